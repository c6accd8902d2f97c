"""`gcac run`: the main job writes its trace, plots and summary; bad options fail cleanly."""
import csv
import json

import pytest

from gcac.cli import main


def test_run_writes_trace_plots_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--frames", "24", "--controller", "GT", "AE", "--out", str(out), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert [c["controller"] for c in summary["controllers"]] == ["GT", "AE"]
    for c in summary["controllers"]:
        assert c["frames"] == 24 and c["out_of_bounds_commands"] == 0
        assert c["decisions"] >= 1
    for name in ("trace.csv", "trace.png", "frames.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    with open(out / "trace.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 48
    gt = [r for r in rows if r["controller"] == "GT"]
    assert all(1000 <= float(r["command_exposure_us"]) <= 20000 for r in gt)
    assert all(0 <= float(r["command_gain_db"]) <= 12 for r in gt)
    assert any(float(r["synthesis_ms"]) > 0 for r in gt)
    # the per-frame cost is the mean of every step's time, decisions and the rest
    mean_ms = sum(float(r["total_ms"]) for r in gt) / len(gt)
    assert summary["controllers"][0]["mean_step_ms"] == pytest.approx(mean_ms, rel=1e-6)


def test_run_rejects_bad_options(tmp_path, capsys):
    assert main(["run", "--frames", "0", "--out", str(tmp_path)]) == 2
    assert "frames" in capsys.readouterr().err
    assert main(["run", "--controller", "nope", "--frames", "2", "--no-plots",
                 "--out", str(tmp_path)]) == 2
    assert "unknown controller" in capsys.readouterr().err
    assert main(["run", "--scene", "nowhere", "--frames", "2", "--out", str(tmp_path)]) == 2


def test_run_on_a_missing_device_fails_fast(tmp_path, capsys):
    rc = main(["run", "--camera", "opencv:/dev/video99", "--controller", "GT",
               "--frames", "2", "--out", str(tmp_path)])
    assert rc == 2
    assert "video99" in capsys.readouterr().err


@pytest.mark.parametrize("controller", ["T", "shim2014", "zhang2017", "fixed"])
def test_run_other_controllers(tmp_path, controller):
    assert main(["run", "--frames", "6", "--controller", controller, "--no-plots",
                 "--out", str(tmp_path / controller)]) == 0


@pytest.mark.parametrize("cores, threads", [(2, 2), (1, 1)])
def test_run_renders_a_world_on_two_cores_where_there_are_two(monkeypatch, cores, threads):
    from conftest import data_path
    from gcac.cli import build_parser
    from gcac.cli import run as run_cli
    data_path("hdri")
    monkeypatch.setattr(run_cli, "_usable_cores", lambda: cores)
    args = build_parser().parse_args(["run", "--scene", "steady-walk", "--frames", "2"])
    camera = run_cli._open_camera(args)
    assert camera.threads == threads and camera._split == (threads == 2)
    camera.close()
    assert run_cli._usable_cores() >= 1
