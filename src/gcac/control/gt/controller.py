"""``GT``: the paper's controller (Kim, Cho & Kim) -- exposure time AND gain, chosen every
decision by Gaussian-process Bayesian optimization of NEWG over images synthesized from
the current frame (SPEC 3-4).

One decision, :meth:`GTController._decide`, reads top-down as its named pieces:

1. **calibrating** (:class:`~gcac.control.gt.calibration.OnlineCalibration`): without a
   response curve, two real frames are taken and the curve fitted online;
2. ``seed = prepare_seed(frame)`` (downsampled to ``synth_max_side``, inverse response once);
3. **monitor** (:class:`~gcac.control.gt.monitor.PredictionMonitor`): an online curve that
   stopped predicting the real frames is calibrated again (a failure the light's own drift
   explains does not count; the frames the guard then catches are checked too);
4. **guard** (:class:`~gcac.control.gt.guards.ClipGuard`): a frame too clipped to optimise
   over steps its exposure amount instead;
5. **optimise**: :func:`gcac.optimize.maximize` (fixed hyper-parameters, an acquisition of
   :mod:`gcac.acquisition`) over the candidates of the **search space**
   (:class:`~gcac.control.gt.space.ExposureGainBox`; T's is a
   :class:`~gcac.control.gt.space.GainLine`); each evaluation renders the seed at the
   candidate (with the motion blur of its exposure time:
   :class:`~gcac.control.gt.blur.MotionBlur`) and scores it with the metric
   (:class:`~gcac.control.gt.objective.RenderedMetric`);
   seed points are the frame's own settings (its value known), the previous decision
   (warm start) and the anchors;
6. **hold** (:class:`~gcac.control.gt.hold.HoldRule`): a decision that does not beat the
   current settings by a margin keeps them;
7. **clip cap** (:class:`~gcac.control.gt.clip_cap.ClipCap`; ``saturation_cap=None,
   black_cap=None`` turns it off, the paper's GT): a decision
   predicted to saturate more than ``saturation_cap`` or blacken more than ``black_cap``
   of the pixels is moved back to that amount (no guard / optimizer limit cycle, no dive
   into a black frame that NEWG scores 0);
8. **rate limit** (:class:`~gcac.control.gt.rate_limit.RateLimit`): the decision becomes a
   goal reached in steps the trackers survive, except a clipped frame (the guard jumps),
   the compensation of a measured light change (passes at once) and a **far move**
   (:class:`~gcac.control.gt.far_move.FarMove`: the first decision, one more than
   ``far_stops`` from the frame, or one from a badly exposed frame, applied at once).

Between 3-4 and 5 the **trigger** (:class:`~gcac.control.gt.trigger.ChangeTrigger`) asks
whether anything changed since the last decision; if not, the frame only steps on
towards the goal (or holds). A recalibration's probe is reached through the rate limit as
well, so the tracker survives it (start-up's applies at once). ``control.get("GT", preset="paper")`` is the
controller as published (:data:`PRESETS`).

Every option is checked when the controller is built (ValueError naming it). Why each
default is what it is: the decision records in docs/decisions/ (each option names its own).

Where new rules go: a rule that decides *whether* to re-optimise (an event trigger) is a
piece beside the monitor, asked before step 5; one that shapes the command (smoothing,
rate limits) a piece after the hold rule; what a candidate costs (saturated area, motion
blur from ``frame.meta``) belongs to the objective; each with its options, ``reset()``
and checks, built in ``__init__`` and reset in :meth:`GTController.reset`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ...optimize import CORNERS
from ...types import Command, Frame, exposure_amount_us
from .._options import check_bool, check_instance, check_int, check_number
from ..base import ControllerBase, StepRecord
from .blur import MotionBlur
from .calibration import OnlineCalibration
from .guards import ClipGuard, white_fraction
from .hold import HoldRule
from .clip_cap import ClipCap
from .monitor import PredictionMonitor, quantile_residual
from .objective import RenderedMetric
from .far_move import FarMove
from .rate_limit import RateLimit
from .space import ExposureGainBox
from .trigger import ChangeTrigger

__all__ = ["GTController", "quantile_residual", "PRESETS"]

#: Named option sets for :func:`gcac.control.get` (``preset=``). ``"paper"`` is Kim et al.'s GT
#: as published (SPEC 1-4): every decision frame optimised with the max-variance acquisition
#: from the current frame and the warm start alone, calibrated at the exposure bounds,
#: decisions applied at once, no clip caps, no motion blur; the clip guard and the response
#: check stay (without the guard a black frame has nothing to optimise over: SPEC 4's safe
#: fallback). ``"light"`` is GT for a slow CPU: an 80-px seed and 10 evaluations, about 0.3x
#: the decision time at a measured tracking cost (why: docs/decisions/005-light-preset.md).
PRESETS = {
    "paper": dict(acquisition="max_variance", anchors=(), hysteresis=0.0,
                  saturation_cap=None, black_cap=None, black_lift=False, cap_probe=False,
                  calibration="bounds",
                  reoptimize="always", max_stops_per_step=None, far_stops=None,
                  bad_fraction=None, dark_floor=None, motion_blur=False,
                  unknown_pixels="saturated"),
    "light": dict(synth_max_side=80, n_max=10),
}


def _add_note(record: StepRecord, note: str) -> None:
    """Append ``note`` to the step's note ("; "-separated)."""
    record.note = f"{record.note}; {note}" if record.note else note


