"""gcac.evaluate.tasks: in-process and Ray runs of independent tasks give the same results."""
from __future__ import annotations

import subprocess
import sys

import pytest

from gcac.cli import main
from gcac.evaluate import bench as B
from gcac.evaluate.seeds import interval
from gcac.evaluate.sweep import sweep_levels
from gcac.evaluate.tasks import RayMissing, Task, TaskResult, run_tasks


def square(x):
    return x * x


def boom(x):
    raise RuntimeError(f"bad input {x}")


def tasks_with_one_failure():
    return [Task(square, {"x": 2}, {"x": 2}), Task(boom, {"x": 3}, {"x": 3, "kind": "boom"}),
            Task(square, {"x": 4}, {"x": 4})]


def test_in_process_keeps_order_and_reports_a_failure_with_its_parameters():
    seen = []
    out = run_tasks(tasks_with_one_failure(), progress=False, on_result=seen.append)
    assert [r.value for r in out] == [4, None, 16]
    assert [r.ok for r in out] == [True, False, True]
    assert out[1].failure()["x"] == 3 and out[1].failure()["kind"] == "boom"
    assert out[1].error.startswith("RuntimeError: bad input 3")
    assert [r.index for r in seen] == [0, 1, 2] and all(isinstance(r, TaskResult) for r in seen)


def test_one_worker_does_not_import_ray():
    code = ("import sys; from gcac.evaluate.tasks import Task, run_tasks; "
            "from gcac.evaluate.bench import bench; "
            "r = bench(scenes=['static'], controllers=['fixed'], frames=3, width=48, "
            "height=32, optimizer=False, progress=False); "
            "assert len(r.runs) == 1 and not r.failed; "
            "assert 'ray' not in sys.modules, 'ray was imported'")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]


def opencv_threads(_):
    import cv2
    return cv2.getNumThreads()


def test_one_worker_is_one_core_and_the_callers_threads_come_back():
    """``workers=1`` means one core, as a Ray worker: OpenCV runs on one thread inside the
    tasks, and the caller's thread count is restored after."""
    import cv2
    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        out = run_tasks([Task(opencv_threads, {"_": 0}, {})] * 2, workers=1, progress=False)
        assert [r.value for r in out] == [1, 1]
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(before)


def test_bad_engine_arguments():
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        run_tasks([], workers=0)
    with pytest.raises(ValueError, match="address must be a Ray address"):
        run_tasks([], address="")
    with pytest.raises(ValueError, match="Task objects"):
        run_tasks([square])


def test_missing_ray_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)          # import ray -> ImportError
    with pytest.raises(RayMissing, match=r"pip install 'gcac\[ray\]'"):
        run_tasks([Task(square, {"x": 1})], workers=2, progress=False)
    rc = main(["bench", "--scenes", "static", "--controllers", "fixed", "--frames", "3",
               "--size", "48", "32", "--no-optimizer", "--no-plots", "--out", str(tmp_path),
               "--workers", "2"])
    assert rc == 2
    assert "pip install 'gcac[ray]'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- on Ray

