"""``GT``: the paper's controller (Kim, Cho & Kim) -- exposure time AND gain, chosen every
decision by Gaussian-process Bayesian optimization of NEWG over images synthesized from
the current frame (SPEC 3-4).

One decision:

1. ``seed = prepare_seed(frame)`` (downsampled to ``synth_max_side``, inverse response
   once);
2. the optimizer (:func:`gcac.optimize.maximize`, fixed hyper-parameters, max-variance
   acquisition) asks for ``(u, v)`` in the unit square = ``(exposure, gain)`` in the
   controller's bounds; each ask renders the seed there (one lookup per pixel) and scores
   it with NEWG, whose SNR term comes from the sensor model at that gain;
3. seed points: the frame's own settings and the previous decision (warm start);
4. the decision is the posterior-mean argmax over the candidate grid, clipped (and damped).

Response curve: a calibration (``curve=``), or fitted online from two real frames
(:func:`gcac.response.fit_online`, intensities paired by quantile): the paper takes them
at the exposure bounds (``calibration="bounds"``); by default we pair the current frame
with one two stops toward mid-grey, which keeps most levels unclipped in both -- and
refitted when it stops predicting the next real frame: the quantiles of the real frame
are compared with those of its prediction from the previous seed (distributions, not
pixels, so small motion does not count). No free brightness scale is fitted: for a
power-law response a wrong gamma is exactly a brightness scale, so a scale would hide it.
The check measures what the fit estimates: the fit reads ``1/gamma = ln rho / ln k`` off
the intensity ratio ``rho`` of two frames ``k`` apart in exposure, so a curve with the wrong
exponent mispredicts every level by the same *ratio*, ``k^(1/gamma_true - 1/gamma_fit)``;
the residual is the median ``|ln(real / predicted)| / |ln k|`` over the quantile pairs the
fit itself would use (256 levels, neither black nor saturated in either, at least 8),
i.e. the error of the curve's exponent, whatever the step size and the brightness. (The
first version compared absolute intensities over 32 quantiles with 4 needed: a wrong
curve showed up only in the few unclipped dark levels of a bright frame, as a small
difference, or not at all -- with the shipped defaults GT never refitted after a tone
change, curve error 0.28.) A light change therefore also fails a check, but a step fails
one check, not several: a residual above ``refit_tol`` (default 0.2: a render one stop
away off by 15 %) on ``refit_after`` (3) consecutive checks with an exposure change of at
least a quarter stop triggers a new calibration. Measured (tests/test_control_gt.py,
simulated scenes at 320x240, noise seeds 0-2): with a correct curve 0.06 on the static
view, up to 0.10 on the corridor, 0.035 on the office; after the camera switched to a
gamma-2.2 LUT, 0.55 on every check (theory: 1 - 1/2.2 = 0.545) -- hence 0.2, three
in a row. The cost, measured: a light *ramp* the controller follows fails consecutive
checks like a wrong curve would (the frames come out darker than predicted each time),
so the tunnel entry now triggers one needless recalibration per run (noise seeds 0-5;
refitted gamma 0.88-0.90 where the camera is linear, the old check: one in seeds 0-2),
and the random-light soak one per ~1,000 steps (was one per ~5,000); corridor, office
and sunset: none in seeds 0-5. A held setting predicts itself, so the check only runs
when the settings change.

Frames that are almost entirely clipped (more than ``clipped_fraction`` of the pixels
black or white) carry no information to optimise over: the controller then steps the
exposure amount by ``clipped_factor`` (x4 up or down, exposure first, then gain) until
the image is back in range -- a safe fallback, noted in the step record. Frames with more
than ``white_guard`` of their pixels saturated step down by half (their darker renders
are unknown where saturated). A decision that would not beat the current settings by
``hysteresis`` of the values' spread keeps them (no wandering along the flat ridge).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .._image import downsample, to_float, to_gray
from ..noise import IMX174, predict_snr_db
from ..types import Command, Frame
from ..optimize import CORNERS
from .ae import split_exposure_amount
from .base import ControllerBase, StepRecord

__all__ = ["GTController"]


class GTController(ControllerBase):
    """Exposure + gain by GP-BO over NEWG on synthesized images (the paper's method).

    Parameters
    ----------
    curve : ResponseCurve, optional
        Camera response. None: fitted online from two frames at the exposure bounds.
    metric : {"newg", "ewg"}
        The objective (NEWG for GT; the T controller uses EWG).
    sensor : SensorModel, optional
        Noise model for NEWG's SNR term (default: IMX174-like).
    snr : {"iso", "photon"}
        SNR definition (SPEC 1).
    snr_level : float
        Output level of the ISO SNR, fraction of full scale.
    kappa, snr_ref : float
        NEWG's weights (SPEC 1).
    synth_max_side : int
        Longer side of the seed the candidates are rendered from, pixels.
    hyper : HyperParams, optional
        GP hyper-parameters (default: the shipped ones, or ``gcac tune-gp`` output).
    n_max : int
        Evaluation budget per decision.
    var_tol : float
        Stop when the largest posterior variance falls below ``var_tol`` x signal variance.
    acquisition : {"gp_mi", "max_variance"}
        GP-MI by default: on the authors' real grids it decides better than the paper's
        max-variance rule at the same budget (bench/optimizer.py, BENCHMARKS.md).
    log_exposure : bool
        Map exposure to the unit interval in log scale (for ranges beyond a decade).
    warm_start : bool
        Seed the optimizer with the previous decision.
    refit_tol : float
        Prediction residual that counts as a failed check: the error of the response
        curve's exponent implied by the real frame (module docstring), dimensionless.
    refit_after : int
        Consecutive failed checks that trigger recalibration.
    clipped_fraction, clipped_factor : float
        The clipped-frame fallback (module docstring).
    white_guard : float
        Fraction of saturated seed pixels above which the controller steps the exposure
        amount down by half instead of optimizing: a saturated pixel cannot be rendered
        darker (SPEC 2 marks it unknown), so from such a seed every darker candidate
        looks no better and the optimizer would stay overexposed. 0.4 (was 0.25): at
        0.25 the GP's one-stop-brighter choices tripped the guard on the next frame and
        the loop (up, guard, down) broke tracking on sunset (bench/results/controllers.md;
        with 0.4 and hysteresis 0.2, CI-size corridor failures 5 -> 2, sunset gain 0 dB).
    anchors : sequence of (u, v)
        Extra seed points of every decision, in the unit square (default: three of
        :data:`gcac.optimize.CORNERS` -- the least and the largest exposure amount and the
        longest exposure at the lowest gain). From a seed far from the optimum -- the
        lights just went off -- the metric is flat near zero around the current settings
        and a local search sees nothing; the anchors give the GP the landscape's shape for
        3 of the ``n_max`` evaluations (T projects them onto its gain line). The fourth
        corner (shortest exposure, highest gain) helps on the authors' grids but measured
        worse on the simulated scenes (CI-size corridor failures above AE's, gain no longer
        low in bright light), so it is not a default.
    hysteresis : float
        Keep the current settings unless the decision's predicted metric beats the
        current frame's by this fraction of the spread of the values seen in the
        decision: the NEWG landscape has a long, nearly flat ridge of equal exposure
        amount (exposure traded for gain), and without it the decision wanders along
        the ridge from frame to frame on noise alone.
    gain_db : float, optional
        The fixed gain of the exposure-only subclass (T); unused by GT.
    calibration : {"adaptive", "bounds"}
        Online fit frames: ``"adaptive"`` (default) pairs the current frame with one two
        stops toward mid-grey; ``"bounds"`` is the paper's pair at the exposure bounds
        (often mostly black or saturated at one end, which leaves few usable levels).
    online_model : str
        Curve model of :func:`gcac.response.fit_online` ("gamma", "gamma_black", ...).
    **kwargs
        ControllerBase options (bounds, settle_frames, max_step_stops, max_step_db).
    """

    name = "GT"
    fixed_gain = False

    def __init__(self, *, curve=None, metric: str = "newg", sensor=None, snr: str = "iso",
                 snr_level: float = 0.18, kappa: float = 5.0, snr_ref: float = 20.0,
                 synth_max_side: int = 160, hyper=None, n_max: int = 15, var_tol: float = 0.05,
                 acquisition: str = "gp_mi", log_exposure: bool = False,
                 warm_start: bool = True, refit_tol: float = 0.2, refit_after: int = 3,
                 clipped_fraction: float = 0.9, clipped_factor: float = 4.0,
                 white_guard: float = 0.4, hysteresis: float = 0.2,
                 anchors=CORNERS[:3],
                 gain_db: float | None = None, calibration: str = "adaptive",
                 online_model: str = "gamma", **kwargs):
        from ..gp import load_hyperparams
        if metric not in ("newg", "ewg"):
            raise ValueError(f'metric must be "newg" or "ewg", got {metric!r}')
        if snr not in ("iso", "photon"):
            raise ValueError(f'snr must be "iso" or "photon", got {snr!r}')
        if not (isinstance(n_max, (int, np.integer)) and n_max >= 1):
            raise ValueError(f"n_max must be an integer >= 1, got {n_max!r}")
        if synth_max_side < 8:
            raise ValueError(f"synth_max_side must be >= 8 pixels, got {synth_max_side}")
        self.initial_curve = curve
        self.metric, self.snr, self.snr_level = metric, snr, snr_level
        self.sensor = IMX174 if sensor is None else sensor
        self.kappa, self.snr_ref = kappa, snr_ref
        self.synth_max_side = int(synth_max_side)
        self.hyper = load_hyperparams() if hyper is None else hyper
        self.n_max, self.var_tol, self.acquisition = int(n_max), var_tol, acquisition
        self.log_exposure, self.warm_start = log_exposure, warm_start
        self.refit_tol, self.refit_after = refit_tol, refit_after
        self.clipped_fraction, self.clipped_factor = clipped_fraction, clipped_factor
        if not 0 < white_guard <= 1:
            raise ValueError(f"white_guard must be in (0, 1], got {white_guard}")
        if not 0 <= hysteresis < 1:
            raise ValueError(f"hysteresis must be in [0, 1), got {hysteresis}")
        self.white_guard, self.hysteresis = white_guard, hysteresis
        self.anchors = tuple((float(a), float(c)) for a, c in anchors)
        if any(not (0 <= a <= 1 and 0 <= c <= 1) for a, c in self.anchors):
            raise ValueError(f"anchors must lie in the unit square, got {anchors!r}")
        if calibration not in ("adaptive", "bounds"):
            raise ValueError(f'calibration must be "adaptive" or "bounds", got {calibration!r}')
        self.gain_db = gain_db
        self.calibration, self.online_model = calibration, online_model
        super().__init__(**kwargs)
        self._candidates = self._make_candidates()

    # -- state -----------------------------------------------------------------------------
    def reset(self) -> None:
        super().reset()
        self.curve = self.initial_curve
        self._calib: list = []          # frames collected for the online fit
        self._calib_targets: tuple = ()
        self._calib_wait = 0
        self._prev_seed = None          # (seed object, exposure_us, gain_db) of the last decision
        self._prev_x = None             # previous decision, unit square
        self._refit_failures = 0
        self._snr_cache: dict = {}      # ISO SNR by gain (a function of gain alone)
        self.last_result = None

    def _make_candidates(self) -> np.ndarray:
        u = np.linspace(0.0, 1.0, 39)
        if self.fixed_gain:
            v0 = self._fixed_v()
            return np.column_stack([u, np.full_like(u, v0)])
        v = np.linspace(0.0, 1.0, 13)
        uu, vv = np.meshgrid(u, v)
        return np.column_stack([uu.ravel(), vv.ravel()])

    def _fixed_gain_db(self) -> float:
        return self.bounds.gain_db_min if self.gain_db is None else float(self.gain_db)

    def _fixed_v(self) -> float:
        b = self.bounds
        return float(np.clip((self._fixed_gain_db() - b.gain_db_min)
                             / (b.gain_db_max - b.gain_db_min), 0.0, 1.0))

    # -- one decision ------------------------------------------------------------------------
    def _decide(self, frame: Frame, image, record: StepRecord) -> Command | None:
        from ..synthesis import prepare_seed
        bits = frame.bits if image.dtype.itemsize == 2 else None
        if self.curve is None:
            return self._calibrate(frame, image, bits, record)
        t_start = time.perf_counter()
        seed = prepare_seed(image, self.curve, bits=bits, max_side=self.synth_max_side)
        prep_s = time.perf_counter() - t_start
        small = seed.image
        dark = float(np.mean(small <= 2.0 / 255.0))
        white = float(np.mean(seed.saturated))
        if dark > self.clipped_fraction or white > min(self.white_guard, self.clipped_fraction):
            if dark > self.clipped_fraction and dark > white:
                factor = self.clipped_factor
            elif white > self.clipped_fraction:
                factor = 1.0 / self.clipped_factor
            else:
                factor = 0.5
            record.note = (f"fallback: {100 * max(dark, white):.0f} % of pixels "
                           f"{'black' if factor > 1 else 'white'}; exposure amount x{factor:g}")
            self._prev_seed = None
            if self.fixed_gain:
                return Command(frame.exposure_us * factor, self._fixed_gain_db())
            amount = frame.exposure_us * 10.0 ** (frame.gain_db / 20.0) * factor
            return split_exposure_amount(amount, self.bounds)
        if self._check_prediction(frame, small, record):
            self.curve = None
            self._calib, self._calib_wait, self._refit_failures = [], 0, 0
            command = self._calibrate(frame, image, bits, record)
            record.note = f"response stopped predicting frames: recalibrating; {record.note}"
            return command
        return self._optimize(frame, image, bits, record, seed=seed, prep_s=prep_s)

    def _optimize(self, frame: Frame, image, bits, record: StepRecord, *, seed=None,
                  prep_s: float = 0.0) -> Command:
        from ..optimize import maximize
        from ..synthesis import prepare_seed
        t_start = time.perf_counter() - prep_s
        if seed is None:
            seed = prepare_seed(image, self.curve, bits=bits, max_side=self.synth_max_side)
            prep_s = time.perf_counter() - t_start
        t0, g0 = float(frame.exposure_us), float(frame.gain_db)
        timers = {"synthesis": prep_s, "metric": 0.0}
        score = self._scorer(seed, t0, g0, timers)
        b = self.bounds

        def objective(u, v):
            exposure_us, gain_db = b.from_unit(u, v, log_exposure=self.log_exposure)
            return score(float(exposure_us), float(gain_db))

        here = b.clip(Command(t0, g0))
        u0, v0 = b.to_unit(here.exposure_us, here.gain_db, log_exposure=self.log_exposure)
        if self.fixed_gain:
            v0 = self._fixed_v()
        # The current settings' own value, computed here so the hysteresis baseline is
        # the current frame even if the optimizer skipped a seed.
        try:
            current_value = float(objective(float(u0), float(v0)))
        except Exception:  # noqa: BLE001 - a failed evaluation is a missing baseline
            current_value = float("nan")
        points = [(float(u0), float(v0))]
        if self.warm_start and self._prev_x is not None:
            points.append(tuple(self._prev_x))
        for a, c in self.anchors:
            point = (a, self._fixed_v() if self.fixed_gain else c)
            if all(abs(point[0] - p[0]) + abs(point[1] - p[1]) > 1e-9 for p in points):
                points.append(point)
        seeds = [(p, None) for p in points]
        if math.isfinite(current_value):
            seeds[0] = (points[0], current_value)
        result = maximize(objective, seeds=seeds, hyper=self.hyper, candidates=self._candidates,
                          acquisition=self.acquisition, var_tol=self.var_tol,
                          n_max=max(1, self.n_max - 1))   # the current value was one call
        self.last_result = result
        u, v = result.x
        values = np.asarray(result.values, dtype=float)
        if values.size >= 2 and math.isfinite(current_value) and self.hysteresis > 0:
            spread = float(np.nanmax(values) - np.nanmin(values))
            if result.value - current_value <= self.hysteresis * spread:
                u, v = float(u0), float(v0)
                record.extra["held"] = True
        exposure_us, gain_db = b.from_unit(u, v, log_exposure=self.log_exposure)
        self._prev_x = (float(u), float(v))
        self._prev_seed = (seed, t0, g0)
        total = time.perf_counter() - t_start
        record.evaluations = int(result.n_evaluations) + 1
        record.synthesis_ms = timers["synthesis"] * 1e3
        record.metric_ms = timers["metric"] * 1e3
        record.gp_ms = max(total - timers["synthesis"] - timers["metric"], 0.0) * 1e3
        record.metric = current_value
        record.extra["stop_reason"] = result.stop_reason
        return Command(float(exposure_us), float(gain_db))

    def _scorer(self, seed, t0: float, g0: float, timers: dict):
        """``score(exposure_us, gain_db) -> metric`` of the seed rendered there (timed)."""
        from ..metrics.ewg import ewg_prepared
        from ..metrics.newg import newg_prepared
        seed_level = None
        if self.metric == "newg" and self.snr == "photon":
            seed_level = float(np.mean(seed.linear))

        def score(exposure_us: float, gain_db: float) -> float:
            ts = time.perf_counter()
            img, mask = seed.render(exposure_us, gain_db, seed_exposure_us=t0, seed_gain_db=g0)
            tm = time.perf_counter()
            if self.metric == "ewg":
                value = ewg_prepared(img, saturated=mask)
            else:
                if self.snr == "iso":
                    snr_db = self._snr_cache.get(gain_db)
                    if snr_db is None:
                        snr_db = predict_snr_db(gain_db, sensor=self.sensor, level=self.snr_level)
                        if len(self._snr_cache) < 4096:
                            self._snr_cache[gain_db] = snr_db
                else:
                    snr_db = predict_snr_db(gain_db, sensor=self.sensor, snr="photon",
                                            exposure_us=exposure_us, seed_exposure_us=t0,
                                            seed_gain_db=g0, seed_level=seed_level)
                value = newg_prepared(img, snr_db, kappa=self.kappa, snr_ref=self.snr_ref,
                                      saturated=mask)
            te = time.perf_counter()
            timers["synthesis"] += tm - ts
            timers["metric"] += te - tm
            return float(value)
        return score

    # -- response curve: online fit and its check --------------------------------------------
    def _calibration_targets(self, frame: Frame, image, bits) -> tuple[float, float]:
        """The two exposures of the online fit (same gain)."""
        b = self.bounds

        def snap(t: float) -> float:  # what the camera will really be sent (increments)
            return float(b.clip(Command(t, b.gain_db_min)).exposure_us)

        if self.calibration == "bounds":
            return snap(b.exposure_us_min), snap(b.exposure_us_max)
        t0 = snap(frame.exposure_us)
        mean = float(to_float(downsample(to_gray(image), 64), bits).mean())
        up, down = snap(min(t0 * 4.0, b.exposure_us_max)), snap(max(t0 / 4.0, b.exposure_us_min))
        # Two stops toward mid-grey; the other way when the box does not allow it; the
        # larger ratio when neither direction has two stops.
        if up / t0 >= 2.0 and (mean < 0.5 or t0 / down < 2.0):
            second = up
        elif t0 / down >= 2.0:
            second = down
        else:
            second = up if up / t0 >= t0 / down else down
        return t0, second

    def _calibrate(self, frame: Frame, image, bits, record: StepRecord) -> Command:
        from ..response import ResponseCurve, fit_online
        if not self._calib_targets:
            self._calib_targets = self._calibration_targets(frame, image, bits)
        targets = self._calib_targets
        gain = self._fixed_gain_db() if self.fixed_gain else self.bounds.clip(
            Command(frame.exposure_us, frame.gain_db)).gain_db
        want = targets[len(self._calib)]
        if abs(frame.exposure_us - want) <= 0.02 * want + 1.0:
            self._calib.append((image, float(frame.exposure_us), float(frame.gain_db), bits))
            self._calib_wait = 0
        else:
            self._calib_wait += 1
        if len(self._calib) == 2:
            (ia, ta, ga, bits_a), (ib, tb, gb, _) = self._calib
            self._calib, self._calib_targets, self._refit_failures = [], (), 0
            try:
                self.curve = fit_online(ia, ta, ib, tb, gain_a_db=ga, gain_b_db=gb,
                                        bits=bits_a or 8, model=self.online_model)
                record.note = f"response fitted online ({self.curve.name})"
            except Exception as exc:  # noqa: BLE001 - any failed fit falls back, never locks up
                self.curve = ResponseCurve.linear()
                record.note = f"fallback: online response fit failed ({exc}); using linear"
            return self._optimize(frame, image, bits, record)
        if self._calib_wait > self.settle_frames + 4:
            self.curve = ResponseCurve.linear()
            self._calib, self._calib_targets = [], ()
            record.note = ("fallback: the camera did not apply the calibration exposures; "
                           "using a linear response")
            return self._optimize(frame, image, bits, record)
        want = targets[len(self._calib)]
        record.note = f"calibrating response: frame {len(self._calib) + 1}/2 at {want:.0f} us"
        return Command(want, gain)

    def _check_prediction(self, frame: Frame, small: np.ndarray, record: StepRecord) -> bool:
        """True when the curve has failed ``refit_after`` consecutive prediction checks."""
        if self._prev_seed is None or self.initial_curve is not None:
            return False
        seed, t_prev, g_prev = self._prev_seed
        change = abs(math.log2(frame.exposure_us / t_prev)) + abs(frame.gain_db - g_prev) / 6.02
        if change < 0.25:
            return False
        pred, unknown = seed.render(float(frame.exposure_us), float(frame.gain_db),
                                    seed_exposure_us=t_prev, seed_gain_db=g_prev)
        top = 1.0 if unknown is None else 1.0 - float(unknown.mean()) - 0.02
        log_k = (math.log(frame.exposure_us / t_prev)
                 + (frame.gain_db - g_prev) / 20.0 * math.log(10.0))
        residual = quantile_residual(pred, small, log_k=log_k, top=top)
        record.extra["prediction_residual"] = residual
        if residual is None:
            return False
        self._refit_failures = self._refit_failures + 1 if residual > self.refit_tol else 0
        return self._refit_failures >= self.refit_after


def quantile_residual(pred: np.ndarray, real: np.ndarray, *, log_k: float, top: float = 1.0,
                      n: int = 256, low: float = 0.02, high: float = 1.0 - 2.0 / 255.0):
    """The response curve's exponent error implied by a real frame and its prediction.

    Parameters
    ----------
    pred, real : ndarray of shape (h, w), float in [0, 1]
        The prediction (the previous seed rendered at the real frame's settings) and the
        real frame, one size.
    log_k : float
        ``ln`` of the exposure-amount ratio between the real frame and the seed.
    top : float
        Leave out the quantiles above ``top``: where the prediction is only a lower bound
        (pixels saturated in the seed, rendered darker).
    n, low, high :
        Quantile levels and the black / saturation thresholds, as the online fit pairs
        intensities (:func:`gcac.response.online.pixel_pairs`).

    Returns
    -------
    float or None
        Median ``|ln(real / pred)| / |ln k|`` over the quantile levels unclipped in both
        (for power-law curves exactly ``|1/gamma_true - 1/gamma_curve|``; comparing
        distributions, not pixels, makes it insensitive to small motion); None when fewer
        than 8 levels are usable (the online fit's own minimum) or ``|ln k| < 1e-3``.
    """
    if abs(log_k) < 1e-3:
        return None
    levels = np.linspace(0.0, 1.0, n + 2)[1:-1]
    levels = levels[levels <= top]
    if levels.size < 8:
        return None
    qp, qr = np.quantile(pred, levels), np.quantile(real, levels)
    ok = (qp > low) & (qp < high) & (qr > low) & (qr < high)
    if ok.sum() < 8:
        return None
    return float(np.median(np.abs(np.log(qr[ok]) - np.log(qp[ok])))) / abs(log_k)
