"""How deep must a trained ORB vocabulary be for ORB-SLAM3 to track?

    nice -n 10 python bench/vocab_depth.py --repeats 3

Trains k=10 vocabularies of depth L = 3..6 from two sources (the real images of
../shared/data, and two generated textures of the test walk: what CI has) and runs
ORB-SLAM3 on the generated textured walk of the tests (tests/_slam_walk.py: a textured
wall 2 m away, a camera sliding and yawing, 20 fps, 640x480) mono (60 frames) and stereo
(40 frames), ``--repeats`` times each. Reports tracked fraction, losses, median tracked map
points, ATE, wall time per run and the training time. Writes
bench/results/vocab_depth.md. The walk's texture seeds (0) differ from the training
textures' (5, 6).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine  # noqa: E402


def main() -> int:
    import cv2
    from _slam_walk import texture, walk
    from gcac.evaluate.slam import run_frames
    from gcac.evaluate.vocab import train_vocabulary

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--levels", type=int, nargs="+", default=[3, 4, 5, 6])
    args = ap.parse_args()
    load = open("/proc/loadavg").read().split()[:3]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "tex").mkdir()
        for seed in (5, 6):
            cv2.imwrite(str(tmp / "tex" / f"t{seed}.png"), texture(seed)[:1024, :1024])
        mono, stereo = walk(60), walk(40, stereo=True)
        for source, folders in (("real images", None), ("generated textures", [tmp / "tex"])):
            for L in args.levels:
                out = tmp / f"v_{len(rows)}.txt"
                t0 = time.perf_counter()
                rec = train_vocabulary(out, folders, k=10, levels=L)
                train_s = time.perf_counter() - t0
                for mode, frames in (("mono", mono), ("stereo", stereo)):
                    runs = run_frames(frames, mode=mode, vocab=out, repeats=args.repeats)
                    rows.append({"source": source, "L": L, "words": rec["words"],
                                 "descriptors": rec["descriptors"], "train_s": train_s,
                                 "mode": mode, "runs": runs})
                    print(source, L, mode, [round(r["tracked_fraction"], 3) for r in runs],
                          flush=True)
    lines = ["# ORB vocabulary depth for ORB-SLAM3 (trained k=10 vocabularies)", "",
             "Question: how deep (L) must a vocabulary trained here be for ORB-SLAM3 to track?",
             "", f"Command: `nice -n 10 python bench/vocab_depth.py --repeats {args.repeats}`",
             f"Machine: {machine()}; load average at start {' '.join(load)} (2 cores shared).",
             "", "Sequence: the tests' textured walk (tests/_slam_walk.py), 640x480, 20 fps; "
             "mono 60 frames, stereo 40 (0.12 m). Mean over repeats (min-max).", "",
             "| vocabulary from | L | words | descriptors | train s | mode | tracked % | "
             "losses | map points | ATE cm | s / run |",
             "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        runs = [x for x in r["runs"] if not x["error"]]

        def col(key, scale=1.0, nd=1):
            v = np.array([x[key] for x in runs], float) * scale
            if not v.size or not np.isfinite(v).any():
                return "-"
            return f"{np.nanmean(v):.{nd}f} ({np.nanmin(v):.{nd}f}-{np.nanmax(v):.{nd}f})"

        lines.append(f"| {r['source']} | {r['L']} | {r['words']} | {r['descriptors']} | "
                     f"{r['train_s']:.1f} | {r['mode']} | {col('tracked_fraction', 100)} | "
                     f"{col('losses', 1, 1)} | {col('median_map_points', 1, 0)} | "
                     f"{col('ate_m', 100, 2)} | {col('seconds', 1, 1)} |")
    lines += ["", "Verdict: see docs/decisions/090-vocabulary-depth.md."]
    out = ROOT / "bench" / "results" / "vocab_depth.md"
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
