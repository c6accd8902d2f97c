"""Helpers for the benchmark scripts: median timing, machine description, data path."""
from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def one_thread() -> None:
    """Pin BLAS / OpenCV to one thread (call before heavy imports where possible)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:
        import cv2
        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover
        pass


def median_time_s(fn, *, repeat: int = 50, warmup: int = 3, inner: int = 1) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeat`` runs (each of ``inner`` calls)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t0) / inner)
    return statistics.median(times)


def code_commit() -> str:
    """The commit the figures' code ran at (short hash of the checkout holding this file),
    with "+ uncommitted changes" when ``src/`` differs from it; "unknown" outside git."""
    import subprocess
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "src"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (" + uncommitted changes" if dirty else "")


def machine() -> str:
    """One line naming the machine the figures were measured on (CPU, cores, Python, OpenCV)."""
    from gcac.evaluate.bench import _machine
    return _machine()
