"""``bench``: every controller on every built-in moving scene, scored by downstream tracking.

For each scene and controller, a fresh camera (same scene, same noise seed: the
controllers see the same world, like ``gcac run``) is driven by the controller through
:func:`gcac.evaluate.loop.run_loop`; the frames it produced are scored by a frame-pair
judge (:func:`score_frames`: :func:`gcac.evaluate.tracking.evaluate_stream` with a
:data:`~gcac.evaluate.tracking.JUDGES` entry, by default ORB-SLAM's FAST threshold and
SPEC section 7's pair rule) against the simulated camera's true motion
(:func:`~gcac.evaluate.tracking.truth_from_frames` of ``Frame.meta``); further judges can
score the same frames beside it (``judges``). The BorealHDR emulation
(``bracketed:borealhdr``) has no ground-truth motion (a real walk): its pairs fail only on
inliers, and its controllers get a gain box of ``[0, 0.01]`` dB (exposure only: the data
set was recorded at one gain).

Besides tracking, the result holds each controller's decision timing (from
:class:`~gcac.control.base.StepRecord`: synthesis, metric, GP and total ms of the frames
where a decision was made) and, when the authors' metric grids are present, the GP-BO
optimizer's quality on them (:func:`optimizer_quality`).

:func:`bench` runs it all; :func:`write_report` writes ``controllers.md`` (markdown
tables), ``controllers.json`` and the plots (per scene: inliers per frame per controller
with the scene light; a bar chart of failures).
"""
from __future__ import annotations

import json
import math
import os
import re
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import scenes as _scenes
from .._files import data_dir
from ..types import Bounds

__all__ = ["SCENES", "QUICK_SCENES", "REAL_SCENES", "WORLD_SCENES", "CONTROLLERS",
           "DEFAULT_JUDGE", "TRACKERS", "SLAM_VARIANTS", "FIXED_GRID", "ControllerRun",
           "BenchResult", "parse_variant", "score_frames", "fixed_grid",
           "bench", "bench_tasks", "run_controller", "variant_label", "optimizer_quality",
           "write_report", "to_markdown"]

#: Real-map scenes (:mod:`gcac.scenes.real`: panoramas seen by a rotating camera).
REAL_SCENES = tuple(_scenes.REAL_SCENES)
#: Moving-world scenarios (:mod:`gcac.scenes.scenarios`: maps on proxy geometry, 6-DoF paths).
WORLD_SCENES = tuple(_scenes.SCENARIOS)
#: Built-in moving scenes of the full run (plus ``bracketed:borealhdr``).
SCENES = (("corridor", "office", "sunset", "tunnel") + REAL_SCENES + WORLD_SCENES
          + ("bracketed:borealhdr",))
#: Scenes of ``--quick``.
QUICK_SCENES = ("corridor", "office", "entrance")
#: Controllers benchmarked (``fixed``: the manual reference).
CONTROLLERS = ("GT", "T", "AE", "camera-AE", "shim2014", "zhang2017", "fixed")
#: The default bench rows: every controller at its defaults, and the paper's GT beside GT.
VARIANTS = (("GT", {}), ("GT", {"preset": "paper"}), ("T", {}), ("AE", {}), ("camera-AE", {}),
            ("shim2014", {}), ("zhang2017", {}), ("fixed", {}))
#: Judges of a run: frame pairs (ORB + RANSAC between consecutive frames) or ORB-SLAM3
#: (:mod:`gcac.evaluate.slam`, in its own process; moving worlds with poses): mono, stereo, or
#: ``orbslam3`` = both from one stereo rendering (mono runs on the left images).
TRACKERS = ("frame-pair", "orbslam3-mono", "orbslam3-stereo", "orbslam3")
#: The ORB-SLAM3 bench's controller rows (the fixed grid is added: :data:`FIXED_GRID`).
SLAM_VARIANTS = (("GT", {}), ("GT", {"preset": "paper"}), ("AE", {}), ("camera-AE", {}),
                 ("shim2014", {}), ("zhang2017", {}))
#: The ORB-SLAM3 bench's fixed settings (exposure_us, gain_db), whose best per scene is the
#: oracle row: 1 to 20 ms at 0 dB in 1.5-stop steps, then the paper box's gain.
FIXED_GRID = ((1_000.0, 0.0), (2_800.0, 0.0), (8_000.0, 0.0), (20_000.0, 0.0),
              (20_000.0, 12.0))
#: Stereo baseline of the ORB-SLAM3 stereo bench, metres.
STEREO_BASELINE_M = 0.12
#: The scenes whose light changes during the run.
LIGHT_CHANGES = ("corridor", "sunset", "tunnel", "cloud", "lights", "entrance", "dusk",
                 "hall-lights", "night-walk", "dusk-drive", "tunnel-drive", "cellar-walk",
                 "sun-walk")
#: The scenes with a window or the sun in view (where the bench compares saturation).
WINDOW_SUN = ("office", "sunset", "sunrise", "entrance", "window-turn", "sun-glare",
              "cellar-walk")

#: The judge scoring the report (:data:`gcac.evaluate.tracking.JUDGES`): ORB-SLAM's FAST
#: threshold and SPEC section 7's pair rule.
DEFAULT_JUDGE = "orbslam"

_PAPER_BOX = (1_000.0, 20_000.0, 0.0, 12.0)
_EXPOSURE_ONLY_GAIN_DB = 0.01


