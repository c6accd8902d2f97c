"""``gcac bench --tracker orbslam3-*``: runs, repeats, the oracle row and the report."""
from __future__ import annotations

import importlib.util
import json

import pytest

from gcac.evaluate import bench as B
from gcac.evaluate import slam as S
from gcac.evaluate import slam_report as R

needs_orbslam3 = pytest.mark.skipif(importlib.util.find_spec("pyorbslam3") is None,
                                    reason="pyorbslam3 (gcac[slam]) not installed")


def _row(controller, variant, seed, tracked, ate, *, t_spread=0.0, a_spread=0.0, all_=None):
    row = {"scene": "walk", "width": 320, "height": 240, "mode": "mono", "controller": controller,
           "variant": variant, "seed": seed, "repeats": 2, "failed_repeats": 0,
           "slam_seconds": 3.0}
    for m in R.SLAM_METRICS:
        row[m], row[m + "_spread"] = 1.0, 0.0
    row.update(tracked_fraction=tracked, tracked_fraction_spread=t_spread, ate_m=ate,
               ate_m_spread=a_spread, tracked_all=tracked if all_ is None else all_,
               tracked_all_spread=t_spread)
    return row


def test_a_late_start_does_not_make_an_oracle():
    # 1 ms initialises at frame 192 of 200 and tracks those 8 frames: "100 %" from its start,
    # 4 % of the run; 20 ms starts at frame 10 and tracks 95 % from there
    rows = []
    for s in range(3):
        rows += [_row("fixed", "exposure_us=1000", s, 1.0, 0.003, all_=0.04),
                 _row("fixed", "exposure_us=20000", s, 0.95, 0.02, all_=0.90)]
    groups = R.slam_groups(rows)
    assert [o["variant"] for o in R.oracle_groups(groups)] == ["exposure_us=20000"]
    d = R.discrimination(groups)[0]
    assert d["best"] == "exposure_us=20000" and d["tracked_diff"] == pytest.approx(0.86)


def test_tracked_all_is_derived_for_stored_runs_without_it():
    run = {"frames": 200, "init_frame": 192, "tracked_fraction": 1.0}
    assert R.tracked_all(run) == pytest.approx(8 / 200)
    assert R.tracked_all({"frames": 200, "init_frame": -1, "tracked_fraction": 0.0}) == 0.0
    states = [1] * 50 + [2] * 100 + [3] * 10 + [2] * 40          # init at 50, a loss at 150
    scored = S.state_metrics(states)
    derived = {k: v for k, v in scored.items() if k != "tracked_all"}
    assert R.tracked_all(derived) == pytest.approx(scored["tracked_all"]) == 140 / 200
    repeats = [dict(derived, ate_m=0.01, rpe_m=0.0, rpe_deg=0.0, median_map_points=100.0,
                    seconds=1.0, error="")] * 2
    assert R.summarise_repeats(repeats)["tracked_all"] == pytest.approx(0.7)


def test_oracle_is_the_best_fixed_setting_and_the_grid_discriminates():
    rows = []
    for s in range(4):
        rows += [_row("fixed", "exposure_us=1000", s, 0.2 + 0.01 * s, 0.05),
                 _row("fixed", "exposure_us=8000", s, 0.95 + 0.01 * s, 0.02, t_spread=0.02),
                 _row("fixed", "exposure_us=20000", s, 0.95 + 0.01 * s, 0.01),
                 _row("AE", "", s, 0.9 + 0.02 * s, 0.02)]
    groups = R.slam_groups(rows)
    oracle = R.oracle_groups(groups)
    assert [o["variant"] for o in oracle] == ["exposure_us=20000"]   # tie on tracked: ATE
    d = R.discrimination(groups)[0]
    assert d["worst"] == "exposure_us=1000" and d["discriminates"]
    assert d["tracked_diff"] == pytest.approx(0.75) and d["tracked_spread"] == 0.0


def test_a_difference_within_the_repeat_spread_is_no_difference():
    rows = []
    for s in range(5):
        rows += [_row("AE", "", s, 0.90 + 0.01 * s, 0.02, t_spread=0.05),
                 _row("GT", "", s, 0.93 + 0.01 * s, 0.02 + 0.001 * (s % 2))]
    p = R.paired_rows(R.slam_groups(rows))[0]
    # +3 points on every seed: the interval excludes 0, but identical repeats differ by 5
    assert p["tracked_fraction"]["diff"] == pytest.approx(0.03)
    assert p["tracked_fraction"]["half_width"] < 1e-9
    assert not p["tracked_fraction"]["differs"]
    rows = [dict(r, tracked_fraction_spread=0.01) for r in rows]
    assert R.paired_rows(R.slam_groups(rows))[0]["tracked_fraction"]["differs"]


def test_repeats_summary_keeps_failed_runs_out_of_the_means():
    ok = {m: 0.5 for m in R.SLAM_METRICS} | {"seconds": 2.0, "error": ""}
    bad = {m: 0.0 for m in R.SLAM_METRICS} | {"seconds": 9.0, "error": "timeout: ..."}
    s = R.summarise_repeats([ok, dict(ok, tracked_fraction=0.7), bad])
    assert s["tracked_fraction"] == pytest.approx(0.6)
    assert s["tracked_fraction_spread"] == pytest.approx(0.2)
    assert s["failed_repeats"] == 1 and s["slam_errors"] == ["timeout: ..."]


def test_unknown_tracker_is_a_value_error():
    with pytest.raises(ValueError, match="tracker must be"):
        B.bench(scenes=["walk"], tracker="orbslam2")
    with pytest.raises(ValueError, match="repeats must be"):
        B.bench(scenes=["walk"], tracker="orbslam3-mono", repeats=0)


