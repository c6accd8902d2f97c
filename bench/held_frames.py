"""What GT costs per frame on a camera: frames without a decision, and decisions, closed loop.

    python bench/held_frames.py [--trees LABEL=PATH ...] [--scenes corridor hall sunrise]
        [--frames 300] [--out bench/results/held_frames.md]

GT at its defaults (event trigger, rate limit, motion blur) drives ``SimulatedCamera(scene,
seed=0, 640x480)`` in closed loop (each command applied to the next frame) with the scene's
own response curve; one thread. Every ``step`` is timed; after the first 30 frames each is
either a decision (it ran the optimizer: ``StepRecord.evaluations > 0``) or a frame without
one (stepping towards the goal, or holding, with the trigger's checks). Medians of each.
This is what a robot pays on average: GT optimises on a few frames in a hundred.

Each source tree (``LABEL=PATH``, a folder holding ``src/gcac``) runs in its own
subprocess, so one run compares code before and after a change.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def child(scene: str, frames: int) -> dict:
    import cv2
    cv2.setNumThreads(1)
    import gcac.control
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.metrics._filters import numba_kernels
    numba_kernels()
    with SimulatedCamera(scene, seed=0, width=640, height=480) as cam:
        ctrl = gcac.control.get("GT", curve=cam.response)
        held, decided = [], []
        for k in range(frames):
            f = cam.grab()
            t0 = time.perf_counter()
            cmd = ctrl.step(f)
            dt = time.perf_counter() - t0
            cam.set(cmd)
            if k >= 30:
                (decided if ctrl.last_record.evaluations else held).append(1e3 * dt)
    return {"held_ms": statistics.median(held), "held": len(held),
            "decision_ms": statistics.median(decided) if decided else float("nan"),
            "decisions": len(decided)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", nargs="+", default=[f"HEAD={ROOT}"])
    ap.add_argument("--scenes", nargs="+", default=["corridor", "hall", "sunrise"])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=1,
                    help="runs of every (scene, tree), trees alternating; the table gives the "
                         "median over the rounds of each run's medians")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "held_frames.md"))
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.child[0], int(a.child[1]))))
        return 0
    trees = [t.split("=", 1) for t in a.trees]
    runs = {}
    for k in range(a.rounds):
        for scene in a.scenes:
            for label, path in (trees if k % 2 == 0 else trees[::-1]):
                env = {**os.environ, "PYTHONPATH": str(Path(path) / "src"),
                       "GCAC_DATA": str(DATA), "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
                out = subprocess.run([sys.executable, __file__, "--child", scene,
                                      str(a.frames)], env=env, capture_output=True, text=True,
                                     check=True)
                r = json.loads(out.stdout.strip().splitlines()[-1])
                runs.setdefault((scene, label), []).append(r)
                print(k + 1, scene, label, r, file=sys.stderr)
    rows = {}
    for (scene, label), rs in runs.items():
        counts = {(r["held"], r["decisions"]) for r in rs}
        if len(counts) > 1:         # closed loop on a seeded camera: the same frames each time
            raise SystemExit(f"{scene} / {label}: the rounds disagree on the frame counts "
                             f"{sorted(counts)}")
        rows[(scene, label)] = {**rs[0], **{m: statistics.median(r[m] for r in rs)
                                            for m in ("held_ms", "decision_ms")}}
    sys.path.insert(0, str(ROOT / "bench"))
    sys.path.insert(0, str(ROOT / "src"))
    from _common import machine
    lines = ["# GT per frame on a camera: frames without a decision, and decisions", "",
             f"Machine: {machine()}; one thread. Command: `python bench/held_frames.py "
             f"{' '.join(sys.argv[1:])}` (trees: "
             + ", ".join(f"{lab}" for lab, _ in trees) + f"). GT at its defaults in closed "
             f"loop on SimulatedCamera(scene, seed=0), 640x480, {a.frames} frames, the first "
             "30 left out; medians of `step`'s wall time"
             + (f", median over {a.rounds} rounds (trees alternating)" if a.rounds > 1 else "")
             + ".", "",
             "| scene | tree | frame without a decision, ms | such frames | decision, ms | "
             "decisions |", "|---|---|---:|---:|---:|---:|"]
    for (scene, label), r in rows.items():
        lines.append(f"| {scene} | {label} | {r['held_ms']:.3f} | {r['held']} | "
                     f"{r['decision_ms']:.2f} | {r['decisions']} |")
    lines.append("")
    for label, _ in trees:
        mine = [r for (_, lab), r in rows.items() if lab == label]
        frames = sum(r["held"] + r["decisions"] for r in mine)
        total = sum(r["held"] * r["held_ms"] + (r["decisions"] * r["decision_ms"]
                                                if r["decisions"] else 0.0) for r in mine)
        lines.append(f"- {label}: {total / frames:.2f} ms a frame over the scenes: the two "
                     "medians (frames without a decision, decisions) weighted by their "
                     "counts, a robust stand-in for the mean")
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