@dataclass
class ControllerRun:
    """One controller on one scene.

    Attributes
    ----------
    scene, controller : str
    frames : int
        Frames grabbed.
    stats : TrackingStats or None
        Downstream tracking of the frame stream (None when not scored).
    light : ndarray of shape (frames,)
        Scene light factor (or lux) per frame.
    exposure_us, gain_db, mean_intensity : ndarray of shape (frames,)
        Settings each frame was captured with, and its mean intensity in [0, 1].
    saturated : ndarray of shape (frames,)
        Fraction of pixels at or above 250/255 per frame.
    timing : dict
        Medians over decided frames: ``synthesis_ms``, ``metric_ms``, ``gp_ms``,
        ``total_ms``, ``evaluations``; ``decisions`` (count).
    seconds : float
        Wall time of the run (camera + control), s.
    error : str
        The loop's error note, if any.
    seed : int
        Noise seed of the simulated camera.
    width, height : int
        Simulated image size, pixels (a bracketed data set: its own size).
    options : dict
        Controller options given beyond the defaults (JSON-ready; ``bounds`` not included).
    judge : str
        The judge of ``stats`` (a :data:`gcac.evaluate.tracking.JUDGES` name).
    other_stats : dict of str -> TrackingStats
        The same frames scored by further judges (their KLT not run).
    """

    scene: str
    controller: str
    frames: int
    stats: object
    light: np.ndarray
    exposure_us: np.ndarray
    gain_db: np.ndarray
    mean_intensity: np.ndarray
    saturated: np.ndarray
    timing: dict
    seconds: float
    error: str = ""
    seed: int = 0
    width: int = 0
    height: int = 0
    options: dict = field(default_factory=dict)
    judge: str = DEFAULT_JUDGE
    other_stats: dict = field(default_factory=dict)
    tracker: str = "frame-pair"
    slam: list = field(default_factory=list)

    @property
    def variant(self) -> str:
        """The option set as text (``"hysteresis=0.1 white_guard=0.4"``; ``""``: defaults)."""
        return variant_label(self.options)

    @property
    def label(self) -> str:
        """The controller and its options as the report names it (``"GT (preset=paper)"``)."""
        return self.controller + (f" ({self.variant})" if self.variant else "")

    @property
    def photometric_step(self) -> float:
        """Median over frames of |change of mean intensity| from the previous frame, [0, 1]."""
        d = np.abs(np.diff(self.mean_intensity))
        d = d[np.isfinite(d)]
        return float(np.median(d)) if d.size else float("nan")

    def summary(self, mode: str | None = None) -> dict:
        """JSON-ready numbers (no per-frame arrays); with ORB-SLAM3, those of ``mode``
        (``"mono"`` / ``"stereo"``; None: every repeat)."""
        keys = ("failures", "failure_rate", "mean_inliers", "median_inliers",
                "mean_track_length", "mean_motion_error_px")
        s = (self.stats.to_dict(per_frame=False) if self.stats is not None
             else dict.fromkeys(keys, float("nan")))
        return {"scene": self.scene, "controller": self.controller, "variant": self.variant,
                "options": self.options, "seed": self.seed, "width": self.width,
                "height": self.height, "frames": self.frames,
                "failures": s["failures"], "failure_rate": s["failure_rate"],
                "mean_inliers": s["mean_inliers"], "median_inliers": s["median_inliers"],
                "mean_track_length": s["mean_track_length"],
                "mean_motion_error_px": s["mean_motion_error_px"],
                "usable_fraction": float(np.mean((self.mean_intensity >= 0.25)
                                                 & (self.mean_intensity <= 0.75))),
                "mean_saturated": float(np.mean(self.saturated)),
                "photometric_step": self.photometric_step,
                "median_gain_db": float(np.median(self.gain_db)),
                "timing": self.timing, "seconds": self.seconds, "error": self.error,
                "judge": self.judge,
                "judges": {name: st.to_dict(per_frame=False) for name, st in
                           ([(self.judge, self.stats)] if self.stats is not None else [])
                           + list(self.other_stats.items())},
                "tracker": self.tracker, **self._slam_summary(mode)}

    @property
    def modes(self) -> list:
        """ORB-SLAM3 modes this run was scored in (``[None]`` for the frame-pair judge)."""
        return list(dict.fromkeys(r["mode"] for r in self.slam)) or [None]

    def _slam_summary(self, mode) -> dict:
        if self.tracker == "frame-pair":
            return {}
        from .slam_report import summarise_repeats
        runs = [r for r in self.slam if mode is None or r["mode"] == mode]
        return {"mode": mode or "", **summarise_repeats(runs), "slam_runs": runs}


@dataclass
class BenchResult:
    """Everything :func:`bench` measured."""

    runs: list
    options: dict
    optimizer: list = field(default_factory=list)
    seconds: float = 0.0
    failed: list = field(default_factory=list)

    def run(self, scene: str, controller: str, *, seed: int | None = None,
            variant: str | None = None) -> ControllerRun:
        """The first run of ``controller`` on ``scene`` (of that seed / option set)."""
        for r in self.runs:
            if (r.scene == scene and r.controller == controller
                    and (seed is None or r.seed == seed)
                    and (variant is None or r.variant == variant)):
                return r
        raise KeyError(f"no run of {controller} on {scene}"
                       + ("" if seed is None else f" with seed {seed}"))

    @property
    def seeds(self) -> list:
        """Noise seeds of the runs, in order."""
        return list(dict.fromkeys(r.seed for r in self.runs))

    def rows(self) -> list:
        """Run summaries: one per run, or per run and ORB-SLAM3 mode."""
        return [r.summary(m) for r in self.runs for m in r.modes]

    def to_dict(self) -> dict:
        rows = self.rows()
        out = {"options": self.options, "seconds": self.seconds, "runs": rows,
               "optimizer": self.optimizer, "failed": self.failed}
        if self.options.get("tracker", "frame-pair") != "frame-pair":
            from .slam_report import discrimination, oracle_groups, paired_rows, slam_groups
            groups = slam_groups(rows)
            groups += oracle_groups(groups)
            out["over_seeds"] = groups
            out["paired_vs_AE"] = paired_rows(groups)
            out["fixed_discrimination"] = discrimination(groups)
        elif len(self.seeds) > 1:
            from .seeds import compare_to, summarise_seeds
            out["over_seeds"] = summarise_seeds(rows)
            out["paired_vs_AE"] = compare_to(rows, ("AE", ""))
        return out


