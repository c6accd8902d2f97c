"""gcac.evaluate.bench and ``gcac bench``: small runs that check the plumbing and the numbers."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import data_path
from gcac.cli import main
from gcac.evaluate import bench as B
from gcac.types import Bounds


@pytest.fixture(scope="module")
def small():
    """fixed and AE on the static scene, 12 frames at 160x120 (fast)."""
    runs = [B.run_controller("static", c, frames=12, width=160, height=120)
            for c in ("fixed", "AE")]
    return B.BenchResult(runs=runs, options={"quick": True, "scenes": ["static"],
                                             "controllers": ["fixed", "AE"], "frames": 12,
                                             "width": 160, "height": 120, "seed": 0})


def test_run_controller_scores_the_stream(small):
    fixed = small.run("static", "fixed")
    assert fixed.frames == 12
    assert fixed.stats.n_frames == 12 and fixed.stats.inliers.shape == (11,)
    # the static scene with fixed settings tracks perfectly: no failures, tiny motion error
    assert fixed.stats.failures == 0
    assert fixed.stats.mean_motion_error_px < 1.0
    assert fixed.light.shape == (12,) and fixed.exposure_us.shape == (12,)
    # fixed commands the geometric middle of 1-20 ms at 0 dB (after the first frame)
    assert np.allclose(fixed.exposure_us[2:], (1000 * 20000) ** 0.5, rtol=1e-3)
    assert np.all(fixed.gain_db == 0)
    assert fixed.timing["decisions"] >= 10
    ae = small.run("static", "AE")
    assert ae.controller == "AE" and ae.timing["total_ms"] >= 0
    with pytest.raises(KeyError):
        small.run("static", "GT")


def test_same_seed_same_frames():
    a, fa = B.run_controller("static", "fixed", frames=3, width=64, height=48, keep_frames=True)
    b, fb = B.run_controller("static", "fixed", frames=3, width=64, height=48, keep_frames=True)
    c, fc = B.run_controller("static", "fixed", frames=3, width=64, height=48, seed=1,
                             keep_frames=True)
    assert all(np.array_equal(x.image, y.image) for x, y in zip(fa, fb))
    assert not np.array_equal(fa[-1].image, fc[-1].image)


def test_bad_frames_rejected():
    with pytest.raises(ValueError, match="frames must be >= 2"):
        B.run_controller("static", "fixed", frames=1)
    with pytest.raises(ValueError, match="unknown controller"):
        B.run_controller("static", "nope", frames=3, width=64, height=48)


def test_bracketed_gets_an_exposure_only_box():
    class Cam:
        bounds = Bounds(10, 100_000, 0, 24, 1, 0)
    b = B._controller_bounds(Cam(), "bracketed:borealhdr")
    assert (b.exposure_us_min, b.exposure_us_max) == (1000, 20000)
    assert b.gain_db_max - b.gain_db_min <= 0.01
    s = B._controller_bounds(Cam(), "corridor")
    assert (s.gain_db_min, s.gain_db_max) == (0, 12)


def test_borealhdr_without_truth():
    data_path("borealhdr", "frames.csv")
    run = B.run_controller("bracketed:borealhdr", "fixed", frames=50)
    assert run.frames == 10                         # 60 captures / 6 brackets, no loop
    assert np.all(np.isnan(run.stats.motion_error_px))
    assert np.all(run.gain_db <= 0.01)
    assert run.stats.median_inliers > 30            # a real walk, well-exposed fixed 4.5 ms


def test_markdown_and_report(small, tmp_path):
    md = B.to_markdown(small, command="gcac bench --test")
    assert "| static | fixed | 0 |" in md
    assert "gcac bench --test" in md and "decisions / s" in md
    files = B.write_report(small, tmp_path, plots=True)
    names = {f.name for f in files}
    assert {"controllers.md", "controllers.json", "controllers_static.png",
            "controllers_failures.png"} <= names
    d = json.loads((tmp_path / "controllers.json").read_text())
    assert [r["controller"] for r in d["runs"]] == ["fixed", "AE"]


def test_optimizer_quality_on_real_grids():
    data_path("metric_grids", "2pm_750.csv")
    q = B.optimizer_quality(data=data_path(), step=50)
    assert [x["grid"] for x in q] == ["2pm_750", "6pm_344"]
    from gcac.gp import load_metric_grid
    rng = np.random.default_rng(0)
    for x in q:
        assert x["starts"] == 11 and x["evaluations"] == 15
        assert 0.0 <= x["p10"] <= x["median"] <= 1.0
        # better than random search with the same 15 evaluations (median 0.95 / 0.92,
        # p10 0.64 / 0.77 on these grids): a bound of 0.8 was below what random search gets
        v = load_metric_grid(data_path("metric_grids", f"{x['grid']}.csv")).values.ravel()
        rand = [(v[rng.choice(v.size, 15, replace=False)].max() - v.min()) / np.ptp(v)
                for _ in range(500)]
        assert x["median"] > np.median(rand) + 0.01, (x, np.median(rand))
        assert x["p10"] > np.percentile(rand, 10) + 0.1, (x, np.percentile(rand, 10))
    assert B.optimizer_quality(data="/nonexistent") == []


def test_cli_bench_json(tmp_path, capsys):
    rc = main(["bench", "--scenes", "static", "--controllers", "fixed", "--frames", "4",
               "--size", "96", "72", "--no-optimizer", "--no-plots", "--out", str(tmp_path),
               "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["options"]["frames"] == 4 and d["options"]["width"] == 96
    assert d["runs"][0]["scene"] == "static" and d["runs"][0]["frames"] == 4
    assert (tmp_path / "controllers.md").exists()


def test_cli_bench_bad_input(tmp_path, capsys):
    assert main(["bench", "--frames", "1", "--out", str(tmp_path)]) == 2
    assert "--frames must be >= 2" in capsys.readouterr().err


def test_tasks_expand_scene_size_controller_seed():
    tasks = B.bench_tasks(scenes=["corridor", "bracketed:borealhdr"],
                          variants=[("GT", {}), ("AE", {"target": 0.4})], seeds=(0, 1, 2),
                          sizes=((64, 48), (128, 96)), frames=5)
    sim = [t for t in tasks if t.kwargs["scene"] == "corridor"]
    assert len(sim) == 2 * 2 * 3
    assert {(t.kwargs["width"], t.kwargs["seed"]) for t in sim} == {
        (w, s) for w in (64, 128) for s in (0, 1, 2)}
    real = [t for t in tasks if t.kwargs["scene"] != "corridor"]
    assert len(real) == 2 and all(t.kwargs["seed"] == 0 for t in real)  # one real sequence
    assert sim[-1].params == {"scene": "corridor", "controller": "AE", "seed": 2,
                              "size": "128x96", "options": "target=0.4"}


def test_photometric_step_is_the_median_absolute_change_of_mean_intensity(small):
    run = small.run("static", "fixed")
    run_copy = B.ControllerRun(**{**run.__dict__,
                                  "mean_intensity": np.array([0.1, 0.2, 0.2, 0.5])})
    assert run_copy.photometric_step == pytest.approx(0.1)        # |d| = 0.1, 0, 0.3
    assert run.summary()["photometric_step"] < 1e-3                # fixed on a static scene


def test_a_failed_task_is_reported_and_the_others_kept(tmp_path, capsys):
    res = B.bench(scenes=["static"], controllers=["fixed", "nope"], seeds=[0, 1], frames=3,
                  width=48, height=32, optimizer=False, progress=False)
    assert [(r.controller, r.seed) for r in res.runs] == [("fixed", 0), ("fixed", 1)]
    assert [(f["controller"], f["seed"]) for f in res.failed] == [("nope", 0), ("nope", 1)]
    assert "unknown controller" in res.failed[0]["error"]
    assert "## Failed tasks" in B.to_markdown(res)
    rc = main(["bench", "--scenes", "static", "--controllers", "fixed", "nope", "--frames", "3",
               "--size", "48", "32", "--no-optimizer", "--no-plots", "--out", str(tmp_path)])
    assert rc == 1
    assert "failed: scene=static controller=nope seed=0" in capsys.readouterr().err


def test_cli_bench_seeds_and_sizes(tmp_path, capsys):
    rc = main(["bench", "--scenes", "static", "--controllers", "fixed", "AE", "--frames", "4",
               "--size", "64", "48", "--size", "96", "72", "--seeds", "3", "--no-optimizer",
               "--out", str(tmp_path), "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["options"]["seeds"] == [0, 1, 2] and len(d["runs"]) == 2 * 2 * 3
    groups = {(g["size"], g["controller"]): g for g in d["over_seeds"]}
    assert groups[("96x72", "AE")]["seeds"] == [0, 1, 2]
    assert {(c["size"], c["controller"]) for c in d["paired_vs_AE"]} == {("64x48", "fixed"),
                                                                       ("96x72", "fixed")}
    md = (tmp_path / "controllers.md").read_text()
    assert "noise seeds 0, 1, 2 (3 seeds)" in md and "Student-t 95 %" in md
    assert "| static | 96x72 | AE | 3 |" in md
    assert (tmp_path / "controllers_failures.png").exists()
    assert main(["bench", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert main(["bench", "--seeds", "a", "--out", str(tmp_path)]) == 2
    assert "--seeds takes a count N" in capsys.readouterr().err


def test_bench_frames_must_be_an_integer_of_at_least_two():
    for bad in (0, 1, 2.5, True):
        with pytest.raises(ValueError, match="frames must be an integer >= 2"):
            B.bench(scenes=["static"], controllers=["fixed"], frames=bad, progress=False)


def test_run_scored_by_two_judges():
    run = B.run_controller("static", "fixed", frames=6, width=160, height=120,
                           judges=("orbslam", "fast5-grid"))
    assert run.judge == "orbslam" and run.stats.rule == "support"
    old = run.other_stats["fast5-grid"]
    assert old.rule == "grid" and old.n_frames == 6 and old.klt_tracks.size == 0
    # the same frames: FAST 5 finds more corners than ORB-SLAM's 20 with fallback 7
    assert old.keypoints.sum() > run.stats.keypoints.sum()
    s = run.summary()
    assert set(s["judges"]) == {"orbslam", "fast5-grid"} and s["judge"] == "orbslam"
    assert s["judges"]["fast5-grid"]["failures"] == old.failures
    json.dumps(s)
    with pytest.raises(ValueError, match="judges"):
        B.run_controller("static", "fixed", frames=3, width=160, height=120,
                         judges=("fast7",))
