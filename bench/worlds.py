"""Moving worlds: frame time, stereo pair time, and ORB features per frame.

Run:  nice python bench/worlds.py [--threads 1|2]
      (writes bench/results/worlds.md; with 2 threads worlds_2threads.md: the world cameras
      built with ``threads=2``, a stereo pair's eyes or a frame's two halves on two threads,
      and OpenCV on two, as ``gcac run`` renders on a two-core machine; the hall reference
      always on one)

1. Speed: SimulatedCamera.grab() at 640x480, motion blur and noise on, on every world
   scenario at 10 ms / 6 dB and at 20 ms / 12 dB (twice the blur), alone and as a stereo
   pair (``stereo_baseline_m=0.12``), and the "hall" panorama in the same run as the
   reference (medians and best-of of interleaved rounds); and the stages of one world grab
   (coordinate kernel, lookups, blur, sensor; best of 30) on four of them. The hall grab runs
   on the NumPy / OpenCV paths (``GCAC_NO_NUMBA``, noise from ``cv2.randn``): the work
   whose idle time is :data:`PANORAMA_IDLE_MS`, whatever the kernels become.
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
from _common import machine, one_thread  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: The hall panorama's grab at 640x480, ms (median), at the host's fastest state: the
#: reference the projections scale. Its code is the same in every run (the NumPy / OpenCV
#: paths), yet the committed runs of this bench measured its median at 2.2-5.7 ms with the
#: machine idle (`git log -p bench/results/worlds.md`): the host's own speed varies.
PANORAMA_IDLE_MS = 2.4
#: One-minute load average, read as the bench begins (its own work raises it), below which
#: the machine counts as idle and the targets are judged on the measured medians themselves.
IDLE_LOAD = 1.0
SPEED_WORLDS = ("steady-walk", "night-walk", "night-street", "tunnel-drive")
#: The reference camera's row: the hall panorama (a rotating camera).
REFERENCE = "hall (panorama)"
#: The settings every world is timed at: (exposure_us, gain_db).
SPEED_SETTINGS = ((10_000.0, 6.0), (20_000.0, 12.0))


def _load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()




def _timed(fn, repeat: int):
    """Median and minimum wall time of ``fn()`` over ``repeat`` calls, seconds."""
    import time
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    times.sort()
    return times[len(times) // 2], times[0]


def _reference(fn):
    """``fn`` on the NumPy / OpenCV paths (``GCAC_NO_NUMBA``) and OpenCV on one thread: the
    hall panorama's grab as it was when its idle time (:data:`PANORAMA_IDLE_MS`) was
    measured, so the reference stays the same work while the world kernels and threads
    change."""
    import cv2

    def run():
        os.environ["GCAC_NO_NUMBA"] = "1"
        threads = cv2.getNumThreads()
        cv2.setNumThreads(1)
        try:
            return fn()
        finally:
            os.environ.pop("GCAC_NO_NUMBA", None)
            cv2.setNumThreads(threads)
    return run


def speed(rounds: int = 5, repeat: int = 12, threads: int = 1):
    """Per camera (``"<world> <ms> ms"``, ``"... stereo pair"``, the hall panorama at
    10 ms): median grab ms (median of the rounds' medians), best grab ms (the minimum over
    all grabs: the least disturbed by other jobs), blur at the centre px."""
    import numpy as np
    import gcac.scenes as scenes
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.types import Command
    cams = {REFERENCE: (SimulatedCamera("hall", width=640, height=480,
                                                noise_backend="opencv"), SPEED_SETTINGS[0])}
    for name in sorted(scenes.SCENARIOS):
        for setting in SPEED_SETTINGS:
            key = f"{name} {setting[0] / 1e3:.0f} ms"
            cams[key] = (SimulatedCamera(name, width=640, height=480, threads=threads), setting)
            cams[key + " stereo pair"] = (SimulatedCamera(name, width=640, height=480,
                                                          stereo_baseline_m=0.12,
                                                          threads=threads), setting)
    med = {k: [] for k in cams}
    best = {k: [] for k in cams}
    for cam, setting in cams.values():
        cam.set(Command(*setting))
        for _ in range(3):
            cam.grab()
    for _ in range(rounds):
        for key, (cam, _) in cams.items():
            m, b = _timed(_reference(cam.grab) if key == REFERENCE else cam.grab, repeat)
            med[key].append(m)
            best[key].append(b)
    blur = {k: float(np.hypot(*c.grab().meta["blur_px"])) for k, (c, _) in cams.items()}
    return ({k: float(np.median(v)) * 1e3 for k, v in med.items()},
            {k: float(np.min(v)) * 1e3 for k, v in best.items()}, blur)


def stages(name: str, rounds: int = 30):
    """Best-of-``rounds`` ms of each stage of one world grab at t = 1 s (interleaved with the
    hall panorama's whole grab): coordinate kernel, texture and cube-map lookups, radiance,
    blur, sensor. A short stage often runs between two preemptions by the other jobs, a
    whole 10-20 ms grab rarely: the sum of the stages' best times estimates the undisturbed
    frame better than the best whole grab."""
    import numpy as np
    from gcac._accel import kernels
    from gcac.cameras.simulated import SimulatedCamera, _blur_along
    from gcac.types import Command
    pano = SimulatedCamera("hall", width=640, height=480, noise_backend="opencv")
    cam = SimulatedCamera(name, width=640, height=480)
    for c in (pano, cam):
        c.set(Command(10_000.0, 6.0))
        c.grab()
    ren, fast, t0, exp_s = cam._world, kernels("gcac.scenes._world_numba"), 1.0, 0.01
    poses = [np.ascontiguousarray(cam.scene.pose(t)) for t in (t0 + exp_s / 2, t0, t0 + exp_s)]
    rad, _, flow = ren.render(poses[0], (1.0, 0.5), flow_poses=poses[1:], coarse_flow=True)
    (mx, my, tx0, ty0, tx1, ty1, blend, *_), coarse, textured = ren._buffers()
    from gcac._accel import numba_parallel
    coordinates = fast.coordinates_parallel if numba_parallel() else fast.coordinates
    k = ren.K
    work: dict = {}   # the blur's work arrays, kept as a camera keeps them

    def coords():
        coordinates(poses[0], k[0, 0], k[0, 2], k[1, 2], ren.mode, ren.lo, ren.hi,
                         ren.ground_y, ren.dome_r, ren.cube_n, ren.tile_rows, ren.mip_rows,
                         ren.tile_px, float(ren.world.tile_m), poses[1], poses[2], True, False,
                         mx, my, tx0, ty0, tx1, ty1, blend, ren._empty, coarse, textured)
    coords()
    fns = {"hall panorama, whole grab": _reference(pano.grab),
           "coordinate kernel (numba, with image motion)": coords,
           "two texture mip lookups (cv2.remap, rows with a textured surface)":
               lambda: ren._textures(0, ren.height),
           "cube-map lookups (cv2.remap; two map layers in one)":
               lambda: ren._cube_lookups(0, ren.height),
           "radiance from the lookups (numba)": lambda: ren._combine(fast, rad.copy(),
                                                                      (1.0, 0.5), 0, ren.height),
           "motion blur (image motion upsampling included)":
               lambda: _blur_along(rad.copy(), flow, work),
           "sensor (N(0, 1) draw, electrons, noise, ADC, LUT)":
               lambda: cam._expose(rad.copy(), exp_s, 6.0),
           "whole grab": cam.grab}
    times = {key: [] for key in fns}
    for _ in range(rounds):
        for key, fn in fns.items():
            times[key].append(_timed(fn, 1)[1])
    out = {key: min(v) * 1e3 for key, v in times.items()}
    out["blur px (longest)"] = float(np.sqrt(np.max(flow[0] ** 2 + flow[1] ** 2)))
    return out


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


def verdict(times: dict, ref: float, threads: int, idle: bool, est: dict) -> list[str]:
    """The verdict's lines: the frames' and pairs' medians, their ratios to the hall frame of
    the same run, and the targets (6 ms a frame, 12 ms a pair) judged on this run's
    milliseconds, then projected to the host's fastest state (each camera's ratio to the
    hall frame times :data:`PANORAMA_IDLE_MS`: the host is shared and its own speed
    varies)."""
    mono = [k for k in times if "stereo" not in k and k != REFERENCE]
    pairs = [k for k in times if "stereo" in k]
    raw = [e[2] for e in est.values()]
    summed = (f"; the stages of four worlds on one thread add up to {min(raw):.1f}-"
              f"{max(raw):.1f} ms" if raw else "")
    slowest = max(mono, key=times.get), max(pairs, key=times.get)

    def judged(ms_frame, ms_pair):
        ok = sum(m <= 6 for m in ms_frame), sum(m <= 12 for m in ms_pair)
        words = " / ".join("met" if n == len(v) else "NOT met"
                           for n, v in zip(ok, (ms_frame, ms_pair)))
        return (f"{min(ms_frame):.1f}-{max(ms_frame):.1f} ms a frame, {min(ms_pair):.1f}-"
                f"{max(ms_pair):.1f} ms a pair: {words} ({ok[0]} of {len(ms_frame)} frames "
                f"within 6 ms, {ok[1]} of {len(ms_pair)} pairs within 12 ms)")
    here = judged([times[k] for k in mono], [times[k] for k in pairs])
    fast = judged([times[k] / ref * PANORAMA_IDLE_MS for k in mono],
                  [times[k] / ref * PANORAMA_IDLE_MS for k in pairs])
    ratio = [times[k] / ref for k in mono], [times[k] / ref for k in pairs]
    state = (f"load < {IDLE_LOAD} when the bench began" if idle
             else f"load >= {IDLE_LOAD} when the bench began: shared")
    return [f"Over {len(mono)} world cameras ({len(mono) // len(SPEED_SETTINGS)} scenarios x "
            f"{len(SPEED_SETTINGS)} settings), `SimulatedCamera(threads={threads})`: frames "
            f"{min(ratio[0]):.2f}-{max(ratio[0]):.2f}x the hall panorama's frame of the same "
            f"run (slowest: {slowest[0]}), stereo pairs {min(ratio[1]):.2f}-"
            f"{max(ratio[1]):.2f}x (slowest: {slowest[1]}){summed}.", "",
            f"- Judged in this run's milliseconds (the hall frame {ref:.2f} ms, "
            f"{ref / PANORAMA_IDLE_MS:.1f}x its time at the host's fastest; {state}): {here}.",
            f"- Projected to the host's fastest state (the hall frame's median {PANORAMA_IDLE_MS} "
            f"ms there; the committed runs of this bench measured it at 2.2-5.7 ms, `git log -p "
            f"bench/results/worlds.md`; each camera's ratio to it in this run times that): "
            f"{fast}."]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1, choices=(1, 2),
                   help="the world cameras' threads for the speed part (default 1: "
                        "SimulatedCamera(threads=1), OpenCV on one thread; 2: threads=2 and "
                        "OpenCV on two, as gcac run renders on a two-core machine); BLAS and "
                        "numba on one thread each, the hall reference on one")
    p.add_argument("--no-orb", action="store_true",
                   help="skip the ORB feature counts (speed only)")
    args = p.parse_args()
    one_thread()
    if args.threads == 2:
        import cv2
        cv2.setNumThreads(2)
    import gcac.scenes as scenes
    load_before, idle = _load(), os.getloadavg()[0] < IDLE_LOAD   # before the bench's own
    times, best, blur = speed(threads=args.threads)
    parts = {name: stages(name) for name in SPEED_WORLDS} if args.threads == 1 else {}
    load_after = _load()
    counts = orb_counts(sorted(scenes.SCENARIOS)) if not args.no_orb else []
    ref, ref_best = times[REFERENCE], best[REFERENCE]
    texture = (", and how much detail (ORB features) do the worlds' frames hold against the "
               "panorama-only rendering of the same maps" if counts else "")
    lines = ["# Moving worlds: speed" + (" and texture" if counts else "")
             + (f" on {args.threads} threads" if args.threads > 1 else ""), "",
             "Question: how long does a 640x480 world frame (motion blur and noise included) and "
             f"a stereo pair take{texture}?", "",
             f"Command: `nice python bench/worlds.py --threads {args.threads}`", "",
             f"Machine: {machine()}; shared by other jobs: load before `{load_before}`, "
             f"after `{load_after}`.", "",
             f"## Frame time, 640x480, blur and noise on, 10 ms / 6 dB and 20 ms / 12 dB "
             f"({args.threads} thread(s); 5 interleaved rounds of 12 grabs)", "",
             "Median: the median of the rounds' medians; best: the fastest grab of all 60 "
             "(12 grabs of one camera in a row: warm caches; on a shared machine a long grab "
             "is preempted more often than a short one, so the best is optimistic and the "
             f"verdict judges the medians; the hall panorama takes {PANORAMA_IDLE_MS} ms at "
             "the host's fastest).", "",
             "| camera | median ms | x hall | best ms | best x hall | "
             "blur at the centre (px) |",
             "|---|---|---|---|---|---|"]
    for key, ms in times.items():
        lines.append(f"| {key} | {ms:.2f} | {ms / ref:.2f} | {best[key]:.2f} | "
                     f"{best[key] / ref_best:.2f} | {blur[key]:.1f} |")
    est = {}
    if parts:   # one thread: the stages of one grab
        lines += ["", "## Stages of one grab at t = 1 s (best of 30 interleaved calls, ms)", "",
                  "The hall panorama's whole grab is the reference (a short task: its best time "
                  "over all 120 calls is near the undisturbed one); a world frame is estimated as "
                  "the sum of its stages, a stereo pair as twice that (the right camera repeats "
                  "every stage).", "",
                  "| stage | " + " | ".join(SPEED_WORLDS) + " |",
                  "|---|" + "---|" * len(SPEED_WORLDS)]
        keys = [k for k in parts[SPEED_WORLDS[0]] if k not in ("blur px (longest)",)]
        for key in keys:
            lines.append(f"| {key} | " + " | ".join(f"{parts[n][key]:.2f}" for n in SPEED_WORLDS)
                         + " |")
        lines.append("| longest blur in the frame (px) | "
                     + " | ".join(f"{parts[n]['blur px (longest)']:.1f}" for n in SPEED_WORLDS) + " |")
        hall = min(parts[n]["hall panorama, whole grab"] for n in SPEED_WORLDS)   # best of 120
        for n in SPEED_WORLDS:
            frame = sum(v for k, v in parts[n].items()
                        if k not in ("hall panorama, whole grab", "whole grab", "blur px (longest)"))
            est[n] = (frame / hall, frame / hall * PANORAMA_IDLE_MS, frame)
        lines.append(f"| sum of the stages, ms (the hall grab's best: {hall:.2f} ms) | "
                     + " | ".join(f"{est[n][2]:.1f}" for n in SPEED_WORLDS) + " |")
        lines.append("| **sum of the stages / hall grab** | "
                     + " | ".join(f"**{est[n][0]:.2f}**" for n in SPEED_WORLDS) + " |")
        lines.append(f"| **idle estimate, frame (x {PANORAMA_IDLE_MS} ms)** | "
                     + " | ".join(f"**{est[n][1]:.1f}**" for n in SPEED_WORLDS) + " |")
        lines.append("| **idle estimate, stereo pair** | "
                     + " | ".join(f"**{2 * est[n][1]:.1f}**" for n in SPEED_WORLDS) + " |")
    if counts:
        lines += ["", "## ORB features per frame (nfeatures 5000; median, min over 12 noise-free "
                  "frames along the path, median pixel at 40 % of full scale)", "",
                  "| scenario | map | panorama | world, map only | world (with albedo) |",
                  "|---|---|---|---|---|"]
        for name, shape, med, low in counts:
            cells = " | ".join(f"{med[k]:.0f} (min {low[k]})"
                               for k in ("panorama", "world, map only", "world"))
            lines.append(f"| {name} | {shape[1]}x{shape[0]} | {cells} |")
    if counts:
        gain = [r[2]["world"] / max(r[2]["panorama"], 1) for r in counts]
        lines += ["", f"The albedo photographs give {min(gain):.1f}-{max(gain):.1f}x the ORB "
                  "features of the panorama rendering (median over the scenarios "
                  f"{sorted(gain)[len(gain) // 2]:.1f}x)."]
    lines += ["", "## Verdict", ""] + verdict(times, ref, args.threads, idle, est) + [""]
    out = RESULTS / ("worlds.md" if args.threads == 1 else "worlds_2threads.md")
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