class _Recorder:
    """A camera proxy keeping every grabbed frame (what the controller's pipeline saw)."""

    def __init__(self, camera):
        self.camera = camera
        self.frames = []

    @property
    def bounds(self):
        return self.camera.bounds

    def set(self, command):
        return self.camera.set(command)

    def grab(self):
        frame = self.camera.grab()
        self.frames.append(frame)
        return frame

    def close(self):
        self.camera.close()


def _open(scene: str, *, width: int, height: int, seed: int, lux: float | None = None,
          stereo: bool = False):
    from ..cameras import open_camera
    if scene.startswith("bracketed:"):
        return open_camera(scene, loop=False)
    kw = {} if lux is None else {"lux": float(lux)}
    if stereo:
        kw["stereo_baseline_m"] = STEREO_BASELINE_M
    return open_camera("sim", scene=scene, seed=seed, width=width, height=height, **kw)


def _controller_bounds(camera, scene: str) -> Bounds:
    cam = camera.bounds
    lo_e, hi_e, lo_g, hi_g = _PAPER_BOX
    lo_e, hi_e = max(lo_e, cam.exposure_us_min), min(hi_e, cam.exposure_us_max)
    lo_g, hi_g = max(lo_g, cam.gain_db_min), min(hi_g, cam.gain_db_max)
    if scene.startswith("bracketed:"):
        hi_g = lo_g + _EXPOSURE_ONLY_GAIN_DB
    return Bounds(lo_e, hi_e, lo_g, hi_g, cam.exposure_us_step, cam.gain_db_step)


def _timing(trace) -> dict:
    decided = trace.decisions()
    out = {"decisions": int(decided.sum())}
    for key in ("synthesis_ms", "metric_ms", "gp_ms", "total_ms", "evaluations"):
        col = trace.column(key)[decided] if decided.any() else np.array([])
        out[key] = float(np.median(col)) if col.size else float("nan")
    return out


def _saturated(frame) -> float:
    from .tracking import to_uint8
    try:
        return float(np.mean(to_uint8(frame.image, bits=frame.bits) >= 250))
    except ValueError:
        return float("nan")


def run_controller(scene: str, controller: str, *, frames: int, width: int = 640,
                   height: int = 480, seed: int = 0, lux: float | None = None,
                   options: dict | None = None, on_frame=None, keep_frames: bool = False,
                   score: bool = True, judges=(DEFAULT_JUDGE,), tracker: str = "frame-pair",
                   repeats: int = 1, vocab=None, slam_timeout_s: float | None = None):
    """Run one controller on a fresh camera of ``scene`` and score its frames.

    Parameters
    ----------
    scene : str
        A :func:`gcac.scenes.get` name (simulated camera) or ``"bracketed:<data set>"``.
    controller : str
        A :func:`gcac.control.get` name.
    frames : int
        Frames to grab (>= 2); a bracketed data set ends earlier at its last time step.
    width, height : int
        Simulated image size, pixels.
    seed : int
        Noise seed of the simulated camera.
    lux : float, optional
        Override the simulated scene's illuminance, lux.
    options : dict, optional
        Extra controller options (``bounds`` is set here: the paper's 1-20 ms x 0-12 dB box
        intersected with the camera's).
    on_frame : callable(TraceRow), optional
        Called after every frame.
    keep_frames : bool
        Also return the frames.
    score : bool
        Score the stream by tracking (``False``: ``stats`` is None; for behaviour checks
        that only need the settings and intensities).
    judges : sequence of str
        :data:`gcac.evaluate.tracking.JUDGES` names: the first scores ``stats``, the others
        ``other_stats`` (default: ORB-SLAM's FAST threshold and SPEC section 7's rule).
    tracker : {"frame-pair", "orbslam3-mono", "orbslam3-stereo"}
        The judge (:data:`TRACKERS`). ORB-SLAM3 needs a moving world (frames with
        ``pose_wc`` and ``K``; stereo: a camera with a 0.12 m baseline) and leaves
        ``stats`` None; its per-repeat metrics go to ``slam``.
    repeats : int
        Identical ORB-SLAM3 runs of the stream (it is not repeatable to the bit).
    vocab : path, optional
        ORB vocabulary (default :func:`gcac.evaluate.vocab.vocabulary_for_bench`).
    slam_timeout_s : float, optional
        Timeout of one ORB-SLAM3 run (default 60 s + 1 s per frame).

    Returns
    -------
    ControllerRun, or (ControllerRun, list of Frame) with ``keep_frames``.
    """
    from .. import control
    from ..cameras.base import CameraDisconnected
    from .loop import run_loop
    if frames < 2:
        raise ValueError(f"frames must be >= 2 (tracking scores pairs), got {frames}")
    judges = _judges(judges)
    if tracker not in TRACKERS:
        raise ValueError(f"tracker must be one of {TRACKERS}, got {tracker!r}")
    slam = tracker != "frame-pair"
    if slam and vocab is None:
        from .vocab import vocabulary_for_bench
        vocab = vocabulary_for_bench()
    t0 = time.perf_counter()
    camera = _Recorder(_open(scene, width=width, height=height, seed=seed, lux=lux,
                             stereo=tracker in ("orbslam3-stereo", "orbslam3")))
    try:
        ctl = control.get(controller, **{**(options or {}),
                                         "bounds": _controller_bounds(camera, scene)})
        try:
            trace = run_loop(camera, ctl, frames, on_frame=on_frame)
        except CameraDisconnected as exc:      # a data set's end
            trace = exc.trace
    finally:
        camera.close()
    seconds = time.perf_counter() - t0
    shot = camera.frames[:len(trace.rows)]
    if len(shot) < 2:
        raise ValueError(f"{scene}: only {len(shot)} frame(s) grabbed; need >= 2")
    stats = ({j: score_frames(shot, j, klt=k == 0) for k, j in enumerate(judges)}
             if score and not slam else {})
    slam_runs = _slam_runs(shot, tracker, repeats, vocab, slam_timeout_s) if slam else []
    run = ControllerRun(
        scene=scene, controller=ctl.name, frames=len(shot), stats=stats.get(judges[0]),
        light=trace.column("light"), exposure_us=trace.column("exposure_us"),
        gain_db=trace.column("gain_db"), mean_intensity=trace.column("mean_intensity"),
        saturated=np.array([_saturated(f) for f in shot]), timing=_timing(trace),
        seconds=seconds, error=trace.error, seed=int(seed),
        width=int(shot[0].image.shape[1]), height=int(shot[0].image.shape[0]),
        options=dict(options or {}), judge=judges[0],
        other_stats={j: stats[j] for j in judges[1:] if j in stats}, tracker=tracker,
        slam=slam_runs)
    return (run, shot) if keep_frames else run


