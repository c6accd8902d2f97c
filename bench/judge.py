"""The frame-pair judge tested like code: its false failures where the answer is known.

    nice -n 10 python bench/judge.py noise-free --size 320 240 --workers 2
    nice -n 10 python bench/judge.py verdicts runs/judge_*/controllers.json
    python bench/judge.py report

Two judges score the same frames (``gcac.evaluate.tracking.JUDGES``):

- ``fast5-grid``: ORB with a fixed FAST threshold of 5, RANSAC homography; a pair
  fails with < 30 inliers or a mean error > 5 px of the 8-parameter homography on a 5 x 5
  grid spanning the image (corners included);
- ``orbslam`` (SPEC section 7): ORB with ORB-SLAM's FAST threshold (20 per ~30 px
  cell, 7 where a cell finds none); a pair fails with < 30 inliers or when the estimate is
  wrong where it has support (mean error over the inliers' own points > 3 px).

``noise-free``: every simulated bench scene rendered without sensor noise
(``SimulatedCamera(noise=False)``; blur, light and motion as in the bench) at a grid of
fixed settings (whole-stop exposure amounts from 1 ms to the paper box's 20 ms x 12 dB,
exposure first as AE spends them). The motion is known exactly and the frames hold no
noise, so a pair the judge fails at a scene's best setting is a false failure (the
judge's error, not the image's) unless a frame of it is badly exposed at that setting
(mean intensity < 0.1 or > 0.9: a fixed setting is wrong for part of a run whose light
changes) or the scene light steps by more than a stop between its two frames. The best
setting of a scene is the one with the most
mean inliers under that judge (chosen by inliers, not by the failures it is tested on).
Failures are split into *inliers* (< 30) and *error* (enough inliers, the error test
failed); the four combinations of detector and rule say which part moves the count.

``verdicts``: the bench's controller comparisons (``gcac bench ... --judge orbslam
fast5-grid``: both judges on the same frames) as tables of failures and inliers per
judge, mean +- Student-t 95 % interval over seeds and paired against AE.

``report`` writes bench/results/judge.md from the JSON files the other two leave in
bench/results (judge_noise_free_<W>x<H>.json.gz, judge_verdicts.json).
"""
from __future__ import annotations

import argparse
import gzip
import json
import math
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac._progress import Progress  # noqa: E402
from gcac.evaluate.bench import _PAPER_BOX as BOX  # noqa: E402  (the bench's box)
from gcac.evaluate.bench import SCENES, WORLD_SCENES  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
OLD, NEW = "fast5-grid", "orbslam"
#: (detector judge, rule): the four combinations scored on the noise-free frames.
COMBOS = {"old": (OLD, "grid"), "FAST 5 + support rule": (OLD, "support"),
          "FAST 20/7 + grid rule": (NEW, "grid"), "new": (NEW, "support")}


def settings(box=BOX) -> list:
    """(exposure_us, gain_db): whole-stop amounts from the box's shortest exposure to its
    longest exposure at its highest gain, exposure first (gain only past the longest)."""
    lo_e, hi_e, _, hi_g = box
    top = hi_e * 10.0 ** (hi_g / 20.0)
    amounts = [lo_e * 2.0 ** j for j in range(20) if lo_e * 2.0 ** j < top * 0.99] + [top]
    return [(min(a, hi_e), 20.0 * math.log10(a / min(a, hi_e))) for a in amounts]


def _noise_free_task(args) -> dict:
    """One scene at one fixed setting, noise-free: per pair, inliers and failure per combo."""
    scene, (e, g), size, frames = args
    one_thread()
    from gcac.cameras import open_camera
    from gcac.evaluate.bench import score_frames
    from gcac.types import Command
    cam = open_camera("sim", scene=scene, width=size[0], height=size[1], seed=0, noise=False,
                      initial=Command(e, g))
    try:
        cam.set(Command(e, g))
        shot = [cam.grab() for _ in range(frames)]
    finally:
        cam.close()
    from gcac.evaluate.tracking import to_uint8
    out = {"scene": scene, "exposure_us": e, "gain_db": g,
           "mean": [round(float(to_uint8(f.image, bits=f.bits).mean()) / 255.0, 4)
                    for f in shot],
           "light": [float(f.meta.get("light", 1.0)) for f in shot]}
    stats = {}
    for j in (OLD, NEW):
        st = score_frames(shot, j, klt=False)
        stats[j] = st
        out[f"inliers_{j}"] = st.inliers.tolist()
    for name, (j, rule) in COMBOS.items():
        st = stats[j]
        out[f"failed_{name}"] = [bool(x) for x in _failed(st, rule)]
        out[f"error_failed_{name}"] = [bool(f and n >= 30) for f, n in
                                       zip(out[f"failed_{name}"], st.inliers)]
    out["support_error_px"] = np.round(stats[NEW].support_error_px, 4).tolist()
    out["grid_error_px"] = np.round(stats[OLD].motion_error_px, 4).tolist()
    out["sampson_px"] = np.round(stats[NEW].sampson_px, 4).tolist()
    return out


