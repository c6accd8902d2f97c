"""How fast GT, T, AE and the paper's GT converge from a bad start, on static scenes.

Question: started 3 stops too dark or too bright, after how many frames is each controller
within 1 stop of where it settles, and is GT (at most 10 frames) no slower than AE?

Every bench scene (:data:`gcac.evaluate.bench.SCENES`) is frozen at its first instant (the
simulated camera's :meth:`~gcac.cameras.simulated.SimulatedCamera.capture` at ``t = 0``
every frame, settings one frame late as in the stream; a fresh noise draw each frame), and
each bracketed stack at its first time step (the camera renders from the capture nearest
each command). The well-exposed amount ``A`` is where AE (mean intensity 0.5) settles from
the camera's default start (seed 0). Each controller then starts at ``A / 8`` (dark) and
``A x 8`` (bright), split exposure first and clipped to the controller's box (the start
actually used is in the table), and runs ``--frames`` frames; where it settles is the median
exposure amount over its last ``--last`` frames, and its convergence the first frame from
which every frame stays within ``--tol`` stop of that
(:func:`gcac.evaluate.convergence.frames_to_settle`; docs/decisions/052-convergence-measure.md).
Mean and Student-t 95 % interval over the noise seeds; GT - AE paired by seed.

    nice -n 10 python bench/convergence.py --controllers GT AE      # seeds 2-6, every scene
    nice -n 10 python bench/convergence.py --controllers T GT:preset=paper \\
        --out-name convergence_baselines
    nice -n 10 python bench/convergence.py --seeds 0 1 --scenes corridor office hall \\
        --controllers GT GT:far_stops=2 GT:far_stops=0.5 GT:bad_fraction=None AE \\
        --frames 90 --last 30 --out-name convergence_choice   # the choice of 051
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, one_thread  # noqa: E402

one_thread()

from gcac import control  # noqa: E402
from gcac._progress import Progress  # noqa: E402
from gcac.control.ae import split_exposure_amount  # noqa: E402
from gcac.evaluate.bench import SCENES, _controller_bounds, parse_variant  # noqa: E402
from gcac.evaluate.convergence import (amount_stops, frames_to_settle, reversals,  # noqa: E402
                                       settled_stops)
from gcac.evaluate.loop import run_loop  # noqa: E402
from gcac.evaluate.seeds import interval, paired  # noqa: E402
from gcac.types import Bounds, Command  # noqa: E402

BRACKETED = ("bracketed:borealhdr", "bracketed:memorial")
CONTROLLERS = ("GT", "GT:preset=paper", "T", "AE")
STARTS_STOPS = {"dark": -3.0, "bright": 3.0}
FRAME_NS = 33_333_333
BRACKETED_GAIN_DB = 0.01     # exposure only: the stacks were recorded at one gain


class FrozenScene:
    """A simulated camera held at one scene instant: every grab is a fresh capture at
    ``t_s``; a command applies ``latency_frames`` frames after the next grab (as the
    stream's)."""

    def __init__(self, camera, *, t_s: float = 0.0, latency_frames: int = 1,
                 initial: Command | None = None):
        self.camera = camera
        self.t_s = float(t_s)
        self.latency_frames = int(latency_frames)
        self._current = camera.bounds.clip(initial or Command(5_000.0, 0.0))
        self._pending = deque()
        self._index = 0

    @property
    def bounds(self):
        return self.camera.bounds

    def set(self, command: Command) -> Command:
        applied = self.bounds.clip(command)
        self._pending.append((self._index + self.latency_frames, applied))
        return applied

    def grab(self):
        while self._pending and self._pending[0][0] <= self._index:
            self._current = self._pending.popleft()[1]
        frame = self.camera.capture(self._current.exposure_us, self._current.gain_db,
                                    t_s=self.t_s)
        frame = dataclasses.replace(frame, stamp_ns=self._index * FRAME_NS)
        self._index += 1
        return frame

    def close(self) -> None:
        self.camera.close()


def open_static(scene: str, *, seed: int, width: int, height: int,
                initial: Command | None = None):
    """A static camera of ``scene`` (module docstring) starting at ``initial``."""
    from gcac.cameras import open_camera
    from gcac.cameras.bracketed import BracketedCamera
    if scene.startswith("bracketed:"):
        cam = open_camera(scene)
        return BracketedCamera([cam.steps[0]], response=cam.response, bits=cam.bits,
                               loop=True, initial=initial, name=cam.name)
    return FrozenScene(open_camera("sim", scene=scene, seed=seed, width=width, height=height),
                       initial=initial)


def controller_bounds(camera, scene: str) -> Bounds:
    """The bench's box (:func:`gcac.evaluate.bench._controller_bounds`), but a bracketed
    stack's whole exposure range (at one gain): the memorial stack is well exposed near
    0.5 s, far outside the paper's 1-20 ms."""
    if not scene.startswith("bracketed:"):
        return _controller_bounds(camera, scene)
    b = camera.bounds
    return Bounds(b.exposure_us_min, b.exposure_us_max, b.gain_db_min,
                  b.gain_db_min + BRACKETED_GAIN_DB)


def controller_options(name: str, options: dict, scene: str) -> dict:
    """``options``, with ``log_exposure=True`` for GT and T on a bracketed stack (its range
    spans 5-15 stops: ``log_exposure`` is the option for ranges beyond a decade)."""
    if scene.startswith("bracketed:") and name in ("GT", "T"):
        return {"log_exposure": True, **options}
    return dict(options)


def run_static(scene: str, variant: str, *, start: Command | None, seed: int, frames: int,
               width: int, height: int):
    """``(exposure_us, gain_db)`` arrays of one run of ``variant`` from ``start``."""
    name, options = parse_variant(variant, check=False)
    camera = open_static(scene, seed=seed, width=width, height=height, initial=start)
    try:
        ctl = control.get(name, **{**controller_options(name, options, scene),
                                   "bounds": controller_bounds(camera, scene)})
        trace = run_loop(camera, ctl, frames)
    finally:
        camera.close()
    return trace.column("exposure_us"), trace.column("gain_db")


def well_exposed_stops(scene: str, *, frames: int, width: int, height: int, last: int) -> float:
    """Where AE settles from the camera's default start (seed 0), stops."""
    e, g = run_static(scene, "AE", start=None, seed=0, frames=frames, width=width,
                      height=height)
    return settled_stops(e, g, last=last)


def start_command(scene: str, stops: float, *, width: int, height: int) -> Command:
    """The start ``2 ** stops`` us of exposure amount, exposure first, in the box."""
    camera = open_static(scene, seed=0, width=width, height=height)
    try:
        bounds = controller_bounds(camera, scene)
    finally:
        camera.close()
    return split_exposure_amount(2.0 ** stops, bounds)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 4, 5, 6])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES[:-1]) + list(BRACKETED))
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--last", type=int, default=20)
    ap.add_argument("--tol", type=float, default=1.0)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--out-name", default="convergence")
    a = ap.parse_args(argv)
    for v in a.controllers:
        parse_variant(v)
    w, h = a.size
    load0 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    rows = []
    traces = {}
    jobs = [(s, k, v, seed) for s in a.scenes for k in STARTS_STOPS for v in a.controllers
            for seed in a.seeds]
    refs = {}
    with Progress(len(jobs), "convergence runs") as bar:
        for scene, kind, variant, seed in jobs:
            if scene not in refs:
                refs[scene] = well_exposed_stops(scene, frames=a.frames, width=w, height=h,
                                                 last=a.last)
            start = start_command(scene, refs[scene] + STARTS_STOPS[kind], width=w, height=h)
            e, g = run_static(scene, variant, start=start, seed=seed, frames=a.frames,
                              width=w, height=h)
            s = amount_stops(e, g)
            rows.append({"scene": scene, "start": kind, "controller": variant, "seed": seed,
                         "well_exposed_stops": refs[scene],
                         "start_offset_stops": float(s[0] - refs[scene]),
                         "settled_offset_stops": settled_stops(e, g, last=a.last) - refs[scene],
                         "frames": frames_to_settle(e, g, last=a.last, tol_stops=a.tol),
                         "reversals": len(reversals({"exposure_us": e, "gain_db": g}))})
            if seed == a.seeds[0]:
                traces[(scene, kind, variant)] = (s - refs[scene]).tolist()
            bar.update(1)
    load1 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    res = ROOT / "bench" / "results"
    (res / f"{a.out_name}.json").write_text(json.dumps(
        {"rows": rows, "args": vars(a)}, indent=1))
    md = report(rows, a, load0, load1)
    (res / f"{a.out_name}.md").write_text(md)
    plot(rows, traces, a, res / f"{a.out_name}.png")
    print(md)
    return 0


