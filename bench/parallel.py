"""``--workers 2`` (Ray) against ``--workers 1`` (in-process) on the same bench task list.

Runs the same list of ``gcac bench`` tasks (scene x controller x seed) serially and on a
local 2-CPU Ray, alternately, ``--repeat`` times; checks that both return the same numbers;
reports the median wall times, the speed-up, Ray's start-up, and the overhead per task:

- *round trip*: wall time per no-op task through the 2-worker Ray (scheduling, pickling,
  result transfer; Ray already running);
- *in the bench*: ``(wall on Ray - sum of task times / 2) / tasks``, i.e. what the run
  lost against perfect division of the work (overhead plus the last tasks' imbalance).

Writes bench/results/parallel.md. The machine is shared: the ``uptime`` load before and
after is recorded; re-run on a quiet machine with the one command below.

    nice -n 5 python bench/parallel.py
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine  # noqa: E402

from gcac.evaluate.bench import bench_tasks, variant_label  # noqa: E402
from gcac.evaluate.seeds import interval  # noqa: E402
from gcac.evaluate.tasks import Task, run_tasks  # noqa: E402


def _numbers(results):
    """Every summary field of every run but the wall times."""
    out = []
    for r in results:
        if not r.ok:
            raise SystemExit(f"task failed: {r.task.describe()}: {r.error}")
        s = r.value.summary()
        s.pop("seconds")
        s.pop("timing")
        out.append(s)
    return out


def _timed(tasks, **kw):
    t0 = time.perf_counter()
    res = run_tasks(tasks, progress=True, **kw)
    return time.perf_counter() - t0, sum(r.seconds for r in res), _numbers(res)


def _timed_threaded(tasks):
    """The tasks one after the other in this process with OpenCV at its default threads:
    what ``--workers 1`` did before it meant one core (no command runs this now)."""
    from gcac.evaluate.tasks import TaskResult
    t0 = time.perf_counter()
    res = []
    for i, t in enumerate(tasks):
        ts = time.perf_counter()
        res.append(TaskResult(t, i, t.fn(**t.kwargs), "", time.perf_counter() - ts))
    return time.perf_counter() - t0, sum(r.seconds for r in res), _numbers(res)


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=["corridor", "office"])
    ap.add_argument("--controllers", nargs="+", default=["GT", "AE", "shim2014", "T"])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--noop", type=int, default=200, help="no-op tasks for the round trip")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "parallel.md"))
    a = ap.parse_args(argv)
    import cv2
    import ray

    tasks = bench_tasks(scenes=a.scenes, variants=[(c, {}) for c in a.controllers],
                        seeds=tuple(range(a.seeds)), sizes=(tuple(a.size),), frames=a.frames)
    n_tasks = len(tasks)
    load0 = _uptime()
    t1, t1_thr, t2, t2_cold, work, init = [], [], [], [], [], []
    reference = None
    default_threads = cv2.getNumThreads()
    for k in range(a.repeat):
        print(f"repeat {k + 1}/{a.repeat}: --workers 1 (one core)", file=sys.stderr)
        wall, _, serial = _timed(tasks, workers=1)
        t1.append(wall)
        print(f"repeat {k + 1}/{a.repeat}: serial, OpenCV at its {default_threads} threads",
              file=sys.stderr)
        wall, _, serial_threads = _timed_threaded(tasks)
        t1_thr.append(wall)
        print(f"repeat {k + 1}/{a.repeat}: Ray, 2 workers (start-up included)", file=sys.stderr)
        wall, _, cold = _timed(tasks, workers=2)
        t2_cold.append(wall)
        t0 = time.perf_counter()
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        init.append(time.perf_counter() - t0)
        try:
            print(f"repeat {k + 1}/{a.repeat}: Ray, 2 workers (running)", file=sys.stderr)
            run_tasks(tasks[:2], workers=2, progress=False)      # workers up, modules loaded
            wall, busy, warm = _timed(tasks, workers=2)
            t2.append(wall)
            work.append(busy)
            if k == 0:
                noop = [Task(variant_label, {"options": {}})] * a.noop
                t0 = time.perf_counter()
                run_tasks(noop, workers=2, progress=False)
                round_trip = (time.perf_counter() - t0) / a.noop
                t0 = time.perf_counter()
                run_tasks(noop, workers=1, progress=False)
                in_process = (time.perf_counter() - t0) / a.noop
        finally:
            ray.shutdown()
        if not serial == serial_threads == cold == warm:
            raise SystemExit("Ray and serial runs differ: the engine is broken")
        reference = reference or serial
        if serial != reference:
            raise SystemExit("two serial runs differ: the bench is not deterministic")
    load1 = _uptime()
    m1, m1t, m2, m2c = (statistics.median(t) for t in (t1, t1_thr, t2, t2_cold))
    per_task = [(w2 - w / 2) / n_tasks for w2, w in zip(t2, work)]
    sp = [a_ / b_ for a_, b_ in zip(t1, t2)]
    spt = [a_ / b_ for a_, b_ in zip(t1_thr, t2)]
    spc = [a_ / b_ for a_, b_ in zip(t1, t2_cold)]
    busy = _load(load0) > 2.5 or _load(load1) > 2.5
    lines = [
        "# Parallel bench on Ray: `--workers 2` against `--workers 1`", "",
        f"Machine: {machine()}. Reproduce: `nice -n 5 python bench/parallel.py`.", "",
        f"Task list: {n_tasks} `gcac bench` tasks ({', '.join(a.scenes)} x "
        f"{', '.join(a.controllers)} x seeds 0-{a.seeds - 1}, {a.frames} frames at "
        f"{a.size[0]}x{a.size[1]}), run {a.repeat} times each way, alternately, in one process. "
        "`--workers N` runs N tasks at once, each on one core: `--workers 1` in-process "
        "(Ray not imported) with OpenCV on one thread, `--workers 2` on a local Ray, one CPU "
        "and one OpenCV thread per task. Also timed: the same tasks in-process with OpenCV at "
        f"its default {default_threads} threads (what `--workers 1` did before it was defined "
        "as one core; no command runs that now). Every run returned the same numbers "
        "(checked: every summary field but the wall times).", "",
        f"Load (`uptime`) before: `{load0}`; after: `{load1}`."
        + (" **The machine was busy** (load above its 2 cores, other jobs running): every "
           "process got a share of the cores, so a run with more threads or processes got "
           "more of them; the speed-up here is not what a quiet machine gives." if busy else ""),
        "", "| run | median wall s | runs (s) |", "|---|---:|---|",
        f"| `--workers 1` (in-process, one core) | {m1:.1f} | "
        f"{', '.join(f'{x:.1f}' for x in t1)} |",
        f"| in-process, OpenCV at {default_threads} threads (`--workers 1` with OpenCV's own threads) | "
        f"{m1t:.1f} | {', '.join(f'{x:.1f}' for x in t1_thr)} |",
        f"| `--workers 2`, Ray started by the run (what the command costs) | {m2c:.1f} | "
        f"{', '.join(f'{x:.1f}' for x in t2_cold)} |",
        f"| `--workers 2`, Ray already running | {m2:.1f} | {', '.join(f'{x:.1f}' for x in t2)} |",
        "", "| figure | value |", "|---|---:|",
        f"| speed-up over `--workers 1`, Ray already running (median of per-repeat ratios) | "
        f"**{statistics.median(sp):.2f}x** (runs {', '.join(f'{x:.2f}' for x in sp)}) |",
        f"| speed-up over the threaded in-process run (OpenCV's own threads), Ray running | "
        f"{statistics.median(spt):.2f}x (runs {', '.join(f'{x:.2f}' for x in spt)}) |",
        f"| speed-up over `--workers 1`, Ray start-up included | {statistics.median(spc):.2f}x "
        f"(runs {', '.join(f'{x:.2f}' for x in spc)}) |",
        f"| Ray start-up (`ray.init`, local, 2 CPUs), median s | {statistics.median(init):.1f} |",
        f"| overhead per task, round trip of a no-op task on Ray ({a.noop} tasks) | "
        f"{1e3 * round_trip:.1f} ms (in-process: {1e3 * in_process:.3f} ms) |",
        f"| overhead per task in the bench, (wall - work / 2) / tasks, median | "
        f"{1e3 * statistics.median(per_task):.0f} ms (work = sum of the tasks' times inside "
        f"their workers, median {statistics.median(work):.1f} s; mean task "
        f"{statistics.median(work) / n_tasks:.2f} s) |",
        f"| what OpenCV's own threads gave the in-process run: one-core / threaded wall, "
        f"medians | {m1 / m1t:.2f}x |",
    ]
    mean, half, n = interval(sp)
    if n > 1:
        lines.append(f"| speed-up, mean ± t 95 % over repeats | {mean:.2f} ± {half:.2f} |")
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def _load(uptime: str) -> float:
    try:
        return float(uptime.rsplit("load average:", 1)[1].split(",")[0])
    except (IndexError, ValueError):
        return float("nan")


if __name__ == "__main__":
    raise SystemExit(main())