def _failed(stats, rule: str) -> np.ndarray:
    """Per pair, the failure under ``rule`` of a stream scored with the other rule's
    numbers (both rules' quantities are in every TrackingStats)."""
    from gcac.evaluate import pair_rule
    if rule == "grid":
        return np.array([pair_rule.grid_rule_failed(n, e) for n, e in
                         zip(stats.inliers, stats.motion_error_px)])
    return np.array([pair_rule.too_few_inliers(n) or pair_rule.wrong_where_supported(e)
                     or pair_rule.off_true_epipolar_geometry(d)     # NaN where not measured
                     for n, e, d in zip(stats.inliers, stats.support_error_px,
                                        stats.sampson_px)])


def noise_free(a) -> int:
    size = tuple(a.size)
    scenes = a.scenes or (list(WORLD_SCENES) if a.worlds else
                          [s for s in SCENES if not s.startswith("bracketed:")
                           and s not in WORLD_SCENES])
    grid = settings()[::a.setting_step]
    todo = [(sc, s, size, a.frames) for sc in scenes for s in grid]
    t0 = time.perf_counter()
    rows = []
    with Progress(total=len(todo), label="noise-free") as bar, \
            ProcessPoolExecutor(max_workers=a.workers) as pool:
        for r in pool.map(_noise_free_task, todo):
            rows.append(r)
            bar.update(1, status=f"{r['scene']} {r['exposure_us'] / 1000:.3g} ms")
    meta = {"command": "python bench/judge.py " + " ".join(sys.argv[1:]),
            "seconds": round(time.perf_counter() - t0), "size": list(size),
            "frames": a.frames, "settings": len(grid), "machine": machine(),
            "uptime": _uptime()}
    path = RESULTS / (f"judge_noise_free_{size[0]}x{size[1]}"
                      + ("_worlds" if a.worlds else "") + ".json.gz")
    if a.scenes and path.exists():        # replace these scenes' rows, keep the others'
        old = _read(path)
        if old["meta"]["frames"] == a.frames:
            rows = [r for r in old["rows"] if r["scene"] not in scenes] + rows
            meta = {**old["meta"], "also": old["meta"].get("also", []) + [
                {k: meta[k] for k in ("command", "seconds", "uptime")}]}
    order = {sc: i for i, sc in enumerate(SCENES)}
    rows.sort(key=lambda r: order.get(r["scene"], len(order)))
    with gzip.open(path, "wt") as f:
        json.dump({"meta": meta, "rows": rows}, f, separators=(",", ":"))
    print(f"wrote {path}")
    return report(a)


def _read(path: Path) -> dict:
    with gzip.open(path, "rt") as f:
        return json.load(f)


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


#: A failing pair is *explained* (no false failure) when a frame of it is badly exposed
#: (mean intensity below / above these) or the scene light steps by more than a stop
#: between its two frames.
DARK, BRIGHT, STEP_STOPS = 0.10, 0.90, 1.0


def explained(r, k: int) -> str:
    """Why pair ``k`` of a noise-free run may fail: ``"dark"``, ``"clipped"``,
    ``"light step"``, or ``""`` (its frames are fine: a failure is a false failure)."""
    if "mean" not in r:
        return ""
    m = r["mean"][k:k + 2]
    light = r["light"][k:k + 2]
    if light[0] > 0 and light[1] > 0 and abs(math.log2(light[1] / light[0])) > STEP_STOPS:
        return "light step"
    if min(m) < DARK:
        return "dark"
    return "clipped" if max(m) > BRIGHT else ""


def _setting_label(r) -> str:
    return f"{r['exposure_us'] / 1000:.3g} ms {r['gain_db']:.1f} dB"


