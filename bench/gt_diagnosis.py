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
#: GT as diagnosed: the clip caps off, i.e. GT before issue 13 (the caps are the fix).
OPTIONS = {"GT": {"saturation_cap": None, "black_cap": None}}
CLASSES = ("calibration", "clip guard", "jump", "dark", "bright", "other")



def run_with_rows(scene, controller, *, bar, label, **kwargs):
    """``run_controller`` keeping every frame's row (and ticking ``bar``): (rows, result)."""
    rows = []

    def on_frame(row):
        rows.append(row)
        bar.update(1, status=label)
    return rows, run_controller(scene, controller, on_frame=on_frame, **kwargs)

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
            "jumpy_frames": int((np.abs(np.diff(mean)) > 0.05).sum()),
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
                    rows, res = run_with_rows(scene, ctl, bar=bar, label=f"s{seed} {scene} {ctl}",
                                              frames=args.frames, width=width, height=height,
                                              seed=seed, options=OPTIONS.get(ctl))
                    out.append({"scene": scene, "controller": ctl, "seed": seed,
                                **diagnose(rows, res.stats, res.saturated)})
    finally:
        bar.close()
    return out


def night_newg(width: int, height: int) -> dict:
    """NEWG (SNR term at 0 dB, the ISO definition) of AE's and GT's last night frame."""
    from gcac.metrics.newg import newg_details
    from gcac.noise import predict_snr_db
    out = {}
    for ctl in ("AE", "GT"):
        res, shot = run_controller("night", ctl, frames=30, width=width, height=height,
                                   seed=0, score=False, keep_frames=True,
                                   options=OPTIONS.get(ctl))
        f = shot[-1]
        d = newg_details(f.image, predict_snr_db(0.0, level=0.18), bits=f.bits)
        out[ctl] = {"exposure_ms": f.exposure_us / 1e3, "gain_db": f.gain_db,
                    "mean": float(np.mean(f.image) / 255.0), "newg": d["value"],
                    "gradient_term": d["gradient_term"],
                    "saturation_term": d["saturation_term"]}
    return out


def findings(recs, newg) -> list:
    """The diagnosis in sentences, every number from ``recs`` / ``newg``."""
    def agg(scene, ctl, key):
        return float(np.mean([r[key] for r in recs if r["scene"] == scene
                              and r["controller"] == ctl]))

    def cls(scene, ctl, key):
        return sum(r["classes"][key] for r in recs if r["scene"] == scene
                   and r["controller"] == ctl)

    def fails(scene, ctl):
        return sum(r["failures"] for r in recs if r["scene"] == scene and r["controller"] == ctl)
    def guard(scene):
        return sum(r["notes"].get("fallback", 0) for r in recs if r["scene"] == scene
                   and r["controller"] == "GT")
    scenes = list(dict.fromkeys(r["scene"] for r in recs))
    out = ["## Diagnosis", ""]
    cyc = [s for s in scenes if agg(s, "GT", "big_moves") >= 5 * max(agg(s, "AE", "big_moves"), 1)]
    if cyc:
        out.append("- **Clip guard / optimizer limit cycle** on " + ", ".join(cyc) + ": " + "; ".join(
            f"{s}: {agg(s, 'GT', 'big_moves'):.0f} moves of >= 1 stop per run (AE "
            f"{agg(s, 'AE', 'big_moves'):.0f}), {agg(s, 'GT', 'travel_stops'):.0f} stops of "
            f"travel (AE {agg(s, 'AE', 'travel_stops'):.0f}), "
            f"{guard(s)} clip-guard steps, "
            f"{cls(s, 'GT', 'jump') + cls(s, 'GT', 'clip guard')} of its {fails(s, 'GT')} "
            "failures right after a jump or a guard step" for s in cyc) + ". In the traces "
            "(`python bench/gt_diagnosis.py` keeps the notes) the guard halves a frame > 40 % "
            "saturated and the next decision brightens 1-2 stops again: GT sees the "
            "saturated area only through NEWG.")
    dark = [s for s in scenes if agg(s, "GT", "median_mean") < 0.1]
    for s in dark:
        out.append(f"- **Dive into black** on {s}: GT's median frame is at "
                   f"{agg(s, 'GT', 'median_exposure_ms'):.1f} ms / "
                   f"{agg(s, 'GT', 'median_gain_db'):.0f} dB, mean intensity "
                   f"{agg(s, 'GT', 'median_mean'):.3f} ({100 * agg(s, 'GT', 'at_floor'):.0f} % "
                   f"of frames at the 1 ms floor), AE's at "
                   f"{agg(s, 'AE', 'median_exposure_ms'):.1f} ms, mean "
                   f"{agg(s, 'AE', 'median_mean'):.3f}; {cls(s, 'GT', 'dark')} of GT's "
                   f"{fails(s, 'GT')} failures are dark frames.")
    if newg:
        a, g = newg["AE"], newg["GT"]
        out.append(f"- Why: NEWG of AE's night frame ({a['exposure_ms']:.0f} ms, "
                   f"{a['gain_db']:.0f} dB, mean {a['mean']:.2f}) is {a['newg']:.5f} (gradient "
                   f"term {a['gradient_term']:.5f}, flat/saturated-patch term "
                   f"{a['saturation_term']:.5f}); of GT's black frame ({g['exposure_ms']:.0f} ms, "
                   f"mean {g['mean']:.3f}) {g['newg']:.5f}. The metric scores a frame with "
                   "no information 0 and a dim frame with weak gradients, flat sky and "
                   "saturated lamps below it, so the optimum is black; from a black seed every "
                   "render is black and nothing brings GT back (less than 90 % of the pixels "
                   "are black, so the clip guard does not fire).")
    calib = sum(cls(s, "GT", "calibration") for s in scenes)
    out.append(f"- The online calibration probe is behind {calib} of GT's "
               f"{sum(fails(s, 'GT') for s in scenes)} failures here.")
    return out + [""]


def report(recs, args, seconds, load, newg=None) -> str:
    ctls = list(dict.fromkeys(r["controller"] for r in recs))
    lines = ["# Why GT fails on the real-map scenes (`bench/gt_diagnosis.py`)", "",
             f"Command: `python bench/gt_diagnosis.py {' '.join(sys.argv[1:])}` "
             f"({seconds:.0f} s; load at the end `{load}`). Machine: {machine()}. "
             f"{args.size[0]}x{args.size[1]}, {args.frames} frames, seeds {args.seeds}. "
             "GT here is GT before issue 13: `saturation_cap=None, black_cap=None` (the clip "
             "caps of bench/results/clip_cap.md are the fix this diagnosis led to).", "",
             *findings(recs, newg),
             "## The numbers", "",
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
    newg = night_newg(*args.size) if "night" in args.scenes else None
    text = report(recs, args, time.perf_counter() - t0, load, newg)
    (RESULTS / f"{args.name}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
