"""World frames on the machine's two cores: which way of using the second one is fastest.

Run:  nice python bench/world_threads.py   (writes bench/results/world_threads.md)

Five ways to render the same world frames (the images are identical in all of them), timed
in one process, interleaved round by round on four worlds (the sun-glare turn and its 4k
map, the window turn, the cellar walk, the dusk drive) at 20 ms / 12 dB, alone and as a
stereo pair (0.12 m), 640x480, against the hall panorama's frame on one thread:

- one thread: OpenCV on one thread, ``SimulatedCamera(threads=1)``;
- OpenCV's threads: OpenCV on two threads (its default here), ``threads=1``;
- OpenCV's and numba's threads: that and the kernels' numba-parallel variants
  (``GCAC_NUMBA_PARALLEL``, ``NUMBA_NUM_THREADS=2``, numba's OpenMP layer);
- the camera's two threads: OpenCV on one thread, ``threads=2`` (a pair's right eye, or a
  frame's bottom half, on a second thread);
- both: OpenCV on two threads and ``threads=2``.

Medians of 5 rounds of 10 grabs (the median of the rounds' medians), ms.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "2")
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402
from worlds import REFERENCE, _load, _reference, _timed  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
WORLDS = ("sun-glare", "window-turn", "cellar-walk", "dusk-drive")
SETTING = (20_000.0, 12.0)
#: Label -> (OpenCV threads, numba-parallel kernels, SimulatedCamera threads).
CONFIGS = {"one thread": (1, False, 1),
           "OpenCV's threads": (2, False, 1),
           "OpenCV's and numba's threads": (2, True, 1),
           "the camera's two threads": (1, False, 2),
           "both": (2, False, 2)}


def run(rounds: int = 5, repeat: int = 10):
    """Median grab ms per (config, camera) and of the hall reference."""
    import cv2
    import numpy as np
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.types import Command
    hall = SimulatedCamera("hall", width=640, height=480, noise_backend="opencv")
    cams = {}
    for name in WORLDS:
        for stereo in (None, 0.12):
            label = name + (" stereo pair" if stereo else "")
            for threads in (1, 2):
                cams[label, threads] = SimulatedCamera(name, width=640, height=480,
                                                       stereo_baseline_m=stereo,
                                                       threads=threads)
    for cam in (hall, *cams.values()):
        cam.set(Command(*SETTING))
        for _ in range(3):
            cam.grab()
    times: dict = {}

    def timed(key, fn):
        times.setdefault(key, []).append(_timed(fn, repeat)[0])

    for _ in range(rounds):
        timed(REFERENCE, _reference(hall.grab))   # on one OpenCV thread
        for config, (cv_threads, parallel, threads) in CONFIGS.items():
            cv2.setNumThreads(cv_threads)
            if parallel:
                os.environ["GCAC_NUMBA_PARALLEL"] = "1"
            try:
                for (label, n), cam in cams.items():
                    if n == threads:
                        timed((config, label), cam.grab)
            finally:
                os.environ.pop("GCAC_NUMBA_PARALLEL", None)
    return {k: float(np.median(v)) * 1e3 for k, v in times.items()}


def main() -> int:
    load_before = _load()
    ms = run()
    load_after = _load()
    ref = ms[REFERENCE]
    labels = [w + s for w in WORLDS for s in ("", " stereo pair")]
    lines = ["# World frames on two cores: OpenCV's, numba's or the camera's threads", "",
             "Question: which use of the second core renders a world frame and a stereo pair "
             "fastest?", "", "Command: `nice python bench/world_threads.py`", "",
             f"Machine: {machine()}; load before `{load_before}`, after `{load_after}`.", "",
             f"Median grab ms at {SETTING[0] / 1e3:.0f} ms / {SETTING[1]:.0f} dB, 640x480 (5 "
             "interleaved rounds of 10 grabs; the images are the same in every column); in "
             f"brackets, x the hall panorama's frame on one thread ({ref:.2f} ms in this run).",
             "", "| camera | " + " | ".join(CONFIGS) + " |", "|---|" + "---|" * len(CONFIGS)]
    for label in labels:
        lines.append(f"| {label} | " + " | ".join(
            f"{ms[c, label]:.2f} ({ms[c, label] / ref:.2f})" for c in CONFIGS) + " |")
    best = {label: min(CONFIGS, key=lambda c: ms[c, label]) for label in labels}
    one = "one thread"
    lines += ["", "Fastest per camera: " + "; ".join(
        f"{label}: {best[label]} ({ms[one, label] / ms[best[label], label]:.2f}x faster than "
        f"one thread)" for label in labels) + ".", ""]
    out = RESULTS / "world_threads.md"
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
