"""GT's clip cap (gcac.control.gt.clip_cap) against GT as shipped and AE, many seeds.

    # choose the caps on seeds 0 1 ...
    nice -n 5 python bench/clip_cap.py --phase choice --seeds 0 1 \
        --variants GT GT:sat=0.4 GT:sat=0.3 GT:sat=0.2 AE
    nice -n 5 python bench/clip_cap.py --phase choice --seeds 0 1 \
        --variants GT:sat=0.3,black=0.3 GT:sat=0.3,black=0.2 GT:sat=0.3,black=0.1
    # ... report the chosen ones on seeds they were not chosen on
    nice -n 5 python bench/clip_cap.py --phase report --seeds 2 3 4 \
        --variants GT GT:sat=0.3 GT:sat=0.3,black=0.2 AE

A variant is a controller name, optionally ``:sat=<fraction>`` (GT's ``saturation_cap``)
and / or ``black=<fraction>`` (``black_cap``), comma-separated. Every run is
gcac.evaluate.bench.run_controller (320x240, 200 frames by default) on the real-map and
the procedural scenes; each run adds to bench/results/clip_cap.json (clip_cap_<part>.json
with ``--part``, for runs split over processes) and bench/results/clip_cap.md is rewritten
from all of them: per scene and seed the
tracking failures, mean ORB inliers, KLT track length, the exposure amount's moves of
>= 1 stop, photometric stability (median |change of mean intensity| per frame), and the
verdicts (fewer failures in every seed, more in every seed, mixed).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac._progress import Progress  # noqa: E402
from gcac.evaluate.bench import REAL_SCENES  # noqa: E402
from gcac.evaluate.bench import parse_variant as _parse  # noqa: E402
from gt_diagnosis import diagnose, run_with_rows  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
OPTION = {"sat": "saturation_cap", "black": "black_cap"}
PROCEDURAL = ("corridor", "office", "sunset", "tunnel")


def parse_variant(text: str) -> tuple[str, dict]:
    """``"GT:sat=0.3,black=0.2"`` -> ``("GT", {"saturation_cap": 0.3, "black_cap": 0.2})``;
    any other ``key=value`` is the controller option of that name
    (:func:`gcac.evaluate.bench.parse_variant`: ``preset=paper``, ``black_cap=None``)."""
    name, options = _parse(text)
    return name, {OPTION.get(k, k): v for k, v in options.items()}


def _load_all(stem: str = "clip_cap") -> dict:
    """Every <stem>*.json (runs split over processes write one each)."""
    out = {"runs": [], "meta": []}
    for p in sorted(RESULTS.glob(f"{stem}*.json")):
        d = json.loads(p.read_text())
        out["runs"] += d["runs"]
        out["meta"] += d["meta"]
    return out


def run(args, stem: str = "clip_cap", script: str = "bench/clip_cap.py") -> None:
    width, height = args.size
    data = RESULTS / (f"{stem}_{args.part}.json" if args.part else f"{stem}.json")
    old = json.loads(data.read_text()) if data.exists() else {"runs": [], "meta": []}
    keep = [r for r in old["runs"] if not (r["phase"] == args.phase and r["seed"] in args.seeds
                                           and r["variant"] in args.variants
                                           and r["scene"] in args.scenes)]
    bar = Progress(len(args.seeds) * len(args.scenes) * len(args.variants) * args.frames,
                   stem.replace("_", " "))
    t0 = time.perf_counter()
    try:
        for seed in args.seeds:
            for scene in args.scenes:
                for variant in args.variants:
                    name, options = parse_variant(variant)
                    rows, res = run_with_rows(scene, name, bar=bar,
                                              label=f"s{seed} {scene} {variant}",
                                              frames=args.frames, width=width, height=height,
                                              seed=seed, options=options)
                    d = diagnose(rows, res.stats, res.saturated)
                    s = res.summary()
                    keep.append({"phase": args.phase, "variant": variant, "scene": scene,
                                 "seed": seed, "width": width, "height": height,
                                 "frames": args.frames, "failures": s["failures"],
                                 "mean_inliers": s["mean_inliers"],
                                 "track_length": s["mean_track_length"],
                                 "usable": s["usable_fraction"],
                                 "saturated": float(np.mean(res.saturated)),
                                 "big_moves": d["big_moves"], "median_dmean": d["median_dmean"],
                                 "jumpy_frames": d["jumpy_frames"]})
                    data.write_text(json.dumps({"runs": keep, "meta": old["meta"]}, indent=1,
                                               default=float))
    finally:
        bar.close()
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    old["meta"].append({"phase": args.phase,
                        "command": f"python {script} " + " ".join(sys.argv[1:]),
                        "seconds": round(time.perf_counter() - t0), "uptime": load})
    data.write_text(json.dumps({"runs": keep, "meta": old["meta"]}, indent=1, default=float))


def _verdicts(rs, a, b, scenes, seeds):
    out = {"better": [], "worse": [], "mixed": []}
    for sc in scenes:
        fa = {r["seed"]: r["failures"] for r in rs if r["variant"] == a and r["scene"] == sc}
        fb = {r["seed"]: r["failures"] for r in rs if r["variant"] == b and r["scene"] == sc}
        common = [s for s in seeds if s in fa and s in fb]
        if not common:
            continue
        d = [fa[s] - fb[s] for s in common]
        key = ("better" if len(d) > 1 and all(x < 0 for x in d) else
               "worse" if len(d) > 1 and all(x > 0 for x in d) else "mixed")
        out[key].append(sc)
    return out


def _decision(data) -> list:
    """The choice and its out-of-sample check in sentences, numbers from ``data``."""
    def total(phase, variant, seed, group):
        return sum(r["failures"] for r in data["runs"] if r["phase"] == phase
                   and r["variant"] == variant and r["seed"] == seed and r["scene"] in group)
    out = ["## Decision", ""]
    for phase in ("choice", "report"):
        rs = [r for r in data["runs"] if r["phase"] == phase]
        seeds = sorted({r["seed"] for r in rs})
        variants = list(dict.fromkeys(r["variant"] for r in rs))
        for label, group in (("real-map", REAL_SCENES), ("procedural", PROCEDURAL)):
            cells = [f"{v} " + " / ".join(str(total(phase, v, s, group)) for s in seeds)
                     for v in variants]
            out.append(f"- {phase} seeds {seeds}, {label} failures per seed: "
                       + "; ".join(cells) + ".")
    out += ["", "Chosen on the choice seeds: `saturation_cap=0.3` (fewest failures over all "
            "scenes and both seeds; 0.2 one more and sunset's inliers fall, 0.4 one more) and `black_cap=0.1` (the "
            "black cap acts on night alone there; 0.1 keeps the most inliers). Both are GT's "
            "defaults since this measurement; `saturation_cap=None, black_cap=None` is the "
            "paper's GT. Left: office is mixed and tunnel's KLT tracks are shorter with the "
            "caps (see the tables); AE still has fewer failures in total."]
    return out


def phase_tables(data, titles, *, baselines=("GT", "AE")) -> list:
    """Markdown lines: per phase (``titles``: (phase, heading) pairs) the commands, the
    per-seed failures and the mean (min-max) of every other number, per scene and
    variant, and the per-scene verdicts against ``baselines``."""
    lines = []
    for phase, title in titles:
        rs = [r for r in data["runs"] if r["phase"] == phase]
        if not rs:
            continue
        seeds = sorted({r["seed"] for r in rs})
        variants = list(dict.fromkeys(r["variant"] for r in rs))
        scenes = [s for s in (*REAL_SCENES, *PROCEDURAL) if any(r["scene"] == s for r in rs)]
        sizes = sorted({(r["width"], r["height"], r["frames"]) for r in rs})
        lines += [f"## {title}", "",
                  f"Seeds {seeds}; {', '.join(f'{w}x{h}, {n} frames' for w, h, n in sizes)}. "
                  "Commands:", ""]
        lines += [f"- `{m['command']}` ({m['seconds']} s; load at the end `{m['uptime']}`)"
                  + (f"; {m['relabelled']}" if m.get("relabelled") else "")
                  for m in data["meta"] if m["phase"] == phase]
        cell = {(r["scene"], r["variant"], r["seed"]): r for r in rs}
        lines += ["", "Tracking failures, one number per seed:", "",
                  "| scene | " + " | ".join(variants) + " |", "|---|" + "---:|" * len(variants)]
        for sc in scenes:
            row = [" / ".join(str(cell[(sc, v, s)]["failures"]) if (sc, v, s) in cell else "-"
                              for s in seeds) for v in variants]
            lines.append(f"| {sc} | " + " | ".join(row) + " |")
        for label, group in (("real-map", [s for s in scenes if s in REAL_SCENES]),
                             ("procedural", [s for s in scenes if s in PROCEDURAL])):
            if group:
                row = [" / ".join(str(sum(cell[(sc, v, s)]["failures"] for sc in group
                                          if (sc, v, s) in cell)) for s in seeds)
                       for v in variants]
                lines.append(f"| **total {label} ({len(group)})** | " + " | ".join(row) + " |")
        for key, head, fmt in (("mean_inliers", "Mean ORB inliers", "{:.0f}"),
                               ("track_length", "KLT track length, frames", "{:.1f}"),
                               ("big_moves", "Exposure-amount moves of >= 1 stop", "{:.1f}"),
                               ("median_dmean", "Median |change of mean intensity| per frame",
                                "{:.4f}"),
                               ("jumpy_frames", "Frames whose mean intensity changed by > 0.05",
                                "{:.1f}"),
                               ("saturated", "Saturated pixels (>= 250/255), %", "{:.1f}")):
            scale = 100 if key == "saturated" else 1
            lines += ["", f"{head} (mean over seeds, min-max in brackets):", "",
                      "| scene | " + " | ".join(variants) + " |",
                      "|---|" + "---:|" * len(variants)]
            for sc in scenes:
                row = []
                for v in variants:
                    vals = [scale * cell[(sc, v, s)][key] for s in seeds if (sc, v, s) in cell
                            and cell[(sc, v, s)].get(key) is not None
                            and np.isfinite(cell[(sc, v, s)][key])]
                    row.append(f"{fmt.format(np.mean(vals))} ({fmt.format(min(vals))}-"
                               f"{fmt.format(max(vals))})" if vals else "-")
                lines.append(f"| {sc} | " + " | ".join(row) + " |")
        if len(seeds) > 1:
            lines += ["", "Verdicts by failures (every seed agrees, else mixed):", "",
                      "| variant | against | better | worse | mixed |", "|---|---|---|---|---|"]
            for v in variants:
                for b in baselines:
                    if v == b or b not in variants or v in baselines[-1:]:
                        continue
                    vd = _verdicts(rs, v, b, scenes, seeds)
                    lines.append(f"| {v} | {b} | " + " | ".join(", ".join(vd[k]) or "-"
                                                              for k in ("better", "worse",
                                                                        "mixed")) + " |")
        lines.append("")
    return lines


def report() -> str:
    data = _load_all()
    lines = ["# GT's clip cap (`bench/clip_cap.py`)", "",
             "Diagnosis (bench/results/gt_diagnosis.md): on sunrise, lights and dusk GT "
             "limit-cycles between the clip guard (halves the amount of a frame > 40 % "
             "saturated) and the optimizer (brightens 1-2 stops again); at night NEWG scores "
             "a black frame 0 and the real one below 0, so GT dives to the 1 ms floor. The "
             "clip cap (gcac.control.gt.clip_cap) moves a decision back to the ratio at which "
             "the seed predicts `saturation_cap` of the pixels saturated (brightening) or "
             "`black_cap` black (darkening). `GT:sat=x,black=y` is "
             "`control.get(\"GT\", saturation_cap=x, black_cap=y)`; `GT` is GT as shipped "
             "(caps off).",
             "", f"Machine: {machine()}.", "", *_decision(data), ""]
    lines += phase_tables(data, (("choice", "Choice seeds (the cap is chosen here)"),
                                 ("report", "Report seeds (not used for the choice)")))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--phase", choices=("choice", "report"), required=True)
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--scenes", nargs="+", default=[*REAL_SCENES, *PROCEDURAL])
    p.add_argument("--variants", nargs="+", default=["GT", "GT:sat=0.3", "AE"])
    p.add_argument("--part", default="", help="write clip_cap_<part>.json (parallel runs)")
    p.add_argument("--report-only", action="store_true")
    args = p.parse_args()
    for v in args.variants:
        parse_variant(v)
    if not args.report_only:
        run(args)
    text = report()
    (RESULTS / "clip_cap.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
