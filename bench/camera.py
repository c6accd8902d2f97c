"""Simulated-camera speed, lux calibration, and BorealHDR emulation error.

Run:  python bench/camera.py        (writes bench/results/camera.md)

1. Frame time of SimulatedCamera.grab() at 640x480 for every scene (median of repeats,
   one thread), procedural and real-map panoramas (a rotating pinhole, remap) in the same
   run, and the noise draw alone: the numba counter-based generator (the default in
   worlds) vs cv2.randn (the default here) vs numpy standard_normal(out=).
2. Exposure at 0 dB that puts the office view's median at 40 % of full scale for the
   paper's lux levels (photometric constant in gcac.scenes._scene).
3. BorealHDR: every bracket rendered from its neighbour one stop shorter / longer in the
   same cycle through pcalib (MAE in 12-bit DN over pixels not saturated in the target
   and not unknown), vs. naive linear scaling.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, machine, median_time_s, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac.cameras.simulated import SimulatedCamera  # noqa: E402
from gcac.scenes import REAL_SCENES, SCENARIOS, get as get_scene, names  # noqa: E402
from gcac.synthesis import SATURATION  # noqa: E402
from gcac.types import Command  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "camera.md"
PAPER = {10: (19.5, 9), 50: (12.5, 0), 80: (5.5, 0), 100: (5.0, 0), 320: (7.0, 1),
         400: (2.0, 4), 1000: (1.5, 1)}


def frame_times():
    """Rows (scene, kind, numba ms, cv2 ms, numpy ms) of the noise backends, every scene in
    one run."""
    order = ([n for n in names() if n != "memorial" and n not in REAL_SCENES
              and n not in SCENARIOS] + ["memorial"]
             + list(REAL_SCENES))
    rows = []
    for name in order:
        try:
            scene = get_scene(name)
        except (ValueError, OSError) as exc:
            rows.append((name, "-", f"skipped: {exc}", "", ""))
            continue
        kind = "panorama" if scene.projection == "equirect" else "flat"
        if scene.emission is not None and kind == "panorama":
            kind = "panorama, 2 maps"
        times = []
        for backend in ("numba", "opencv", "numpy"):
            cam = SimulatedCamera(scene, width=640, height=480, noise_backend=backend)
            cam.set(Command(10_000.0, 6.0))
            times.append(median_time_s(cam.grab, repeat=60, warmup=5))
        rows.append((name, kind) + tuple(f"{t * 1e3:.2f}" for t in times))
    return rows


def noise_times():
    import cv2
    buf = np.empty((480, 640), np.float32)
    rng = np.random.Generator(np.random.PCG64(0))

    def ocv():
        cv2.setRNGSeed(1)
        cv2.randn(buf, 0.0, 1.0)
    from gcac._accel import kernels
    fast = kernels("gcac.cameras._simulated_numba")
    nb = (median_time_s(lambda: fast.normal(np.uint64(1), buf), repeat=60) * 1e3
          if fast is not None else float("nan"))
    return (nb, median_time_s(ocv, repeat=60) * 1e3,
            median_time_s(lambda: rng.standard_normal(dtype=np.float32, out=buf), repeat=60) * 1e3)


def lux_table():
    rows = []
    for lux, (t_ms, g_db) in PAPER.items():
        cam = SimulatedCamera("static", lux=lux, width=320, height=240, latency_frames=0,
                              motion_blur=False)
        cam.set(Command(1_000.0, 0.0))
        med = np.median(cam.radiance(0.0, 1e-3)[0])
        # linear sensor: median DN fraction scales with exposure
        from gcac.scenes import PHOTONS_PER_LUX_S
        e_per_s = med * lux * PHOTONS_PER_LUX_S * cam.sensor.quantum_efficiency
        t_us = 0.4 * cam.sensor.full_well_e / e_per_s * 1e6
        rows.append((lux, f"{t_us / 1e3:.1f}", f"{t_ms} ms / {g_db} dB"))
    return rows


def boreal_errors():
    folder = DATA / "borealhdr"
    if not folder.exists():
        return None
    from gcac.cameras.bracketed import BracketedCamera
    cam = BracketedCamera.from_borealhdr(folder)
    out = {"up": [], "down": [], "lin_up": []}
    for i, step in enumerate(cam.steps):
        for b in step:
            for factor, key in ((0.5, "up"), (2.0, "down")):
                nb = b.exposure_us * factor
                if not any(x.exposure_us == nb for x in step):
                    continue
                excl = tuple(x.exposure_us for x in step if x.exposure_us != nb)
                img, unknown, src = cam.render(i, b.exposure_us, exclude=excl)
                real = b.image.astype(float)
                ok = real < SATURATION * 4095
                if unknown is not None:
                    ok &= ~unknown
                out[key].append(np.abs(img.astype(float) - real)[ok].mean())
                if key == "up":
                    lin = np.minimum(src.image.astype(float) / factor, 4095)
                    out["lin_up"].append(np.abs(lin - real)[ok].mean())
    return {k: (float(np.mean(v)), float(np.min(v)), float(np.max(v)), len(v))
            for k, v in out.items()}


def main() -> None:
    lines = ["# Simulated camera and bracketed emulation", "",
             f"Machine: {machine()}", "", "Reproduce: `python bench/camera.py`", ""]
    nb, ocv, npy = noise_times()
    import subprocess
    rows = frame_times()
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines += ["## Frame time, 640x480, 10 ms / 6 dB, one thread (median of 60)", "",
              f"Load when measured: `{load}` (2 cores shared; compare rows of one run).", "",
              "| scene | map | grab() ms (numba noise) | grab() ms (cv2.randn noise, default) "
              "| grab() ms (numpy noise) |",
              "|---|---|---|---|---|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    flat = [float(r[3]) for r in rows if r[1] == "flat" and r[0] != "flat"]
    pano = [float(r[3]) for r in rows if r[1].startswith("panorama")]
    if flat and pano:
        lines += ["", f"Panorama frames: median {np.median(pano):.2f} ms (max {max(pano):.2f}) "
                  f"against {np.median(flat):.2f} ms for the procedural (flat) scenes in this "
                  f"run: x{np.median(pano) / np.median(flat):.2f}."]
    lines += ["", f"Noise draw alone (307,200 N(0,1) float32): numba counter-based {nb:.2f} ms, "
              f"cv2.randn {ocv:.2f} ms, numpy Generator.standard_normal(out=) {npy:.2f} ms.",
              "",
              "## Lux calibration (office view, `static` scene)", "",
              "Exposure at 0 dB that puts the view's median at 40 % of full scale, vs. the "
              "paper's NEWG optimum at that lux (their scenes differ per lux level).", "",
              "| lux | t for median 0.4 (ms) | paper NEWG optimum |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in lux_table()]
    err = boreal_errors()
    lines += ["", "## BorealHDR: a bracket rendered from its neighbour (pcalib, LUT)", ""]
    if err is None:
        lines.append("skipped: ../shared/data/borealhdr absent")
    else:
        lines += ["MAE in 12-bit DN over pixels not saturated in the target and not unknown; "
                  "the camera walks, so the ~45 ms between brackets adds motion error.", "",
                  "| source | mean MAE | min | max | pairs |", "|---|---|---|---|---|"]
        names_ = {"up": "one stop shorter (k = 2)", "down": "one stop longer (k = 0.5)",
                  "lin_up": "one stop shorter, naive linear x2"}
        lines += [f"| {names_[k]} | {m:.1f} | {lo:.1f} | {hi:.1f} | {n} |"
                  for k, (m, lo, hi, n) in err.items()]
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
