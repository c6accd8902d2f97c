"""ORB-SLAM3 as a judge: run a frame sequence through it, score its tracking and trajectory.

:func:`run_orbslam3` runs one image sequence (monocular, or rectified stereo) through
ORB-SLAM3 (the optional ``pyorbslam3`` wheel, GPL-3: ``pip install 'gcac[slam]'``) **in its
own process** with a timeout: the images go to a temporary folder as ``.npy`` stacks, a
child Python (:mod:`gcac.evaluate.slam_worker`) tracks them and writes the per-frame
tracking state, pose and tracked map points back. A crash (a segfault in the C++ code), a
hang or a missing package is a :class:`SlamRun` with ``error`` set, never a dead bench. The
core never imports this module's optional dependencies; :func:`score_run` imports ``evo``
(also in the extra) only to align trajectories.

Run metrics (``../shared/SPEC.md`` section 7), per run:

- ``init_frame``: first frame with state OK (-1: never).
- ``tracked_fraction``: frames with state OK / frames from ``init_frame`` on (0 when the run
  never initialises).
- ``losses``: transitions from OK to any other state (RECENTLY_LOST, LOST, or a map reset).
- ``ate_m``: RMSE of the camera positions of the tracked frames (state OK, with a pose)
  against the truth after one alignment, Sim(3) for monocular (scale unknown), SE(3) for
  stereo. A monocular run that loses track starts a new map (new frame and scale): one
  alignment over both maps makes its ATE large, which is meant (a loss costs).
- ``rpe_m``, ``rpe_deg``: relative pose error (translation RMSE, rotation RMSE) between
  frames ``delta`` apart, 1 s by default (walks, turns) or 1 m (drives), after the same
  alignment.
- ``median_map_points``: median over tracked frames of the map points tracked.

ORB-SLAM3 is not repeatable to the bit (its mapping thread runs beside the tracking):
identical runs differ by a few mm of ATE and a keyframe or so, which is why the bench
repeats runs and reports the spread between repeats (:func:`repeat_spread`).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SlamRun", "STATE_OK", "MODES", "run_orbslam3", "run_frames", "settings_yaml",
           "state_metrics", "align_positions", "ate_rmse", "rpe_rmse", "score_run",
           "repeat_spread", "frames_to_arrays"]

#: ORB-SLAM3 tracking states counted as tracked (OK; OK_KLT of the KLT variant).
STATE_OK = (2, 5)
#: The modes :func:`run_orbslam3` runs.
MODES = ("mono", "stereo")
#: State recorded for a frame the worker never reached (it crashed or timed out there).
STATE_NOT_RUN = -9
_INSTALL = "pip install 'gcac[slam]'"


@dataclass
class SlamRun:
    """One ORB-SLAM3 run over a sequence.

    Attributes
    ----------
    mode : {"mono", "stereo"}
    states : ndarray of shape (n,), int
        ORB-SLAM3 ``TrackingState`` value per frame (:data:`STATE_NOT_RUN` past a crash).
    poses_wc : ndarray of shape (n, 4, 4)
        Estimated camera-to-world pose per frame, in the map's frame (NaN without a pose).
    map_points : ndarray of shape (n,), int
        Map points tracked in each frame.
    seconds : float
        Wall time of the worker process (vocabulary load included), s.
    error : str
        ``""``, or why the run failed (crash with its exit status, timeout, import error).
    params : dict
        What was run (mode, frames, size, vocabulary, timeout, ORB settings).
    """

    mode: str
    states: np.ndarray
    poses_wc: np.ndarray
    map_points: np.ndarray
    seconds: float
    error: str = ""
    params: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.error


def state_metrics(states) -> dict:
    """``init_frame``, ``tracked_fraction`` and ``losses`` of a tracking-state sequence.

    Parameters
    ----------
    states : sequence of int
        ORB-SLAM3 ``TrackingState`` values per frame (:data:`STATE_OK` counts as tracked).

    Returns
    -------
    dict
        ``init_frame`` (-1 when never OK), ``tracked_fraction`` (OK frames over frames from
        ``init_frame`` on; 0 when never OK), ``tracked_all`` (OK frames over all frames: a
        late start counts against it, so a setting that initialises at the last frames
        does not rank as "100 %"), ``losses`` (OK -> not OK transitions), ``frames``.

    Examples
    --------
    >>> state_metrics([1, 1, 2, 2, 3, 4, 2, 2])
    {'frames': 8, 'init_frame': 2, 'tracked_fraction': 0.6666666666666666, 'tracked_all': 0.5, 'losses': 1}
    """
    s = np.asarray(states).astype(int).ravel()
    ok = np.isin(s, STATE_OK)
    if not ok.any():
        return {"frames": int(s.size), "init_frame": -1, "tracked_fraction": 0.0,
                "tracked_all": 0.0, "losses": 0}
    init = int(np.argmax(ok))
    losses = int(np.sum(ok[init:-1] & ~ok[init + 1:]))
    return {"frames": int(s.size), "init_frame": init,
            "tracked_fraction": float(ok[init:].mean()), "tracked_all": float(ok.mean()),
            "losses": losses}


def _evo():
    try:
        from evo.core import geometry
    except ImportError as exc:
        raise ImportError(f"trajectory metrics need evo, which is not installed: {_INSTALL}"
                          ) from exc
    return geometry


#: The true path's smallest extent (m) over the posed frames that is aligned for ATE: below
#: it (a turn in place) the positions have nothing to align and ATE is NaN.
MIN_EXTENT_M = 1e-3
#: Why a monocular run on a path without translation is not run.
NO_TRANSLATION = ("not run: monocular ORB-SLAM3 needs translation to initialise, and the true "
                  "camera positions span < 1 mm (a turn in place)")


def translates(pose_wc) -> bool:
    """Do the true camera-to-world poses (n, 4, 4) move the camera by
    :data:`MIN_EXTENT_M` or more along some axis?"""
    xyz = np.asarray(pose_wc, float).reshape(-1, 4, 4)[:, :3, 3]
    return bool(xyz.size and np.ptp(xyz, axis=0).max() >= MIN_EXTENT_M)


def align_positions(est_xyz, ref_xyz, *, scale: bool) -> tuple[np.ndarray, float]:
    """Least-squares alignment of ``est_xyz`` onto ``ref_xyz`` (Umeyama, via evo).

    Parameters
    ----------
    est_xyz, ref_xyz : ndarray of shape (n, 3)
        Positions, metres (the estimate in its map's frame and scale).
    scale : bool
        Sim(3) (True: monocular) or SE(3).

    Returns
    -------
    (ndarray of shape (n, 3), float)
        The aligned estimate and the scale applied (1 for SE(3)).
    """
    geometry = _evo()
    est = np.asarray(est_xyz, float)
    ref = np.asarray(ref_xyz, float)
    if est.shape != ref.shape or est.ndim != 2 or est.shape[1] != 3:
        raise ValueError(f"positions must be two (n, 3) arrays of one shape, got {est.shape} "
                         f"and {ref.shape}")
    if len(est) < 3:
        raise ValueError(f"alignment needs at least 3 positions, got {len(est)}")
    r, t, c = geometry.umeyama_alignment(est.T, ref.T, with_scale=bool(scale))
    return (c * (r @ est.T)).T + t, float(c)


def ate_rmse(est_xyz, ref_xyz, *, scale: bool) -> float:
    """Absolute trajectory error: RMSE of positions after :func:`align_positions`, metres."""
    aligned, _ = align_positions(est_xyz, ref_xyz, scale=scale)
    return float(np.sqrt(np.mean(np.sum((aligned - np.asarray(ref_xyz, float)) ** 2, axis=1))))


def rpe_rmse(est_wc, ref_wc, *, delta: int, scale: float = 1.0) -> tuple[float, float]:
    """Relative pose error between frames ``delta`` apart: (translation RMSE m, rotation RMSE
    deg), the estimate's translations multiplied by ``scale`` (a monocular run's Sim(3)
    scale). Pairs with a pose at both ends only; NaN when there is none.

    Parameters
    ----------
    est_wc, ref_wc : ndarray of shape (n, 4, 4)
        Camera-to-world poses, NaN where the estimate has none.
    delta : int
        Frame offset (>= 1).
    """
    est = np.asarray(est_wc, float).copy()
    ref = np.asarray(ref_wc, float)
    est[:, :3, 3] *= scale
    if int(delta) < 1:
        raise ValueError(f"delta must be >= 1 frame, got {delta}")
    te, re = [], []
    for i in range(len(est) - delta):
        j = i + delta
        if not (np.isfinite(est[i]).all() and np.isfinite(est[j]).all()):
            continue
        e = np.linalg.inv(np.linalg.inv(ref[i]) @ ref[j]) @ (np.linalg.inv(est[i]) @ est[j])
        te.append(float(np.linalg.norm(e[:3, 3])))
        cos = (np.trace(e[:3, :3]) - 1) / 2
        re.append(math.degrees(math.acos(min(1.0, max(-1.0, cos)))))
    if not te:
        return float("nan"), float("nan")
    return float(np.sqrt(np.mean(np.square(te)))), float(np.sqrt(np.mean(np.square(re))))


def _delta_frames(ref_wc, t_s, rpe_delta) -> int:
    """Frames spanning ``rpe_delta`` = (value, "s" | "m") along the true trajectory."""
    value, unit = rpe_delta
    if unit == "s":
        dt = float(np.median(np.diff(t_s))) if len(t_s) > 1 else 1.0
        return max(1, int(round(value / dt)))
    if unit == "m":
        step = np.linalg.norm(np.diff(ref_wc[:, :3, 3], axis=0), axis=1)
        med = float(np.median(step)) if step.size else 0.0
        return max(1, int(round(value / med))) if med > 0 else 1
    raise ValueError(f'rpe_delta must be (value, "s") or (value, "m"), got {rpe_delta!r}')


def score_run(run: SlamRun, ref_wc, t_s, *, rpe_delta=(1.0, "s")) -> dict:
    """The run metrics (module docstring) of ``run`` against the true poses ``ref_wc``.

    Parameters
    ----------
    run : SlamRun
    ref_wc : ndarray of shape (n, 4, 4)
        True camera-to-world poses (the left camera's for stereo), metres.
    t_s : ndarray of shape (n,)
        Frame times, s.
    rpe_delta : (float, "s" or "m")
        RPE offset, 1 s (walk, turn) or 1 m (drive).

    Returns
    -------
    dict
        :func:`state_metrics` plus ``ate_m``, ``rpe_m``, ``rpe_deg``, ``scale`` (Sim(3)
        scale, 1 for stereo), ``posed_frames``, ``median_map_points``, ``seconds``,
        ``error``; the trajectory numbers are NaN with fewer than 3 posed frames, and ATE,
        scale and the translation RPE on a path that does not translate (a turn in place:
        its extent under :data:`MIN_EXTENT_M`).
    """
    ref = np.asarray(ref_wc, float)
    out = state_metrics(run.states)
    posed = np.isfinite(run.poses_wc).all(axis=(1, 2)) & np.isin(run.states, STATE_OK)
    tracked = np.isin(run.states, STATE_OK)
    out.update({"ate_m": float("nan"), "rpe_m": float("nan"), "rpe_deg": float("nan"),
                "scale": float("nan"), "posed_frames": int(posed.sum()),
                "median_map_points": float(np.median(run.map_points[tracked]))
                if tracked.any() else 0.0,
                "seconds": float(run.seconds), "error": run.error})
    if posed.sum() >= 3:
        mono = run.mode == "mono"
        est_xyz, ref_xyz = run.poses_wc[posed, :3, 3], ref[posed, :3, 3]
        est = np.where(posed[:, None, None], run.poses_wc, np.nan)
        delta = _delta_frames(ref, t_s, rpe_delta)
        if not translates(ref[posed]):
            # a turn in place: no extent to align (evo's Umeyama is degenerate), so no ATE
            # and no translation error; the rotation error needs no alignment
            out["rpe_deg"] = rpe_rmse(est, ref, scale=1.0, delta=delta)[1]
            return out
        aligned, scale = align_positions(est_xyz, ref_xyz, scale=mono)
        out["ate_m"] = float(np.sqrt(np.mean(np.sum((aligned - ref_xyz) ** 2, axis=1))))
        out["scale"] = scale
        out["rpe_m"], out["rpe_deg"] = rpe_rmse(est, ref, scale=scale, delta=delta)
    return out


def repeat_spread(values) -> float:
    """Spread between identical repeats: max - min of the finite values (0 for one; NaN
    for none). A difference between controllers smaller than this is no difference."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    return float(np.ptp(x)) if x.size else float("nan")


# ----------------------------------------------------------------------------- settings

def settings_yaml(K, width: int, height: int, *, fps: float, baseline_m: float | None = None,
                  n_features: int = 1000, fast_init: int = 20, fast_min: int = 7) -> str:
    """ORB-SLAM3 settings for an undistorted pinhole camera (mono or rectified stereo).

    The ORB-SLAM2-style file (no ``File.version``): ORB-SLAM3 reads it as is, and it takes
    rectified stereo as ``Camera.bf`` (baseline x fx), where the ``1.0`` format's
    "Rectified" camera crashes ORB-SLAM3 while printing its settings.

    Parameters
    ----------
    K : ndarray of shape (3, 3)
        Intrinsics, pixels.
    width, height : int
        Image size, pixels.
    fps : float
        Frame rate (ORB-SLAM3 uses it for its keyframe and relocalisation timing; it reads
        an integer, so it is rounded).
    baseline_m : float, optional
        Rectified stereo baseline, metres (None: monocular).
    n_features, fast_init, fast_min : int
        ORB extractor: features per image, FAST threshold and its fall-back (ORB-SLAM's
        defaults: 1000 at 640x480, 20, 7).
    """
    K = np.asarray(K, float)
    if K.shape != (3, 3) or not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"K must be a finite (3, 3) intrinsics matrix with fx, fy > 0, "
                         f"got {K!r}")
    lines = ["%YAML:1.0", 'Camera.type: "PinHole"',
             f"Camera.fx: {K[0, 0]:.6f}", f"Camera.fy: {K[1, 1]:.6f}",
             f"Camera.cx: {K[0, 2]:.6f}", f"Camera.cy: {K[1, 2]:.6f}",
             "Camera.k1: 0.0", "Camera.k2: 0.0", "Camera.p1: 0.0", "Camera.p2: 0.0",
             f"Camera.width: {int(width)}", f"Camera.height: {int(height)}",
             f"Camera.fps: {max(1, round(fps))}", "Camera.RGB: 1"]
    if baseline_m is not None:
        if not (math.isfinite(baseline_m) and baseline_m > 0):
            raise ValueError(f"baseline_m must be a finite number > 0, got {baseline_m!r}")
        lines += [f"Camera.bf: {float(baseline_m) * K[0, 0]:.6f}", "ThDepth: 40.0"]
    lines += [f"ORBextractor.nFeatures: {int(n_features)}", "ORBextractor.scaleFactor: 1.2",
              "ORBextractor.nLevels: 8", f"ORBextractor.iniThFAST: {int(fast_init)}",
              f"ORBextractor.minThFAST: {int(fast_min)}",
              "Viewer.KeyFrameSize: 0.05", "Viewer.KeyFrameLineWidth: 1.0",
              "Viewer.GraphLineWidth: 0.9", "Viewer.PointSize: 2.0",
              "Viewer.CameraSize: 0.08", "Viewer.CameraLineWidth: 3.0",
              "Viewer.ViewpointX: 0.0", "Viewer.ViewpointY: -0.7", "Viewer.ViewpointZ: -1.8",
              "Viewer.ViewpointF: 500.0"]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- running

