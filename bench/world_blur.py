"""World motion blur: per-band tap counts against the whole frame's, in fidelity and time.

Run:  nice python bench/world_blur.py   (writes bench/results/world_blur.md)

The blur of a world frame (``gcac.cameras.simulated._blur_along``) picks its doubling tap
count per band of 32 rows from the band's longest motion (a band moving less than
``MIN_BLUR_PX``, 1 px, is left as rendered); with one band the size of the frame it is the
whole frame's count. Those, the bands left as rendered up to 2 px, and no blur at all, are
compared with the mean of 32 noise-free renders at poses spread over the exposure (the blur
the doubling approximates), on six worlds (walks, a drive, two turns) at three instants,
10 ms exposures, 640x480; mean absolute error as a fraction of the reference's
99th-percentile radiance, and the blur's time (best of 15 interleaved calls, ms).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread

RESULTS = Path(__file__).resolve().parent / "results"
WORLDS = ("steady-walk", "night-walk", "night-street", "tunnel-drive", "window-turn",
          "sun-glare")
TIMES_S = (0.7, 1.9, 3.1)
EXPOSURE_S = 0.01
SUBFRAMES = 32


def _load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()


def measure(name: str):
    """Per instant: (longest motion px, errors of banded / banded from 2 px / whole-frame /
    no blur, best ms of banded / banded from 2 px / whole-frame)."""
    import numpy as np

    import gcac.cameras.simulated as sim
    from gcac.cameras.simulated import SimulatedCamera

    def blur(rad, coarse, min_px=sim.MIN_BLUR_PX, **kw):
        keep, sim.MIN_BLUR_PX = sim.MIN_BLUR_PX, min_px
        try:
            return sim._blur_along(rad, coarse, **kw)
        finally:
            sim.MIN_BLUR_PX = keep
    cam = SimulatedCamera(name, width=640, height=480, noise=False)
    ren, h = cam._world, cam.height
    rows = []
    for t0 in TIMES_S:
        poses = [cam.scene.pose(t) for t in (t0 + EXPOSURE_S / 2, t0, t0 + EXPOSURE_S)]
        weights = cam._factors(t0, EXPOSURE_S)
        rad, _, coarse = ren.render(poses[0], weights, flow_poses=poses[1:], coarse_flow=True)
        truth = np.mean([ren.render(cam.scene.pose(t0 + EXPOSURE_S * (j + 0.5) / SUBFRAMES),
                                    weights)[0] for j in range(SUBFRAMES)], axis=0)
        scale = float(np.percentile(truth, 99))
        variants = {"banded": {}, "from 2 px": {"min_px": 2.0}, "whole": {"band_px": h}}
        errs = [float(np.mean(np.abs(blur(rad.copy(), coarse, **kw) - truth))) / scale
                for kw in variants.values()]
        errs.append(float(np.mean(np.abs(rad - truth))) / scale)
        best = {k: float("inf") for k in variants}
        for _ in range(15):
            for key, kw in variants.items():
                copy = rad.copy()
                start = time.perf_counter()
                blur(copy, coarse, **kw)
                best[key] = min(best[key], time.perf_counter() - start)
        length = float(np.sqrt(np.max(coarse[0] ** 2 + coarse[1] ** 2)))
        rows.append((t0, length, errs, [best[k] * 1e3 for k in variants]))
    return rows


def main() -> int:
    one_thread()
    load_before = _load()
    results = {name: measure(name) for name in WORLDS}
    load_after = _load()
    lines = ["# World motion blur: tap counts per band of rows or per frame", "",
             ("Question: how close is a world frame's blur, with its doubling tap count chosen "
             "per band of 32 rows (a band moving under 1 px left as rendered; or under 2 px) or "
             "for the whole frame, to the mean of 32 renders over the exposure, and how long "
             "does it take?"), "",
             "Command: `nice python bench/world_blur.py`", "",
             (f"Machine: {machine()}; shared by other jobs: load before `{load_before}`, after "
             f"`{load_after}`."), "",
             (f"640x480, {EXPOSURE_S * 1e3:.0f} ms exposures, noise-free radiance. Error: mean "
             "absolute difference from the mean of 32 renders at poses spread over the "
             "exposure, as a fraction of its 99th-percentile radiance. Time: best of 15 "
             "interleaved calls, ms, image motion upsampling included."), "",
             ("| world | t (s) | longest motion (px) | error, banded (from 1 px) | error, "
              "banded from 2 px | error, whole frame | error, no blur | ms, banded | ms, from "
              "2 px | ms, whole frame |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    closer = closer_2px = 0
    for name, rows in results.items():
        for t0, length, errs, ms in rows:
            closer += errs[0] <= errs[2]
            closer_2px += errs[1] <= errs[0]
            lines.append(f"| {name} | {t0:.1f} | {length:.1f} | "
                         + " | ".join(f"{e:.5f}" for e in errs) + " | "
                         + " | ".join(f"{m:.2f}" for m in ms) + " |")
    n = sum(len(r) for r in results.values())
    ratio = [r[3][0] / r[3][2] for rows in results.values() for r in rows if r[3][2] > 0.2]
    ratio_2px = [r[3][1] / r[3][0] for rows in results.values() for r in rows if r[3][0] > 0.2]
    lines += ["", (f"Verdict: the banded blur (bands under 1 px as rendered) is at least as close "
              f"to the exposure's mean as the whole frame's in {closer} of {n} frames and takes "
              f"{min(ratio):.2f}-{max(ratio):.2f}x its time where that takes over 0.2 ms. "
              f"Leaving bands under 2 px as rendered is as close or closer in {closer_2px} of "
              f"{n} (the doubling's bilinear resamplings smooth more than such a motion) at "
              f"{min(ratio_2px):.2f}-{max(ratio_2px):.2f}x the time, but it made one noise-free "
              "pair of the dusk drive fail falsely under the judge (bench/results/judge.md), "
              "so the threshold stays at 1 px."), ""]
    out = RESULTS / "world_blur.md"
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