@pytest.fixture(scope="module")
def local_ray():
    """A local Ray with 2 CPUs for this module, shut down at the end."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False)
    yield ray
    ray.shutdown()
    assert not ray.is_initialized()


def _numbers(result):
    """Every number of every run but the wall times."""
    rows = []
    for r in result.runs:
        s = r.summary()
        s.pop("seconds")
        s["timing"] = {k: v for k, v in s["timing"].items() if not k.endswith("_ms")}
        s["inliers"] = r.stats.inliers.tolist()
        s["exposure_us"] = r.exposure_us.tolist()
        rows.append(s)
    return rows


def test_ray_grid_matches_serial(local_ray):
    kw = dict(scenes=["static", "corridor"], controllers=["GT", "AE"], seeds=[0, 1],
              frames=6, width=64, height=48, optimizer=False, progress=False)
    serial = B.bench(**kw)
    on_ray = B.bench(**kw, workers=2)
    assert len(serial.runs) == 8 and not serial.failed
    assert [(r.scene, r.controller, r.seed) for r in on_ray.runs] == \
        [(r.scene, r.controller, r.seed) for r in serial.runs]
    assert _numbers(on_ray) == _numbers(serial)
    assert local_ray.is_initialized()                       # the caller's Ray is left running


def test_ray_failure_is_reported_and_the_others_kept(local_ray):
    # functions importable on the workers (this test module is not on their path)
    tasks = [Task(interval, {"values": [1.0, 3.0]}, {"k": 0}),
             Task(interval, {"values": "not numbers"}, {"k": 1, "kind": "bad"}),
             Task(interval, {"values": [2.0]}, {"k": 2})]
    out = run_tasks(tasks, workers=2, progress=False)
    assert [r.ok for r in out] == [True, False, True]
    assert out[0].value[0] == 2.0 and out[2].value == (2.0, out[2].value[1], 1)
    assert out[1].failure()["kind"] == "bad" and out[1].error.startswith("ValueError")
    res = B.bench(scenes=["static"], controllers=["fixed", "nope"], frames=3, width=48,
                  height=32, optimizer=False, progress=False, workers=2)
    assert [r.controller for r in res.runs] == ["fixed"]
    assert res.failed[0]["controller"] == "nope" and "unknown controller" in res.failed[0]["error"]


def test_ray_starts_the_costliest_tasks_first_and_returns_task_order(local_ray):
    # one task in flight on the caller's Ray: the completion order is the start order
    tasks = [Task(interval, {"values": [float(k), 1.0]}, {"k": k}, cost=c)
             for k, c in enumerate((1.0, 5.0, 3.0, 5.0))]
    seen = []
    out = run_tasks(tasks, workers=1, address="auto", progress=False,
                    on_result=lambda r: seen.append(r.index))
    assert seen == [1, 3, 2, 0]                     # largest cost first, ties in list order
    assert [r.index for r in out] == [0, 1, 2, 3] and all(r.ok for r in out)
    bench = B.bench_tasks(scenes=["static"], variants=[("AE", {})], seeds=(0,),
                          sizes=((64, 48), (320, 240)), frames=5)
    assert [t.cost for t in bench] == [5 * 64 * 48, 5 * 320 * 240]


def test_a_task_cost_must_be_positive():
    import numpy as np
    for bad in (0, -1.0, float("nan"), float("inf"), "2", True):
        with pytest.raises(ValueError, match="cost"):
            run_tasks([Task(square, {"x": 1}, cost=bad)], progress=False)
    for good in (np.int64(3), np.float32(0.5), 7):
        assert run_tasks([Task(square, {"x": 3}, cost=good)], progress=False)[0].value == 9


def test_ray_sweep_matches_serial(local_ray):
    kw = dict(metrics=("newg",), n_exposure=4, n_gain=2, width=64, height=48)
    serial = sweep_levels("office", [100.0, 1000.0], **kw, progress=False)
    on_ray = sweep_levels("office", [100.0, 1000.0], **kw, workers=2, progress=False)
    for a, b in zip(serial, on_ray):
        assert a.lux == b.lux
        assert (a.values["newg"] == b.values["newg"]).all()


def test_ray_study_matches_serial(local_ray):
    from gcac.evaluate.study import effects, load_grid, study
    grid = load_grid({"controller": "AE", "options": {"target": [0.3, 0.6]},
                      "scenes": ["office"], "seeds": 2, "frames": 5, "sizes": [[64, 48]]})
    serial, on_ray = study(grid, progress=False), study(grid, workers=2, progress=False)
    assert len(on_ray.bench.runs) == 3 * 2 and not on_ray.bench.failed
    assert _numbers(on_ray.bench) == _numbers(serial.bench)
    assert effects(on_ray) == effects(serial)


def test_a_sweep_with_bad_input_is_a_clear_error_not_a_traceback(tmp_path, capsys):
    """A failed level reaches the CLI as ValueError: exit 2 with the message, no traceback."""
    from gcac.cli import main
    for bad in (["--scene", "nosuch"], ["--lux", "-5"]):
        assert main(["sweep", *bad, "--grid", "3x2", "--size", "64x48", "--no-plots",
                     "--out", str(tmp_path)]) == 2
    assert "nosuch" in capsys.readouterr().err
