"""What a smaller seed buys and costs: GT's ``synth_max_side`` against decision time and quality.

    python bench/seed_size.py [--sizes 160 128 112 96 80 80:12] [--decisions 60] [--rounds 3]
        [--seeds 2 3 4] [--frames 200] [--workers 2] [--out bench/results/seed_size.md]

A size is ``SIDE`` or ``SIDE:N_MAX`` (also a smaller evaluation budget ``n_max``, GT's
default 15); the first one listed is the reference the others are compared with.

SPEC fixes the seed GT renders its candidates from at 160 px on the longer side; the local
entropy of 15 renders of it is most of a decision (bench/results/profile_after.md). A
robot on a slower CPU may rather give up pixels than frames. Three measurements per size:

1. **Decision time**, as ``bench/control.py`` times it (640x480 office frame, 15
   evaluations, warm-started, one thread), rounds interleaved over the sizes; median of
   each round's median ``StepRecord.total_ms``, and the round's spread.
2. **The same decision?** For the first frame and frames 60 and 120 of every built-in
   simulated scene (640x480, the camera's own settings, noise seed 0), GT at each size
   decides once from the same frame (``reoptimize="always"``, the camera's response
   curve): the optimizer's decided point, as exposure amount (stops) and gain (dB),
   against the 160-px seed's.
3. **Tracking**: ``gcac bench`` of GT at each size on every scene but the bracketed data
   set, noise seeds ``--seeds`` (none of them used to choose anything here), 320x240,
   ``--frames`` frames: failures, ORB inliers and KLT track length, paired by scene and
   seed against 160 px (mean and t 95 % interval of the differences).

Nothing here changes a default; it gives the numbers to choose ``synth_max_side`` (and
``n_max``) by.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402


def _config(text: str) -> str:
    """``SIDE`` or ``SIDE:N_MAX`` (argparse type): checked, returned as given."""
    side, _, n_max = text.partition(":")
    if not side.isdigit() or (n_max and not n_max.isdigit()):
        raise argparse.ArgumentTypeError(f"a size is SIDE or SIDE:N_MAX, got {text!r}")
    return text


def _options(size: str) -> dict:
    """GT options of a size: ``synth_max_side`` and, when given, ``n_max``."""
    side, _, n_max = str(size).partition(":")
    return {"synth_max_side": int(side), **({"n_max": int(n_max)} if n_max else {})}


def _controller(size: str, curve, **kw):
    import gcac.control
    return gcac.control.get("GT", curve=curve, settle_frames=0, reoptimize="always",
                            **_options(size), **kw)


def time_sizes(sizes, n: int, rounds: int) -> dict:
    """{side: [median ms of each round]} of bench/control.py's decision."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.metrics._filters import numba_kernels
    from gcac.response.curve import ResponseCurve
    from gcac.types import Frame
    numba_kernels()
    with SimulatedCamera("office", seed=0) as cam:
        f = cam.grab()
    out = {s: [] for s in sizes}
    for r in range(rounds):
        for side in sizes if r % 2 == 0 else sizes[::-1]:
            ctrl = _controller(side, ResponseCurve.linear(), var_tol=0.0)
            times = []
            for i in range(10 + n):
                ctrl.step(Frame(f.image, f.exposure_us, f.gain_db, (i + 1) * 33_333_333, f.bits))
                if i >= 10:
                    times.append(ctrl.last_record.total_ms)
            out[side].append(statistics.median(times))
        print(f"timing round {r + 1}/{rounds}: " + ", ".join(
            f"{s}: {out[s][-1]:.2f} ms" for s in sizes), file=sys.stderr)
    return out


