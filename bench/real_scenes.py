"""Every controller on the real-map scenes (and the procedural ones, as the reference).

    nice -n 5 python bench/real_scenes.py --size 320 240 --seeds 0 1 --frames 300 \
        --scenes corridor office sunset tunnel hall sunrise cloud lights entrance dusk night
    nice -n 5 python bench/real_scenes.py --size 640 480 --seeds 0 --frames 300 --sheet

Each run adds to bench/results/real_scenes_<W>x<H>.json (and its command, time and load to
real_scenes_<W>x<H>_meta.json), so the 320x240 and 640x480 runs can be made separately or
at once, and bench/results/real_scenes.md is rewritten from all of them: failures and mean ORB inliers per scene x controller and seed, totals over the
real-map and the procedural scenes, and the pairwise verdicts (A has fewer failures than
B on a scene in every seed, the reverse, or mixed / tied). ``--sheet`` also writes
bench/results/real_scenes_sheet.png: five frames of every real-map scene under GT, AE and
T (the first seed of that run).

Scoring is gcac.evaluate.bench.run_controller's (ORB + RANSAC, motion error against the
simulated camera's true motion, on a panorama K R2 R1^T K^-1).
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

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from gcac._progress import Progress  # noqa: E402
from gcac.evaluate.bench import CONTROLLERS, REAL_SCENES, run_controller  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SHEET_CONTROLLERS = ("GT", "AE", "T")
SHEET_FRAMES = 5


def _files(width: int, height: int) -> tuple[Path, Path]:
    return (RESULTS / f"real_scenes_{width}x{height}.json",
            RESULTS / f"real_scenes_{width}x{height}_meta.json")


def _load() -> list:
    return [r for p in sorted(RESULTS.glob("real_scenes_*x*.json")) if "_meta" not in p.name
            for r in json.loads(p.read_text())]


def _load_meta() -> dict:
    out = {}
    for p in sorted(RESULTS.glob("real_scenes_*x*_meta.json")):
        out[p.name[len("real_scenes_"):-len("_meta.json")]] = json.loads(p.read_text())
    return out


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    cv2.rectangle(out, (0, 0), (out.shape[1], 13), (0, 0, 0), -1)
    cv2.putText(out, text, (2, 10), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 255, 255), 1,
                cv2.LINE_AA)
    return out


def _sheet(samples: dict, path: Path) -> None:
    """One row per (scene, controller), SHEET_FRAMES thumbnails each (cv2, no matplotlib)."""
    rows = []
    for (scene, ctl), frames in samples.items():
        tiles = [_label(cv2.resize(img, (213, 160), interpolation=cv2.INTER_AREA),
                        f"{scene} {ctl} #{i} {t_ms:.1f}ms {g_db:.0f}dB")
                 for i, img, t_ms, g_db in frames]
        rows.append(np.hstack(tiles))
    cv2.imwrite(str(path), np.vstack(rows))


def run(args) -> None:
    width, height = args.size
    total = len(args.seeds) * len(args.scenes) * len(args.controllers) * args.frames
    bar = Progress(total, "real scenes")
    data, meta_file = _files(width, height)
    old = json.loads(data.read_text()) if data.exists() else []
    records = [r for r in old if not (r["seed"] in args.seeds
                                          and r["scene"] in args.scenes
                                          and r["controller"] in args.controllers
                                          and r["frames"] == args.frames)]
    samples = {}
    t0 = time.perf_counter()
    try:
        for seed in args.seeds:
            for scene in args.scenes:
                for ctl in args.controllers:
                    keep = args.sheet and seed == args.seeds[0] and scene in REAL_SCENES \
                        and ctl in SHEET_CONTROLLERS

                    def on_frame(row, scene=scene, ctl=ctl, seed=seed):
                        bar.update(1, status=f"s{seed} {scene} {ctl}")
                    res = run_controller(scene, ctl, frames=args.frames, width=width,
                                         height=height, seed=seed, on_frame=on_frame,
                                         keep_frames=keep)
                    if keep:
                        res, shot = res
                        idx = np.linspace(0, len(shot) - 1, SHEET_FRAMES).round().astype(int)
                        samples[(scene, ctl)] = [
                            (int(i), shot[i].image, shot[i].exposure_us / 1e3, shot[i].gain_db)
                            for i in idx]
                        del shot
                        _sheet(samples, RESULTS / "real_scenes_sheet.png")   # as it grows
                    records.append({**res.summary(), "controller": ctl, "seed": seed,
                                    "width": width, "height": height})
                    data.write_text(json.dumps(records, indent=1, default=float))
    finally:
        bar.close()
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    meta = json.loads(meta_file.read_text()) if meta_file.exists() else []
    meta.append({"command": "python bench/real_scenes.py " + " ".join(sys.argv[1:]),
                 "seconds": round(time.perf_counter() - t0), "uptime": load})
    meta_file.write_text(json.dumps(meta, indent=1))


def _verdict(recs, a, b, scene):
    fa = {r["seed"]: r["failures"] for r in recs if r["controller"] == a and r["scene"] == scene}
    fb = {r["seed"]: r["failures"] for r in recs if r["controller"] == b and r["scene"] == scene}
    seeds = sorted(set(fa) & set(fb))
    if not seeds:
        return None
    diff = [fa[s] - fb[s] for s in seeds]
    if len(seeds) > 1 and all(d < 0 for d in diff):
        return "better"
    if len(seeds) > 1 and all(d > 0 for d in diff):
        return "worse"
    return "mixed"


def report() -> str:
    recs = _load()
    meta = _load_meta()
    lines = ["# Controllers on real-map scenes (`bench/real_scenes.py`)", ""]
    lines += ["Real-map scenes (gcac.scenes.real; README's scene list): Poly Haven panoramas seen "
              "by a rotating 60-deg pinhole, light scripts on the maps. Procedural scenes are the "
              "reference, run with the same script. A verdict needs every seed to agree: one "
              "seed's difference is noise.", "",
              "200 frames are 3.3-4 s of scene time (a frame every max(exposure, 16.7 ms)): "
              "they see the cloud's 2-stop drop at 1.5 s and its return at 3.5 s, the lights' "
              "-3 stops at 1.5 s and back at 3.5 s, the entrance's 6.3-stop fade at 2 s, 4.6-5.6 "
              "of the dusk's 7 stops; of the procedural scenes, the corridor's lights-off at 3 s "
              "but not its lights-on (7 s), and only the first seconds of the sunset's 60-s ramp "
              "and the tunnel, so the procedural rows here are a weaker test than the 450-frame "
              "ones in the controllers section.", ""]
    for size in sorted({(r["width"], r["height"]) for r in recs}):
        key = f"{size[0]}x{size[1]}"
        rs = [r for r in recs if (r["width"], r["height"]) == size]
        seeds = sorted({r["seed"] for r in rs})
        frames = sorted({r["frames"] for r in rs})
        scenes = list(dict.fromkeys(r["scene"] for r in rs))
        ctls = [c for c in CONTROLLERS if any(r["controller"] == c for r in rs)]
        lines += [f"## {key}", "", f"Seeds {seeds}, {frames} frames per run. Commands:", ""]
        lines += [f"- `{m['command']}` ({m['seconds']} s; load at the end `{m['uptime']}`)"
                  for m in meta.get(key, [])]
        lines += ["", f"Machine: {machine()}.", "",
                  "Tracking failures (pairs with < 30 inliers or > 5 px motion error), one "
                  "number per seed:", "",
                  "| scene | " + " | ".join(ctls) + " |", "|---|" + "---:|" * len(ctls)]
        cell = {}
        for r in rs:
            cell.setdefault((r["scene"], r["controller"]), {})[r["seed"]] = r
        for sc in scenes:
            row = []
            for c in ctls:
                d = cell.get((sc, c), {})
                row.append(" / ".join(str(d[s]["failures"]) if s in d else "-" for s in seeds))
            lines.append(f"| {sc} | " + " | ".join(row) + " |")
        for title, key, scale in (("Mean ORB inliers", "mean_inliers", 1),
                                  ("Usable frames (mean intensity 0.25-0.75), %",
                                   "usable_fraction", 100)):
            lines += ["", f"{title} (mean over seeds):", "",
                      "| scene | " + " | ".join(ctls) + " |", "|---|" + "---:|" * len(ctls)]
            for sc in scenes:
                row = []
                for c in ctls:
                    v = [x[key] for x in cell.get((sc, c), {}).values() if x[key] is not None]
                    row.append(f"{scale * np.mean(v):.0f}" if v else "-")
                lines.append(f"| {sc} | " + " | ".join(row) + " |")
        groups = (("real-map", [s for s in scenes if s in REAL_SCENES]),
                  ("procedural", [s for s in scenes if s not in REAL_SCENES]))
        lines += ["", "Total failures per seed over each scene group:", "",
                  "| group | " + " | ".join(ctls) + " |", "|---|" + "---:|" * len(ctls)]
        for name, group in groups:
            if not group:
                continue
            row = []
            for c in ctls:
                per = [sum(cell.get((sc, c), {}).get(s, {}).get("failures", 0) for sc in group)
                       for s in seeds]
                row.append(" / ".join(map(str, per)))
            lines.append(f"| {name} ({len(group)}) | " + " | ".join(row) + " |")
        if len(seeds) > 1:
            lines += ["", "Verdicts, GT against each other controller: scenes where GT has "
                      "fewer failures in every seed (better), more in every seed (worse), or "
                      "neither (mixed / tied):", "",
                      "| against | group | better | worse | mixed |", "|---|---|---|---|---|"]
            for other in [c for c in ctls if c != "GT"]:
                for name, group in groups:
                    v = {sc: _verdict(rs, "GT", other, sc) for sc in group}
                    lines.append(f"| {other} | {name} | "
                                 + " | ".join(", ".join(sc for sc in group if v[sc] == k) or "-"
                                              for k in ("better", "worse", "mixed")) + " |")
        lines.append("")
    if (RESULTS / "real_scenes_sheet.png").exists():
        lines += ["Contact sheet: `bench/results/real_scenes_sheet.png` (five frames of every "
                  "real-map scene under GT, AE and T; frame index, exposure, gain).", ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--scenes", nargs="+", default=list(REAL_SCENES))
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--sheet", action="store_true", help="also write the contact sheet")
    ap.add_argument("--report-only", action="store_true", help="rewrite the .md from the .json")
    args = ap.parse_args()
    if not args.report_only:
        run(args)
    text = report()
    (RESULTS / "real_scenes.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
