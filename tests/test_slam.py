"""The ORB-SLAM3 judge: run metrics on known inputs, failed workers, and a real smoke run."""
from __future__ import annotations

import importlib.util
import math
import os
import sys

import numpy as np
import pytest

from gcac.evaluate import slam as S

HAVE_ORBSLAM3 = importlib.util.find_spec("pyorbslam3") is not None
if os.environ.get("CI") and not HAVE_ORBSLAM3:
    raise ImportError("CI: pyorbslam3 (the slam extra) must be installed for the ORB-SLAM3 "
                      "smoke run")
needs_orbslam3 = pytest.mark.skipif(not HAVE_ORBSLAM3,
                                    reason="pyorbslam3 (gcac[slam]) not installed")

OK, RECENT, LOST, NOT_INIT = 2, 3, 4, 1


def _circle(n=50, radius=2.0):
    a = np.linspace(0, 1.5 * np.pi, n)
    return np.stack([radius * np.cos(a), radius * np.sin(a), 0.3 * a], axis=1)


def _rot(axis, deg):
    import cv2
    r, _ = cv2.Rodrigues(np.asarray(axis, float) / np.linalg.norm(axis) * math.radians(deg))
    return r


def _poses(xyz, yaw_deg=None):
    out = np.repeat(np.eye(4)[None], len(xyz), axis=0)
    out[:, :3, 3] = xyz
    for i in range(len(xyz)):
        out[i, :3, :3] = _rot([0, 1, 0], (yaw_deg or 0) * i / len(xyz))
    return out


# ------------------------------------------------------------------ states -> metrics

def test_a_blank_stretch_counts_one_loss():
    states = [NOT_INIT] * 3 + [OK] * 10 + [RECENT] * 2 + [LOST] * 5 + [OK] * 10
    m = S.state_metrics(states)
    assert m == {"frames": 30, "init_frame": 3, "tracked_fraction": 20 / 27,
                 "tracked_all": 20 / 30, "losses": 1}


def test_every_drop_from_ok_is_a_loss_and_a_run_that_never_tracks_scores_zero():
    assert S.state_metrics([OK, LOST, OK, NOT_INIT, NOT_INIT, OK, OK])["losses"] == 2
    assert S.state_metrics([OK] * 5)["losses"] == 0
    assert S.state_metrics([NOT_INIT] * 4 + [LOST]) == {
        "frames": 5, "init_frame": -1, "tracked_fraction": 0.0, "tracked_all": 0.0, "losses": 0}
    assert S.state_metrics([OK, LOST])["tracked_fraction"] == 0.5
    assert S.state_metrics([OK, LOST])["losses"] == 1


# ------------------------------------------------------------------ ATE / RPE

def test_trajectory_against_itself_scaled_rotated_and_moved_is_zero_after_sim3():
    ref = _circle()
    est = 0.37 * (_rot([1, 2, 3], 40) @ ref.T).T + [5.0, -2.0, 1.0]
    assert S.ate_rmse(est, ref, scale=True) < 1e-9
    _, scale = S.align_positions(est, ref, scale=True)
    assert scale == pytest.approx(1 / 0.37)
    assert S.ate_rmse(est, ref, scale=False) > 0.5        # SE(3) cannot undo the scale


def test_known_error_gives_its_rmse():
    ref = _circle(n=60)
    est = ref.copy()
    est[:, 2] += 0.05 * (-1.0) ** np.arange(60)            # +-5 cm, zero mean
    assert S.ate_rmse(est, ref, scale=False) == pytest.approx(0.05, rel=0.05)
    moved = (_rot([0, 0, 1], 30) @ est.T).T + [1.0, 2.0, 3.0]
    assert S.ate_rmse(moved, ref, scale=False) == pytest.approx(0.05, rel=0.05)


def test_rpe_of_a_constant_drift():
    turning = _poses(_circle(n=40), yaw_deg=90)
    assert S.rpe_rmse(turning, turning, delta=5) == pytest.approx((0.0, 0.0), abs=1e-9)
    ref = _poses(_circle(n=40))
    est = ref.copy()
    est[:, 0, 3] += 0.01 * np.arange(40)     # 1 cm per frame of drift along x
    t, r = S.rpe_rmse(est, ref, delta=5)
    assert t == pytest.approx(0.05, rel=1e-6) and r == pytest.approx(0.0, abs=1e-6)
    gaps = est.copy()
    gaps[::2] = np.nan                       # no pair with both ends posed at an odd delta
    assert all(math.isnan(v) for v in S.rpe_rmse(gaps, ref, delta=1))