def _judges(judges) -> tuple:
    from .tracking import JUDGES
    names = tuple(dict.fromkeys([judges] if isinstance(judges, str) else judges))
    bad = [j for j in names if j not in JUDGES]
    if not names or bad:
        raise ValueError(f"judges must name one or more of {sorted(JUDGES)}, got {judges!r}")
    return names


def score_frames(frames, judge: str = DEFAULT_JUDGE, *, klt: bool = True):
    """A run's frames scored by one judge against the truth in their ``meta``.

    Parameters
    ----------
    frames : sequence of Frame
    judge : str
        A :data:`gcac.evaluate.tracking.JUDGES` name.
    klt : bool
        Also run the KLT tracks (the same for every judge).

    Returns
    -------
    TrackingStats
    """
    from .tracking import JUDGES, evaluate_stream, make_orb, truth_from_frames
    spec = JUDGES[_judges(judge)[0]]
    return evaluate_stream(frames, detector=make_orb(fast_threshold=spec["fast_threshold"]),
                           rule=spec["rule"], klt=None if klt else False,
                           **truth_from_frames(frames))


def _slam_runs(shot, tracker: str, repeats: int, vocab, timeout_s) -> list:
    """ORB-SLAM3's per-repeat metrics of a stream; RPE over 1 m on a drive, else 1 s. With
    both modes (``"orbslam3"``) a stream that does not translate (a turn in place) is
    tracked in stereo only; asked for mono alone, its runs are recorded as not run."""
    from .slam import run_frames, translates
    kind = shot[0].meta.get("path_kind", "")
    modes = ("mono", "stereo") if tracker == "orbslam3" else (tracker.split("-", 1)[1],)
    poses = [f.meta.get("pose_wc") for f in shot]
    if tracker == "orbslam3" and all(p is not None for p in poses) and not translates(poses):
        modes = ("stereo",)
    return [r for mode in modes
            for r in run_frames(shot, mode=mode, vocab=vocab, repeats=repeats,
                                rpe_delta=(1.0, "m") if kind == "drive" else (1.0, "s"),
                                timeout_s=timeout_s)]


def fixed_grid(settings=FIXED_GRID) -> list:
    """``fixed`` controller rows at ``settings`` = ((exposure_us, gain_db), ...)."""
    return [("fixed", {"exposure_us": float(e), "gain_db": float(g)}) for e, g in settings]


def _option_value(text: str):
    """An option value written on a command line: None, a bool, a number or the text."""
    if text in ("None", "none"):
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_variant(text: str, *, check: bool = True) -> tuple[str, dict]:
    """A controller with options from ``"NAME[:key=value,...]"``.

    ``"GT:preset=paper"`` -> ``("GT", {"preset": "paper"})``; values are read as None,
    True / False, an int, a float or else the text. With ``check`` the controller is built
    once here, so a bad name or option is a ValueError before any run (``gcac bench``
    leaves that to the task, which is then reported as failed with its parameters).

    >>> parse_variant("GT:max_stops_per_step=None,reoptimize=always")
    ('GT', {'max_stops_per_step': None, 'reoptimize': 'always'})
    """
    from .. import control
    name, _, rest = str(text).partition(":")
    options = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ValueError(f"controller {text!r}: options are written key=value, "
                             f"comma-separated (got {item!r})")
        options[key] = _option_value(value)
    if check:
        control.get(name, **options)
    return name, options


def variant_label(options: dict | None) -> str:
    """Controller options as a short stable label: ``"a=1 b=x"`` (sorted); ``""`` for none."""
    return " ".join(f"{k}={options[k]}" for k in sorted(options or {}))


