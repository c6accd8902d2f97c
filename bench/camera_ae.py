"""How the camera's own auto exposure (``camera-AE``) meets a light drop, against ``AE``.

Scenes with a drop of the light: ``corridor`` (the lights go off at 3 s to 10 %: -3.3 stops,
and on at 7 s), ``tunnel`` (driving into a tunnel) and the moving world ``hall-lights`` (the
paper's case: walking through a hall at night, the lights go off, -4.6 stops, at 2 s). Controllers: ``AE`` (the idealised
mean AE, target 0.5), ``camera-AE`` (Basler's documented values, target 0.3),
``camera-AE:preset=flir`` and ``camera-AE:target=0.5`` (AE's target: what is left differs in
the dynamics only). No parameter is chosen here (they are the vendors'), so every seed
reports. Per run (:func:`gcac.evaluate.bench.run_controller`, 320x240, 450 frames, tracking
scored): frames after the drop until the mean grey is back within 0.25 stop of the
controller's own level before it (each has its own target), the darkest frame after the
drop relative to that level (stops), and tracking failures (all pairs, and pairs of the 60
frames after the drop). Mean +- Student-t 95 % interval over noise seeds 0-2.

Writes ``bench/results/camera_ae.md``, ``camera_ae.json`` (per run; a rerun runs only what
it lacks) and ``camera_ae.png`` (mean grey, exposure and gain around the corridor drop,
seed 0; redrawn when the corridor runs).

    python bench/camera_ae.py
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

from gcac.evaluate.bench import parse_variant, run_controller  # noqa: E402
from gcac.evaluate.seeds import interval, paired  # noqa: E402

RESULTS = ROOT / "bench" / "results"
SCENES = ("corridor", "tunnel", "hall-lights")
CONTROLLERS = ("AE", "camera-AE", "camera-AE:preset=flir", "camera-AE:target=0.5")
SEEDS = (0, 1, 2)
FRAMES, W, H = 450, 320, 240
WINDOW = 60       # frames after the drop scored separately
BACK_STOPS = 0.25
VERDICT = ("camera-AE gets back to its level sooner than AE after the corridor and tunnel "
           "drops (11 against 17 frames, 33 against 40; the same on every seed), but its "
           "target 0.3 (pylon's sample value) gives about 80 fewer median ORB inliers than "
           "AE's 0.5 there, and its tracking failures cannot be told from AE's (3 seeds). At "
           "AE's target the inliers are AE's and the corridor has 4.3 +- 2.9 fewer failures: "
           "the target, not the dynamics, is what costs the camera's AE here. On hall-lights "
           "(-4.6 stops) no controller gets back to its level before the lights return (all "
           "sit at the box's 20 ms / 12 dB), and none fails in the 60 frames after the drop. "
           "Its 'failures (all)' are not comparable between rows: runs of 450 frames span "
           "more scene time at long exposures (50 against 60 fps), so the 20 ms rows reach "
           "the second lights-off at 8 s (frames 401-448: their ~49 failures) and the flir "
           "preset (15 ms limit) ends before it.")


def drop_frame(light: np.ndarray) -> int:
    """First frame whose light is below half the first frame's (the drop)."""
    below = np.flatnonzero(light < 0.5 * light[0])
    return int(below[0]) if below.size else -1


def score(run) -> dict:
    """The numbers of one run (module docstring)."""
    light, mean = np.asarray(run.light, float), np.asarray(run.mean_intensity, float)
    d = drop_frame(light)
    out = {"scene": run.scene, "controller": run.label, "seed": run.seed, "drop_frame": d,
           "failures": int(run.stats.failures),
           "median_inliers": float(run.stats.median_inliers)}
    if d < 30:
        return {**out, "recovery_frames": float("nan"), "dip_stops": float("nan"),
                "failures_after_drop": float("nan")}
    level = float(np.median(mean[d - 30:d]))
    stops = np.log2(np.maximum(mean[d:], 1e-4) / level)
    back = np.flatnonzero(np.abs(stops) <= BACK_STOPS)
    out["recovery_frames"] = float(back[0]) if back.size else float("nan")
    out["dip_stops"] = float(stops[:WINDOW].min())
    out["failures_after_drop"] = int(run.stats.failed[d - 1:d - 1 + WINDOW].sum())
    return out