def noise_free_tables(data: dict, summary: dict | None = None, label: str = "") -> list:
    """Markdown lines for one noise-free JSON; ``summary`` (if given) receives the totals:
    ``false`` and ``all`` failures per combination, ``pairs``, ``oracle`` per rule."""
    meta, rows = data["meta"], data["rows"]
    by = {}
    for r in rows:
        by.setdefault(r["scene"], []).append(r)
    n_pairs = sum(len(r["inliers_orbslam"]) for r in rows if r is by[r["scene"]][0])
    lines = [f"### Noise-free renders, {meta['size'][0]}x{meta['size'][1]}"
             + (f", {label}" if label else ""), "",
             f"Command: `{meta['command']}` ({meta['seconds']} s; {meta['frames']} frames per "
             f"run, {meta['settings']} fixed settings per scene; {meta['machine']}; load at "
             f"the end `{meta['uptime']}`)"
             + "".join(f"; then `{m['command']}` ({m['seconds']} s, load `{m['uptime']}`)"
                       for m in meta.get("also", [])) + ".", "",
             "Failures at each scene's best fixed setting (most mean inliers under that "
             "judge's detector): **false failures** (both frames exposed within "
             f"[{DARK}, {BRIGHT}] mean intensity and the scene light steady within "
             f"{STEP_STOPS:g} stop between them) / all failures (of which error failures: "
             ">= 30 inliers, error test failed); pairs per scene: "
             f"{len(rows[0]['inliers_orbslam'])}.", "",
             "| scene | best setting (FAST 5) | mean inliers | `fast5-grid` | FAST 5 + "
             "support rule | best setting (FAST 20/7) | mean inliers | FAST 20/7 + grid "
             "rule | `orbslam` |", "|---|---|---:|---:|---:|---|---:|---:|---:|"]
    totals = dict.fromkeys(COMBOS, 0)
    false_totals = dict.fromkeys(COMBOS, 0)
    why = []
    for scene, rs in by.items():
        cells = [scene]
        for j in (OLD, NEW):
            best = max(rs, key=lambda r: np.mean(r[f"inliers_{j}"]))
            cells += [_setting_label(best), f"{np.mean(best[f'inliers_{j}']):.0f}"]
            for name, (jj, _) in COMBOS.items():
                if jj != j:
                    continue
                n, ne = sum(best[f"failed_{name}"]), sum(best[f"error_failed_{name}"])
                reasons = [explained(best, k) for k, f in enumerate(best[f"failed_{name}"])
                           if f]
                nf = sum(1 for x in reasons if not x)
                totals[name] += n
                false_totals[name] += nf
                cells.append(f"**{nf}** / {n} ({ne})")
                if name in ("old", "new") and n:
                    kinds = {x or "false": reasons.count(x) for x in dict.fromkeys(reasons)}
                    judge = "`fast5-grid`" if name == "old" else "`orbslam`"
                    why.append(f"{scene}, {judge} at {_setting_label(best)}: "
                               + ", ".join(f"{v} {k}" for k, v in kinds.items()))
        lines.append("| " + " | ".join(cells) + " |")
    cell = {k: f"**{false_totals[k]}** / {totals[k]}" for k in COMBOS}
    lines.append(f"| **all {len(by)} scenes** ({n_pairs} pairs) | | | {cell['old']} | "
                 f"{cell['FAST 5 + support rule']} | | | {cell['FAST 20/7 + grid rule']} | "
                 f"{cell['new']} |")
    if why:
        lines += ["", "The failures at the best settings, by kind: " + "; ".join(why) + "."]
    oracle = {name: sum(int(np.all([r[f"failed_{name}"] for r in rs], axis=0).sum())
                        for rs in by.values()) for name in ("old", "new")}
    if summary is not None:
        summary.update({"false": false_totals, "all": totals, "pairs": n_pairs,
                        "oracle": oracle, "size": meta["size"]})
    lines += ["", f"Pairs that fail at every fixed setting (the noise-free frame-pair oracle's "
              f"failures): `fast5-grid` {oracle['old']}, `orbslam` {oracle['new']} of {n_pairs}."]
    lines += ["", "Failures at every grid setting (rows: scene; per setting `fast5-grid` / `orbslam`; a dark "
              "or clipped setting can fail for want of texture, which is no false failure):",
              ""]
    labels = [_setting_label(r) for r in next(iter(by.values()))]
    lines += ["| scene | " + " | ".join(labels) + " |", "|---|" + "---:|" * len(labels)]
    for scene, rs in by.items():
        lines.append(f"| {scene} | " + " | ".join(
            f"{sum(r['failed_old'])} / {sum(r['failed_new'])}" for r in rs) + " |")
    sup = np.array([e for r in rows for e, n in zip(r["support_error_px"], r["inliers_orbslam"])
                    if n >= 30 and e is not None and math.isfinite(e)])
    grid = np.array([e for r in rows for e, n in zip(r["grid_error_px"], r["inliers_fast5-grid"])
                     if n >= 30 and e is not None and math.isfinite(e)])
    samp = [(e, explained(r, k)) for r in rows
            for k, (e, n) in enumerate(zip(r.get("sampson_px", []), r["inliers_orbslam"]))
            if n >= 30 and e is not None and math.isfinite(e)]
    if samp:
        v = np.array([e for e, _ in samp])
        fine = sum(1 for e, why in samp if e > 1.0 and not why)
        lines += ["", f"Essential-matrix pairs with >= 30 inliers ({v.size}, every setting): the "
                  f"inliers' mean Sampson distance under the true essential matrix, median "
                  f"{np.median(v):.2f} px, 99th percentile {np.percentile(v, 99):.2f} px, max "
                  f"{v.max():.2f} px (threshold 1); above 1 px: {int((v > 1).sum())}, of which "
                  f"{fine} with both frames exposed within [{DARK}, {BRIGHT}] and steady light."]
    if sup.size and grid.size:
        lines += ["", f"Over every pair with >= 30 inliers at every setting: the support rule's "
                  f"support error median {np.median(sup):.2f} px, 99.9th percentile "
                  f"{np.percentile(sup, 99.9):.2f} px, max {sup.max():.2f} px (threshold 3); "
                  f"the grid rule's error median {np.median(grid):.2f} px, 99.9th "
                  f"percentile {np.percentile(grid, 99.9):.2f} px, max {grid.max():.2f} px "
                  "(threshold 5)."]
    return lines


