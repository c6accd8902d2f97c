"""What the bench's trackers could get from the best possible exposure / gain, frame by frame.

    nice -n 5 python bench/oracle.py --seeds 2 3 --size 320 240 --workers 2

An upper bound for the targets GT is measured against, measured, not assumed. For every scene and noise
seed the simulated camera is run at each setting of a grid held constant for the whole run
(``fixed``: exposure amounts 1 ms x 2^(j/2) up to the paper box's 20 ms x 12 dB, each spent
exposure-first as AE does and, where it differs, gain-first with the shortest exposure).
The same scene, seed and frame times are also run with ``AE`` and ``GT``. Per pair of
consecutive frames ``(k-1, k)``:

- the **oracle** takes the most ORB/RANSAC inliers any grid setting gives that pair (both
  frames at that setting: a controller that changes settings between the two frames gets a
  brightness step on top, so this bounds what a controller in the box can get, up to
  the grid's half-stop spacing; the maximum over noisy runs errs high, and the held-out
  pick below measures by how much);
- an oracle **failure** is a pair that fails (under the judge's pair rule, SPEC section 7
  by default: < 30 inliers or a mean error over the inliers' own points > 3 px) at every
  grid setting.

Reported per scene (mean over seeds, min-max): AE's, GT's and the oracle's mean inliers and
failures, the oracle / AE inlier ratio (the target asks GT >= 1.2x AE on the light-change
scenes: a ratio below 1.2 says no controller can), the best *constant* setting's inliers, and
where the trackers' preference lies: the saturated fraction (>= 250/255) and the mean
intensity of the oracle's frames against GT's and AE's (median over pairs), and how many
stops GT's and AE's exposure amount sit from the oracle's (median over pairs, + = brighter).
Writes bench/results/oracle.md (+ oracle.json.gz, every run's per-pair numbers).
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
from gcac.evaluate.bench import LIGHT_CHANGES, SCENES, WINDOW_SUN, run_controller  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"



def grid(box=BOX, step: int = 1) -> list:
    """(exposure_us, gain_db) settings: amounts ``step`` half-stops apart (1: half stops),
    exposure-first and gain-first."""
    lo_e, hi_e, lo_g, hi_g = box
    top = hi_e * 10.0 ** (hi_g / 20.0)
    amounts = [lo_e * 2.0 ** (j / 2.0) for j in range(0, 40, step)
               if lo_e * 2.0 ** (j / 2.0) < top]
    amounts.append(top)
    out = []
    for a in amounts:
        e = min(a, hi_e)
        out.append((e, 20.0 * math.log10(a / e)))                  # exposure first (AE)
        e2 = max(lo_e, a / 10.0 ** (hi_g / 20.0))
        if e2 < e * 0.99:
            out.append((e2, min(hi_g, 20.0 * math.log10(a / e2))))  # gain first
    return out


def _task(args) -> dict:
    scene, seed, label, controller, options, size, frames, judges = args
    one_thread()
    r = run_controller(scene, controller, frames=frames, width=size[0], height=size[1],
                       seed=seed, options=options, judges=judges)
    others = {j: {"inliers": st.inliers.tolist(), "failed": st.failed.tolist()}
              for j, st in r.other_stats.items()}
    return {"scene": scene, "seed": seed, "label": label, "judge": r.judge, "judges": others,
            "inliers": r.stats.inliers.tolist(), "failed": r.stats.failed.tolist(),
            "saturated": np.round(r.saturated, 5).tolist(),
            "mean": np.round(r.mean_intensity, 5).tolist(),
            "amount_us": np.round(r.exposure_us * 10.0 ** (r.gain_db / 20.0), 1).tolist(),
            "failures": int(r.stats.failures), "mean_inliers": float(r.stats.mean_inliers)}


def tasks(scenes, seeds, size, frames, judges=("orbslam",), step: int = 1) -> list:
    out = []
    judges = tuple(judges)
    for scene in scenes:
        for seed in seeds:
            out.append((scene, seed, "AE", "AE", {}, size, frames, judges))
            out.append((scene, seed, "GT", "GT", {}, size, frames, judges))
            for e, g in grid(step=step):
                out.append((scene, seed, f"fixed {e / 1000:.3g} ms {g:.2g} dB", "fixed",
                            {"exposure_us": e, "gain_db": g}, size, frames, judges))
    return out


def oracle(runs: list) -> dict:
    """Per-pair best over the fixed grid for one scene and seed."""
    fixed = [r for r in runs if r["label"].startswith("fixed")]
    inl = np.array([r["inliers"] for r in fixed], float)          # (settings, pairs)
    failed = np.array([r["failed"] for r in fixed], bool)
    sat = np.array([r["saturated"] for r in fixed], float)[:, 1:]  # frame k of pair k-1,k
    mean = np.array([r["mean"] for r in fixed], float)[:, 1:]
    amount = np.array([r["amount_us"] for r in fixed], float)[:, 1:]
    best = np.argmax(inl, axis=0)
    cols = np.arange(inl.shape[1])
    return {"inliers": inl[best, cols], "failures": int(failed.all(axis=0).sum()),
            "constant": float(inl.mean(axis=1).max()),
            "constant_label": fixed[int(np.argmax(inl.mean(axis=1)))]["label"],
            "saturated": sat[best, cols], "mean": mean[best, cols],
            "amount_us": amount[best, cols]}


def held_out_pick(runs_a: list, runs_b: list) -> tuple[float, int]:
    """Mean inliers and failures of seed b's runs at the setting seed a's runs pick per
    pair: the oracle without the optimism of a maximum over noisy values (a controller
    that knew the best setting of every pair, on a camera with other noise)."""
    labels = [r["label"] for r in runs_a if r["label"].startswith("fixed")]
    a = {r["label"]: r["inliers"] for r in runs_a}
    b = {r["label"]: r for r in runs_b}
    ia = np.array([a[lab] for lab in labels], float)
    ib = np.array([b[lab]["inliers"] for lab in labels], float)
    fb = np.array([b[lab]["failed"] for lab in labels], bool)
    pick, cols = np.argmax(ia, axis=0), np.arange(ia.shape[1])
    return float(ib[pick, cols].mean()), int(fb[pick, cols].sum())


def summarise(rows: list) -> dict:
    by = {}
    for r in rows:
        by.setdefault(r["scene"], {}).setdefault(r["seed"], []).append(r)
    out = {}
    for scene, seeds in by.items():
        per = []
        for seed, runs in sorted(seeds.items()):
            o = oracle(runs)
            ctl = {r["label"]: r for r in runs if r["label"] in ("AE", "GT")}
            d = {"seed": seed, "oracle_inliers": float(np.mean(o["inliers"])),
                 "oracle_failures": o["failures"], "constant": o["constant"],
                 "constant_label": o["constant_label"],
                 "oracle_saturated": float(np.median(o["saturated"])),
                 "oracle_mean": float(np.median(o["mean"]))}
            for name, r in ctl.items():
                d[f"{name}_inliers"] = r["mean_inliers"]
                d[f"{name}_failures"] = r["failures"]
                d[f"{name}_saturated"] = float(np.median(r["saturated"][1:]))
                d[f"{name}_mean"] = float(np.median(r["mean"][1:]))
                d[f"{name}_stops"] = float(np.median(np.log2(
                    np.asarray(r["amount_us"][1:]) / o["amount_us"])))
            per.append(d)
        order = sorted(seeds)
        for d, other in zip(per, order[1:] + order[:1]):
            d["held_out"], d["held_out_failures"] = (
                held_out_pick(seeds[other], seeds[d["seed"]]) if other != d["seed"]
                else (float("nan"), float("nan")))
        out[scene] = per
    return out


def _mm(values, fmt="{:.0f}") -> str:
    v = np.asarray(values, float)
    if len(v) == 1:
        return fmt.format(v[0])
    return f"{fmt.format(v.mean())} ({fmt.format(v.min())}-{fmt.format(v.max())})"


def to_markdown(summary: dict, meta: dict) -> str:
    lines = ["# What the best exposure could give the trackers (`bench/oracle.py`)", "",
             __doc__.split("\n\n", 2)[2].strip(), "", f"Machine: {machine()}.", "",
             f"Command: `{meta['command']}` ({meta['seconds']} s; {meta['settings']} grid "
             f"settings; {meta['size'][0]}x{meta['size'][1]}, {meta['frames']} frames, seeds "
             f"{meta['seeds']}; load at the end `{meta['uptime']}`"
             + (f"; {meta['reused']} fixed / AE runs reused from the previous JSON, the "
                "time is the rest's" if meta.get("reused") else "") + ")"
             + (f"; the reused runs were measured by `{meta['first']['command']}` "
                f"({meta['first']['seconds']} s)" if meta.get("first") else "") + ".", "",
             "| scene | inliers AE | GT | oracle | oracle / AE | held-out pick / AE "
             "| best constant | failures AE | GT | oracle | held-out pick |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for scene, per in summary.items():
        col = lambda k: [d[k] for d in per]  # noqa: E731
        ratio = [d["oracle_inliers"] / d["AE_inliers"] for d in per]
        held = [d["held_out"] / d["AE_inliers"] for d in per]
        lines.append(f"| {scene} | {_mm(col('AE_inliers'))} | {_mm(col('GT_inliers'))} | "
                     f"{_mm(col('oracle_inliers'))} | {_mm(ratio, '{:.2f}')} | "
                     f"{_mm(held, '{:.2f}')} | "
                     f"{_mm(col('constant'))} | {_mm(col('AE_failures'), '{:.1f}')} | "
                     f"{_mm(col('GT_failures'), '{:.1f}')} | "
                     f"{_mm(col('oracle_failures'), '{:.1f}')} | "
                     f"{_mm(col('held_out_failures'), '{:.1f}')} |")
    lines += ["", "Where the trackers' preference lies (median over pairs; stops: the "
              "controller's exposure amount over the oracle's, + = brighter):", "",
              "| scene | saturated % AE | GT | oracle | mean AE | GT | oracle | stops AE "
              "| stops GT |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for scene, per in summary.items():
        col = lambda k: [d[k] for d in per]  # noqa: E731
        pc = lambda k: [100 * d[k] for d in per]  # noqa: E731
        lines.append(f"| {scene} | {_mm(pc('AE_saturated'), '{:.1f}')} | "
                     f"{_mm(pc('GT_saturated'), '{:.1f}')} | "
                     f"{_mm(pc('oracle_saturated'), '{:.1f}')} | "
                     f"{_mm(col('AE_mean'), '{:.2f}')} | {_mm(col('GT_mean'), '{:.2f}')} | "
                     f"{_mm(col('oracle_mean'), '{:.2f}')} | "
                     f"{_mm(col('AE_stops'), '{:+.2f}')} | {_mm(col('GT_stops'), '{:+.2f}')} |")
    return "\n".join(lines + [""] + against_targets(summary)) + "\n"


def against_targets(summary: dict) -> list:
    """Markdown lines: the inlier and saturation targets against the bound."""
    mean = lambda per, k: float(np.mean([d[k] for d in per]))  # noqa: E731
    light = [s for s in summary if s in LIGHT_CHANGES]
    reach = [s for s in light
             if mean(summary[s], "oracle_inliers") >= 1.2 * mean(summary[s], "AE_inliers")]
    short = [f"{s} {mean(summary[s], 'oracle_inliers') / mean(summary[s], 'AE_inliers'):.2f}"
             for s in light if s not in reach]
    tot_held = sum(mean(per, "held_out_failures") for per in summary.values())
    tot_ae = sum(mean(per, "AE_failures") for per in summary.values())
    worse_held = [s for s, per in summary.items()
                  if mean(per, "held_out_failures") > mean(per, "AE_failures")]
    win = [s for s in summary if s in WINDOW_SUN]
    over = [f"{s} {100 * (mean(summary[s], 'oracle_saturated') - mean(summary[s], 'AE_saturated')):+.1f}"
            for s in win]
    out = ["Against the targets:", "",
           f"- *ORB inliers >= 1.2x AE on the light-change scenes*: the best setting of every "
           f"pair reaches it on {len(reach)} of {len(light)} ({', '.join(reach) or 'none'}); "
           f"on the others no setting of the grid does ({', '.join(short) or 'none'}; "
           "oracle / AE).",
           f"- *failures GT <= AE on every scene*: a controller that knew the best setting of "
           f"every pair (the held-out pick) fails {tot_held:.1f} times per seed over these "
           f"scenes against AE's {tot_ae:.1f}, and more than AE on "
           f"{', '.join(worse_held) or 'no scene'}: what is left are failures no exposure "
           "choice avoids for sure, so "
           "a scene's mean over a few seeds can go either way.",
           f"- *saturated pixels <= AE + 2 points on the window / sun scenes*: the frames "
           f"that give the trackers the most inliers saturate, in points over AE's: "
           f"{', '.join(over) or 'none'} (median over pairs)."]
    return out


def plot(rows: list, path: Path, *, scenes=("night", "lights", "sunset", "tunnel"),
         seed=None) -> None:
    """Exposure amount per frame of AE, GT and the oracle's pick (one seed), and each
    pair's inliers, for ``scenes``: where the trackers' best frames lie over time."""
    from gcac.evaluate.plots import _pyplot
    plt = _pyplot()
    scenes = [sc for sc in scenes if any(r["scene"] == sc for r in rows)]
    if not scenes:
        return
    seed = min(r["seed"] for r in rows) if seed is None else seed
    fig, axes = plt.subplots(2, len(scenes), figsize=(4.2 * len(scenes), 6.0), sharex=True,
                             squeeze=False)
    for j, sc in enumerate(scenes):
        runs = [r for r in rows if r["scene"] == sc and r["seed"] == seed]
        o = oracle(runs)
        ctl = {r["label"]: r for r in runs if r["label"] in ("AE", "GT")}
        k = np.arange(1, len(o["amount_us"]) + 1)
        top, bottom = axes[0, j], axes[1, j]
        top.plot(k, o["amount_us"] / 1000, ".", ms=3, color="0.6", label="oracle's pick")
        for name, color in (("AE", "tab:blue"), ("GT", "tab:red")):
            if name in ctl:
                top.plot(np.asarray(ctl[name]["amount_us"]) / 1000, color=color, label=name)
                bottom.plot(k, ctl[name]["inliers"], color=color, lw=0.8, label=name)
        bottom.plot(k, o["inliers"], color="0.4", lw=0.8, label="oracle")
        top.set_yscale("log")
        top.set_title(f"{sc} (seed {seed})")
        bottom.set_xlabel("frame")
        if j == 0:
            top.set_ylabel("exposure amount, ms at 0 dB")
            bottom.set_ylabel("ORB / RANSAC inliers")
            top.legend(fontsize=7)
            bottom.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", default=[2, 3])
    p.add_argument("--scenes", nargs="+",
                   default=[s for s in SCENES if not s.startswith("bracketed:")])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--judge", nargs="+", default=["orbslam"],
                   help="frame-pair judges (gcac.evaluate.tracking.JUDGES): the first is "
                   "reported here; the others are kept per run in the JSON")
    p.add_argument("--step", type=int, default=1,
                   help="grid spacing in half stops (1: every half stop, 2: whole stops)")
    p.add_argument("--out", default=str(RESULTS / "oracle.md"))
    p.add_argument("--reuse", action="store_true",
                   help="keep the fixed-setting and AE runs of --out's JSON (same size and "
                   "frames; their code does not depend on GT's) and run only the rest")
    a = p.parse_args(argv)
    todo = tasks(a.scenes, a.seeds, tuple(a.size), a.frames, a.judge, a.step)
    t0 = time.perf_counter()
    rows, first = [], None
    old = Path(a.out).with_suffix(".json.gz")
    if a.reuse and old.exists():
        with gzip.open(old, "rt") as f:
            prev = json.load(f)
        if (prev["meta"]["size"] == list(a.size) and prev["meta"]["frames"] == a.frames
                and prev["meta"].get("judges", ["fast5-grid"]) == list(a.judge)):
            have = {(r["scene"], r["seed"], r["label"]): r for r in prev["runs"]
                    if r["label"] != "GT"}
            rows = [have[(t[0], t[1], t[2])] for t in todo if (t[0], t[1], t[2]) in have]
            todo = [t for t in todo if (t[0], t[1], t[2]) not in have]
            first = prev["meta"].get("first") or prev["meta"]
    with Progress(total=len(todo), label="oracle") as bar, \
            ProcessPoolExecutor(max_workers=a.workers) as pool:
        for r in pool.map(_task, todo):
            rows.append(r)
            bar.update(1, status=f"{r['scene']} s{r['seed']} {r['label']}")
    meta = {"command": "python bench/oracle.py " + " ".join(sys.argv[1:] if argv is None
                                                           else argv),
            "seconds": round(time.perf_counter() - t0), "settings": len(grid(step=a.step)),
            "judges": list(a.judge),
            "size": list(a.size), "frames": a.frames, "seeds": a.seeds,
            "reused": len(rows) - len(todo) if a.reuse else 0,
            **({"first": first} if a.reuse and rows else {}),
            "uptime": subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()}
    summary = summarise(rows)
    out = Path(a.out)
    with gzip.open(out.with_suffix(".json.gz"), "wt") as f:
        json.dump({"meta": meta, "summary": summary, "runs": rows}, f, default=float,
                  separators=(",", ":"))
    plot(rows, out.with_name(out.stem + "_traces.png"))
    out.write_text(to_markdown(summary, meta)
                   + f"\n![traces]({out.stem}_traces.png)\n\nExposure amount per frame "
                   "(top; grey dots: the grid setting the oracle picks for the pair that "
                   "ends there) and inliers per pair (bottom), first seed.\n")
    print(out.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
