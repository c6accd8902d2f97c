"""How do the controllers compare on the bench, over every scene? (``gcac bench`` + a summary)

Runs (or reads) ``gcac bench``'s JSON and writes bench/results/controllers.md: the bench's
own per-scene report, headed by the totals over all scenes a user asks for first (failures
per seed summed over the scenes, mean ORB inliers and KLT track length over the scenes),
each paired by seed against AE (mean +- Student-t 95 % half-width; **bold** where the
interval excludes 0), under every judge the run recorded.

    gcac bench --size 320 240 --frames 200 --seeds 2 3 4 5 6 \\
        --controllers GT GT:preset=paper AE camera-AE --judge orbslam fast5-grid \\
        --no-optimizer --workers 2 --out /tmp/bench_controllers \\
        --scenes corridor office sunset tunnel hall sunrise cloud lights entrance dusk night
    python bench/controllers.py /tmp/bench_controllers
"""
from __future__ import annotations

import argparse
import json
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

RESULTS = Path(__file__).resolve().parent / "results"
KEYS = (("failures", np.sum, "failures (sum over scenes)", 1),
        ("mean_inliers", np.mean, "ORB inliers (mean over scenes)", 0),
        ("mean_track_length", np.mean, "KLT track length, frames", 1))


def _per_seed(runs, key, reduce, judge):
    table = defaultdict(lambda: defaultdict(list))
    for r in runs:
        value = r.get("judges", {}).get(judge, {}).get(key)
        value = r[key] if value is None else value    # KLT is scored once, beside judge 1
        table[r.get("variant") or r["controller"]][r["seed"]].append(value)
    return {lab: np.array([reduce(v[s]) for s in sorted(v)], float) for lab, v in table.items()}


def _cell(x, nd):
    if len(x) < 2:
        return f"{x.mean():+.{nd}f}"
    h = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
    text = f"{x.mean():+.{nd}f} ± {h:.{nd}f}"
    return f"**{text}**" if abs(x.mean()) > h else text


def totals(runs, judge) -> list:
    """Markdown lines: per controller, each key's mean over seeds and its difference vs AE."""
    lines = ["| controller | " + " | ".join(f"{t} | vs AE" for _, _, t, _ in KEYS) + " |",
             "|---|" + "---:|---:|" * len(KEYS)]
    cols = {key: _per_seed(runs, key, red, judge) for key, red, _, _ in KEYS}
    for lab in cols["failures"]:
        cells = []
        for key, _, _, nd in KEYS:
            x, ae = cols[key][lab], cols[key]["AE"]
            cells += [f"{x.mean():.{nd}f}", "" if lab == "AE" else _cell(x - ae, nd)]
        lines.append(f"| {lab} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="the folder gcac bench --out wrote (controllers.json, .md)")
    a = p.parse_args()
    src = Path(a.run)
    data = json.loads((src / "controllers.json").read_text())
    judges = data["options"].get("judges") or ["orbslam"]
    report = (src / "controllers.md").read_text()
    head, _, rest = report.partition("## ")
    out = ["# How the controllers compare on the bench", "",
           "Question: over the bench's simulated scenes and held-out noise seeds (no default "
           "was chosen on them), does GT fail less, keep more ORB inliers and longer KLT "
           "tracks than AE, the paper's GT and the camera's own AE?", "", head.strip(), ""]
    for judge in judges:
        out += [f"## Over all scenes, judge `{judge}`", "",
                "Per seed: failures summed over the scenes, inliers and KLT track length "
                "averaged over them; mean over seeds, and the difference paired by seed "
                "against AE (± Student-t 95 % half-width, **bold**: excludes 0).", ""]
        out += totals(data["runs"], judge) + [""]
    out += ["## " + rest]
    (RESULTS / "controllers.md").write_text("\n".join(out))
    if src.resolve() != RESULTS.resolve():
        shutil.copy(src / "controllers.json", RESULTS / "controllers.json")
    print("wrote", RESULTS / "controllers.md")


if __name__ == "__main__":
    main()