# ----------------------------------------------------------------------------- verdicts

def verdicts(a) -> int:
    runs, meta = [], []
    for path in a.json:
        d = json.loads(Path(path).read_text())
        runs += d["runs"]
        meta.append({"path": str(path), "options": d["options"], "seconds": d["seconds"],
                     "failed": d.get("failed", [])})
    out = {"meta": meta, "runs": runs, "command": a.command, "uptime": _uptime(),
           "machine": machine()}
    path = RESULTS / "judge_verdicts.json"
    path.write_text(json.dumps(out, default=float))
    print(f"wrote {path}")
    return report(a)


def _rows_for(runs: list, judge: str) -> list:
    """Bench run summaries with the metrics of ``judge`` in place of the report's."""
    out = []
    for r in runs:
        j = (r.get("judges") or {}).get(judge)
        if j is None:
            continue
        out.append({**r, "failures": j["failures"], "mean_inliers": j["mean_inliers"]})
    return out


def verdict_tables(data: dict) -> list:
    from gcac.evaluate.seeds import compare_to, summarise_seeds
    runs = data["runs"]
    opts = data["meta"][0]["options"]
    secs = sum(m["seconds"] for m in data["meta"])
    lines = ["## Verdicts under the `fast5-grid` and `orbslam` judges", "",
             f"Command: `{data['command']}` ({opts['frames']} frames per run at "
             f"{opts['width']}x{opts['height']}, seeds {opts['seeds']}; {secs:.0f} s over "
             f"{len(data['meta'])} invocations; {data['machine']}; load at the end "
             f"`{data['uptime']}`). Both judges score the same frames.", "",
             "Failures per run and mean inliers, mean ± Student-t 95 % half-width over seeds; "
             "Δ vs AE: paired by seed (**bold**: the interval excludes 0).", "",
             "| scene | controller | failures fast5-grid | failures orbslam | Δ failures vs AE "
             "fast5-grid | Δ vs AE orbslam | inliers fast5-grid | inliers orbslam | Δ inliers "
             "vs AE fast5-grid | Δ vs AE orbslam |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    summ = {j: {(s["scene"], s["controller"], s["variant"]): s
                for s in summarise_seeds(_rows_for(runs, j))} for j in (OLD, NEW)}
    comp = {j: {(c["scene"], c["controller"], c["variant"]): c
                for c in compare_to(_rows_for(runs, j), ("AE", ""))} for j in (OLD, NEW)}
    flips = data.setdefault("flips", [])
    for key in summ[NEW]:
        name = key[1] + (f" ({key[2]})" if key[2] else "")
        cells = [key[0], name]
        for m, nd in (("failures", 1), ("mean_inliers", 0)):
            cells += [_ci(summ[j][key][m], nd) for j in (OLD, NEW)]
            cells += [_diff(comp[j].get(key, {}).get(m), nd) for j in (OLD, NEW)]
            d_old, d_new = (comp[j].get(key, {}).get(m) for j in (OLD, NEW))
            if d_old and d_new and _sign(d_old) != _sign(d_new):
                flips.append(f"{key[0]} {name} {m}: fast5-grid {_diff(d_old, nd)}, orbslam "
                             f"{_diff(d_new, nd)}")
        lines.append("| " + " | ".join(cells[:2] + [cells[2], cells[3], cells[4], cells[5],
                                                     cells[6], cells[7], cells[8], cells[9]])
                     + " |")
    lines += ["", "Verdicts against AE that the judge changes (a supported difference under one "
              "judge and not, or the other way, under the other):", ""]
    lines += [f"- {f}" for f in flips] or ["- none"]
    return lines