def _plot(traces, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for label, run in traces.items():
        d = drop_frame(np.asarray(run.light, float))
        x = np.arange(run.frames) - d
        axes[0].plot(x, run.mean_intensity, label=label)
        axes[1].plot(x, np.asarray(run.exposure_us) / 1e3, label=label)
        axes[2].plot(x, run.gain_db, label=label)
    for ax, name in zip(axes, ("mean grey [0, 1]", "exposure (ms)", "gain (dB)")):
        ax.set_ylabel(name)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlim(-40, 120)
    axes[0].legend(fontsize=8)
    axes[2].set_xlabel("frames after the lights go off (corridor, seed 0)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _cell(values, fmt="{:.1f}") -> str:
    m, h, n = interval(values)
    if not np.isfinite(m):
        return "-"
    return fmt.format(m) + ("" if not np.isfinite(h) else " +- " + fmt.format(h))


def _label(text: str) -> str:
    name, options = parse_variant(text, check=False)
    return name + (f" ({' '.join(f'{k}={v}' for k, v in sorted(options.items()))})"
                   if options else "")


def report(rows, load) -> str:
    """The markdown of ``camera_ae.md`` from the per-run rows."""
    lines = ["# camera-AE against AE at a light drop", "",
             "Question: how does the camera's own auto exposure (`camera-AE`: Basler's and "
             "FLIR's documented target, damping, latency and profile; "
             "docs/decisions/070-camera-ae.md) meet a drop of the light, against the "
             "idealised `AE` row of the bench?", "",
             "Command: `python bench/camera_ae.py` "
             f"({FRAMES} frames, {W}x{H}, noise seeds {', '.join(map(str, SEEDS))}; "
             "mean +- Student-t 95 % interval over seeds; `--report` rewrites this page "
             "from camera_ae.json).", "",
             f"Machine: {machine()}; load {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}.", "",
             "Recovery: frames after the drop until the mean grey is back within "
             f"{BACK_STOPS} stop of the controller's own level before it; dip: the darkest "
             f"of the {WINDOW} frames after the drop against that level, stops; failures: "
             f"tracking failures of all pairs, and of the {WINDOW} pairs after the drop.", "",
             "| scene | controller | recovery (frames) | dip (stops) | failures after drop "
             "| failures (all) | median inliers |",
             "|---|---|---|---|---|---|---|"]
    for scene in SCENES:
        for text in CONTROLLERS:
            sel = [r for r in rows if r["scene"] == scene and r["controller"] == _label(text)]
            lines.append(f"| {scene} | {_label(text)} | "
                         f"{_cell([r['recovery_frames'] for r in sel])} | "
                         f"{_cell([r['dip_stops'] for r in sel], '{:.2f}')} | "
                         f"{_cell([r['failures_after_drop'] for r in sel])} | "
                         f"{_cell([r['failures'] for r in sel])} | "
                         f"{_cell([r['median_inliers'] for r in sel], '{:.0f}')} |")
    lines += ["", "Paired against AE (same scene and noise seed; difference, mean +- 95 % "
              "interval; * where the interval excludes 0):", "",
              "| scene | controller | failures (all) | median inliers |", "|---|---|---|---|"]
    for scene in SCENES:
        ref = {r["seed"]: r for r in rows if r["scene"] == scene and r["controller"] == "AE"}
        for text in CONTROLLERS[1:]:
            mine = {r["seed"]: r for r in rows
                    if r["scene"] == scene and r["controller"] == _label(text)}
            cells = []
            for key, fmt in (("failures", "{:+.1f}"), ("median_inliers", "{:+.0f}")):
                p = paired({s: r[key] for s, r in mine.items()},
                           {s: r[key] for s, r in ref.items()})
                star = " *" if p["differs"] else ""
                cells.append(fmt.format(p["diff"]) + (
                    "" if not np.isfinite(p["half_width"]) else
                    " +- " + fmt.format(p["half_width"]).lstrip("+")) + star)
            lines.append(f"| {scene} | {_label(text)} | {cells[0]} | {cells[1]} |")
    lines += ["", "![mean grey, exposure and gain around the corridor drop](camera_ae.png)",
              "", "Verdict (read from these tables when they were written): " + VERDICT, ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", action="store_true",
                        help="only rewrite camera_ae.md from camera_ae.json")
    args = parser.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.report:
        rows = json.loads((RESULTS / "camera_ae.json").read_text())
        load = json.loads((RESULTS / "camera_ae_load.json").read_text())
    else:
        cache = RESULTS / "camera_ae.json"
        rows = json.loads(cache.read_text()) if cache.exists() else []
        done = {(r["scene"], r["controller"], r["seed"]) for r in rows}
        traces = {}
        for scene in SCENES:
            for text in CONTROLLERS:
                name, options = parse_variant(text)
                for seed in SEEDS:
                    if (scene, _label(text), seed) in done:
                        continue
                    run = run_controller(scene, name, frames=FRAMES, width=W, height=H,
                                         seed=seed, options=options)
                    rows.append(score(run))
                    print(json.dumps(rows[-1]), flush=True)
                    if scene == "corridor" and seed == 0:
                        traces[run.label] = run
                    cache.write_text(json.dumps(rows, indent=1))
        load = os.getloadavg()
        (RESULTS / "camera_ae_load.json").write_text(json.dumps(list(load)))
        if traces:
            _plot(traces, RESULTS / "camera_ae.png")
    text = report(rows, load)
    (RESULTS / "camera_ae.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
