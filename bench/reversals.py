"""Limit cycles in the bench's traces: exposure-amount reversals of GT and T on every scene.

Question: does GT or T move its exposure amount by more than a stop and back within 10
frames anywhere in the bench's runs, outside frames where the scene's light changed?
(:func:`gcac.evaluate.convergence.reversals`; the light is the simulated scene's light
factor, a window whose light spans more than 0.25 stop is left out.)

    nice -n 10 python bench/reversals.py                      # seeds 2-4, 450 frames, 320x240
    nice -n 10 python bench/reversals.py --out-name reversals_before   # on the code before
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, one_thread  # noqa: E402

one_thread()

from gcac._progress import Progress  # noqa: E402
from gcac.evaluate.bench import SCENES, parse_variant, run_controller  # noqa: E402
from gcac.evaluate.convergence import reversals  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 4])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--controllers", nargs="+", default=["GT", "T"])
    ap.add_argument("--frames", type=int, default=450)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--out-name", default="reversals")
    a = ap.parse_args(argv)
    load0 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    jobs = [(s, c, seed) for s in a.scenes for c in a.controllers
            for seed in (a.seeds if not s.startswith("bracketed:") else a.seeds[:1])]
    rows = []
    with Progress(len(jobs), "reversal runs") as bar:
        for scene, variant, seed in jobs:
            name, options = parse_variant(variant)
            run = run_controller(scene, name, frames=a.frames, width=a.size[0],
                                 height=a.size[1], seed=seed, options=options, score=False)
            found = reversals(run)
            rows.append({"scene": scene, "controller": variant, "seed": seed,
                         "reversals": [list(r) for r in found]})
            bar.update(1)
    load1 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    res = ROOT / "bench" / "results"
    (res / f"{a.out_name}.json").write_text(json.dumps({"rows": rows, "args": vars(a)},
                                                       indent=1))
    ctls = list(dict.fromkeys(r["controller"] for r in rows))
    lines = [f"# Exposure-amount reversals of {', '.join(ctls)} on the bench's scenes", "",
             "Question: a move of more than 1 stop and one back within 10 frames, outside "
             "windows where the scene's light spans more than 0.25 stop "
             "(`gcac.evaluate.convergence.reversals`)?", "",
             f"Command: `nice -n 10 python bench/reversals.py --seeds {' '.join(map(str, a.seeds))}"
             f" --frames {a.frames} --size {a.size[0]} {a.size[1]}"
             f" --controllers {' '.join(a.controllers)} --out-name {a.out_name}`"
             " (a bracketed data set: one run, first seed)", "",
             f"Machine: {machine()}; load before: `{load0}`, after: `{load1}`.", "",
             "Reversals summed over seeds (first ones: start-turn-end frame, stops out / back).",
             "", "| scene | " + " | ".join(ctls) + " | first reversals |",
             "|---" * (len(ctls) + 2) + "|"]
    for scene in a.scenes:
        sel = [r for r in rows if r["scene"] == scene]
        counts = [sum(len(r["reversals"]) for r in sel if r["controller"] == c) for c in ctls]
        first = "; ".join(f"{r['controller']} s{r['seed']}: {v[0]}-{v[1]}-{v[2]} "
                          f"({v[3]:+.1f}/{v[4]:+.1f})"
                          for r in sel for v in r["reversals"][:1])
        lines.append(f"| {scene} | " + " | ".join(map(str, counts)) + f" | {first or '-'} |")
    total = {c: sum(len(r["reversals"]) for r in rows if r["controller"] == c) for c in ctls}
    lines += ["", "Verdict: " + ", ".join(f"{c} {n} reversal{'s' * (n != 1)}"
                                           for c, n in total.items())
              + f" in {len(rows)} runs.", ""]
    md = "\n".join(lines)
    (res / f"{a.out_name}.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