def test_score_run_aligns_only_tracked_frames():
    n = 40
    ref = _poses(_circle(n=n), yaw_deg=30)
    est = ref.copy()
    est[:, :3, 3] = 0.5 * est[:, :3, 3] + 1.0             # mono: scaled, moved map
    states = np.array([NOT_INIT] * 5 + [OK] * 25 + [LOST] * 10)
    est[:5] = np.nan
    est[30:, :3, 3] += 100.0                             # garbage poses of lost frames
    run = S.SlamRun("mono", states, est, np.full(n, 200), 1.0)
    m = S.score_run(run, ref, np.arange(n) / 20.0)
    assert m["init_frame"] == 5 and m["losses"] == 1 and m["posed_frames"] == 25
    assert m["ate_m"] < 1e-9 and m["scale"] == pytest.approx(2.0)
    assert m["rpe_m"] < 1e-9 and m["median_map_points"] == 200
    stereo = S.score_run(S.SlamRun("stereo", states, est, np.zeros(n), 1.0), ref,
                         np.arange(n) / 20.0)
    assert stereo["ate_m"] > 0.1 and stereo["scale"] == 1.0


def test_score_run_on_a_turn_in_place_has_no_ate_but_its_states_and_rotation():
    """A camera that only turns: the true positions do not move, so there is nothing to
    align (evo's Umeyama raises on it) -- ATE NaN, not a failed run; the tracked fraction
    and the rotation error are still measured."""
    n = 30
    ref = _poses(np.zeros((n, 3)), yaw_deg=60)
    est = ref.copy()
    states = np.array([NOT_INIT] * 4 + [OK] * 26)
    est[:4] = np.nan
    m = S.score_run(S.SlamRun("stereo", states, est, np.full(n, 50), 1.0), ref,
                    np.arange(n) / 20.0)
    assert m["tracked_fraction"] == 1.0 and m["init_frame"] == 4
    assert math.isnan(m["ate_m"]) and math.isnan(m["rpe_m"]) and m["rpe_deg"] < 1e-6


def _turn_frames(n=12, translate_m=0.0):
    from gcac.types import Frame
    ref = _poses(np.stack([np.linspace(0.0, translate_m, n), np.zeros(n), np.zeros(n)], 1),
                 yaw_deg=30)
    K = np.diag([50.0, 50.0, 1.0])
    return [Frame(np.zeros((48, 64), np.uint8), 10_000.0, 0.0, int(i * 5e7), bits=8,
                  meta={"pose_wc": ref[i], "K": K, "t_s": i * 0.05,
                        "right_image": np.zeros((48, 64), np.uint8), "baseline_m": 0.12})
            for i in range(n)]


def test_mono_on_a_turn_in_place_is_recorded_as_not_run(monkeypatch):
    """Mono ORB-SLAM3 cannot initialise without translation (on a turn it searched for 10+
    minutes a run): run_frames records the repeats as not run without starting it, and a
    bench task in both modes tracks a turn in stereo only."""
    def never(*a, **k):
        raise AssertionError("ORB-SLAM3 started")
    monkeypatch.setattr(S, "run_orbslam3", never)
    runs = S.run_frames(_turn_frames(), mode="mono", vocab="v.txt", repeats=2)
    assert [r["repeat"] for r in runs] == [0, 1]
    assert all(r["error"] == S.NO_TRANSLATION and r["tracked_fraction"] == 0.0
               and r["init_frame"] == -1 for r in runs)
    with pytest.raises(AssertionError, match="started"):          # a walk is tracked
        S.run_frames(_turn_frames(translate_m=0.5), mode="mono", vocab="v.txt")
    from gcac.evaluate import bench as B
    seen = []
    monkeypatch.setattr(S, "run_frames", lambda shot, mode, **k: seen.append(mode) or [])
    B._slam_runs(_turn_frames(), "orbslam3", 1, "v.txt", None)
    B._slam_runs(_turn_frames(translate_m=0.5), "orbslam3", 1, "v.txt", None)
    B._slam_runs(_turn_frames(), "orbslam3-mono", 1, "v.txt", None)
    assert seen == ["stereo", "mono", "stereo", "mono"]


def test_repeat_spread():
    assert S.repeat_spread([0.010, 0.012, 0.011]) == pytest.approx(0.002)
    assert S.repeat_spread([0.5]) == 0.0
    assert math.isnan(S.repeat_spread([float("nan")]))


# ------------------------------------------------------------------ the worker process

def _images(n=5):
    return np.zeros((n, 48, 64), np.uint8), np.arange(n) / 10.0, np.diag([50.0, 50.0, 1.0])


def test_a_crashing_worker_is_a_recorded_failure():
    img, t, K = _images()
    run = S.run_orbslam3(img, t, K, vocab="v.txt",
                         _worker=[sys.executable, "-c", "import os; os.abort()"])
    assert not run.ok and "exited with status" in run.error
    assert run.params["frames"] == 5 and run.params["mode"] == "mono"
    m = S.score_run(run, _poses(np.zeros((5, 3))), t)
    assert m["tracked_fraction"] == 0.0 and m["error"] == run.error


