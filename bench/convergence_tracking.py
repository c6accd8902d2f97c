"""Tracking verdicts before / after the far move and the dark floor (two `gcac bench` runs).

Question: do GT's and T's failures, ORB inliers and KLT track lengths get worse with the
far-move rule (GT) and the dark floor (T)? Reads two ``controllers.json`` written by
``gcac bench`` on the same scenes, seeds and size -- one on the code before, one after --
and reports per scene and controller the mean over seeds of each, and the paired
difference after - before (same seed = same noise) with its Student-t 95 % interval.

    # the code before (a checkout of it), then this one:
    nice -n 10 python -m gcac bench --scenes corridor lights tunnel sunset entrance \\
        --controllers GT T AE --seeds 2 3 4 5 6 --size 320 240 --no-optimizer --no-plots \\
        --out /tmp/before
    nice -n 10 python -m gcac bench ... --controllers GT T ... --out /tmp/after
    python bench/convergence_tracking.py /tmp/before/controllers.json \\
        /tmp/after/controllers.json      # several after files (scenes split): joined
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT  # noqa: E402

from gcac.evaluate.seeds import interval, paired  # noqa: E402

METRICS = (("failures", "failures", 1), ("mean_inliers", "ORB inliers", 0),
           ("mean_track_length", "KLT track length", 1))


def _runs(path) -> list:
    return json.loads(Path(path).read_text())["runs"]


def _per_seed(runs, scene, controller, key) -> dict:
    return {r["seed"]: float(r[key]) for r in runs
            if r["scene"] == scene and r["controller"] == controller and not r["variant"]}


def _cell(mean, half, digits) -> str:
    return f"{mean:.{digits}f}" + ("" if half != half else f" +- {half:.{digits}f}")


def table(before, after, controllers, scenes) -> list[str]:
    lines = ["| scene | controller | " + " | ".join(
        f"{label} before | after | after - before" for _, label, _ in METRICS) + " |",
        "|---" * (2 + 3 * len(METRICS)) + "|"]
    totals = {}
    for scene in scenes:
        for c in controllers:
            cells = []
            for key, _, digits in METRICS:
                b, a = _per_seed(before, scene, c, key), _per_seed(after, scene, c, key)
                if not b or not a:
                    cells += ["-", "-", "-"]
                    continue
                d = paired(a, b)
                mark = " *" if d["differs"] else ""
                cells += [_cell(*interval(list(b.values()))[:2], digits),
                          _cell(*interval(list(a.values()))[:2], digits),
                          _cell(d["diff"], d["half_width"], digits) + mark]
                for seed in set(a) & set(b):
                    totals.setdefault((c, key), {}).setdefault(seed, [0.0, 0.0])
                    totals[(c, key)][seed][0] += a[seed]
                    totals[(c, key)][seed][1] += b[seed]
            lines.append(f"| {scene} | {c} | " + " | ".join(cells) + " |")
    lines += ["", "Over the scenes (sum of failures, mean of the others; per seed, paired):", "",
              "| controller | " + " | ".join(f"{label} after - before" for _, label, _ in METRICS)
              + " |", "|---" * (1 + len(METRICS)) + "|"]
    n = len(scenes)
    for c in controllers:
        cells = []
        for key, _, digits in METRICS:
            per = totals.get((c, key), {})
            scale = 1.0 if key == "failures" else 1.0 / n
            d = paired({s: v[0] * scale for s, v in per.items()},
                       {s: v[1] * scale for s, v in per.items()})
            cells.append(_cell(d["diff"], d["half_width"], digits)
                         + (" *" if d["differs"] else ""))
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after", nargs="+", help="one or more controllers.json (runs joined)")
    ap.add_argument("--controllers", nargs="+", default=["GT", "T"])
    ap.add_argument("--out-name", default="convergence_tracking")
    ap.add_argument("--header", default="", help="markdown put above the table")
    a = ap.parse_args(argv)
    before = _runs(a.before)
    after = [r for path in a.after for r in _runs(path)]
    scenes = list(dict.fromkeys(r["scene"] for r in after))
    md = "\n".join([a.header, ""] if a.header else []) + "\n".join(
        table(before, after, a.controllers, scenes)) + "\n"
    (ROOT / "bench" / "results" / f"{a.out_name}.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
