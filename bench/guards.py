"""GT's ``white_guard`` / ``hysteresis`` chosen on some noise seeds, reported on others.

The shipped values (0.4 / 0.2, were 0.25 / 0.05) were chosen and reported on noise seed 0.
Here a small grid is scored by tracking failures (:func:`gcac.evaluate.bench.run_controller`,
450 frames, 320x240, GT with its response fitted online as ``gcac run`` does) on the
*choice* set (corridor and sunset, noise seeds 0-2: the scenes the values were tuned for);
the best grid point (fewest failures in total; ties: fewer in the worst run, then the
shipped values) is then reported with AE (and the shipped values, if another point wins)
on the *report* set (corridor,
office, sunset, tunnel, noise seeds 3-7), which played no part in the choice.

Every run is cached in ``bench/results/guards.json`` (key scene/controller/options/seed), so
an interrupted run resumes. Writes ``bench/results/guards.md``.

    python bench/guards.py                 # the choice, then the report
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from gcac.evaluate.bench import run_controller  # noqa: E402

RESULTS = ROOT / "bench" / "results"
GRID = ((0.25, 0.05), (0.25, 0.2), (0.4, 0.05), (0.4, 0.2))   # (white_guard, hysteresis)
SHIPPED, OLD = (0.4, 0.2), (0.25, 0.05)
CHOICE_SCENES, CHOICE_SEEDS = ("corridor", "sunset"), (0, 1, 2)
REPORT_SCENES, REPORT_SEEDS = ("corridor", "office", "sunset", "tunnel"), (3, 4, 5, 6, 7)
FRAMES, W, H = 450, 320, 240


def _key(scene, controller, guards, seed) -> str:
    g = "" if guards is None else f"wg{guards[0]:g}-h{guards[1]:g}"
    return f"{scene}/{controller}/{g}/{seed}"


def failures(cache: dict, path: Path, scene: str, controller: str, guards, seed: int) -> int:
    """Tracking failures of one run (cached)."""
    key = _key(scene, controller, guards, seed)
    if key not in cache:
        opts = None if guards is None else {"white_guard": guards[0], "hysteresis": guards[1]}
        run = run_controller(scene, controller, frames=FRAMES, width=W, height=H, seed=seed,
                             options=opts)
        cache[key] = {"failures": int(run.stats.failures),
                      "median_inliers": float(run.stats.median_inliers)}
        path.write_text(json.dumps(cache, indent=1, sort_keys=True))
    return cache[key]["failures"]


def choose(cache, path) -> tuple:
    """The grid point with the fewest failures on the choice set, and the table."""
    jobs = [(g, sc, s) for g in GRID for sc in CHOICE_SCENES for s in CHOICE_SEEDS]
    got = {}
    for g, sc, s in tqdm(jobs, desc="choice set (GT grid)"):
        got[g, sc, s] = failures(cache, path, sc, "GT", g, s)
    rows, score = [], {}
    for g in GRID:
        per = [got[g, sc, s] for sc in CHOICE_SCENES for s in CHOICE_SEEDS]
        score[g] = (sum(per), max(per), g != SHIPPED)
        rows.append(f"| {g[0]:g} / {g[1]:g} | " + " | ".join(
            "/".join(str(got[g, sc, s]) for s in CHOICE_SEEDS) for sc in CHOICE_SCENES)
            + f" | {sum(per)} |")
    best = min(GRID, key=lambda g: score[g])
    return best, rows


def report(cache, path, chosen) -> list:
    variants = [("GT " + f"{chosen[0]:g} / {chosen[1]:g}" + " (chosen)", "GT", chosen)]
    if chosen != SHIPPED:     # (the old values are in the choice table; compute is scarce)
        variants.append((f"GT {SHIPPED[0]:g} / {SHIPPED[1]:g} (shipped)", "GT", SHIPPED))
    variants.append(("AE", "AE", None))
    jobs = [(v, sc, s) for v in variants for sc in REPORT_SCENES for s in REPORT_SEEDS]
    got = {}
    for (label, ctl, g), sc, s in tqdm(jobs, desc="report set"):
        got[label, sc, s] = failures(cache, path, sc, ctl, g, s)
    lines = ["| controller (white_guard / hysteresis) | " + " | ".join(
        f"{sc}: seeds {REPORT_SEEDS[0]}-{REPORT_SEEDS[-1]} | mean (sd)" for sc in REPORT_SCENES)
        + " |", "|---|" + "---:|---:|" * len(REPORT_SCENES)]
    for label, _, _ in variants:
        cells = []
        for sc in REPORT_SCENES:
            per = np.array([got[label, sc, s] for s in REPORT_SEEDS])
            cells += ["/".join(str(v) for v in per), f"{per.mean():.1f} ({per.std(ddof=1):.1f})"]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    gt_label = variants[0][0]
    lines += ["", "Per seed, chosen GT against AE (report set): runs where GT had fewer / "
              "equal / more failures, and the mean difference GT - AE with its standard "
              "error over the seeds:", "",
              "| scene | GT fewer | equal | GT more | mean GT - AE (se) |", "|---|---:|---:|---:|---:|"]
    for sc in REPORT_SCENES:
        d = np.array([got[gt_label, sc, s] - got["AE", sc, s] for s in REPORT_SEEDS])
        lines.append(f"| {sc} | {int((d < 0).sum())} | {int((d == 0).sum())} | "
                     f"{int((d > 0).sum())} | {d.mean():+.1f} ({d.std(ddof=1) / np.sqrt(d.size):.1f}) |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default=str(RESULTS / "guards.json"))
    ap.add_argument("--out", default=str(RESULTS / "guards.md"))
    a = ap.parse_args(argv)
    path = Path(a.cache)
    cache = json.loads(path.read_text()) if path.exists() else {}
    chosen, choice_rows = choose(cache, path)
    report_lines = report(cache, path, chosen)
    lines = ["# GT's guards chosen on seeds 0-2, reported on seeds 3-7", "",
             f"Machine: {machine()}; load average at the end {os.getloadavg()[0]:.1f} "
             "(failures do not depend on the load).", "",
             "Reproduce: `python bench/guards.py` (runs cached in bench/results/guards.json; "
             f"{FRAMES} frames at {W}x{H}, GT with its defaults otherwise, response fitted "
             "online; tracking failures by gcac.evaluate.tracking).", "",
             f"## Choice set: {', '.join(CHOICE_SCENES)}, noise seeds "
             f"{CHOICE_SEEDS[0]}-{CHOICE_SEEDS[-1]}", "",
             "Tracking failures per seed; the grid point with the fewest in total is chosen "
             f"(ties: the smaller worst run, then the shipped {SHIPPED[0]:g} / {SHIPPED[1]:g}).", "",
             "| white_guard / hysteresis | " + " | ".join(
                 f"{sc} (seeds {'/'.join(map(str, CHOICE_SEEDS))})" for sc in CHOICE_SCENES)
             + " | total |", "|---|" + "---:|" * (len(CHOICE_SCENES) + 1)] + choice_rows + [
             "", f"Chosen: **white_guard {chosen[0]:g}, hysteresis {chosen[1]:g}**"
             + (" (the shipped values)." if chosen == SHIPPED else
                f" (the shipped values are {SHIPPED[0]:g} / {SHIPPED[1]:g})."), "",
             f"## Report set: {', '.join(REPORT_SCENES)}, noise seeds "
             f"{REPORT_SEEDS[0]}-{REPORT_SEEDS[-1]} (not used for the choice)", "",
             "Tracking failures per seed, and their mean (sample sd) over the seeds:", ""]
    lines += report_lines
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
