"""Why GT loses tracking on the real-map scenes: GT's and AE's traces, failure by failure.

    nice -n 5 python bench/gt_diagnosis.py --size 320 240 --frames 200 --seeds 0 1

For every scene x controller x seed it runs gcac.evaluate.bench.run_controller and keeps
the per-frame trace (settings, mean intensity, the controller's note) and the per-pair
tracking result. Every failed pair (i, i+1) is put in the first class it fits, by the
decisions of frames i-2 .. i (a command is seen one or two frames after it is decided):

- ``calibration``: a calibration (or recalibration) step of the response -- the probe
  the tracker has to survive;
- ``clip guard``: a clip-guard fallback (a frame too clipped to optimise over);
- ``jump``: the exposure amount (exposure x gain) changed by >= 1 stop between the frames;
- ``dark``: either frame's mean intensity is below 0.1 (too little signal for ORB);
- ``bright``: either frame has >= 30 % of its pixels at or above 250/255;
- ``other``.

It also reports, per run, the median |change of mean intensity| per frame (photometric
stability), the exposure amount's total travel (sum of |stops| per frame) and the median
settings. Writes bench/results/gt_diagnosis.md (+ .json with the per-run numbers).
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac._progress import Progress  # noqa: E402
from gcac.evaluate.bench import REAL_SCENES, run_controller  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
CLASSES = ("calibration", "clip guard", "jump", "dark", "bright", "other")


def _kind(note: str) -> str:
    note = note.lower()
    if "calibrat" in note:
        return "calibration"
    if note.startswith("fallback"):
        return "clip guard"
    return ""


def diagnose(rows, stats, saturated) -> dict:
    """Per-run numbers from the trace ``rows`` (TraceRow list) and TrackingStats."""
    exp = np.array([r.exposure_us for r in rows], float)
    gain = np.array([r.gain_db for r in rows], float)
    mean = np.array([r.mean_intensity for r in rows], float)
    stops = np.log2(exp) + gain / (20 * np.log10(2))
    kinds = [_kind(r.note) for r in rows]
    failed = np.asarray(stats.failed, bool)
    counts = dict.fromkeys(CLASSES, 0)
    for i in np.flatnonzero(failed):
        # A command decided at frame j is first seen in frame j + 1 or later (settling):
        # the decisions behind the pair are those of frames i - 2 .. i.
        behind = [kinds[j] for j in range(max(0, i - 2), min(i + 1, len(kinds)))]
        if "calibration" in behind:
            c = "calibration"
        elif "clip guard" in behind:
            c = "clip guard"
        elif abs(stops[i + 1] - stops[i]) >= 1.0:
            c = "jump"
        elif min(mean[i], mean[i + 1]) < 0.1:
            c = "dark"
        elif max(saturated[i], saturated[i + 1]) >= 0.3:
            c = "bright"
        else:
            c = "other"
        counts[c] += 1
    notes = {}
    for r in rows:
        if r.note:
            key = re.split(r"[:(;]", r.note)[0].strip()
            notes[key] = notes.get(key, 0) + 1
    return {"failures": int(failed.sum()), "classes": counts,
            "median_dmean": float(np.median(np.abs(np.diff(mean)))),
            "travel_stops": float(np.abs(np.diff(stops)).sum()),
            "big_moves": int((np.abs(np.diff(stops)) >= 1.0).sum()),
            "median_exposure_ms": float(np.median(exp) / 1e3),
            "median_gain_db": float(np.median(gain)),
            "median_mean": float(np.median(mean)),
            "at_floor": float(np.mean(exp <= 1.05e3)),
            "notes": notes}


def run(args) -> list:
    width, height = args.size
    bar = Progress(len(args.seeds) * len(args.scenes) * len(args.controllers) * args.frames,
                   "gt diagnosis")
    out = []
    try:
        for seed in args.seeds:
            for scene in args.scenes:
                for ctl in args.controllers:
                    rows = []

                    def on_frame(row, scene=scene, ctl=ctl, seed=seed):
                        rows.append(row)
                        bar.update(1, status=f"s{seed} {scene} {ctl}")
                    res = run_controller(scene, ctl, frames=args.frames, width=width,
                                         height=height, seed=seed, on_frame=on_frame)
                    out.append({"scene": scene, "controller": ctl, "seed": seed,
                                **diagnose(rows, res.stats, res.saturated)})
    finally:
        bar.close()
    return out


def report(recs, args, seconds, load) -> str:
    ctls = list(dict.fromkeys(r["controller"] for r in recs))
    lines = ["# Why GT fails on the real-map scenes (`bench/gt_diagnosis.py`)", "",
             f"Command: `python bench/gt_diagnosis.py {' '.join(sys.argv[1:])}` "
             f"({seconds:.0f} s; load at the end `{load}`). Machine: {machine()}. "
             f"{args.size[0]}x{args.size[1]}, {args.frames} frames, seeds {args.seeds}.", "",
             "Failed pairs (i, i+1) by cause (first class that fits, by the decisions of "
             "frames i-2 .. i: calibration probe, clip-guard fallback, "
             "exposure-amount jump >= 1 stop, dark frame (mean < 0.1), bright frame "
             "(>= 30 % saturated), other), summed over seeds:", "",
             "| scene | controller | failures | " + " | ".join(CLASSES) + " |",
             "|---|---|---:|" + "---:|" * len(CLASSES)]
    for sc in args.scenes:
        for c in ctls:
            rs = [r for r in recs if r["scene"] == sc and r["controller"] == c]
            tot = sum(r["failures"] for r in rs)
            cls = [sum(r["classes"][k] for r in rs) for k in CLASSES]
            lines.append(f"| {sc} | {c} | {tot} | " + " | ".join(map(str, cls)) + " |")
    lines += ["", "Behaviour per run (mean over seeds): median |change of mean intensity| per "
              "frame (photometric stability), exposure-amount travel (sum of |stops| per "
              "frame), moves of >= 1 stop, median exposure / gain / mean intensity, share of "
              "frames at the 1 ms exposure floor:", "",
              "| scene | controller | median dI | travel, stops | moves >= 1 stop | "
              "exposure, ms | gain, dB | mean I | at 1 ms |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for sc in args.scenes:
        for c in ctls:
            rs = [r for r in recs if r["scene"] == sc and r["controller"] == c]

            def m(k, rs=rs):
                return float(np.mean([r[k] for r in rs]))
            lines.append(f"| {sc} | {c} | {m('median_dmean'):.4f} | {m('travel_stops'):.1f} | "
                         f"{m('big_moves'):.1f} | {m('median_exposure_ms'):.2f} | "
                         f"{m('median_gain_db'):.1f} | {m('median_mean'):.3f} | "
                         f"{100 * m('at_floor'):.0f} % |")
    lines += ["", "Notes GT wrote (frames per note kind, summed over seeds):", ""]
    for sc in args.scenes:
        notes = {}
        for r in recs:
            if r["scene"] == sc and r["controller"] == "GT":
                for k, v in r["notes"].items():
                    notes[k] = notes.get(k, 0) + v
        lines.append(f"- {sc}: " + (", ".join(f"{k} x{v}" for k, v in sorted(notes.items()))
                                    or "none"))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--scenes", nargs="+", default=list(REAL_SCENES))
    p.add_argument("--controllers", nargs="+", default=["GT", "AE"])
    p.add_argument("--name", default="gt_diagnosis")
    args = p.parse_args()
    t0 = time.perf_counter()
    recs = run(args)
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    (RESULTS / f"{args.name}.json").write_text(json.dumps(recs, indent=1))
    text = report(recs, args, time.perf_counter() - t0, load)
    (RESULTS / f"{args.name}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