def optimizer_quality(*, data=None, n_max: int = 15, step: int = 1, acquisition: str = "gp_mi"):
    """GP-BO decision quality on the authors' real metric grids.

    From every ``step``-th grid point as the start (its value known), ``gcac.optimize.maximize``
    with the shipped hyper-parameters decides after ``n_max`` evaluations (the start
    included) over the grid's own candidate points; the score of a start is the fraction
    of the way from the grid minimum to its maximum reached by the decided point.

    Parameters
    ----------
    data : path, optional
        Folder holding ``metric_grids/`` (default ``../shared/data`` beside the project, or
        ``$GCAC_DATA``).
    n_max : int
        Evaluation budget per decision.
    step : int
        Use every ``step``-th grid point as a start.
    acquisition : {"gp_mi", "max_variance"}

    Returns
    -------
    list of dict
        One per grid found: ``grid``, ``starts``, ``median``, ``p10``, ``share_98``; empty when
        the grids are absent.
    """
    from ..gp import load_metric_grid
    from ..optimize import maximize

    folder = Path(data) if data is not None else _data_dir()
    out = []
    for name in ("2pm_750", "6pm_344"):
        path = folder / "metric_grids" / f"{name}.csv"
        if not path.exists():
            continue
        g = load_metric_grid(path)
        vals = g.values
        n_v, n_u = vals.shape
        lo, hi = float(vals.min()), float(vals.max())
        pts = g.points()

        def f(u, v):
            return float(vals[int(round(v * (n_v - 1))), int(round(u * (n_u - 1)))])

        fr = []
        for s in pts[::step]:
            # the known start is one of the n_max evaluations (as in GT's decisions)
            res = maximize(f, seeds=[(tuple(s), f(*s))], candidates=pts,
                           acquisition=acquisition, n_max=max(1, n_max - 1))
            fr.append((f(*res.x) - lo) / (hi - lo))
        fr = np.array(fr)
        out.append({"grid": name, "starts": int(fr.size), "evaluations": n_max,
                    "median": float(np.median(fr)), "p10": float(np.percentile(fr, 10)),
                    "share_98": float(np.mean(fr >= 0.98))})
    return out


def _data_dir() -> Path:
    return data_dir()


def _sizes(sizes, width, height, quick) -> tuple:
    if sizes is None:
        sizes = [(width or (320 if quick else 640), height or (240 if quick else 480))]
    out = []
    for size in sizes:
        try:
            w, h = (int(v) for v in size)
        except (TypeError, ValueError):
            raise ValueError(f"sizes must be (width, height) pairs of integers, got "
                             f"{size!r}") from None
        if min(w, h) < 16:
            raise ValueError(f"image size must be at least 16 x 16 pixels, got {w} x {h}")
        out.append((w, h))
    return tuple(dict.fromkeys(out))


def _seeds(seeds) -> tuple:
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f"seeds must be integers >= 0, got {s!r}")
        out.append(int(s))
    if not out:
        raise ValueError("give at least one seed")
    return tuple(dict.fromkeys(out))


def bench_tasks(*, scenes, variants, seeds, sizes, frames: int,
                judges=(DEFAULT_JUDGE,), slam: dict | None = None) -> list:
    """The benchmark as independent tasks: scene x size x (controller, options) x seed.

    A bracketed data set is one real sequence at its own size: it gets one task per
    controller (the first seed and size; seeds and sizes do not apply).

    Parameters
    ----------
    scenes : sequence of str
    variants : sequence of (str, dict)
        Controller name and its options (``{}``: defaults).
    seeds : sequence of int
    sizes : sequence of (int, int)
        Simulated image sizes ``(width, height)``, pixels.
    frames : int
    judges : sequence of str
        As in :func:`run_controller`.
    slam : dict, optional
        ``tracker``, ``repeats``, ``vocab`` (and ``slam_timeout_s``) of an ORB-SLAM3 bench.

    Returns
    -------
    list of Task
        Each calls :func:`run_controller`.
    """
    from .tasks import Task
    tasks = []
    for scene in scenes:
        real = scene.startswith("bracketed:")
        for w, h in sizes[:1] if real else sizes:
            for name, opts in variants:
                for seed in seeds[:1] if real else seeds:
                    params = {"scene": scene, "controller": name, "seed": seed,
                              "size": f"{w}x{h}"}
                    if opts:
                        params["options"] = variant_label(opts)
                    if slam:
                        params["tracker"] = slam["tracker"]
                    tasks.append(Task(run_controller, {
                        "scene": scene, "controller": name, "frames": frames, "width": w,
                        "height": h, "seed": seed, "options": dict(opts),
                        "judges": tuple(judges), **(slam or {})}, params,
                        cost=float(frames * w * h)))   # rendering and tracking scale so
    return tasks