def test_a_hanging_worker_is_killed_at_the_timeout():
    img, t, K = _images()
    run = S.run_orbslam3(img, t, K, vocab="v.txt", timeout_s=1.0,
                         _worker=[sys.executable, "-c", "import time; time.sleep(60)"])
    assert not run.ok and run.error.startswith("timeout")
    assert run.seconds < 30 and run.params["timeout_s"] == 1.0


@pytest.mark.parametrize("kwargs, match", [
    ({"t_s": [0, 0.1, 0.1, 0.3, 0.4]}, "increasing"),
    ({"right": np.zeros((5, 48, 64), np.uint8)}, "both right and baseline_m"),
    ({"images": np.zeros((5, 48, 64), np.float32)}, "uint8"),
    ({"K": np.eye(2)}, "K must"),
])
def test_bad_input_is_a_value_error(kwargs, match):
    img, t, K = _images()
    args = {"images": img, "t_s": t, "K": K, **kwargs}
    with pytest.raises(ValueError, match=match):
        S.run_orbslam3(args.pop("images"), args.pop("t_s"), args.pop("K"), vocab="v.txt",
                       **args)


def test_frames_without_world_meta_are_refused():
    from gcac.types import Frame
    with pytest.raises(ValueError, match="lacks meta"):
        S.frames_to_arrays([Frame(np.zeros((8, 8), np.uint8), 1000.0, 0.0)], stereo=False)


def test_stereo_settings_give_baseline_times_fx():
    text = S.settings_yaml(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), 640, 480,
                           fps=29.97, baseline_m=0.12)
    assert "Camera.bf: 60.000000" in text and "Camera.fps: 30" in text
    assert "Camera.bf" not in S.settings_yaml(np.eye(3) * 100, 64, 48, fps=10)


# ------------------------------------------------------------------ real ORB-SLAM3

@pytest.fixture(scope="module")
def small_vocab(tmp_path_factory):
    """k=10, L=5 from the walk's own texture (no real data needed; L <= 4 loses this walk:
    decisions/090-vocabulary-depth.md)."""
    import cv2
    from _slam_walk import texture
    from gcac.evaluate.vocab import train_vocabulary
    folder = tmp_path_factory.mktemp("vocab_images")
    for seed in (5, 6):
        cv2.imwrite(str(folder / f"t{seed}.png"), texture(seed)[:1024, :1024])
    out = folder / "voc.txt"
    train_vocabulary(out, [folder], k=10, levels=5)
    return out


@needs_orbslam3
def test_orbslam3_smoke_mono_tracks_a_walk_and_loses_a_blank_stretch(small_vocab):
    from _slam_walk import walk
    # ORB-SLAM3 is not repeatable (its mapping thread; more so on a loaded machine): the
    # better of two repeats must track the walk, and every repeat loses the blank stretch
    runs = S.run_frames(walk(60), mode="mono", vocab=small_vocab, repeats=2, pace_s=0.02)
    good = max(runs, key=lambda r: r["tracked_fraction"])
    assert good["error"] == ""
    assert 0 <= good["init_frame"] < 40 and good["tracked_fraction"] > 0.9
    assert good["losses"] == 0 and good["ate_m"] < 0.1
    for blank in S.run_frames(walk(60, blank=range(40, 50)), mode="mono", vocab=small_vocab,
                              repeats=2, pace_s=0.02):
        assert 0 <= blank["init_frame"] < 40
        assert blank["losses"] >= 1 and blank["tracked_fraction"] < 0.9


@needs_orbslam3
def test_orbslam3_smoke_stereo_has_metric_scale(small_vocab):
    from _slam_walk import walk
    run = S.run_frames(walk(40, stereo=True), mode="stereo", vocab=small_vocab)[0]
    assert run["error"] == "" and run["init_frame"] == 0 and run["tracked_fraction"] == 1.0
    assert run["ate_m"] < 0.03


@needs_orbslam3
def test_orbslam3_smoke_mono_on_a_moving_world(small_vocab):
    from conftest import data_path
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.types import Command
    hall = data_path("hdri", "st_fagans_interior_1k.hdr")
    data_path("textures")
    camera = SimulatedCamera(f"{hall}:walk", width=640, height=480, seed=0)
    camera.set(Command(8_000.0, 0.0))
    frames = [camera.grab() for _ in range(90)]
    run = S.run_frames(frames, mode="mono", vocab=small_vocab)[0]
    assert run["error"] == "" and 0 <= run["init_frame"] < 70
    assert run["tracked_fraction"] > 0.9 and run["ate_m"] < 0.1