def _stat(rows, **match) -> tuple[float, float, int]:
    vals = [r["frames"] for r in rows if all(r[k] == v for k, v in match.items())]
    return interval(vals)


def _cell(stat) -> str:
    mean, half, n = stat
    if n == 0:
        return "-"
    return f"{mean:.1f}" + ("" if half != half else f" +- {half:.1f}")


def report(rows, a, load0: str, load1: str) -> str:
    ctls = list(dict.fromkeys(r["controller"] for r in rows))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    lines = [f"# Convergence from a bad start ({a.size[0]}x{a.size[1]}, static scenes)", "",
             "Question: started 3 stops too dark / too bright, after how many frames is each "
             f"controller within {a.tol:g} stop of where it settles (median exposure amount "
             f"of its last {a.last} of {a.frames} frames)? Requirement: GT <= 10 frames and "
             "no slower than AE.", "",
             "Command: `nice -n 10 python bench/convergence.py " + " ".join(
                 f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, (list, tuple)) else v}"
                 for k, v in vars(a).items()) + "`", "",
             f"Machine: {machine()}; load before: `{load0}`, after: `{load1}`.", "",
             f"Frames to converge, mean +- 95 % interval over seeds {a.seeds} "
             "(start: the start's offset from the well-exposed amount, stops; a start is "
             "clipped to the box; settled: where GT settles, stops from well exposed; "
             "reversals: exposure-amount reversals of > 1 stop within 10 frames, summed over "
             "runs).", ""]
    for kind in STARTS_STOPS:
        lines += [f"## Start {kind}", "",
                  "| scene | start | " + " | ".join(ctls) + " | GT - AE (paired) | GT settled |",
                  "|---" * (len(ctls) + 4) + "|"]
        for scene in scenes:
            sel = [r for r in rows if r["scene"] == scene and r["start"] == kind]
            if not sel:
                continue
            cells = [_cell(_stat(sel, controller=c)) for c in ctls]
            diff = "-"
            if "GT" in ctls and "AE" in ctls:
                p = paired({r["seed"]: r["frames"] for r in sel if r["controller"] == "GT"},
                           {r["seed"]: r["frames"] for r in sel if r["controller"] == "AE"})
                diff = (f"{p['diff']:+.1f} +- {p['half_width']:.1f}"
                        if p["half_width"] == p["half_width"] else f"{p['diff']:+.1f}")
            gt = [r["settled_offset_stops"] for r in sel if r["controller"] == "GT"]
            settled = f"{np.median(gt):+.1f}" if gt else "-"
            lines.append(f"| {scene} | {sel[0]['start_offset_stops']:+.1f} | "
                         + " | ".join(cells) + f" | {diff} | {settled} |")
        lines.append("")
    lines += ["## Over every scene and start", "",
              "| controller | mean frames | worst scene mean | runs > 10 frames | reversals |",
              "|---|---|---|---|---|"]
    for c in ctls:
        sel = [r for r in rows if r["controller"] == c]
        per = [_stat(sel, scene=s, start=k)[0] for s in scenes for k in STARTS_STOPS
               if any(r["scene"] == s and r["start"] == k for r in sel)]
        over = sum(r["frames"] > 10 for r in sel)
        lines.append(f"| {c} | {_cell(interval([r['frames'] for r in sel]))} | "
                     f"{np.nanmax(per):.1f} | {over} of {len(sel)} | "
                     f"{sum(r['reversals'] for r in sel)} |")
    lines.append("")
    return "\n".join(lines)


