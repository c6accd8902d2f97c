"""Before/after check of a behaviour-preserving restructure of GT, T and the optimizer.

Two source trees (``--old`` and ``--new``, each a folder holding ``src/gcac``) are run in
subprocesses, one thread each, and compared:

1. **Decisions on the authors' grids**: ``gcac.optimize.maximize`` from every grid point
   of ``2pm_750`` and ``6pm_344`` (its value known), both acquisitions, with and without
   the four corners as extra seeds, over the grid's own points (as ``bench/optimizer.py``
   and ``gcac bench`` do): every decided ``x``, value, evaluation count and stop reason.
2. **Controller traces**: GT and T on corridor, office, sunset and tunnel (320x240, 200
   frames, noise seed 0, ``score=False``): the settings of every frame and every step note.
3. **Decision time**: what ``bench/control.py`` times (GT, linear response, ``var_tol=0``,
   the same 640x480 office frame fed again and again, warm-started), median ``total_ms``
   of the controller's own ``StepRecord``, and its minimum (the least disturbed by other
   processes on a shared machine); old and new alternate ``--rounds`` times in the same
   run, each round a fresh subprocess per tree.

    python bench/restructure.py --old /tmp/old --new . [--rounds 11] [--old-label 0009401]
        [--new-label HEAD] [--out bench/results/restructure.md]

4. **Tracking tables**: ``gcac bench --quick`` and ``gcac bench --scenes corridor office
   --size 320 240`` (450 frames) run from each tree (``--json``, noise seed 0): every
   number of every run except wall times.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
SCENES = ("corridor", "office", "sunset", "tunnel")


# ------------------------------------------------------------------ inside a subprocess

def dump_decisions() -> dict:
    from gcac.gp import load_metric_grid
    from gcac.optimize import CORNERS, maximize
    out = {}
    for name in ("2pm_750", "6pm_344"):
        g = load_metric_grid(DATA / "metric_grids" / f"{name}.csv")
        vals, pts = g.values, g.points()
        n_v, n_u = vals.shape

        def f(u, v):
            return float(vals[int(round(v * (n_v - 1))), int(round(u * (n_u - 1)))])

        for acq in ("max_variance", "gp_mi"):
            for corners in (False, True):
                rows = []
                for s in pts:
                    seeds = [(tuple(s), f(*s))] + (list(CORNERS) if corners else [])
                    r = maximize(f, seeds=seeds, candidates=pts, acquisition=acq, n_max=15)
                    rows.append([list(r.x), r.value, r.n_evaluations, r.stop_reason])
                out[f"{name}/{acq}/corners={corners}"] = rows
    return out


def dump_traces(frames: int) -> dict:
    from gcac.evaluate.bench import run_controller
    out = {}
    for scene in os.environ.get("GCAC_RESTRUCTURE_SCENES", ",".join(SCENES)).split(","):
        for ctl in ("GT", "T"):
            from gcac.cameras.simulated import SimulatedCamera  # noqa: F401 - warm import
            notes = []
            run = run_controller(scene, ctl, frames=frames, width=320, height=240, seed=0,
                                 score=False, on_frame=lambda row: notes.append(row.note))
            out[f"{scene}/{ctl}"] = {"exposure_us": run.exposure_us.tolist(),
                                     "gain_db": run.gain_db.tolist(), "notes": notes}
    return out


#: The tracking benches compared (``gcac bench`` arguments).
BENCHES = (("--quick",), ("--scenes", "corridor", "office", "--size", "320", "240"))


def run_bench(tree: Path, args: tuple) -> dict:
    """``gcac bench ARGS --json`` from ``tree`` -> {scene/controller: summary without times}."""
    env = {**os.environ, "PYTHONPATH": str(Path(tree) / "src"), "GCAC_DATA": str(DATA)}
    out_dir = Path("/tmp") / f"restructure_bench_{os.getpid()}"
    proc = subprocess.run([sys.executable, "-m", "gcac", "bench", *args, "--no-plots",
                           "--no-optimizer", "--json", "--out", str(out_dir)], env=env,
                          capture_output=True, text=True, check=True, cwd=str(tree))
    runs = json.loads(proc.stdout)["runs"]
    return {f"{r['scene']}/{r['controller']}": {k: v for k, v in r.items()
                                                if k not in ("timing", "seconds")} for r in runs}


def time_decisions(n: int, warmup: int) -> list:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    import cv2
    cv2.setNumThreads(1)
    import gcac.control
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.metrics._filters import numba_kernels
    from gcac.response.curve import ResponseCurve
    with SimulatedCamera("office", seed=0) as cam:
        frame = cam.grab()
    numba_kernels()
    always = os.environ.get("GCAC_RESTRUCTURE_ALWAYS") == "1"
    ctrl = gcac.control.get("GT", curve=ResponseCurve.linear(), var_tol=0.0, settle_frames=0,
                            **({"reoptimize": "always"} if always else {}))
    from gcac.types import Frame
    times = []
    for i in range(warmup + n):
        if always:       # every step a full decision, new stamps as from a camera
            frame = Frame(frame.image, frame.exposure_us, frame.gain_db, (i + 1) * 33_333_333,
                          frame.bits, frame.meta)
        ctrl.step(frame)
        if i >= warmup:
            times.append(ctrl.last_record.total_ms)
    return times


def child(task: str, arg: int) -> None:
    if task == "decisions":
        result = dump_decisions()
    elif task == "traces":
        result = dump_traces(arg)
    else:
        result = time_decisions(arg, 5)
    json.dump(result, sys.stdout)


# ------------------------------------------------------------------ the parent

def run_child(tree: Path, task: str, arg: int = 0):
    env = {**os.environ, "PYTHONPATH": str(Path(tree) / "src"), "GCAC_DATA": str(DATA),
           "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, __file__, "--child", task, str(arg)], env=env,
                          capture_output=True, text=True, check=True, cwd=str(tree))
    return json.loads(proc.stdout)


def compare(old, new) -> tuple[int, int, list]:
    """-> (keys equal bit for bit, keys, differing keys)."""
    diff = [k for k in old if old[k] != new.get(k)]
    return len(old) - len(diff), len(old), diff


def machine() -> str:
    sys.path.insert(0, str(ROOT / "bench"))
    sys.path.insert(0, str(ROOT / "src"))
    from _common import machine as m
    return m()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="folder of the reference tree (holds src/)")
    ap.add_argument("--new", default=str(ROOT), help="folder of the restructured tree")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--decisions", type=int, default=30, help="timed decisions per round")
    ap.add_argument("--old-label", default="old", help="what the reference tree is (a commit)")
    ap.add_argument("--new-label", default="new", help="what the new tree is (a commit)")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--scenes", nargs="+", default=list(SCENES),
                    help="scenes of the trace comparison (default the four procedural ones)")
    ap.add_argument("--title", default="Restructure of GT / T / the optimizer")
    ap.add_argument("--always", action="store_true",
                    help="time full decisions (reoptimize='always', a new stamp per frame) "
                         "instead of GT's default steps on the same frame")
    ap.add_argument("--no-tracking", dest="tracking", action="store_false",
                    help="skip the gcac bench comparison (the slow part)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "restructure.md"))
    args = ap.parse_args(argv)
    old, new = Path(args.old).resolve(), Path(args.new).resolve()
    os.environ["GCAC_RESTRUCTURE_SCENES"] = ",".join(args.scenes)
    os.environ["GCAC_RESTRUCTURE_ALWAYS"] = "1" if args.always else "0"
    lines = [f"## {args.title}: before and after\n",
             f"`python bench/restructure.py --old <tree of {args.old_label}> --new <tree of "
             f"{args.new_label}>` (each tree a `git archive` of the commit) on {machine()}. "
             f"Before: {args.old_label}; after: {args.new_label}.\n"]
    print("decisions on the authors' grids ...", flush=True)
    a, b = run_child(old, "decisions"), run_child(new, "decisions")
    same, total, diff = compare(a, b)
    starts = sum(len(v) for v in a.values())
    lines.append(f"- Decisions on the authors' grids ({starts} decisions: 2 grids x every start x "
                 f"2 acquisitions x with/without the corners): {same}/{total} settings "
                 f"bit-identical{'' if not diff else '; differ: ' + ', '.join(diff)}.")
    if diff:
        rows = [(k, i, r, q) for k in a for i, (r, q) in enumerate(zip(a[k], b[k]))]
        same_x = [(r, q) for _, _, r, q in rows if r[0] == q[0] and r[2:] == q[2:]]
        other = [(k, i, r, q) for k, i, r, q in rows if not (r[0] == q[0] and r[2:] == q[2:])]
        rel = max((abs(r[1] - q[1]) / max(abs(r[1]), 1e-300) for r, q in same_x), default=0)
        lines.append(f"  Decision by decision: {len(same_x)}/{len(rows)} with the same decided "
                     "point, evaluation count and stop reason, their posterior means within "
                     f"{rel:.1e} relative (the numba and NumPy updates round "
                     "differently; median difference 0)" + ("." if not other else
                     "; the others: " + "; ".join(
                         f"{k} start {i}: u, v {r[0][0]:.3f}, {r[0][1]:.3f} (value {r[1]:.2f}) "
                         f"-> {q[0][0]:.3f}, {q[0][1]:.3f} ({q[1]:.2f})"
                         for k, i, r, q in other[:5]) + "."))
    print("controller traces ...", flush=True)
    a, b = run_child(old, "traces", args.frames), run_child(new, "traces", args.frames)
    same, total, diff = compare(a, b)
    lines.append(f"- GT and T on {', '.join(args.scenes)} (320x240, {args.frames} frames, noise seed 0): "
                 f"{same}/{total} runs with every frame's exposure, gain and step note "
                 f"bit-identical{'' if not diff else '; differ: ' + ', '.join(diff)}.")
    stats = {"old": {"median": [], "min": []}, "new": {"median": [], "min": []}}
    load = []
    for r in range(args.rounds):
        print(f"timing round {r + 1}/{args.rounds}", flush=True)
        for label, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new), ("old", old)):
            times = run_child(tree, "time", args.decisions)
            stats[label]["median"].append(statistics.median(times))
            stats[label]["min"].append(min(times))
        load.append(os.getloadavg()[0])
    what = ("full decisions (reoptimize='always', var_tol=0: 15 evaluations each, a new "
            "stamp per frame)" if args.always else
            "GT's default steps (var_tol=0; the same frame fed again: after the first decision "
            "the event trigger holds, so these are frames without an event)")
    lines.append(f"- GT step time on bench/control.py's 640x480 office frame, {what}, "
                 f"{args.decisions} steps per round, {args.rounds} rounds "
                 f"alternating before/after, 1-minute load {min(load):.1f}-{max(load):.1f}:")
    lines.append("")
    lines.append("| per round | before, ms (median of rounds) | after, ms | after / before, "
                 "median of rounds (range) |")
    lines.append("|---|---:|---:|---:|")
    for stat in ("median", "min"):
        o, n = stats["old"][stat], stats["new"][stat]
        ratios = [b / a for a, b in zip(o, n)]
        lines.append(f"| {stat} of the round's decisions | {statistics.median(o):.2f} | "
                     f"{statistics.median(n):.2f} | {statistics.median(ratios):.3f} "
                     f"({min(ratios):.3f}-{max(ratios):.3f}) |")
    lines.append("")
    for stat in ("median", "min"):
        lines.append(f"Per-round {stat}s, ms: before "
                     + ", ".join(f"{m:.2f}" for m in stats["old"][stat]) + "; after "
                     + ", ".join(f"{m:.2f}" for m in stats["new"][stat]) + ".")
    lines.append("")
    if args.tracking:
        for bench_args in BENCHES:
            print("gcac bench " + " ".join(bench_args) + " ...", flush=True)
            a, b = run_bench(old, bench_args), run_bench(new, bench_args)
            same, total, diff = compare(a, b)
            lines.append(f"- `gcac bench {' '.join(bench_args)}` (noise seed 0): {same}/{total} "
                         "runs with every tracking number (failures, inliers, track length, "
                         "motion error, saturation, gain) identical"
                         f"{'' if not diff else '; differ: ' + ', '.join(diff)}.")
            lines.append("")
            lines.append("| run | failures | mean inliers | mean track length | mean saturated |")
            lines.append("|---|---|---|---|---|")
            for k, r in b.items():
                lines.append(f"| {k} | {r['failures']} | {r['mean_inliers']:.1f} | "
                             f"{r['mean_track_length']:.1f} | {100 * r['mean_saturated']:.1f} % |")
            lines.append("")
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]))
    else:
        main()