def bench(*, quick: bool = False, scenes=None, controllers=None, frames: int | None = None,
          width: int | None = None, height: int | None = None, seed: int = 0, seeds=None,
          sizes=None, variants=None, optimizer: bool = True, progress: bool | None = None,
          workers: int | None = 1, address: str | None = None,
          judges=(DEFAULT_JUDGE,), tracker: str = "frame-pair", repeats: int = 1,
          vocab=None, slam_timeout_s: float | None = None) -> BenchResult:
    """Run the controller benchmark (module docstring) as independent tasks.

    Parameters
    ----------
    quick : bool
        CI size: :data:`QUICK_SCENES`, 200 frames at 320 x 240 (the corridor's lights go off
        at 3 s, near frame 180; the entrance's 6-stop fade starts at 2 s), optimizer from
        every 7th start. Otherwise
        :data:`SCENES`, 450 frames at 640 x 480, every start.
    scenes, controllers : sequence of str, optional
        Override the scene and controller lists (default controllers: :data:`VARIANTS`,
        every controller at its defaults and GT with ``preset="paper"``).
    frames : int, optional
        Frames per run (>= 2).
    width, height : int, optional
        Simulated image size, pixels.
    seed : int
        Noise seed (the same for every controller) when ``seeds`` is not given.
    seeds : sequence of int, optional
        Noise seeds; every (scene, controller) runs once per seed.
    sizes : sequence of (int, int), optional
        Several simulated image sizes ``(width, height)`` (instead of ``width, height``).
    variants : sequence of (str, dict), optional
        Controllers with options, instead of ``controllers`` at their defaults.
    optimizer : bool
        Also score the optimizer on the real metric grids (one more task).
    progress : bool or None
        Progress bar on stderr, one step per task: None when stderr is a terminal, True
        always, False never.
    workers : int or None
        Tasks at once: 1 runs them in-process; more (or None: every CPU) on Ray
        (:func:`gcac.evaluate.tasks.run_tasks`).
    address : str, optional
        A running Ray cluster to use.
    judges : sequence of str
        :data:`gcac.evaluate.tracking.JUDGES` names: the first scores the report, the
        others are recorded beside it (``summary()["judges"]``).
    tracker : {"frame-pair", "orbslam3-mono", "orbslam3-stereo"}
        The judge (:data:`TRACKERS`). With ORB-SLAM3 the default rows are
        :data:`SLAM_VARIANTS` (those registered) plus the fixed grid :data:`FIXED_GRID`
        (its best per scene is the oracle row), and ``optimizer`` is not run.
    repeats : int
        Identical ORB-SLAM3 runs per stream (>= 1; the report gives their spread).
    vocab : path, optional
        ORB vocabulary; default :func:`gcac.evaluate.vocab.vocabulary_for_bench`
        (``$PYORBSLAM3_VOCAB``, else one trained from the real images and cached), resolved
        here once, before any task.
    slam_timeout_s : float, optional
        Timeout of one ORB-SLAM3 run (default 60 s + 1 s per frame).

    Returns
    -------
    BenchResult
        Runs in task order (scene, size, controller, seed); failed tasks in ``failed``.
    """
    from .tasks import Task, run_tasks

    if tracker not in TRACKERS:
        raise ValueError(f"tracker must be one of {TRACKERS}, got {tracker!r}")
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    slam = None
    scenes = tuple(scenes or (QUICK_SCENES if quick else SCENES))
    if tracker != "frame-pair":
        from .. import control
        from .vocab import vocabulary_for_bench
        slam = {"tracker": tracker, "repeats": repeats,
                "vocab": str(vocabulary_for_bench(vocab, progress=progress)),
                "slam_timeout_s": slam_timeout_s}
        optimizer = False
        if variants is None and not controllers:
            variants = [v for v in SLAM_VARIANTS if v[0] in control.names()] + fixed_grid()
    if variants is None:
        variants = [(c, {}) for c in controllers] if controllers else list(VARIANTS)
    variants = [(str(c), dict(o or {})) for c, o in variants]
    if frames is not None and (isinstance(frames, bool) or int(frames) != frames or frames < 2):
        raise ValueError(f"frames must be an integer >= 2, got {frames!r}")
    frames = int(frames if frames is not None else (200 if quick else 450))
    if frames < 2:
        raise ValueError(f"frames must be >= 2, got {frames}")
    sizes = _sizes(sizes, width, height, quick)
    seeds = _seeds([seed] if seeds is None else seeds)
    judges = _judges(judges)
    tasks = bench_tasks(scenes=scenes, variants=variants, seeds=seeds, sizes=sizes,
                        frames=frames, judges=judges, slam=slam)
    if optimizer:
        tasks.insert(0, Task(optimizer_quality, {"step": 7 if quick else 1},
                             {"task": "optimizer quality"},
                             cost=max((t.cost for t in tasks), default=1.0)))  # starts first
    t0 = time.perf_counter()
    results = run_tasks(tasks, workers=workers, address=address, progress=progress,
                        label="bench")
    opt = [r.value for r in results if r.ok and r.task.fn is optimizer_quality]
    runs = [r.value for r in results if r.ok and r.task.fn is run_controller]
    options = {"quick": quick, "scenes": list(scenes),
               "controllers": list(dict.fromkeys(c for c, _ in variants)),
               "frames": frames, "width": sizes[0][0], "height": sizes[0][1],
               "sizes": [list(s) for s in sizes], "seed": seeds[0], "seeds": list(seeds),
               "workers": workers, "address": address, "judges": list(judges),
               "tracker": tracker, "repeats": repeats,
               "vocab": slam["vocab"] if slam else None}
    return BenchResult(runs=runs, options=options, optimizer=opt[0] if opt else [],
                       seconds=time.perf_counter() - t0,
                       failed=[r.failure() for r in results if not r.ok])


# ----------------------------------------------------------------------------- report

def _f(x, nd=1) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def _machine() -> str:
    try:
        import cv2
        cvv = cv2.__version__
    except ImportError:          # pragma: no cover
        cvv = "?"
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, OpenCV {cvv}"