def decisions(sizes) -> dict:
    """{side: [(scene, frame index, log2 amount, gain dB)]} of one decision per frame."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.bench import SCENES
    out = {s: [] for s in [*sizes, "next"]}
    for scene in [s for s in SCENES if not s.startswith("bracketed:")]:
        with SimulatedCamera(scene, seed=0, width=640, height=480) as cam:
            frames = [cam.grab() for _ in range(122)]
            curve = cam.response
        for k in (0, 60, 120):
            for side in [*sizes, "next"]:
                # "next": the full-size seed of the next frame (new noise, 1/30 s later):
                # how far two decisions on the same view differ anyway
                ctrl = _controller(sizes[0] if side == "next" else side, curve)
                ctrl.step(frames[k + 1 if side == "next" else k])
                if ctrl.last_result is None:     # a clipped frame: the guard stepped
                    out[side].append((scene, k, None, None))
                    continue
                e, g = ctrl.space.settings(*ctrl.last_result.x)
                out[side].append((scene, k, math.log2(e) + g / (20 * math.log10(2)), g))
    return out


def tracking(sizes, seeds, frames: int, workers: int) -> list:
    from gcac.evaluate.bench import SCENES, bench
    scenes = [s for s in SCENES if not s.startswith("bracketed:")]
    res = bench(scenes=scenes, variants=[("GT", _options(s)) for s in sizes],
                seeds=seeds, frames=frames, width=320, height=240, optimizer=False,
                progress=True, workers=workers)
    if res.failed:
        raise SystemExit(f"bench tasks failed: {res.failed}")
    return [r.summary() for r in res.runs]


def _interval(values):
    from gcac.evaluate.seeds import interval
    mean, half, n = interval(values)
    return mean, half


def render(args, times, dec, runs) -> str:
    sizes = args.sizes
    ref = sizes[0]
    lines = ["# GT's seed size: decision time against decision quality", "",
             f"Machine: {machine()}; one thread for the timing. Command: `python "
             f"bench/seed_size.py {' '.join(sys.argv[1:])}`.", "",
             f"## Decision time (bench/control.py's decision, {args.decisions} decisions per "
             f"round, {args.rounds} rounds interleaved)", "",
             f"| synth_max_side[:n_max] | seed | median ms (of round medians) | rounds | "
             f"x {ref}'s |",
             "|---:|---|---:|---|---:|"]
    base = statistics.median(times[ref])
    for s in sizes:
        m = statistics.median(times[s])
        side = _options(s)["synth_max_side"]
        lines.append(f"| {s} | {side}x{round(side * 3 / 4)} | {m:.2f} | {', '.join(f'{t:.2f}' for t in times[s])} "
                     f"| {m / base:.2f} |")
    clipped = sum(a[2] is None for a in dec[ref])
    lines += ["", f"## The same decision? ({len(dec[ref])} frames: 11 scenes x frames 0, 60, "
              f"120, each decided once at every size; {clipped} clipped frames, where the guard "
              "steps instead, left out)", "",
              "| synth_max_side[:n_max] | median abs. difference, stops of amount | 90th pct | "
              "median abs. difference, gain dB | 90th pct | within 0.15 stop and 1 dB |",
              "|---:|---:|---:|---:|---:|---:|"]
    for s in ["next", *sizes[1:]]:
        pairs = [(a, b) for a, b in zip(dec[ref], dec[s]) if a[2] is not None
                 and b[2] is not None]
        da = [abs(a[2] - b[2]) for a, b in pairs]
        dg = [abs(a[3] - b[3]) for a, b in pairs]
        ok = sum(x <= 0.15 and y <= 1.0 for x, y in zip(da, dg))
        label = f"{ref}, the next frame (the noise floor)" if s == "next" else s
        lines.append(f"| {label} | {np.median(da):.3f} | {np.percentile(da, 90):.3f} | "
                     f"{np.median(dg):.2f} | {np.percentile(dg, 90):.2f} | "
                     f"{ok}/{len(da)} |")
    if runs:
        key = lambda r: (r["scene"], r["seed"])  # noqa: E731
        by = {s: {key(r): r for r in runs if r["options"] == _options(s)} for s in sizes}
        lines += ["", f"## Tracking (gcac bench, GT only, 320x240, {args.frames} frames, "
                  f"seeds {', '.join(map(str, args.seeds))}, 11 scenes; differences paired by "
                  f"scene and seed against {ref}, mean +- t 95 %)", "",
                  "| synth_max_side[:n_max] | failures per run | d failures | mean ORB inliers | "
                  "d inliers | KLT track length | d track length |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]
        for s in sizes:
            rows = by[s]
            keys = sorted(rows)
            f = [rows[k]["failures"] for k in keys]
            i = [rows[k]["mean_inliers"] for k in keys]
            t = [rows[k]["mean_track_length"] for k in keys]
            if s == ref:
                lines.append(f"| {s} | {np.mean(f):.2f} | - | {np.mean(i):.1f} | - | "
                             f"{np.mean(t):.1f} | - |")
                continue
            d = [(_interval([rows[k][m] - by[ref][k][m] for k in keys]))
                 for m in ("failures", "mean_inliers", "mean_track_length")]
            lines.append(f"| {s} | {np.mean(f):.2f} | {d[0][0]:+.2f} +- {d[0][1]:.2f} | "
                         f"{np.mean(i):.1f} | {d[1][0]:+.1f} +- {d[1][1]:.1f} | "
                         f"{np.mean(t):.1f} | {d[2][0]:+.1f} +- {d[2][1]:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=_config, nargs="+",
                    default=["160", "128", "112", "96", "80"])
    ap.add_argument("--decisions", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3, 4])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-tracking", dest="tracking", action="store_false")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "seed_size.md"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    times = time_sizes(args.sizes, args.decisions, args.rounds)
    print("decisions per frame ...", file=sys.stderr)
    dec = decisions(args.sizes)
    runs = tracking(args.sizes, args.seeds, args.frames, args.workers) if args.tracking else []
    text = render(args, times, dec, runs)
    Path(args.out).write_text(text)
    Path(args.out).with_suffix(".json").write_text(json.dumps(
        {"times": times, "decisions": dec, "runs": runs}, indent=1))
    print(text)
    print(f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