@pytest.fixture
def walk_camera(monkeypatch):
    from _slam_walk import WalkCamera

    def open_walk(scene, *, stereo=False, **kw):
        return WalkCamera(stereo_baseline_m=B.STEREO_BASELINE_M if stereo else None, **kw)
    monkeypatch.setattr(B, "_open", open_walk)


@pytest.fixture(scope="module")
def vocab(tmp_path_factory):
    import cv2
    from _slam_walk import texture
    from gcac.evaluate.vocab import train_vocabulary
    folder = tmp_path_factory.mktemp("images")
    cv2.imwrite(str(folder / "t.png"), texture(7)[:1024, :1024])
    return str(train_vocabulary(folder / "v.txt", [folder], k=10, levels=5) and folder / "v.txt")


@needs_orbslam3
def test_bench_with_orbslam3_scores_streams_and_reports_the_oracle(walk_camera, vocab, tmp_path):
    variants = [("AE", {})] + B.fixed_grid(((50_000.0, 0.0), (5_000.0, 0.0)))
    result = B.bench(scenes=["walk"], variants=variants, frames=50, sizes=[(320, 240)],
                     seeds=[0], tracker="orbslam3", repeats=2, vocab=vocab)
    assert not result.failed and len(result.runs) == 3 and len(result.rows()) == 6
    good = result.run("walk", "fixed", variant="exposure_us=5000.0 gain_db=0.0")
    assert good.modes == ["mono", "stereo"]
    good = good.summary("stereo")
    white = result.run("walk", "fixed", variant="exposure_us=50000.0 gain_db=0.0").summary(
        "stereo")
    assert good["repeats"] == 2 and good["tracked_fraction"] == 1.0 and good["ate_m"] < 0.05
    assert white["tracked_fraction"] < 0.5    # 3.3 stops over: saturated, nothing to track
    files = B.write_report(result, tmp_path, command="test")
    text = (tmp_path / "controllers.md").read_text()
    assert "| stereo | oracle (exposure_us=5000.0 gain_db=0.0)" in text
    assert "| yes |" in text                          # the grid discriminates
    data = json.loads((tmp_path / "controllers.json").read_text())
    assert data["fixed_discrimination"][0]["discriminates"]
    assert len(data["runs"][0]["slam_runs"]) == 2 and len(files) == 2
    assert {r["mode"] for r in data["runs"]} == {"mono", "stereo"}


def test_cli_fixed_grid_and_tracker_options(monkeypatch, tmp_path):
    from gcac.cli import bench as cli
    from gcac.cli import main
    seen = {}

    def fake_bench(**kw):
        seen.update(kw)
        raise ValueError("stop here")
    monkeypatch.setattr(B, "bench", fake_bench)
    assert main(["bench", "--tracker", "orbslam3-mono", "--repeats", "3", "--fixed-grid",
                 "1000:0", "20000:12", "--controllers", "AE", "--out", str(tmp_path)]) == 2
    assert seen["tracker"] == "orbslam3-mono" and seen["repeats"] == 3
    assert seen["variants"] == [("AE", {}), ("fixed", {"exposure_us": 1000.0, "gain_db": 0.0}),
                                ("fixed", {"exposure_us": 20000.0, "gain_db": 12.0})]
    with pytest.raises(ValueError, match="exposure_us:gain_db"):
        cli._grid(["fast:0"])


def _paired(tracked, tracked_differs, ate=0.0, ate_differs=False, rpe=0.0, rpe_differs=False):
    cell = lambda d, on: {"diff": d, "half_width": 0.0, "n": 5, "spread": 0.0, "differs": on}
    return {"tracked_all": cell(tracked, tracked_differs), "ate_m": cell(ate, ate_differs),
            "rpe_deg": cell(rpe, rpe_differs), "init_frame": cell(2.0, True)}


def test_the_summary_verdict_needs_a_marked_difference_of_some_frames():
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    summary = pytest.importorskip("slam_summary")
    v = summary._verdict
    assert v(_paired(0.08, True), turn=False) == (1, "tracked_all")
    assert v(_paired(-0.08, True), turn=False) == (-1, "tracked_all")
    assert v(_paired(0.08, False), turn=False) == (0, "")                # not marked
    # a 2-frame start-up offset (-1 point): marked, under the minimum, read as even ...
    assert v(_paired(-0.01, True), turn=False) == (0, "tracked_all")
    # ... unless the trajectory error decides: ATE on a walk, the rotation RPE on a turn
    assert v(_paired(-0.01, True, ate=-0.02, ate_differs=True), turn=False) == (1, "ate_m")
    assert v(_paired(0.0, False, rpe=0.3, rpe_differs=True), turn=True) == (-1, "rpe_deg")
    assert v(_paired(0.0, False, rpe=0.3, rpe_differs=True), turn=False) == (0, "")


def test_on_a_turn_the_oracle_breaks_ties_by_rotation_error_and_nan_ranks_last():
    rows = []
    for s in range(3):
        rows += [_row("fixed", "exposure_us=20000", s, float("nan"), float("nan")),  # first seen
                 _row("fixed", "exposure_us=1000", s, 1.0, float("nan")),
                 _row("fixed", "exposure_us=8000", s, 1.0, float("nan"))]
    for r in rows:
        r["rpe_deg"] = 0.5 if r["variant"] == "exposure_us=1000" else 0.2
    groups = R.slam_groups(rows)
    assert [o["variant"] for o in R.oracle_groups(groups)] == ["exposure_us=8000"]