def _run_table(result: BenchResult, *, several_sizes: bool) -> list:
    lines = ["| scene | controller | failures | failure % | inliers mean | inliers median | "
             "KLT track length (frames) | motion error px | usable frames % | saturated px % | "
             "median gain dB | photometric step (8-bit levels) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in result.runs:
        s = r.summary()
        scene = f"{r.scene} {r.width}x{r.height}" if several_sizes else r.scene
        lines.append(f"| {scene} | {r.label} | {s['failures']} | "
                     f"{_f(100 * s['failure_rate'])} | {_f(s['mean_inliers'], 0)} | "
                     f"{_f(s['median_inliers'], 0)} | {_f(s['mean_track_length'])} | "
                     f"{_f(s['mean_motion_error_px'], 2)} | {_f(100 * s['usable_fraction'], 0)} | "
                     f"{_f(100 * s['mean_saturated'], 2)} | {_f(s['median_gain_db'])} | "
                     f"{_f(255 * s['photometric_step'], 2)} |")
    scenes = list(dict.fromkeys(r.scene for r in result.runs))
    ctls = list(dict.fromkeys(r.label for r in result.runs))
    lines += ["", "## Tracking failures (pairs), scene x controller", "",
              "| scene | " + " | ".join(ctls) + " |", "|---|" + "---:|" * len(ctls)]
    first = {}
    for r in result.runs:
        first.setdefault((r.scene, r.label), r)
    for sc in scenes:
        cells = []
        for c in ctls:
            r = first.get((sc, c))
            cells.append("-" if r is None or r.stats is None else str(r.stats.failures))
        lines.append(f"| {sc} | " + " | ".join(cells) + " |")
    return lines


def _judge_text(judge: str) -> str:
    """One sentence naming what a judge does (report text)."""
    if judge == "fast5-grid":
        return ("Judge `fast5-grid`: ORB (1000 features, FAST 5) + ratio test 0.8 + RANSAC "
                "homography 3 px between consecutive frames; a pair fails with < 30 inliers "
                "or a motion error > 5 px on a 5 x 5 grid spanning the image, against the "
                "simulated camera's true motion (BorealHDR: no truth, inliers only).")
    return (f"Judge `{judge}`: ORB (1000 features, FAST 20 per ~30 px cell, 7 where a cell "
            "finds none, as ORB-SLAM) + ratio test 0.8 + RANSAC homography 3 px (an essential "
            "matrix, 1 px, where the camera moves); a pair fails with < 30 inliers or when "
            "the estimate is wrong where it has support: mean error over the inliers' own "
            "points > 3 px (essential matrix: the inliers' mean Sampson distance under the "
            "true one > 1 px) (BorealHDR: no truth, inliers only; SPEC section 7).")


def _seed_text(seeds) -> str:
    if len(seeds) == 1:
        return f"noise seed {seeds[0]}"
    return f"noise seeds {', '.join(map(str, seeds))} ({len(seeds)} seeds)"


def to_markdown(result: BenchResult, *, command: str = "gcac bench") -> str:
    """The benchmark's tables as markdown (BENCHMARKS.md-ready).

    One seed: a row per run. Several: mean +- Student-t 95 % interval over seeds per scene
    and controller, and the paired differences against AE (:mod:`gcac.evaluate.seeds`).
    """
    o = result.options
    seeds = result.seeds or o.get("seeds", [o["seed"]])
    sizes = list(dict.fromkeys(f"{r.width}x{r.height}" for r in result.runs
                               if not r.scene.startswith("bracketed:")))
    size_text = ", ".join(sizes) or f"{o['width']}x{o['height']}"
    workers = o.get("workers", 1)
    lines = [f"Machine: {_machine()}. Whole run {result.seconds:.0f} s"
             + (f" on {workers} workers (Ray)." if workers != 1 or o.get("address") else "."),
             f"Command: `{command}` ({o['frames']} frames per run at {size_text}, "
             f"{_seed_text(seeds)}; each controller on its own camera, same scene and seed).",
             "", "## Downstream tracking per scene and controller", "",
             _judge_text(o.get("judges", ["fast5-grid"])[0]) + " KLT: "
             "`goodFeaturesToTrack` + pyramidal LK with a forward-backward check.", ""]
    if o.get("tracker", "frame-pair") != "frame-pair":
        from .slam_report import slam_tables
        lines[3:] = ["", "## ORB-SLAM3 per scene and controller", "",
                     f"ORB-SLAM3 ({o['tracker']}) via pyorbslam3 in its own process, "
                     f"{o['repeats']} identical run(s) per stream, vocabulary "
                     f"`{Path(o['vocab']).name}`; metrics as ../shared/SPEC.md section 7 "
                     "(tracked fraction from the first OK frame, losses = OK -> lost, ATE "
                     "after Sim(3) mono / SE(3) stereo, RPE over 1 s or 1 m).", ""]
        lines += slam_tables(result.rows())
    elif len(seeds) > 1:
        from .seeds import seed_tables
        lines += seed_tables([r.summary() for r in result.runs])
    else:
        lines += _run_table(result, several_sizes=len(sizes) > 1)
    if result.failed:
        lines += ["", "## Failed tasks", "", "| task | error |", "|---|---|"]
        for f in result.failed:
            params = " ".join(f"{k}={v}" for k, v in f.items() if k != "error")
            lines.append(f"| {params} | {f['error'].splitlines()[0]} |")
    ctls = list(dict.fromkeys(r.label for r in result.runs))
    # timing
    lines += ["", "## Decision time per module (paper's table format)", "",
              "Medians over the frames where the controller decided, from its StepRecord, "
              "pooled over the simulated scenes (input at the run's image size; the speed "
              "benchmark at 640x480 with one thread is bench/control.py). Decision rate = "
              "1000 / total ms.", "",
              "| controller | evaluations | synthesis ms | metric eval ms | GP ms | "
              "total control ms | decisions / s |", "|---|---:|---:|---:|---:|---:|---:|",
              "| paper (Kim, Cho & Kim; their table) | 15 | - | - | - | 93-101 | ~10 |"]
    for c in ctls:
        rs = [r for r in result.runs if r.label == c and not r.scene.startswith("bracketed")]
        if not rs:
            continue
        t = {k: float(np.nanmedian([r.timing[k] for r in rs])) if any(
            math.isfinite(r.timing[k]) for r in rs) else float("nan")
            for k in ("evaluations", "synthesis_ms", "metric_ms", "gp_ms", "total_ms")}
        rate = 1000.0 / t["total_ms"] if t["total_ms"] > 0 else float("nan")
        lines.append(f"| {c} | {_f(t['evaluations'], 0)} | {_f(t['synthesis_ms'], 2)} | "
                     f"{_f(t['metric_ms'], 2)} | {_f(t['gp_ms'], 2)} | {_f(t['total_ms'], 2)} | "
                     f"{_f(rate, 0)} |")
    if result.optimizer:
        lines += ["", "## Optimizer quality on the authors' real metric grids", "",
                  "`gcac.optimize.maximize` (GP-MI, shipped hyper-parameters), 15 evaluations "
                  "with the start's value known, candidates = the 39 x 13 grid points; fraction of "
                  "the way from the grid's minimum to its maximum reached by the decision.", "",
                  "| grid | starts | median fraction | 10th percentile | share >= 0.98 |",
                  "|---|---:|---:|---:|---:|"]
        for q in result.optimizer:
            lines.append(f"| {q['grid']} | {q['starts']} | {q['median']:.3f} | {q['p10']:.3f} | "
                         f"{q['share_98']:.2f} |")
    return "\n".join(lines) + "\n"


def write_report(result: BenchResult, out, *, command: str = "gcac bench",
                 plots: bool = True) -> list:
    """Write ``controllers.md``, ``controllers.json`` and plots to folder ``out``.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "controllers.md", out / "controllers.json"]
    written[0].write_text(to_markdown(result, command=command))
    written[1].write_text(json.dumps(result.to_dict(), indent=2, default=float))
    if plots and all(r.stats is not None for r in result.runs):
        written += _plots(result, out)
    return written


def _first_seed_runs(runs) -> list:
    """The runs of the first seed at the first simulated size (and every bracketed run)."""
    if not runs:
        return []
    sim = [r for r in runs if not r.scene.startswith("bracketed:")]
    size = (sim[0].width, sim[0].height) if sim else None
    return [r for r in runs if r.seed == runs[0].seed
            and (r.scene.startswith("bracketed:") or (r.width, r.height) == size)]


def _plots(result: BenchResult, out: Path) -> list:
    """Per scene: inliers per frame per controller (first seed and size, defaults); a bar
    chart of failures (mean over seeds, with the Student-t 95 % interval)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .seeds import summarise_seeds

    files = []
    shown = _first_seed_runs(result.runs)
    scenes = list(dict.fromkeys(r.scene for r in result.runs))
    for sc in scenes:
        rs = [r for r in shown if r.scene == sc]
        if not rs:
            continue
        fig, ax = plt.subplots(figsize=(9, 4))
        for r in rs:
            ax.plot(np.arange(1, r.frames), r.stats.inliers, lw=1,
                    label=r.label)
        ax.axhline(30, color="k", ls=":", lw=1)
        ax.set_xlabel("frame")
        ax.set_ylabel("RANSAC inliers to previous frame")
        ax.set_title(f"{sc}: inliers per frame, noise seed {rs[0].seed} "
                     "(dotted: failure threshold 30)")
        light = rs[0].light
        if np.isfinite(light).any():
            ax2 = ax.twinx()
            ax2.plot(np.arange(rs[0].frames), light, color="0.6", lw=2, alpha=0.5)
            ax2.set_ylabel("scene light (grey)")
        ax.legend(fontsize=8, ncol=3, loc="upper right")
        fig.tight_layout()
        name = out / f"controllers_{re.sub(r'[^A-Za-z0-9_.-]+', '_', sc)}.png"
        fig.savefig(name, dpi=90)
        plt.close(fig)
        files.append(name)
    groups = summarise_seeds([r.summary() for r in result.runs])
    labels = list(dict.fromkeys((g["scene"], g["size"]) for g in groups))
    ctls = list(dict.fromkeys((g["controller"], g["variant"]) for g in groups))
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(1, len(ctls))
    for k, (c, v) in enumerate(ctls):
        cell = {(g["scene"], g["size"]): g["failures"] for g in groups
                if (g["controller"], g["variant"]) == (c, v)}
        vals = [cell[x]["mean"] if x in cell else 0.0 for x in labels]
        err = [cell[x]["half_width"] if x in cell else 0.0 for x in labels]
        err = np.nan_to_num(np.array(err, float))
        ax.bar(np.arange(len(labels)) + k * width, vals, width,
               yerr=err if err.any() else None, capsize=2,
               label=c + (f" ({v})" if v else ""))
    several = len({size for _, size in labels}) > 1
    ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2,
                  [f"{sc}\n{size}" if several else sc for sc, size in labels])
    ax.set_ylabel("tracking failures (pairs)")
    n_seeds = len(result.seeds)
    ax.set_title("Tracking failures per scene and controller" + (
        f" (mean over {n_seeds} seeds, 95 % t-interval)" if n_seeds > 1 else ""))
    ax.legend(fontsize=8)
    fig.tight_layout()
    name = out / "controllers_failures.png"
    fig.savefig(name, dpi=90)
    plt.close(fig)
    files.append(name)
    return files
