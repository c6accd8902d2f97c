"""Metric fidelity: is a metric's best setting really the best one for a vision pipeline?

For one scene instant and illuminance, :func:`fidelity` captures, at every point of an
exposure x gain grid, ``n_pairs + 1`` consecutive frames of the *moving* simulated camera
(:meth:`SimulatedCamera.capture` at ``t_s, t_s + dt, ...``, ``dt = max(exposure,
readout)`` as the camera's own frame period) and scores the setting twice:

- by **downstream tracking**: :func:`gcac.evaluate.tracking.track_pair` (ORB, ratio test,
  RANSAC homography) between consecutive frames, with the true frame-to-frame homography
  (:func:`~gcac.evaluate.tracking.relative_homographies` of ``Frame.meta["homography"]``);
  the setting's tracking quality is the mean inlier count over the pairs (and the fraction
  of failed pairs: < ``min_inliers`` inliers or motion error on the 5 x 5 image grid >
  ``max_motion_error_px``, the pair judge's ``rule="grid"``);
- by **each metric**, averaged over the same frames. NEWG is stored as its pieces
  (``G_t``, ``e_bar`` and the mean linear level per frame), so any SNR definition, ``L_ref``
  and ``kappa`` is evaluated afterwards without capturing again
  (:meth:`FidelityGrid.metric_grid`).

:meth:`FidelityGrid.score` gives the tracking quality at a metric's arg-max as a fraction of
the best setting's on the grid (1 = the metric picks a tracking-optimal setting).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._image import prepare, to_float, to_gray
from .._progress import Progress
from ..metrics import mean_intensity, shim2014, zhang2017
from ..metrics.ewg import ewg_terms
from ..noise import IMX174, SensorModel, predict_snr_db
from ..types import Bounds
from .sweep import grid_axes
from .tracking import make_orb, relative_homographies, track_pair

__all__ = ["FidelityGrid", "FidelityScore", "fidelity", "BASELINES"]

#: Metrics stored per setting besides NEWG / EWG's pieces.
BASELINES = ("shim2014", "zhang2017", "mean_intensity")
_BASE_FN = {"shim2014": shim2014, "zhang2017": zhang2017, "mean_intensity": mean_intensity}


@dataclass(frozen=True)
class FidelityScore:
    """Tracking quality at one metric's arg-max.

    Attributes
    ----------
    fraction : float
        Mean inliers at the metric's arg-max / the best mean inliers on the grid, in [0, 1]
        (NaN when no setting tracked at all).
    exposure_us, gain_db : float
        The metric's arg-max.
    inliers : float
        Mean inliers there.
    failures : float
        Fraction of failed pairs there.
    """

    fraction: float
    exposure_us: float
    gain_db: float
    inliers: float
    failures: float


@dataclass(frozen=True)
class FidelityGrid:
    """Tracking quality and metric pieces over an exposure x gain grid (module docstring).

    Attributes
    ----------
    scene : str
    lux : float
        Scene illuminance, lux (the light script's factor at ``t_s`` applies on top).
    t_s : float
        Scene time of the first frame of every setting, s.
    exposure_us : ndarray of shape (n_exp,)
    gain_db : ndarray of shape (n_gain,)
    inliers : ndarray of shape (n_gain, n_exp)
        Mean RANSAC inliers per pair.
    failures : ndarray of shape (n_gain, n_exp)
        Fraction of failed pairs.
    motion_error_px : ndarray of shape (n_gain, n_exp)
        Median motion error against ground truth over the pairs, pixels (inf if all failed).
    pieces : dict of str -> ndarray of shape (n_gain, n_exp)
        Frame means of ``g_t`` (EWG), ``e_bar``, ``level`` (mean linear level), ``mean``
        (mean output intensity) and of the :data:`BASELINES` metrics (raw values).
    light : float
        The scene's light factor at ``t_s``.
    sensor : SensorModel
        The camera's sensor (NEWG's SNR model).
    """

    scene: str
    lux: float
    t_s: float
    exposure_us: np.ndarray
    gain_db: np.ndarray
    inliers: np.ndarray
    failures: np.ndarray
    motion_error_px: np.ndarray
    pieces: dict
    light: float = 1.0
    sensor: SensorModel = field(default=IMX174, repr=False)

    def metric_grid(self, name: str, *, snr: str = "iso", snr_level: float = 0.18,
                    kappa: float = 5.0, snr_ref: float = 20.0) -> np.ndarray:
        """Grid of metric ``name`` to *maximise* (a distance negated), (n_gain, n_exp).

        ``name``: ``"ewg"``, ``"newg"`` (with ``snr``, ``snr_level`` = L_ref, ``kappa``,
        ``snr_ref``: SPEC 1; the photon SNR at each setting's mean linear level) or one of
        :data:`BASELINES`.
        """
        p = self.pieces
        if name == "ewg":
            return p["g_t"].copy()
        if name in BASELINES:
            return -p[name] if name == "mean_intensity" else p[name].copy()
        if name != "newg":
            raise ValueError(f"metric must be ewg, newg or one of {', '.join(BASELINES)}, "
                             f"got {name!r}")
        if not (math.isfinite(kappa) and kappa > 0):
            raise ValueError(f"kappa must be > 0, got {kappa}")
        gains = np.broadcast_to(self.gain_db[:, None], p["g_t"].shape)
        if snr == "iso":
            snr_db = predict_snr_db(gains, sensor=self.sensor, level=snr_level)
        elif snr == "photon":
            exps = np.broadcast_to(self.exposure_us[None, :], p["g_t"].shape)
            snr_db = np.empty(p["g_t"].shape)
            for idx in np.ndindex(snr_db.shape):
                snr_db[idx] = predict_snr_db(
                    float(gains[idx]), sensor=self.sensor, snr="photon",
                    exposure_us=float(exps[idx]), seed_exposure_us=float(exps[idx]),
                    seed_gain_db=float(gains[idx]), seed_level=float(p["level"][idx]))
        else:
            raise ValueError(f'snr must be "iso" or "photon", got {snr!r}')
        return p["g_t"] - (1.0 - np.asarray(snr_db) / snr_ref) * p["e_bar"] / kappa

    def score(self, metric, **options) -> FidelityScore:
        """Tracking quality at the arg-max of ``metric`` (a name for :meth:`metric_grid`
        with ``options``, or a grid of shape (n_gain, n_exp) to maximise)."""
        grid = (self.metric_grid(metric, **options) if isinstance(metric, str)
                else np.asarray(metric, dtype=float))
        if grid.shape != self.inliers.shape:
            raise ValueError(f"metric grid has shape {grid.shape}; accepted: "
                             f"{self.inliers.shape} (n_gain, n_exp)")
        finite = np.where(np.isfinite(grid), grid, -np.inf)
        i, j = np.unravel_index(int(np.argmax(finite)), grid.shape)
        best = float(np.max(self.inliers))
        got = float(self.inliers[i, j])
        frac = got / best if best > 0 else float("nan")
        return FidelityScore(frac, float(self.exposure_us[j]), float(self.gain_db[i]), got,
                             float(self.failures[i, j]))

    @property
    def best(self) -> tuple:
        """``(exposure_us, gain_db, inliers)`` of the tracking-optimal setting."""
        i, j = np.unravel_index(int(np.argmax(self.inliers)), self.inliers.shape)
        return float(self.exposure_us[j]), float(self.gain_db[i]), float(self.inliers[i, j])


def _frame_pieces(frame, response, max_side) -> dict:
    image, bits = frame.image, frame.bits
    gray = np.ascontiguousarray(prepare(image, bits=bits, max_side=max_side))
    g_t, e_bar = ewg_terms(gray)
    full = to_float(to_gray(image), bits)
    out = {"g_t": float(g_t), "e_bar": float(e_bar), "mean": float(np.mean(full)),
           "level": float(np.mean(response.inverse(full)))}
    for name in BASELINES:
        out[name] = float(_BASE_FN[name](image, bits=bits, max_side=max_side))
    return out


def _setting(cam, t_us, g_db, t_s, n_pairs, detector, max_side, min_inliers, max_err):
    dt_s = max(t_us, cam.readout_us) * 1e-6
    frames = [cam.capture(t_us, g_db, t_s=t_s + k * dt_s) for k in range(n_pairs + 1)]
    hs = relative_homographies([f.meta["homography"] for f in frames])
    pairs = [track_pair(a.image, b.image, true_h=h, detector=detector, bits=a.bits)
             for a, b, h in zip(frames, frames[1:], hs)]
    inl = float(np.mean([p.n_inliers for p in pairs]))
    fail = float(np.mean([p.failed(rule="grid", min_inliers=min_inliers,
                                   max_motion_error_px=max_err)
                          for p in pairs]))
    err = float(np.median([p.motion_error_px for p in pairs]))
    per = [_frame_pieces(f, cam.response, max_side) for f in frames]
    pieces = {k: float(np.mean([d[k] for d in per])) for k in per[0]}
    return inl, fail, err, pieces


def fidelity(scene="office", *, lux: float | None = None, t_s: float = 0.0,
             bounds: Bounds = Bounds(), n_exposure: int = 13, n_gain: int = 7,
             n_pairs: int = 3, width: int = 640, height: int = 480,
             sensor: SensorModel | None = None, min_inliers: int = 30,
             max_motion_error_px: float = 5.0, n_features: int = 1000,
             fast_threshold: int | None = 5, max_side: int | None = 320, seed: int = 0,
             progress: bool | None = None) -> FidelityGrid:
    """Score an exposure x gain grid by tracking quality and by the metrics' pieces.

    Parameters
    ----------
    scene : str or Scene
        Scene for a simulated camera (moving: its path is followed, motion blur on).
    lux : float, optional
        Illuminance override, lux.
    t_s : float
        Scene time of every setting's first frame, s (e.g. corridor lights off at 5 s).
    bounds : Bounds
        Box of the grid (default 1-20 ms, 0-12 dB).
    n_exposure, n_gain : int
        Grid size (default 13 x 7).
    n_pairs : int
        Frame pairs per setting (>= 1).
    width, height : int
        Image size, pixels.
    sensor : SensorModel, optional
        Camera sensor (default IMX174-like).
    min_inliers, max_motion_error_px :
        A pair fails below this many inliers or above this motion error (pixels).
    n_features : int
        ORB features per frame (:func:`~gcac.evaluate.tracking.make_orb`; default the
        tracking module's 1000). With a small cap the inlier count saturates on every
        well-exposed frame and the cap is spent wherever texture is left, so it hardly
        falls with saturation; a larger cap (e.g. 4000) lets it measure how much of the
        image is trackable.
    fast_threshold : int or None
        ORB's FAST threshold (:func:`~gcac.evaluate.tracking.make_orb`): 5, the fixed
        threshold this grid's published results were measured with (bench/results/
        fidelity.md); None for ORB-SLAM's 20 with fallback 7, the bench judge's.
    max_side : int or None
        Working size of the metrics.
    seed : int
        Noise seed.
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    FidelityGrid
    """
    from ..cameras.simulated import SimulatedCamera
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, (int, np.integer)) or n_pairs < 1:
        raise ValueError(f"n_pairs must be an integer >= 1, got {n_pairs!r}")
    if not math.isfinite(t_s):
        raise ValueError(f"t_s must be finite, got {t_s}")
    exp_axis, gain_axis = grid_axes(bounds, n_exposure=n_exposure, n_gain=n_gain)
    cam = SimulatedCamera(scene, lux=lux, sensor=IMX174 if sensor is None else sensor,
                          width=width, height=height, latency_frames=0, seed=seed)
    shape = (n_gain, n_exposure)
    inl, fail, err = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    pieces: dict = {}
    detector = make_orb(n_features=int(n_features), fast_threshold=fast_threshold)
    bar = Progress(n_gain * n_exposure, f"fidelity {cam.scene.name}", enabled=progress)
    try:
        for i, g in enumerate(gain_axis):
            for j, t in enumerate(exp_axis):
                a, b, c, d = _setting(cam, float(t), float(g), t_s, n_pairs, detector,
                                      max_side, min_inliers, max_motion_error_px)
                inl[i, j], fail[i, j], err[i, j] = a, b, c
                for k, v in d.items():
                    pieces.setdefault(k, np.zeros(shape))[i, j] = v
                bar.update(status=f"{t / 1e3:4.1f} ms {g:4.1f} dB {a:5.0f} inliers")
    finally:
        bar.close()
    light = float(cam.scene.factors(t_s)[0])
    return FidelityGrid(cam.scene.name, float(cam.scene.lux), float(t_s), exp_axis, gain_axis,
                        inl, fail, err, pieces, light, cam.sensor)
