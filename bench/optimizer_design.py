"""Initial designs for the optimizer on the authors' real metric grids.

From every grid point as start, GP-MI with the shipped hyper-parameters and 15 evaluations
in all (the start and the design's points included), on the grid interpolated bilinearly
between its points; the fraction of the way from the grid minimum to its maximum that the
decision reaches. Writes bench/results/optimizer_design.md.

    python bench/optimizer_design.py
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, machine  # noqa: E402

from gcac.gp import load_metric_grid  # noqa: E402
from gcac.optimize import CORNERS, maximize  # noqa: E402

DESIGNS = {"start alone": (), "three corners (GT's anchors)": CORNERS[:3],
           "three corners + centre": CORNERS[:3] + ((0.5, 0.5),), "four corners": CORNERS}


def fractions(grid, design):
    f = grid.interpolator()
    lo, hi = grid.values.min(), grid.values.max()
    out = []
    for start in grid.points():
        extra = [(p, None) for p in design if np.abs(np.asarray(p) - start).sum() > 1e-9]
        r = maximize(f, seeds=[(tuple(start), None)] + extra, acquisition="gp_mi", n_max=15)
        out.append((f(*r.x) - lo) / (hi - lo))
    return np.array(out)


GRIDS = ("2pm_750", "6pm_344")


def cross_grid(results: dict) -> list:
    """Out of sample: on each grid, the design that was best (median, then 10th
    percentile) on the *other* grid, next to what GT ships (the three corners)."""
    lines = ["| reported on | design chosen on | chosen design | its median there | "
             "10th percentile | GT's three corners: median | meets 98 % median? |",
             "|---|---|---|---:|---:|---:|---|"]
    gt_label = "three corners (GT's anchors)"
    for name in GRIDS:
        other = next(g for g in GRIDS if g != name)
        best = max(DESIGNS, key=lambda d: (np.median(results[other, d]),
                                           np.percentile(results[other, d], 10)))
        fr, gt = results[name, best], results[name, gt_label]
        lines.append(f"| {name} | {other} | {best} | {np.median(fr):.3f} | "
                     f"{np.percentile(fr, 10):.3f} | {np.median(gt):.3f} | chosen: "
                     f"{'yes' if np.median(fr) >= 0.98 else 'no'}; GT's: "
                     f"{'yes' if np.median(gt) >= 0.98 else 'no'} |")
    return lines


def main() -> None:
    rows, results = [], {}
    for name in GRIDS:
        grid = load_metric_grid(DATA / "metric_grids" / f"{name}.csv")
        for label, design in DESIGNS.items():
            fr = fractions(grid, design)
            results[name, label] = fr
            rows.append(f"| {name} | {label} | {np.median(fr):.3f} | {np.percentile(fr, 10):.3f} "
                        f"| {np.mean(fr >= 0.98):.2f} |")
            print(rows[-1], flush=True)
    text = "\n".join([
        "# Optimizer: initial designs on the real grids", "",
        f"Machine: {machine()}", "Command: `python bench/optimizer_design.py`", "",
        "GP-MI, shipped hyper-parameters, 15 evaluations in all from each of the 507 grid "
        "points as start (the design's points are evaluated within the budget); fraction of "
        "the way from the grid's minimum to its maximum reached by the decision.", "",
        "| grid | design | median | 10th percentile | share >= 0.98 |",
        "|---|---|---:|---:|---:|", *rows, "",
        "The table above is in-sample: each design is scored on the grids it was chosen on. "
        "Out of sample, each grid is scored with the design chosen on the other one (two "
        "grids are all there are), next to what GT actually runs:", "", *cross_grid(results),
        "", "The four-corner design (`gcac.optimize.CORNERS`) meets the 98 % median on both "
        "grids in and out of sample. **GT does not run it**: it uses the first three corners "
        "(with the fourth, shortest exposure at the highest gain, GT tracked worse on the "
        "simulated scenes: corridor failures above AE's, gain not low in bright light), and "
        "with those GT's optimizer meets 98 % on 2pm_750 only; on 6pm_344 it misses "
        "(target not moved).", ""])
    out = Path(__file__).resolve().parent / "results" / "optimizer_design.md"
    out.write_text(text)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
