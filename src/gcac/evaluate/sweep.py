"""Exhaustive metric landscapes over an exposure x gain grid (the paper's figures 3 and 5).

:func:`sweep` captures one frame per grid point and scores it with any registered metric
(several at once: one capture per point, every metric on the same frame):

- **simulated camera** (a scene name, a :class:`~gcac.scenes.Scene` or a
  :class:`~gcac.cameras.simulated.SimulatedCamera`): every point is rendered at the *same*
  scene instant ``t_s`` (:meth:`SimulatedCamera.capture`: mid-exposure at ``t_s``, the
  stream's clock untouched), through the sensor's noise, gain and ADC;
- **bracketed data set** (a :class:`~gcac.cameras.bracketed.BracketedCamera`): exposure
  only, the real brackets of one time step at 0 dB (no synthesis).

A real frame's NEWG uses the SNR of the sensor model at the frame's gain (SPEC 1,
:func:`gcac.noise.predict_snr_db`): ``snr="iso"`` at the output level ``snr_level``, or
``snr="photon"`` at the frame's own mean linear level (the response curve's inverse of the
image). EWG and NEWG share one set of gradient / entropy terms per frame.

:func:`gp_estimate` runs the controller's optimizer (:func:`gcac.optimize.maximize`) on a
landscape itself and returns the GP posterior mean over the grid with its query points
(the paper's figure 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import metrics as _metrics
from .._image import prepare, to_float, to_gray
from .._progress import Progress
from ..metrics.ewg import ewg_terms
from ..noise import IMX174, SensorModel, predict_snr_db
from ..types import Bounds, Frame

__all__ = ["Landscape", "Optimum", "GPEstimate", "sweep", "sweep_levels", "score_frame",
           "gp_estimate",
           "grid_axes", "DEFAULT_METRICS"]

#: Metrics of the paper's figure 5 (top row EWG, bottom row NEWG).
DEFAULT_METRICS = ("ewg", "newg")


@dataclass(frozen=True)
class Optimum:
    """Best grid point of one metric: settings, value and grid index ``(i_gain, i_exp)``."""

    exposure_us: float
    gain_db: float
    value: float
    index: tuple

    def to_dict(self) -> dict:
        return {"exposure_us": self.exposure_us, "gain_db": self.gain_db,
                "value": self.value, "index": list(self.index)}


@dataclass(frozen=True)
class Landscape:
    """Metric values over an exposure x gain grid.

    Attributes
    ----------
    exposure_us : ndarray of shape (n_exp,)
        Exposure axis, microseconds (columns).
    gain_db : ndarray of shape (n_gain,)
        Gain axis, dB (rows).
    values : dict of str -> ndarray of shape (n_gain, n_exp)
        Raw metric values per metric name (a distance such as ``mean_intensity`` is *not*
        negated; :meth:`optimum` minimises it).
    source : str
        What was swept (e.g. ``"sim:office"``, ``"bracketed:borealhdr"``).
    lux : float or None
        Scene illuminance (simulated camera), lux.
    t_s : float or None
        Scene time of every capture (simulated) or the time step (bracketed).
    extra : dict
        Per-point side grids, shape (n_gain, n_exp): ``mean_intensity`` of the output
        (``"mean"``), mean linear level (``"level"``), SNR used by NEWG (``"snr_db"``).
    """

    exposure_us: np.ndarray
    gain_db: np.ndarray
    values: dict
    source: str = ""
    lux: float | None = None
    t_s: float | None = None
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def shape(self) -> tuple:
        """``(n_gain, n_exp)``."""
        return (len(self.gain_db), len(self.exposure_us))

    @property
    def names(self) -> tuple:
        """Metric names, in sweep order."""
        return tuple(self.values)

    def objective(self, name: str) -> np.ndarray:
        """The grid of ``name`` to maximise (a distance negated), shape (n_gain, n_exp)."""
        grid = self._grid(name)
        higher = _metrics.higher_is_better(name) if name in _metrics.names() else True
        return grid if higher else -grid

    def _grid(self, name: str) -> np.ndarray:
        try:
            return self.values[name]
        except KeyError:
            raise ValueError(f"metric {name!r} not in this landscape; it holds "
                             f"{', '.join(self.values)}") from None

    def optimum(self, name: str) -> Optimum:
        """Best grid point of metric ``name`` (NaN cells ignored; ties: lowest gain, then
        shortest exposure)."""
        obj = self.objective(name)
        if not np.any(np.isfinite(obj)):
            raise ValueError(f"metric {name!r} has no finite value on the grid")
        flat = int(np.nanargmax(np.where(np.isfinite(obj), obj, -np.inf)))
        i, j = np.unravel_index(flat, obj.shape)
        return Optimum(float(self.exposure_us[j]), float(self.gain_db[i]),
                       float(self._grid(name)[i, j]), (int(i), int(j)))

    @property
    def optima(self) -> dict:
        """``{name: Optimum}`` for every metric."""
        return {name: self.optimum(name) for name in self.values}

    def to_dict(self, *, grids: bool = False) -> dict:
        """JSON-ready summary: axes, source, optima (and the grids when ``grids``)."""
        out = {"source": self.source, "lux": self.lux, "t_s": self.t_s,
               "exposure_us": self.exposure_us.tolist(), "gain_db": self.gain_db.tolist(),
               "optima": {k: v.to_dict() for k, v in self.optima.items()}}
        if grids:
            out["values"] = {k: v.tolist() for k, v in self.values.items()}
        return out

    def to_csv(self, name: str, path) -> None:
        """Write metric ``name`` as CSV: a header row ``gain_db\\exposure_us, t_1, ...``
        then one row per gain ``g_i, v_i1, ...``."""
        grid = self._grid(name)
        with open(path, "w", encoding="utf-8") as fh:
            fh.write("gain_db\\exposure_us," + ",".join(f"{t:g}" for t in self.exposure_us)
                     + "\n")
            for g, row in zip(self.gain_db, grid):
                fh.write(f"{g:g}," + ",".join(f"{v:.9g}" for v in row) + "\n")


def grid_axes(bounds: Bounds = Bounds(), *, n_exposure: int = 39, n_gain: int = 13,
              log_exposure: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Exposure (us) and gain (dB) axes spanning ``bounds``: ``n_exposure`` exposures
    (linear, or geometric with ``log_exposure``) and ``n_gain`` gains (linear). The default
    is the authors' 39 x 13 over 1-20 ms, 0-12 dB (0.5 ms and 1 dB steps)."""
    for name, n in (("n_exposure", n_exposure), ("n_gain", n_gain)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {n!r}")
    if not isinstance(bounds, Bounds):
        raise ValueError(f"bounds must be a gcac.types.Bounds, got {type(bounds).__name__}")
    lo, hi = bounds.exposure_us_min, bounds.exposure_us_max
    exp = np.geomspace(lo, hi, n_exposure) if log_exposure else np.linspace(lo, hi, n_exposure)
    gain = np.linspace(bounds.gain_db_min, bounds.gain_db_max, n_gain)
    return exp, gain


def _check_names(names) -> tuple:
    if isinstance(names, str):
        names = (names,)
    names = tuple(names)
    if not names:
        raise ValueError(f"give at least one metric; known: {', '.join(_metrics.names())}")
    for name in names:
        _metrics.get(name)                       # ValueError listing the known ones
    return names


def score_frame(frame: Frame, names=DEFAULT_METRICS, *, sensor: SensorModel | None = None,
                response=None, snr: str = "iso", snr_level: float = 0.18, kappa: float = 5.0,
                snr_ref: float = 20.0, max_side: int | None = 320) -> dict:
    """Score one real frame by several metrics.

    Parameters
    ----------
    frame : Frame
        The capture; its ``gain_db`` (and ``exposure_us``) set NEWG's SNR.
    names : sequence of str
        Registered metric names (:func:`gcac.metrics.names`).
    sensor : SensorModel, optional
        Noise model for NEWG's SNR (default IMX174-like).
    response : ResponseCurve, optional
        Camera response, to linearise the image for ``snr="photon"`` (default linear).
    snr : {"iso", "photon"}
        SNR definition (SPEC 1).
    snr_level : float
        ``L_ref`` of ``snr="iso"`` (fraction of full scale).
    kappa, snr_ref : float
        NEWG's penalty balance and reference SNR (dB).
    max_side : int or None
        Working size of the metrics.

    Returns
    -------
    dict
        ``{name: value}`` plus ``"_mean"`` (mean output intensity in [0, 1]),
        ``"_level"`` (mean linear level) and ``"_snr_db"`` (NEWG's SNR).
    """
    names = _check_names(names)
    image, bits = frame.image, frame.bits
    gray = to_float(to_gray(image), bits)
    linear = gray if response is None else np.asarray(response.inverse(gray), np.float32)
    level = float(np.mean(linear))
    if snr == "iso":
        snr_db = predict_snr_db(frame.gain_db, sensor=sensor, level=snr_level)
    elif snr == "photon":
        snr_db = predict_snr_db(frame.gain_db, sensor=sensor, snr="photon",
                                exposure_us=frame.exposure_us,
                                seed_exposure_us=frame.exposure_us,
                                seed_gain_db=frame.gain_db, seed_level=level)
    else:
        raise ValueError(f'snr must be "iso" or "photon", got {snr!r}')
    out = {"_mean": float(np.mean(gray)), "_level": level, "_snr_db": float(snr_db)}
    if "ewg" in names or "newg" in names:
        g_t, e_bar = ewg_terms(np.ascontiguousarray(prepare(image, bits=bits,
                                                            max_side=max_side)))
        if "ewg" in names:
            out["ewg"] = float(g_t)
        if "newg" in names:
            out["newg"] = float(g_t - (1.0 - snr_db / snr_ref) * e_bar / kappa)
    for name in names:
        if name not in out:
            out[name] = float(_metrics.get(name)(image, bits=bits, max_side=max_side))
    return out


def _sim_camera(source, lux, width, height, motion_blur, sensor, seed):
    from ..cameras.simulated import SimulatedCamera
    if isinstance(source, SimulatedCamera):
        if lux is not None:
            raise ValueError("lux= applies to a scene; a SimulatedCamera has its scene's lux "
                             "(build it with lux=)")
        return source
    return SimulatedCamera(source, lux=lux, sensor=IMX174 if sensor is None else sensor,
                           width=width, height=height, motion_blur=motion_blur,
                           latency_frames=0, seed=seed)


def sweep(source="office", *, metrics=DEFAULT_METRICS, lux: float | None = None,
          t_s: float = 0.0, bounds: Bounds = Bounds(), n_exposure: int = 39, n_gain: int = 13,
          log_exposure: bool = False, width: int = 640, height: int = 480,
          motion_blur: bool = True, sensor: SensorModel | None = None, snr: str = "iso",
          snr_level: float = 0.18, kappa: float = 5.0, max_side: int | None = 320,
          step: int = 0, seed: int = 0, progress: bool | None = None) -> Landscape:
    """Exhaustive landscape of one or more metrics over an exposure x gain grid.

    Parameters
    ----------
    source : str, Scene, SimulatedCamera or BracketedCamera
        A scene (name for :func:`gcac.scenes.get`, or a Scene) rendered by a simulated
        camera built here; a simulated camera as is; or a bracketed data set (exposure only:
        the real brackets of time step ``step`` at 0 dB; the grid options are ignored).
    metrics : str or sequence of str
        Registered metric names.
    lux : float, optional
        Scene illuminance override, lux (scenes only).
    t_s : float
        Scene time of every capture (mid-exposure), seconds.
    bounds : Bounds
        Box of the grid (default the controllers' 1-20 ms, 0-12 dB).
    n_exposure, n_gain : int
        Grid size (default the authors' 39 x 13).
    log_exposure : bool
        Geometric exposure axis.
    width, height : int
        Image size of a camera built here, pixels.
    motion_blur : bool
        Blur along the scene's motion (a camera built here).
    sensor : SensorModel, optional
        Sensor of a camera built here and NEWG's noise model (default IMX174-like).
    snr, snr_level, kappa : see :func:`score_frame`
    max_side : int or None
        Working size of the metrics.
    step : int
        Time step of a bracketed data set.
    seed : int
        Noise seed of a camera built here.
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    Landscape
        ``values[name]`` of shape (n_gain, n_exp).
    """
    from ..cameras.bracketed import BracketedCamera
    names = _check_names(metrics)
    if isinstance(source, BracketedCamera):
        return _sweep_bracketed(source, names, step=step, sensor=sensor, snr=snr,
                                snr_level=snr_level, kappa=kappa, max_side=max_side,
                                progress=progress)
    if not math.isfinite(t_s):
        raise ValueError(f"t_s must be finite, got {t_s}")
    exp_axis, gain_axis = grid_axes(bounds, n_exposure=n_exposure, n_gain=n_gain,
                                    log_exposure=log_exposure)
    cam = _sim_camera(source, lux, width, height, motion_blur, sensor, seed)
    model = cam.sensor if sensor is None else sensor
    grids = {k: np.full((n_gain, n_exposure), np.nan) for k in names + ("_mean", "_level",
                                                                          "_snr_db")}
    bar = Progress(n_gain * n_exposure, f"sweep {cam.scene.name}", enabled=progress)
    try:
        for i, g in enumerate(gain_axis):
            for j, t in enumerate(exp_axis):
                frame = cam.capture(float(t), float(g), t_s=t_s)
                vals = score_frame(frame, names, sensor=model, response=cam.response,
                                   snr=snr, snr_level=snr_level, kappa=kappa,
                                   max_side=max_side)
                for k, v in vals.items():
                    grids[k][i, j] = v
                bar.update(status=f"{t / 1e3:4.1f} ms {g:4.1f} dB")
    finally:
        bar.close()
    return Landscape(exp_axis, gain_axis, {k: grids[k] for k in names},
                     source=f"sim:{cam.scene.name}", lux=float(cam.scene.lux), t_s=float(t_s),
                     extra={"mean": grids["_mean"], "level": grids["_level"],
                            "snr_db": grids["_snr_db"]})


def _sweep_bracketed(cam, names, *, step, sensor, snr, snr_level, kappa, max_side, progress):
    if not (isinstance(step, (int, np.integer)) and 0 <= step < len(cam.steps)):
        raise ValueError(f"step must be an integer in 0..{len(cam.steps) - 1}, got {step!r}")
    brackets = cam.steps[step]
    exp_axis = np.array([b.exposure_us for b in brackets])
    grids = {k: np.full((1, len(brackets)), np.nan) for k in names + ("_mean", "_level",
                                                                        "_snr_db")}
    bar = Progress(len(brackets), f"sweep {cam.name}", enabled=progress)
    try:
        for j, b in enumerate(brackets):
            frame = Frame(b.image, b.exposure_us, 0.0, b.stamp_ns, bits=cam.bits)
            vals = score_frame(frame, names, sensor=sensor, response=cam.response, snr=snr,
                               snr_level=snr_level, kappa=kappa, max_side=max_side)
            for k, v in vals.items():
                grids[k][0, j] = v
            bar.update(status=f"{b.exposure_us / 1e3:5.2f} ms")
    finally:
        bar.close()
    return Landscape(exp_axis, np.array([0.0]), {k: grids[k] for k in names},
                     source=f"bracketed:{cam.name}", lux=None, t_s=float(step),
                     extra={"mean": grids["_mean"], "level": grids["_level"],
                            "snr_db": grids["_snr_db"]})


def sweep_levels(source="office", lux_levels=(None,), *, workers: int | None = 1,
                 address: str | None = None, progress: bool | None = None,
                 **options) -> list[Landscape]:
    """One :func:`sweep` per illuminance, as independent tasks (in-process or on Ray).

    Each level gets its own camera (same ``seed``), as a loop of :func:`sweep` calls does,
    so the landscapes are those of the serial loop whatever ``workers`` is.

    Parameters
    ----------
    source : str or Scene
        Scene to sweep (a camera object cannot be shipped to workers; sweep it directly).
    lux_levels : sequence of float or None
        Illuminances, lux (None: the scene's own).
    workers, address :
        As :func:`gcac.evaluate.tasks.run_tasks` (1: in-process).
    progress : bool, optional
        Progress bar (default: when stderr is a terminal): per grid point in-process, per
        level on Ray.
    **options :
        The other :func:`sweep` options (metrics, bounds, grid, size, seed, ...).

    Returns
    -------
    list of Landscape
        One per level, in order.

    Raises
    ------
    ValueError
        A level failed (its lux and the error): bad input reaches the CLI as a clear message.
    """
    from .tasks import Task, run_tasks
    levels = list(lux_levels) or [None]
    name = source if isinstance(source, str) else getattr(source, "name", "scene")
    serial = workers == 1 and address is None      # then a bar per grid point, as sweep's
    tasks = [Task(sweep, {**options, "source": source, "lux": lux,
                          "progress": progress if serial else False},
                  {"scene": name, "lux": "scene's" if lux is None else lux})
             for lux in levels]
    results = run_tasks(tasks, workers=workers, address=address,
                        progress=False if serial else progress, label=f"sweep {name}")
    bad = [r for r in results if not r.ok]
    if bad:
        raise ValueError("; ".join(f"{r.task.describe()}: {r.error.splitlines()[0]}"
                                     for r in bad))
    return [r.value for r in results]


@dataclass(frozen=True)
class GPEstimate:
    """The optimizer run on a landscape (the paper's figure 3).

    Attributes
    ----------
    mean : ndarray of shape (n_gain, n_exp)
        GP posterior mean over the grid (the metric's raw units; negated for a distance).
    points : ndarray of shape (k, 2)
        Query points in order, as ``(exposure_us, gain_db)`` (seeds first).
    optimum : Optimum
        The optimizer's decision (arg-max of the posterior mean over the grid).
    truth : Optimum
        The landscape's own best point.
    n_evaluations : int
    """

    mean: np.ndarray
    points: np.ndarray
    optimum: Optimum
    truth: Optimum
    n_evaluations: int


def gp_estimate(landscape: Landscape, name: str, *, hyper=None, n_max: int = 15,
                acquisition: str = "max_variance", var_tol: float = 0.05,
                seed_index: tuple | None = None) -> GPEstimate:
    """Run :func:`gcac.optimize.maximize` with the landscape itself as the objective.

    The candidates are the grid points at unit coordinates ``(j / (n_exp - 1), i / (n_gain
    - 1))`` (the controller's 39 x 13 grid when the landscape is the default one); the
    objective of a candidate is its grid value (maximised: a distance is negated).

    Parameters
    ----------
    landscape : Landscape
    name : str
        Metric to optimise.
    hyper : HyperParams, optional
        GP hyper-parameters (default the shipped ones, :func:`gcac.gp.default_hyperparams`).
    n_max, acquisition, var_tol :
        As :func:`gcac.optimize.maximize`.
    seed_index : (int, int), optional
        ``(i_gain, i_exp)`` of the seed evaluation (default the grid centre: the "current
        frame").

    Returns
    -------
    GPEstimate
    """
    from ..gp import GaussianProcess, default_hyperparams
    from ..optimize import maximize
    obj = landscape.objective(name)
    n_gain, n_exp = obj.shape
    if n_gain < 2 or n_exp < 2:
        raise ValueError(f"a GP estimate needs a grid of at least 2 x 2, got {n_exp} x {n_gain}")
    hyper = default_hyperparams() if hyper is None else hyper
    uu, vv = np.meshgrid(np.linspace(0, 1, n_exp), np.linspace(0, 1, n_gain))
    cand = np.column_stack([uu.ravel(), vv.ravel()])

    def objective(u: float, v: float) -> float:
        return float(obj[int(round(v * (n_gain - 1))), int(round(u * (n_exp - 1)))])

    si, sj = (n_gain // 2, n_exp // 2) if seed_index is None else map(int, seed_index)
    seed_pt = (sj / (n_exp - 1), si / (n_gain - 1))
    res = maximize(objective, seeds=[(seed_pt, objective(*seed_pt))], hyper=hyper,
                   candidates=cand, acquisition=acquisition, var_tol=var_tol, n_max=n_max)
    gp = GaussianProcess(hyper.length_scales, hyper.signal_var, hyper.noise_var,
                         candidates=cand, capacity=len(res.values))
    for pt, val in zip(res.points, res.values):
        gp.add(tuple(pt), float(val))
    mean = gp.mean.reshape(n_gain, n_exp)
    j = int(round(res.x[0] * (n_exp - 1)))
    i = int(round(res.x[1] * (n_gain - 1)))
    ex, ga = landscape.exposure_us, landscape.gain_db
    pts = np.column_stack([np.interp(res.points[:, 0] * (n_exp - 1), np.arange(n_exp), ex),
                           np.interp(res.points[:, 1] * (n_gain - 1), np.arange(n_gain), ga)])
    decided = Optimum(float(ex[j]), float(ga[i]), float(landscape.values[name][i, j]), (i, j))
    return GPEstimate(mean, pts, decided, landscape.optimum(name), int(res.n_evaluations))
