"""Moving worlds: frame time, stereo pair time, and ORB features per frame.

Run:  nice python bench/worlds.py [--threads 1|2]
      (writes bench/results/worlds.md; with 2 threads worlds_2threads.md)

1. Speed: SimulatedCamera.grab() at 640x480, 10 ms / 6 dB, motion blur and noise on, on
   world scenarios (a room, a ground under a dome, a world with an emitter layer), a
   stereo pair (``stereo_baseline_m=0.12``), and the "hall" panorama in the same run as
   the reference (medians of interleaved rounds).
2. Texture: ORB features (nfeatures 5000, OpenCV defaults otherwise) per frame on 12
   noise-free frames along each scenario's path, exposed so the median pixel sits at 40 %
   of full scale, against the same views rendered from the map alone: as a panorama
   (rotation only, from the capture point, the look of today's real-map scenes) and as the
   world without the albedo photographs.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median_time_s, one_thread  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SPEED_WORLDS = ("steady-walk", "night-walk", "night-street", "tunnel-drive")


def _load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def speed(rounds: int = 5, repeat: int = 12):
    import numpy as np
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.types import Command
    cams = {"hall (panorama)": SimulatedCamera("hall", width=640, height=480)}
    for name in SPEED_WORLDS:
        cams[name] = SimulatedCamera(name, width=640, height=480)
        cams[name + " stereo pair"] = SimulatedCamera(name, width=640, height=480,
                                                      stereo_baseline_m=0.12)
    times = {k: [] for k in cams}
    for cam in cams.values():
        cam.set(Command(10_000.0, 6.0))
        for _ in range(3):
            cam.grab()
    for _ in range(rounds):
        for key, cam in cams.items():
            times[key].append(median_time_s(cam.grab, repeat=repeat, warmup=1))
    blur = {k: float(np.hypot(*cams[k].grab().meta["blur_px"])) for k in cams}
    return {k: float(np.median(v)) * 1e3 for k, v in times.items()}, blur


def _exposed(cam, t_s: float):
    """A noise-free frame at ``t_s`` with the median at 40 % of full scale (0 dB)."""
    from gcac.scenes import PHOTONS_PER_LUX_S
    import numpy as np
    rad, _ = cam.radiance(t_s - 0.0005, 0.001)
    med = max(float(np.median(rad)), 1e-6)
    s = cam.sensor
    e_target = 0.4 * s.white_dn / s.system_gain(0.0)
    exp_s = e_target / (med * cam.scene.lux * PHOTONS_PER_LUX_S * s.quantum_efficiency)
    exp_us = min(max(exp_s * 1e6, cam.bounds.exposure_us_min), cam.bounds.exposure_us_max)
    return cam.capture(exp_us, 0.0, t_s=t_s)


def _view(pose):
    """(yaw_deg, pitch_deg) of a camera-to-world pose, panorama conventions."""
    fwd = pose[:3, 2]
    return (math.degrees(math.atan2(fwd[0], fwd[2])),
            math.degrees(math.atan2(-fwd[1], math.hypot(fwd[0], fwd[2]))))


def orb_counts(names, frames: int = 12):
    import cv2
    import numpy as np
    import gcac.scenes as scenes
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.scenes import panorama
    from gcac.types import Bounds
    wide = Bounds(10.0, 1_000_000.0, 0.0, 24.0)
    orb = cv2.ORB_create(5000)
    rows = []
    for name in names:
        world = scenes.get(name)
        times = np.linspace(0.2, min(getattr(world.path, "period_s", 8.0), 8.0) - 0.2, frames)
        views = [_view(world.pose(float(t))) for t in times]
        pano_path = lambda t, _v=dict(zip(times, views)): (*_v[min(_v, key=lambda x: abs(x - t))],
                                                         world.hfov_deg)
        pano = scenes.Scene(name, world.radiance if world.emission is None
                            else world.radiance + world.emission, lux=world.lux,
                            path=pano_path, projection="equirect")
        cams = {"panorama": SimulatedCamera(pano, noise=False, motion_blur=False, bounds=wide),
                "world, map only": SimulatedCamera(world.replace(surfaces={}), noise=False,
                                                   motion_blur=False, bounds=wide),
                "world": SimulatedCamera(world, noise=False, motion_blur=False, bounds=wide)}
        counts = {k: [] for k in cams}
        for t, (yaw, pitch) in zip(times, views):
            assert np.allclose(panorama.rotation(yaw, pitch)[:, 2], world.pose(float(t))[:3, 2],
                               atol=1e-9)
            for key, cam in cams.items():
                counts[key].append(len(orb.detect(_exposed(cam, float(t)).image, None)))
        rows.append((name, world.shape, {k: float(np.median(v)) for k, v in counts.items()},
                     {k: int(np.min(v)) for k, v in counts.items()}))
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1, choices=(1, 2),
                   help="OpenCV threads for the speed part (default 1; the world kernels are serial)")
    args = p.parse_args()
    if args.threads == 1:
        one_thread()
    else:
        os.environ.setdefault("NUMBA_NUM_THREADS", "2")
    import gcac.scenes as scenes
    load_before = _load()
    times, blur = speed()
    load_after = _load()
    counts = orb_counts(sorted(scenes.SCENARIOS))
    ref = times["hall (panorama)"]
    lines = ["# Moving worlds: speed and texture", "",
             "Question: how long does a 640x480 world frame (motion blur and noise included) and "
             "a stereo pair take, and how much detail (ORB features) do the worlds' frames hold "
             "against the panorama-only rendering of the same maps?", "",
             f"Command: `nice python bench/worlds.py --threads {args.threads}`", "",
             f"Machine: {machine()}; shared by other jobs: load before `{load_before}`, "
             f"after `{load_after}`.", "",
             f"## Frame time, 640x480, 10 ms / 6 dB, blur and noise on ({args.threads} "
             "thread(s); medians of 5 interleaved rounds of 12 grabs)", "",
             "| camera | grab() ms | x hall panorama | blur at the centre (px) |",
             "|---|---|---|---|"]
    for key, ms in times.items():
        lines.append(f"| {key} | {ms:.2f} | {ms / ref:.2f} | {blur[key]:.1f} |")
    lines += ["", "## ORB features per frame (nfeatures 5000; median, min over 12 noise-free "
              "frames along the path, median pixel at 40 % of full scale)", "",
              "| scenario | map | panorama | world, map only | world (with albedo) |",
              "|---|---|---|---|---|"]
    for name, shape, med, low in counts:
        cells = " | ".join(f"{med[k]:.0f} (min {low[k]})" for k in ("panorama", "world, map only",
                                                                    "world"))
        lines.append(f"| {name} | {shape[1]}x{shape[0]} | {cells} |")
    gain = [r[2]["world"] / max(r[2]["panorama"], 1) for r in counts]
    lines += ["", f"Verdict: world frames take {min(v for k, v in times.items() if 'stereo' not in k and 'hall' not in k):.1f}-"
              f"{max(v for k, v in times.items() if 'stereo' not in k and 'hall' not in k):.1f} ms "
              f"(the hall panorama {ref:.1f} ms in the same run), stereo pairs "
              f"{min(v for k, v in times.items() if 'stereo' in k):.1f}-"
              f"{max(v for k, v in times.items() if 'stereo' in k):.1f} ms; the albedo "
              f"photographs give {min(gain):.1f}-{max(gain):.1f}x the ORB features of the "
              "panorama rendering (median over the scenarios "
              f"{sorted(gain)[len(gain) // 2]:.1f}x).", ""]
    out = RESULTS / ("worlds.md" if args.threads == 1 else "worlds_2threads.md")
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
