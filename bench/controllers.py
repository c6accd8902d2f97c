"""Issue 6 behaviour numbers on the simulated camera (the claims tests/test_tracking_controllers.py
checks), written to bench/results/controllers_behaviour.md.

1. Night corridor, lights to 10 % at 3 s: per controller, the frames after the switch with
   their settings, mean intensity and NEWG, against the best fixed setting for the dark
   light found by exhaustive search (1-20 ms x 0-12 dB, 20 x 13 settings, NEWG averaged
   over three scene instants right after the switch).
2. Bright scenes (office at 1000 lux, sunset early): gain chosen by GT (and AE, T).
3. Office (bright window): fraction of saturated pixels (>= 250/255) per controller and at
   NEWG's exhaustive optimum.

    python bench/controllers.py              # 320x240, as the tests
    python bench/controllers.py --size 640 480

The tracking benchmark itself is ``gcac bench`` (src/gcac/evaluate/bench.py).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine  # noqa: E402

import numpy as np  # noqa: E402

from gcac.cameras.simulated import SimulatedCamera  # noqa: E402
from gcac.evaluate.bench import run_controller  # noqa: E402
from gcac.evaluate.loop import frame_mean  # noqa: E402
from gcac.evaluate.tracking import to_uint8  # noqa: E402
from gcac.metrics import newg  # noqa: E402
from gcac.noise import predict_snr_db  # noqa: E402

EXPOSURES = np.linspace(1000, 20000, 20)
GAINS = np.linspace(0, 12, 13)


def q(frame):
    return newg(frame.image, snr_db=predict_snr_db(frame.gain_db))


def exhaustive(scene, times, w, h, lux=None):
    cam = SimulatedCamera(scene, seed=123, width=w, height=h, lux=lux)
    grid = np.array([[np.mean([q(cam.capture(e, g, t_s=t)) for t in times]) for e in EXPOSURES]
                     for g in GAINS])
    j, i = np.unravel_index(np.argmax(grid), grid.shape)
    return cam, grid, EXPOSURES[i], GAINS[j]


def first_dark(run) -> int:
    """The first frame exposed wholly in the dark (the switch frame is partly lit)."""
    sw = int(np.flatnonzero(run.light < 0.99)[0])
    return sw + int(np.flatnonzero(run.light[sw:] <= 1.01 * run.light[sw:].min())[0])


def usable(run, fr, cam, e_best, g_best, n=11):
    """(k, frame, mean, NEWG, NEWG / best, usable) for k = 0..n-1 from the first dark frame."""
    s = first_dark(run)
    out = []
    for k in range(s, min(s + n, run.frames)):
        f = fr[k]
        ref = np.mean([q(cam.capture(e_best, g_best, t_s=f.meta["t_s"])) for _ in range(3)])
        m, v = frame_mean(f), q(f)
        out.append((k - s, f, m, v, v / ref, ref > 0 and 0.25 <= m <= 0.75 and v >= 0.9 * ref))
    return out


CORRIDOR_CONTROLLERS = ("GT", "T", "AE", "shim2014", "zhang2017")


def corridor_runs(w, h, frames, seed):
    runs = {c: run_controller("corridor", c, frames=frames, width=w, height=h, keep_frames=True,
                              score=False, seed=seed) for c in CORRIDOR_CONTROLLERS}
    gt, gt_frames = runs["GT"]
    s = first_dark(gt)
    times = [gt_frames[k].meta["t_s"] for k in range(s, s + 3)]
    return runs, times


def corridor(w, h, frames=200, seeds=range(6)):
    lines = ["## Night corridor: lights to 10 % at 3 s", ""]
    runs, times = corridor_runs(w, h, frames, 0)
    cam, grid, e_best, g_best = exhaustive("corridor", times, w, h)
    best_mean = np.mean([frame_mean(cam.capture(e_best, g_best, t_s=t)) for t in times])
    lines += [f"Best fixed setting for the dark corridor (exhaustive, {len(EXPOSURES)} x "
              f"{len(GAINS)} settings, NEWG averaged over the first 3 dark frames' instants): "
              f"**{e_best / 1e3:.1f} ms, {g_best:.0f} dB** (NEWG {grid.max():.5f}, mean intensity "
              f"{best_mean:.3f}). Best at 0 dB: {EXPOSURES[np.argmax(grid[0])] / 1e3:.1f} ms, "
              f"NEWG {grid[0].max():.5f}.", "",
              "Per frame from the first dark frame (k = 0: the first frame exposed wholly in "
              "the dark; the frame before it, exposed across the switch, is partly lit and its "
              "reference NEWG is not positive, so it cannot count); 'NEWG / best' = the "
              "frame's NEWG over the mean of 3 captures at the best fixed setting at the same "
              "scene time; usable = mean in [0.25, 0.75] and NEWG / best >= 0.9. Noise seed 0:", "",
              "| controller | k | exposure ms | gain dB | mean intensity | NEWG | NEWG / best | usable |",
              "|---|---:|---:|---:|---:|---:|---:|---|"]
    first, dark_max = {}, {}
    for seed in seeds:
        if seed != 0:
            runs, times = corridor_runs(w, h, frames, seed)
            cam, grid, e_best, g_best = exhaustive("corridor", times, w, h)
        for c, (run, fr) in runs.items():
            rows = usable(run, fr, cam, e_best, g_best)
            ok = [k for k, *_, u in rows if u]
            first.setdefault(c, []).append(ok[0] if ok else None)
            if seed == 0:
                dark_max[c] = max(frame_mean(f) for f in fr[first_dark(run):])
                for k, f, m, v, ratio, u in rows[:7]:
                    lines.append(f"| {c} | {k} | {f.exposure_us / 1e3:.2f} | {f.gain_db:.1f} | "
                                 f"{m:.3f} | {v:.5f} | {ratio:.2f} | {'yes' if u else 'no'} |")
        print(f"corridor seed {seed}: " + ", ".join(f"{c} {v[-1]}" for c, v in first.items()),
              flush=True)
    seeds = list(seeds)
    lines += ["", f"First usable frame k after the first dark frame ('-': none within 10), "
              f"noise seeds {seeds[0]}-{seeds[-1]} (each seed its own best fixed setting):", "",
              "| controller | " + " | ".join(f"seed {s}" for s in seeds) + " | median | "
              "max mean intensity in the dark (seed 0) |",
              "|---|" + "---:|" * (len(seeds) + 2)]
    for c, ks in first.items():
        got = [k for k in ks if k is not None]
        med = f"{np.median(got):.0f}" if len(got) == len(ks) else "-" if not got else \
            f"{len(ks) - len(got)} of {len(ks)} never"
        lines.append(f"| {c} | " + " | ".join("-" if k is None else str(k) for k in ks)
                     + f" | {med} | {dark_max[c]:.3f} |")
    return lines


def bright(w, h):
    lines = ["", "## Bright scenes: gain", "",
             "| scene | controller | median gain dB (last 50 frames) | frames at <= 1 dB % | "
             "median exposure ms | mean intensity |", "|---|---|---:|---:|---:|---:|"]
    for scene, lux, n in (("office", 1000, 150), ("sunset", None, 150)):
        for c in ("GT", "T", "AE"):
            r = run_controller(scene, c, frames=n, width=w, height=h, lux=lux, score=False)
            lines.append(f"| {scene}{'' if lux is None else f' at {lux} lux'}"
                         f"{' (first 150 frames)' if scene == 'sunset' else ''} | {c} | "
                         f"{np.median(r.gain_db[-50:]):.1f} | {100 * np.mean(r.gain_db <= 1):.0f} | "
                         f"{np.median(r.exposure_us[-50:]) / 1e3:.2f} | "
                         f"{r.mean_intensity[-50:].mean():.3f} |")
        cam, grid, e, g = exhaustive(scene, [2.0], w, h, lux=lux)
        lines.append(f"| {scene} | NEWG exhaustive optimum at t = 2 s | {g:.0f} | - | "
                     f"{e / 1e3:.2f} | {frame_mean(cam.capture(e, g, t_s=2.0)):.3f} |")
    return lines


def office(w, h, frames=150):
    lines = ["", "## Office (bright window): saturated pixels (>= 250 / 255)", "",
             "| controller | saturated % (last 50 frames) | mean intensity | median exposure ms | "
             "median gain dB |", "|---|---:|---:|---:|---:|"]
    for c in ("GT", "T", "AE", "shim2014", "zhang2017"):
        r = run_controller("office", c, frames=frames, width=w, height=h, score=False)
        lines.append(f"| {c} | {100 * r.saturated[-50:].mean():.1f} | "
                     f"{r.mean_intensity[-50:].mean():.3f} | "
                     f"{np.median(r.exposure_us[-50:]) / 1e3:.2f} | {np.median(r.gain_db[-50:]):.1f} |")
    cam, grid, e, g = exhaustive("office", [2.0, 2.2, 2.4], w, h)
    f = cam.capture(e, g, t_s=2.0)
    lines.append(f"| NEWG exhaustive optimum ({e / 1e3:.1f} ms, {g:.0f} dB) | "
                 f"{100 * np.mean(to_uint8(f.image) >= 250):.1f} | {frame_mean(f):.3f} | "
                 f"{e / 1e3:.2f} | {g:.0f} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "controllers_behaviour.md"))
    a = ap.parse_args(argv)
    w, h = a.size
    lines = ["# Issue 6 behaviour numbers (simulated camera, noise seed 0 unless a table "
             "says otherwise)", "",
             f"Machine: {machine()}", "",
             f"Reproduce: `python bench/controllers.py --size {w} {h}`; controllers with their "
             "default options (GT and T fit the response online), each on its own camera.", ""]
    lines += corridor(w, h) + bright(w, h) + office(w, h)
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