def _worker_argv() -> list:
    return [sys.executable, "-m", "gcac.evaluate.slam_worker"]


def _child_env() -> dict:
    """The environment of the worker: this gcac first on its path, one OpenCV thread."""
    import gcac
    env = dict(os.environ)
    root = str(Path(gcac.__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _check_images(images, name: str) -> np.ndarray:
    a = np.asarray(images)
    if a.ndim != 3 or a.dtype != np.uint8 or a.shape[0] < 1:
        raise ValueError(f"{name} must be an (n, H, W) uint8 stack of grey images, got shape "
                         f"{a.shape} dtype {a.dtype}")
    return a


def run_orbslam3(images, t_s, K, *, right=None, baseline_m: float | None = None,
                 vocab, timeout_s: float | None = None, n_features: int = 1000,
                 fast_init: int = 20, fast_min: int = 7, pace_s: float = 0.0,
                 _worker=None) -> SlamRun:
    """Track a sequence with ORB-SLAM3 in a child process.

    Parameters
    ----------
    images : ndarray of shape (n, H, W), uint8
        Left (or only) images.
    t_s : ndarray of shape (n,)
        Frame times, s, increasing.
    K : ndarray of shape (3, 3)
        Pinhole intrinsics, pixels (no distortion).
    right : ndarray of shape (n, H, W), uint8, optional
        Right images of a rectified stereo pair (stereo mode).
    baseline_m : float, optional
        Stereo baseline, metres (with ``right``).
    vocab : str or Path
        DBoW2 vocabulary file (:func:`gcac.evaluate.vocab.vocabulary_for_bench`).
    timeout_s : float, optional
        Kill the worker after this long (default: 60 s + 1 s per frame).
    n_features, fast_init, fast_min : int
        ORB extractor settings (:func:`settings_yaml`).
    pace_s : float
        Pause after each frame, s, giving ORB-SLAM3's mapping thread time (frames are fed
        as fast as they track; on a loaded machine the map lags and tracking is lost more
        often than in real time).
    _worker : list of str, optional
        The command run instead of :mod:`gcac.evaluate.slam_worker` (the job folder is
        appended), for tests of crashing and hanging workers.

    Returns
    -------
    SlamRun
        ``error`` set (and states :data:`STATE_NOT_RUN`) when the worker crashed, hung or
        could not start; its ``params`` say what was run.
    """
    left = _check_images(images, "images")
    n, h, w = left.shape
    t = np.asarray(t_s, float).ravel()
    if t.shape != (n,) or not np.isfinite(t).all() or (n > 1 and np.any(np.diff(t) <= 0)):
        raise ValueError(f"t_s must be {n} finite, increasing times in seconds")
    if (right is None) != (baseline_m is None):
        raise ValueError("stereo needs both right and baseline_m (monocular: neither)")
    mode = "mono" if right is None else "stereo"
    if right is not None:
        right = _check_images(right, "right")
        if right.shape != left.shape:
            raise ValueError(f"right images must have the left's shape {left.shape}, got "
                             f"{right.shape}")
    fps = 1.0 / float(np.median(np.diff(t))) if n > 1 else 30.0
    yaml = settings_yaml(K, w, h, fps=fps, baseline_m=baseline_m, n_features=n_features,
                         fast_init=fast_init, fast_min=fast_min)
    timeout_s = 60.0 + 1.0 * n if timeout_s is None else float(timeout_s)
    params = {"mode": mode, "frames": n, "width": w, "height": h, "vocab": str(vocab),
              "timeout_s": timeout_s, "n_features": n_features, "fast_init": fast_init,
              "fast_min": fast_min, "baseline_m": baseline_m}
    blank = SlamRun(mode, np.full(n, STATE_NOT_RUN), np.full((n, 4, 4), np.nan),
                    np.zeros(n, int), 0.0, "", params)
    with tempfile.TemporaryDirectory(prefix="gcac_slam_") as tmp:
        tmp = Path(tmp)
        np.save(tmp / "left.npy", left)
        if right is not None:
            np.save(tmp / "right.npy", right)
        np.save(tmp / "t_s.npy", t)
        (tmp / "settings.yaml").write_text(yaml)
        (tmp / "job.json").write_text(json.dumps({"mode": mode, "vocab": str(vocab),
                                                  "pace_s": pace_s}))
        argv = list(_worker or _worker_argv()) + [str(tmp)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(argv, env=_child_env(), stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            blank.seconds = time.perf_counter() - t0
            blank.error = f"timeout: the ORB-SLAM3 worker ran longer than {timeout_s:.0f} s"
            return blank
        except OSError as exc:
            blank.error = f"the ORB-SLAM3 worker could not start: {exc}"
            return blank
        seconds = time.perf_counter() - t0
        result = tmp / "result.npz"
        if proc.returncode != 0 or not result.exists():
            tail = proc.stderr.decode(errors="replace").strip().splitlines()[-3:]
            blank.seconds = seconds
            blank.error = (f"the ORB-SLAM3 worker exited with status {proc.returncode}"
                           + (f": {' | '.join(tail)}" if tail else ""))
            return blank
        with np.load(result) as r:
            return SlamRun(mode, r["states"].astype(int), r["poses_wc"].astype(float),
                           r["map_points"].astype(int), seconds, "", params)


def frames_to_arrays(frames, *, stereo: bool) -> dict:
    """The arrays :func:`run_orbslam3` and :func:`score_run` need, from ``Frame`` objects
    carrying the moving-world meta (``pose_wc``, ``t_s``, ``K``; stereo: ``right_image``,
    ``baseline_m``).

    Returns
    -------
    dict
        ``images``, ``right`` (or None), ``baseline_m`` (or None), ``t_s``, ``K``, ``pose_wc``.

    Raises
    ------
    ValueError
        A frame lacks the meta needed (the message names the key).
    """
    from .tracking import to_uint8
    frames = list(frames)
    if not frames:
        raise ValueError("no frames to track")
    need = ("pose_wc", "K") + (("right_image", "baseline_m") if stereo else ())
    for i, f in enumerate(frames):
        missing = [k for k in need if f.meta.get(k) is None]
        if missing:
            raise ValueError(f"frame {i} lacks meta {missing}: ORB-SLAM3 is scored on moving "
                             f"worlds (poses, intrinsics{', stereo' if stereo else ''})")
    t = np.array([f.meta.get("t_s", f.stamp_ns * 1e-9) for f in frames], float)
    return {"images": np.stack([to_uint8(f.image, bits=f.bits) for f in frames]),
            "right": (np.stack([to_uint8(f.meta["right_image"], bits=f.bits) for f in frames])
                      if stereo else None),
            "baseline_m": float(frames[0].meta["baseline_m"]) if stereo else None,
            "t_s": t, "K": np.asarray(frames[0].meta["K"], float),
            "pose_wc": np.stack([np.asarray(f.meta["pose_wc"], float) for f in frames])}


def run_frames(frames, *, mode: str = "mono", vocab, repeats: int = 1,
               rpe_delta=(1.0, "s"), timeout_s: float | None = None, **orb) -> list[dict]:
    """Track ``frames`` ``repeats`` times with ORB-SLAM3 and score each run.

    Parameters
    ----------
    frames : sequence of Frame
        With the moving-world meta (:func:`frames_to_arrays`).
    mode : {"mono", "stereo"}
    vocab : path
    repeats : int
        Identical runs (ORB-SLAM3 is not repeatable to the bit).
    rpe_delta, timeout_s, **orb :
        As :func:`score_run` and :func:`run_orbslam3`.

    Returns
    -------
    list of dict
        One :func:`score_run` dict per repeat (with ``repeat`` and ``mode``); a failed run has its
        ``error`` and the metrics of a run that never tracked. Mono on frames whose true
        positions do not move (:func:`translates`: a turn in place) is not run: each repeat
        is recorded with the error :data:`NO_TRANSLATION`.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    a = frames_to_arrays(frames, stereo=mode == "stereo")
    if mode == "mono" and not translates(a["pose_wc"]):
        # the monocular initialiser needs parallax: on a turn in place it searches for
        # minutes a run (10+ at 640x480 on 2 cores) and never starts
        n = len(a["t_s"])
        run = SlamRun("mono", np.full(n, STATE_NOT_RUN), np.full((n, 4, 4), np.nan),
                      np.zeros(n, int), 0.0, error=NO_TRANSLATION)
        return [{"repeat": k, "mode": mode, **score_run(run, a["pose_wc"], a["t_s"])}
                for k in range(int(repeats))]
    out = []
    for k in range(int(repeats)):
        run = run_orbslam3(a["images"], a["t_s"], a["K"], right=a["right"],
                           baseline_m=a["baseline_m"], vocab=vocab, timeout_s=timeout_s, **orb)
        out.append({"repeat": k, "mode": mode, **score_run(run, a["pose_wc"], a["t_s"],
                                                           rpe_delta=rpe_delta)})
    return out