def plot(rows, traces, a, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ctls = list(dict.fromkeys(r["controller"] for r in rows))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    width = 0.8 / max(len(ctls), 1)
    for col, kind in enumerate(STARTS_STOPS):
        ax = axes[0, col]
        for i, c in enumerate(ctls):
            stats = [_stat(rows, scene=s, start=kind, controller=c) for s in scenes]
            means = [m for m, _, _ in stats]
            errs = [0 if h != h else h for _, h, _ in stats]
            ax.bar(np.arange(len(scenes)) + i * width, means, width, yerr=errs, label=c,
                   capsize=2)
        ax.axhline(10, color="k", lw=0.8, ls="--")
        ax.set_xticks(np.arange(len(scenes)) + width * (len(ctls) - 1) / 2)
        ax.set_xticklabels([s.replace("bracketed:", "b:") for s in scenes], rotation=45,
                           ha="right")
        ax.set_ylabel(f"frames to within {a.tol:g} stop")
        ax.set_title(f"start {kind} (3 stops {'below' if kind == 'dark' else 'above'} well exposed)")
        ax.legend(fontsize=8)
        ax = axes[1, col]
        scene = scenes[0]
        for c in ctls:
            t = traces.get((scene, kind, c))
            if t is not None:
                ax.plot(t[:60], label=c)
        ax.set_xlabel("frame")
        ax.set_ylabel("exposure amount - well exposed, stops")
        ax.set_title(f"{scene}, seed {a.seeds[0]}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