def _option(piece: str, name: str) -> property:
    """A read-only attribute ``name`` of the controller that is ``piece``'s option."""
    return property(lambda self: getattr(getattr(self, piece), name),
                    doc=f"The ``{name}`` option (held by ``self.{piece}``).")


class GTController(ControllerBase):
    """Exposure + gain by GP-BO over NEWG on synthesized images (the paper's method).

    Options are keywords, grouped by the piece that holds them (its attribute in brackets).

    Parameters
    ----------
    curve : ResponseCurve, optional
        Camera response. None: fitted online by the calibration below.

    **Objective** (``objective``: :class:`~gcac.control.gt.objective.RenderedMetric`)
    metric : {"newg", "ewg"}
        A name of :data:`gcac.metrics.PREPARED_METRIC_METHODS` (NEWG for GT, EWG for T).
    sensor, snr, snr_level, kappa, snr_ref
        NEWG's SNR term (SPEC 1): sensor model, ``"iso"`` / ``"photon"``, level (fraction
        of full scale), weight, reference in dB. Why: docs/decisions/018-newg-parameters.md.
    synth_max_side : int
        Longer side of the seed, px (>= 8). Why 160: docs/decisions/004-seed-size.md.
    motion_blur : bool
        Render each candidate with the motion blur of its exposure time (``blur``:
        :class:`~gcac.control.gt.blur.MotionBlur`; motion from ``frame.meta``'s IMU rate,
        else consecutive frames); False: the paper. Why: docs/decisions/012-motion-blur.md.
    unknown_pixels : {"saturated", "excluded"}
        A darker candidate's view of the seed's saturated pixels: flat saturated patches
        (the paper) or left out. Why: docs/decisions/013-unknown-pixels.md.
    threads : int
        Threads of one evaluation's entropy (>= 1): docs/decisions/020-threads.md.

    **Optimizer** (:func:`gcac.optimize.maximize` over ``space``, an ``ExposureGainBox``)
    hyper : HyperParams, optional
        GP hyper-parameters (the shipped ones: docs/decisions/002-gp-hyperparameters.md).
    n_max, var_tol : int, float
        Evaluations per decision, the current settings included (>= 1); stop below this
        largest posterior variance, x the signal variance (>= 0).
    acquisition : {"gp_mi", "max_variance"} or Acquisition
        A name of :data:`gcac.acquisition.ACQUISITION_METHODS` or an acquisition object
        (max-variance is the paper's; why GP-MI: docs/decisions/001-acquisition-gp-mi.md).
    log_exposure, warm_start : bool
        Exposure on a log axis (ranges beyond a decade); seed with the previous decision.
    anchors : sequence of (u, v)
        Extra seed points of every decision in the unit square (default
        :data:`gcac.optimize.CORNERS` ``[:3]``: least and largest exposure amount, longest
        exposure at the lowest gain), projected by the search space (T: onto its gain
        line). Why: docs/decisions/003-anchors.md.

    **Calibration** (``calibrator``: :class:`~gcac.control.gt.calibration.OnlineCalibration`)
    calibration : {"adaptive", "bounds"}
        ``"adaptive"``: intensity quantiles of the current frame and one ``probe_stops``
        toward mid-grey, reached through the rate limit; ``"bounds"``: the paper's pair at
        the exposure bounds. Why: docs/decisions/006-calibration-probe.md.
    online_model : {"gamma", "gamma_black"}
        Curve model of :func:`gcac.response.fit_online`.
    probe_stops : float
        Distance of the adaptive probe frame, stops in [0.25, 4].
    cap_probe : bool
        A brightening probe stops where a decision would (past ``saturation_cap`` of the
        pixels saturated, else ``white_guard``), at least 0.25 stop out, and the fit takes
        that frame. Why: docs/decisions/007-cap-probe.md.

    **Response check** (``monitor``: :class:`~gcac.control.gt.monitor.PredictionMonitor`)
    refit_tol, refit_after : float, int
        Exponent error of the response (the real frame against the prediction) that fails
        a check, in (0, 1]; failed checks in a row (>= 1) that recalibrate an online curve.
        Why: docs/decisions/009-response-check.md.

    **Guards** (``guard``: :class:`~gcac.control.gt.guards.ClipGuard`)
    clipped_fraction, clipped_factor : float
        Fraction (0, 1] of black or white pixels of a clipped frame; its amount step (> 1).
    white_guard : float
        Fraction (0, 1] of saturated seed pixels above which the amount is halved instead
        of optimised.
    white_guard_jumps : bool
        That halving at once, or at the rate limit. Why: docs/decisions/008-clip-guards.md.

    **Trigger** (``trigger``: :class:`~gcac.control.gt.trigger.ChangeTrigger`)
    reoptimize : {"event", "always"}
        Optimise on events only, or on every decision frame (the paper).
    light_tol_stops, metric_tol, max_interval
        The events: a light change in stops (> 0), a metric fall as a fraction of the last
        decision's value spread (> 0), decision frames between optimisations at most
        (>= 1). Why: docs/decisions/010-event-trigger.md.

    **Hold** (``hold``: :class:`~gcac.control.gt.hold.HoldRule`)
    hysteresis : float
        Keep the current settings unless the decision beats them by this fraction of the
        decision's value spread, in [0, 1) (default 0; why: docs/decisions/014-hold-margin.md).

    **Clip cap** (``cap``: :class:`~gcac.control.gt.clip_cap.ClipCap`)
    saturation_cap, black_cap : float or None
        Largest predicted fraction (0, 1] of saturated (black) pixels a brightening
        (darkening) decision may reach; both None: the paper.
        Why: docs/decisions/015-clip-cap.md.
    black_lift : bool
        Lift a frame with more than ``black_cap`` of its pixels black towards the amount
        where no more than that is predicted black (at most a stop a decision, never past
        ``saturation_cap``). Why: docs/decisions/016-black-lift.md.
    dark_floor : float or None
        Predicted mean intensity in (0, 1) below which a decision may not darken the
        frame (None: off, the paper's). Why: docs/decisions/050-dark-floor.md.

    **Rate limit** (``rate``: :class:`~gcac.control.gt.rate_limit.RateLimit`)
    max_stops_per_step : float or None
        Largest exposure-amount step between a frame and the next command, stops (None:
        decisions apply at once, the paper).
    jump_stops : float
        A measured light change of at least this many stops is compensated at once.
        Why both: docs/decisions/017-rate-limit.md.
    far_stops, bad_fraction : float or None
        A decision more than ``far_stops`` from the frame, one from a frame more than
        ``bad_fraction`` black or saturated, and the first one apply at once (``far_move``:
        :class:`~gcac.control.gt.far_move.FarMove`; None: off).
        Why: docs/decisions/051-far-move.md.

    **kwargs
        ControllerBase options (bounds, settle_frames, max_step_stops, max_step_db).

    Raises
    ------
    ValueError
        Any option outside what is accepted, naming it.
    """

    name = "GT"
    PRESETS = PRESETS

    def __init__(self, *, curve=None, metric: str = "newg", sensor=None, snr: str = "iso",
                 snr_level: float = 0.18, kappa: float = 5.0, snr_ref: float = 20.0,
                 synth_max_side: int = 160, hyper=None, n_max: int = 15, var_tol: float = 0.05,
                 acquisition="gp_mi", log_exposure: bool = False,
                 warm_start: bool = True, refit_tol: float = 0.2, refit_after: int = 3,
                 clipped_fraction: float = 0.9, clipped_factor: float = 4.0,
                 white_guard: float = 0.4, hysteresis: float = 0.0,
                 saturation_cap: float | None = 0.3,
                 black_cap: float | None = 0.1, black_lift: bool = True,
                 dark_floor: float | None = 0.15,
                 reoptimize: str = "event",
                 light_tol_stops: float = 0.25, metric_tol: float = 0.5,
                 max_interval: int = 30, max_stops_per_step: float | None = 0.05,
                 far_stops: float | None = 1.0, bad_fraction: float | None = 0.5,
                 jump_stops: float = 0.5, motion_blur: bool = True,
                 white_guard_jumps: bool = True,
                 anchors=CORNERS[:3], calibration: str = "adaptive",
                 online_model: str = "gamma", probe_stops: float = 1.0,
                 cap_probe: bool = True, threads: int = 1,
                 unknown_pixels: str = "saturated", **kwargs):
        from ... import acquisition as acquisitions
        from ...gp import HyperParams, load_hyperparams
        from ...response import ResponseCurve
        self.initial_curve = check_instance("curve", curve, ResponseCurve,
                                            "a gcac.response.ResponseCurve")
        self.objective = RenderedMetric(metric, sensor=sensor, snr=snr, snr_level=snr_level,
                                        kappa=kappa, snr_ref=snr_ref, threads=threads,
                                        unknown_pixels=unknown_pixels)
        self.synth_max_side = check_int("synth_max_side", synth_max_side, lo=8)
        self.hyper = (load_hyperparams() if check_instance(
            "hyper", hyper, HyperParams, "a gcac.gp.HyperParams") is None else hyper)
        self.n_max = check_int("n_max", n_max, lo=1)
        self.var_tol = check_number("var_tol", var_tol, lo=0)
        self.acquisition = acquisitions.get(acquisition)
        self.log_exposure = check_bool("log_exposure", log_exposure)
        self.warm_start = check_bool("warm_start", warm_start)
        self.anchors = _check_anchors(anchors)
        self.calibrator = OnlineCalibration(calibration=calibration, online_model=online_model,
                                            probe_stops=probe_stops)
        self.guard = ClipGuard(clipped_fraction=clipped_fraction, clipped_factor=clipped_factor,
                               white_guard=white_guard)
        self.monitor = PredictionMonitor(refit_tol=refit_tol, refit_after=refit_after)
        self.hold = HoldRule(hysteresis=hysteresis)
        self.cap = ClipCap(saturation_cap=saturation_cap, black_cap=black_cap,
                           black_lift=black_lift, dark_floor=dark_floor)
        self.trigger = ChangeTrigger(reoptimize=reoptimize, light_tol_stops=light_tol_stops,
                                     metric_tol=metric_tol, max_interval=max_interval)
        self.rate = RateLimit(max_stops_per_step=max_stops_per_step, jump_stops=jump_stops)
        self.far_move = FarMove(far_stops=far_stops, bad_fraction=bad_fraction)
        self.blur = MotionBlur(enabled=motion_blur)
        self.white_guard_jumps = check_bool("white_guard_jumps", white_guard_jumps)
        self.cap_probe = check_bool("cap_probe", cap_probe)
        super().__init__(**kwargs)
        self.space = self._make_space()

    def _make_space(self) -> ExposureGainBox:
        """The search space (T overrides it)."""
        return ExposureGainBox(self.bounds, log_exposure=self.log_exposure)

    # -- the pieces' options under their option names (read-only) -----------------------
    metric, sensor, snr, snr_level, kappa, snr_ref, threads, unknown_pixels = (
        _option("objective", n) for n in ("metric", "sensor", "snr", "snr_level", "kappa",
                                          "snr_ref", "threads", "unknown_pixels"))
    clipped_fraction, clipped_factor, white_guard = (
        _option("guard", n) for n in ("clipped_fraction", "clipped_factor", "white_guard"))
    refit_tol, refit_after = (_option("monitor", n) for n in ("refit_tol", "refit_after"))
    calibration, online_model, probe_stops = (
        _option("calibrator", n) for n in ("calibration", "online_model", "probe_stops"))
    hysteresis = _option("hold", "hysteresis")
    saturation_cap, black_cap, black_lift, dark_floor = (_option("cap", n) for n in (
        "saturation_cap", "black_cap", "black_lift", "dark_floor"))
    reoptimize, light_tol_stops, metric_tol, max_interval = (
        _option("trigger", n) for n in ("reoptimize", "light_tol_stops", "metric_tol",
                                        "max_interval"))
    max_stops_per_step, jump_stops = (_option("rate", n)
                                      for n in ("max_stops_per_step", "jump_stops"))
    far_stops, bad_fraction = (_option("far_move", n) for n in ("far_stops", "bad_fraction"))
    motion_blur = _option("blur", "enabled")

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        super().reset()
        self.curve = self.initial_curve
        self._prev_x = None             # previous decision, unit square (warm start)
        self._jump = False              # the next decision may jump (after clipped frames)
        self.last_result = None
        for piece in (self.calibrator, self.guard, self.monitor, self.hold, self.cap,
                      self.trigger, self.rate, self.far_move, self.blur, self.objective):
            piece.reset()

    # -- one decision --------------------------------------------------------------------
    def _decide(self, frame: Frame, image, record: StepRecord) -> Command | None:
        from ...synthesis import prepare_seed
        bits = frame.bits if image.dtype.itemsize == 2 else None
        self.monitor.observe(self._index, frame)
        if self.curve is None:
            start = (None if self.calibrator.collecting else self.far_move.startup_factor(
                image, bits, self.synth_max_side, self.guard.clipped_factor,
                self.guard.clipped_fraction))
            if start is not None:
                factor, record.note = start
                return self.space.scale_amount(frame, factor)
            return self._calibrate(frame, image, bits, record)
        t_start = time.perf_counter()
        seed = prepare_seed(image, self.curve, bits=bits, max_side=self.synth_max_side)
        prep_s = time.perf_counter() - t_start
        self.blur.update(frame, seed, full_width=image.shape[1])
        # the check first: a frame the white guard catches right after a decision the clip
        # cap let through is a failed prediction too (a curve fitted with the wrong
        # exponent puts every brightening decision past the cap)
        if self.initial_curve is None and self.monitor.failed(frame, seed.image, record,
                                                              index=self._index):
            self.curve = None
            self.calibrator.reset()
            self._forget()
            command = self._calibrate(frame, image, bits, record)
            record.note = f"response stopped predicting frames: recalibrating; {record.note}"
            return command
        clipped = self.guard.step(seed)
        if clipped is not None:
            factor, record.note = clipped
            if self.guard.is_clipped(seed) or self.white_guard_jumps:
                self._forget()
                self._jump = True   # the tracker lost these frames: the way back may jump
                return self.space.scale_amount(frame, factor)
            # a frame with much saturated but a trackable rest: stepped down at the rate,
            # on from the step already under way (not from a lagging camera's settings)
            self.monitor.forget()
            self.trigger.reset()
            return self.rate.limit(frame, self.space.scale_amount(frame, factor))
        event = self.trigger.due(frame, seed, lambda: self._frame_metric(frame, seed, record))
        if event is None:
            return self._keep(frame, record)
        record.extra["event"] = event
        return self._optimize(frame, image, bits, record, seed=seed, prep_s=prep_s)

    def _between_decisions(self, frame: Frame) -> Command | None:
        """Settling frames step on towards the goal (the rate limit's), if any."""
        self.monitor.observe(self._index, frame)   # the light's drift reads settling frames
        return self.rate.step(frame) if self.rate.pending else None

    def _damped(self, wanted: Command, sent: Command) -> None:
        self.rate.held_back(wanted, sent)

    def _forget(self) -> None:
        """A fallback took over: no prediction to check, no goal, optimise next time."""
        self.monitor.forget()
        self.rate.clear()
        self.trigger.reset()

    def _keep(self, frame: Frame, record: StepRecord) -> Command | None:
        """No event: step on towards the goal, or hold (None)."""
        record.extra["held"] = True
        command = self.rate.step(frame)
        record.note = ("no event: stepping towards the decision" if command is not None
                       else "no event: keeping the decision")
        return command

    def _frame_metric(self, frame: Frame, seed, record: StepRecord) -> float:
        """The metric of the frame itself (its seed at its own settings). No synthetic
        blur: the frame already holds its own motion blur, so a camera that starts moving
        lowers it as it lowers the tracker's image (and a held frame never needs the
        motion estimate)."""
        t0, g0 = float(frame.exposure_us), float(frame.gain_db)
        timers = {"synthesis": 0.0, "metric": 0.0}
        record.metric = self.objective.scorer(seed, t0, g0, timers)(t0, g0)
        record.metric_ms += timers["metric"] * 1e3
        return record.metric

    def _blur(self):
        """The candidates' motion blur (None when off)."""
        return self.blur if self.blur.enabled else None

    def _calibrate(self, frame: Frame, image, bits, record: StepRecord) -> Command:
        step = self.calibrator.step(frame, image, bits, bounds=self.bounds,
                                     gain_db=self.space.calibration_gain_db(frame),
                                     settle_frames=self.settle_frames,
                                     approaching=self.rate.pending,
                                     far_enough=self._probe_capped(image, bits))
        record.note = step.note
        if step.curve is None:
            # a recalibration's probe is reached in steps the tracker survives; start-up's
            # at once (nothing there worth keeping) unless it would saturate the frame
            cap = self.saturation_cap if self.saturation_cap is not None else self.white_guard
            jump = self.far_move.probe_at_once(
                image, bits, self.synth_max_side,
                exposure_amount_us(step.command.exposure_us, step.command.gain_db)
                / max(exposure_amount_us(float(frame.exposure_us), float(frame.gain_db)), 1e-9),
                cap if self.cap_probe else None)
            return self.rate.limit(frame, step.command, jump=jump)
        self.curve = step.curve
        self.rate.clear()
        return self._optimize(frame, image, bits, record)

    def _probe_capped(self, image, bits) -> bool:
        """A brightening probe goes no further than a decision may: past the saturation
        cap (else the white guard) it would saturate what the guard then jumps back from.
        Counted only while a brightening probe is under way."""
        if not (self.cap_probe and self.calibrator.probing_brighter):
            return False
        limit = self.saturation_cap if self.saturation_cap is not None else self.white_guard
        return white_fraction(image, bits, self.synth_max_side) > limit

    def _optimize(self, frame: Frame, image, bits, record: StepRecord, *, seed=None,
                  prep_s: float = 0.0) -> Command:
        from ...optimize import maximize
        from ...synthesis import prepare_seed
        t_start = time.perf_counter() - prep_s
        if seed is None:
            seed = prepare_seed(image, self.curve, bits=bits, max_side=self.synth_max_side)
            prep_s = time.perf_counter() - t_start
        t0, g0 = float(frame.exposure_us), float(frame.gain_db)
        timers = {"synthesis": prep_s, "metric": 0.0}
        score = self.objective.scorer(seed, t0, g0, timers, blur=self._blur())
        space = self.space

        def objective(u, v):
            return score(*space.settings(u, v))

        here = space.current(frame)
        # The current settings' own value, computed here so the hold rule's baseline is
        # the current frame even if the optimizer skipped a seed.
        try:
            current_value = float(objective(*here))
        except Exception:  # noqa: BLE001 - a failed evaluation is a missing baseline
            current_value = float("nan")
        result = maximize(objective, seeds=self._seeds(here, current_value), hyper=self.hyper,
                          candidates=space.candidates, acquisition=self.acquisition,
                          var_tol=self.var_tol,
                          n_max=max(1, self.n_max - 1))   # the current value was one call
        self.last_result = result
        x = result.x
        if self.hold.holds(result, current_value):
            x = here
            record.extra["held"] = True
        self._prev_x = (float(x[0]), float(x[1]))
        self.monitor.remember(seed, t0, g0, self._index)
        total = time.perf_counter() - t_start
        record.evaluations = int(result.n_evaluations) + 1
        record.synthesis_ms = timers["synthesis"] * 1e3
        record.metric_ms = timers["metric"] * 1e3
        record.gp_ms = max(total - timers["synthesis"] - timers["metric"], 0.0) * 1e3
        record.metric = current_value
        record.extra["stop_reason"] = result.stop_reason
        command = Command(*space.settings(*x))
        capped, note = self.cap.limit(seed, exposure_amount_us(t0, g0),
                                      exposure_amount_us(command.exposure_us, command.gain_db))
        if capped is not None:
            command = space.with_amount(command, capped)
            _add_note(record, note)
        values = np.asarray(result.values, dtype=float)
        spread = float(np.nanmax(values) - np.nanmin(values)) if values.size else 0.0
        light = self.trigger.light_stops
        decided = self.bounds.clip(command)
        self.trigger.remember(seed, t0, g0, decided, spread)
        # the compensation of a light change the tracker already saw passes at once, and so
        # do the first decision after clipped frames (nothing left to keep tracking) and a
        # far move, after which the next decision frame optimises from where it landed
        jump, self._jump = self._jump, False
        far = self.far_move.far(frame, seed, decided, self._index)
        self.far_move.decided()
        if far is not None:
            _add_note(record, far)
            if self.far_move.refine:
                self.trigger.optimise_next("the last decision was a far move")
        if self.far_move.undoing:
            light = None          # a move back from a far move is reached at the rate
            _add_note(record, "undoes a far move: at the rate")
        return self.rate.limit(frame, command, jump=jump or far is not None,
                               allowance_stops=-light if light is not None else 0.0)

    def _seeds(self, here, current_value: float) -> list:
        """The optimizer's seeds: the current settings (value known when finite), the
        previous decision (warm start), then the anchors not already among them."""
        points = [here]
        if self.warm_start and self._prev_x is not None:
            points.append(tuple(self._prev_x))
        for anchor in self.anchors:
            point = self.space.project(anchor)
            if all(abs(point[0] - p[0]) + abs(point[1] - p[1]) > 1e-9 for p in points):
                points.append(point)
        seeds = [(p, None) for p in points]
        if math.isfinite(current_value):
            seeds[0] = (points[0], current_value)
        return seeds


def _check_anchors(anchors) -> tuple:
    try:
        out = tuple((float(a), float(c)) for a, c in anchors)
    except (TypeError, ValueError):
        raise ValueError(f"anchors must be a sequence of (u, v) pairs in the unit square, "
                         f"got {anchors!r}") from None
    if any(not (0 <= a <= 1 and 0 <= c <= 1) for a, c in out):
        raise ValueError(f"anchors must lie in the unit square, got {anchors!r}")
    return out