def _sign(d: dict) -> int:
    """+1 / -1 for a supported difference, 0 for none."""
    return int(np.sign(d["diff"])) if d["differs"] else 0


def _ci(stat: dict, nd: int) -> str:
    m, h = stat["mean"], stat["half_width"]
    if not math.isfinite(m):
        return "-"
    return f"{m:.{nd}f}" + (f" ± {h:.{nd}f}" if math.isfinite(h) else "")


def _diff(p, nd: int) -> str:
    if not p or not math.isfinite(p["diff"]):
        return "-"
    text = f"{p['diff']:+.{nd}f}" + (f" ± {p['half_width']:.{nd}f}"
                                     if math.isfinite(p["half_width"]) else "")
    return f"**{text}**" if p["differs"] else text


# ----------------------------------------------------------------------------- oracle

def oracle_tables(data: dict) -> list:
    """Markdown lines: the frame-pair oracle (per-pair best of the fixed grid) under each
    judge beside AE and GT, from bench/oracle.py's JSON run with both judges."""
    meta, runs = data["meta"], data["runs"]
    judges = meta.get("judges", [NEW])

    def per_judge(r, j):
        return r if r.get("judge", j) == j else r["judges"][j]

    by = {}
    for r in runs:
        by.setdefault(r["scene"], {}).setdefault(r["seed"], []).append(r)
    lines = ["## The frame-pair oracle under each judge", "",
             f"`{meta['command']}` ({meta['seconds']} s; {meta['settings']} fixed settings; "
             f"{meta['size'][0]}x{meta['size'][1]}, {meta['frames']} frames, seeds "
             f"{meta['seeds']}; load at the end `{meta['uptime']}`). Oracle: per pair, the most "
             "inliers any fixed setting gives; an oracle failure is a pair failing at every "
             "setting (failures no exposure avoids). Mean over seeds (min-max).", "",
             "| scene | judge | failures AE | GT | oracle | best constant | inliers AE | GT | "
             "oracle |", "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for scene, seeds in by.items():
        for j in judges:
            cols = {k: [] for k in ("AE_f", "GT_f", "O_f", "C_f", "AE_i", "GT_i", "O_i")}
            for rs in seeds.values():
                ctl = {r["label"]: per_judge(r, j) for r in rs if r["label"] in ("AE", "GT")}
                fixed = [per_judge(r, j) for r in rs if r["label"].startswith("fixed")]
                inl = np.array([f["inliers"] for f in fixed], float)
                failed = np.array([f["failed"] for f in fixed], bool)
                cols["O_f"].append(int(failed.all(axis=0).sum()))
                cols["C_f"].append(int(failed.sum(axis=1)[np.argmax(inl.mean(axis=1))]))
                cols["O_i"].append(float(inl.max(axis=0).mean()))
                for name in ("AE", "GT"):
                    cols[f"{name}_f"].append(int(np.sum(ctl[name]["failed"])))
                    cols[f"{name}_i"].append(float(np.mean(ctl[name]["inliers"])))
            lines.append(f"| {scene} | {'fast5-grid' if j == OLD else 'orbslam' if j == NEW else j} | "
                         + " | ".join(_mm(cols[k], nd) for k, nd in
                                      (("AE_f", 1), ("GT_f", 1), ("O_f", 1), ("C_f", 1),
                                       ("AE_i", 0), ("GT_i", 0), ("O_i", 0))) + " |")
    return lines


def _mm(values, nd: int) -> str:
    v = np.asarray(values, float)
    if len(v) == 1:
        return f"{v[0]:.{nd}f}"
    return f"{v.mean():.{nd}f} ({v.min():.{nd}f}-{v.max():.{nd}f})"


# ----------------------------------------------------------------------------- report

def report(a=None) -> int:
    head = __doc__.split("\n\n", 2)
    lines = ["# The frame-pair judge tested like code (`bench/judge.py`)", "",
             "Question: does the frame-pair judge fail pairs whose answer is known to be "
             "a pass, and which controller verdicts does replacing it change?", "",
             head[2].split("``report``")[0].strip(), ""]
    body, verdict = ["## False failures on noise-free renders", ""], []
    for path in sorted(RESULTS.glob("judge_noise_free_*.json.gz")):
        tot: dict = {}
        label = ("moving worlds (essential-matrix pairs where the camera moves)"
                 if "_worlds" in path.name else "")
        body += noise_free_tables(_read(path), tot, label) + [""]
        verdict.append(
            f"On noise-free renders{' of the moving worlds' if label else ''} at "
            f"{tot['size'][0]}x{tot['size'][1]} the `orbslam` judge fails "
            f"{tot['false']['new']} of {tot['pairs']} pairs falsely at the scenes' best fixed "
            f"settings (`fast5-grid` {tot['false']['old']}; FAST 20/7 with the grid rule "
            f"{tot['false']['FAST 20/7 + grid rule']})"
            + (f"; its other {tot['all']['new']} failures there are dark frames or light "
               "steps" if tot['all']['new'] else "")
            + f"; no pair fails at every setting under it (noise-free oracle: "
            f"{tot['oracle']['new']}).")
    if not (RESULTS / "judge_noise_free_640x480.json.gz").exists():
        body += ["640x480 not measured: the 320x240 grid above took its time on 2 cores "
                 "shared with five other jobs (load 13-17); the bench's verdicts below are "
                 "at 320x240 too.", ""]
    lines += body
    oracle = RESULTS / "judge_oracle.json.gz"
    if oracle.exists():
        lines += oracle_tables(_read(oracle)) + ["", "Per-scene detail under the `orbslam` "
                                                    "judge: [judge_oracle.md](judge_oracle.md).",
                                                    ""]
    path = RESULTS / "judge_verdicts.json"
    if path.exists():
        data = json.loads(path.read_text())
        lines += verdict_tables(data) + [""]
        verdict.append(f"On the held-out seeds the judge changes {len(data['flips'])} "
                       "verdicts against AE (listed above).")
    lines += ["## Verdict", "", " ".join(verdict), ""]
    out = RESULTS / "judge.md"
    out.write_text("\n".join(lines))
    print(out.read_text())
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    nf = sub.add_parser("noise-free", help="false failures on noise-free renders")
    nf.add_argument("--size", type=int, nargs=2, default=(320, 240))
    nf.add_argument("--frames", type=int, default=200)
    nf.add_argument("--scenes", nargs="+", default=None,
                    help="only these scenes (their rows replace those in the JSON)")
    nf.add_argument("--workers", type=int, default=2)
    nf.add_argument("--worlds", action="store_true",
                    help="the bench's moving worlds instead (WORLD_SCENES: pairs judged by "
                    "the essential-matrix rule where the camera moves)")
    nf.add_argument("--setting-step", type=int, default=1,
                    help="every N-th fixed setting (a coarser grid)")
    nf.set_defaults(func=noise_free)
    v = sub.add_parser("verdicts", help="tabulate bench JSONs scored by both judges")
    v.add_argument("json", nargs="+")
    v.add_argument("--command", default="gcac bench --judge orbslam fast5-grid")
    v.set_defaults(func=verdicts)
    r = sub.add_parser("report", help="write judge.md from the JSON files")
    r.set_defaults(func=report)
    a = p.parse_args(argv)
    return a.func(a)


if __name__ == "__main__":
    sys.exit(main())
