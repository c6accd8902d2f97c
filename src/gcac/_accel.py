"""Lazy loading of gcac's numba kernel modules (numba is a default dependency).

Every kernel module imports numba at its top, so nothing imports one eagerly: callers ask
:func:`kernels` for it on first use. ``None`` -- the caller's plain path (OpenCV /
NumPy) -- when ``GCAC_NO_NUMBA`` is set to anything but "" or "0" (checked on every call,
so tests and benchmarks can switch), when numba is not installed, or when importing or
warming up the module failed once in this process (remembered; no retry). A module's
optional ``warmup()`` compiles its kernels (or loads them from numba's on-disk cache)
at that first use, never at import.
"""
from __future__ import annotations

import importlib
import os
import warnings

import numpy as np

__all__ = ["alongside", "in_bands", "kernels", "numba_disabled", "numba_parallel"]

_LOADED: dict = {}      # module name -> module, or None once it failed


def numba_disabled() -> bool:
    """True when ``GCAC_NO_NUMBA`` asks for the plain paths."""
    return os.environ.get("GCAC_NO_NUMBA", "0") not in ("", "0")


def kernels(name: str):
    """The numba kernel module ``name`` (absolute, e.g. ``"gcac.gp._kernels"``), or None."""
    if numba_disabled():
        return None
    if name in _LOADED:
        return _LOADED[name]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            module = importlib.import_module(name)
            warm = getattr(module, "warmup", None)
            if warm is not None:
                warm()
    except Exception:  # noqa: BLE001 - no numba, or it cannot compile here: plain path
        module = None
    _LOADED[name] = module
    return module



def numba_parallel() -> bool:
    """True when ``GCAC_NUMBA_PARALLEL`` (anything but "" or "0") asks the kernels that have
    a parallel variant to run it over numba's threads (``NUMBA_NUM_THREADS``). Off by
    default: on a loaded machine, or with one worker per core, a parallel region waits for
    its slowest thread (2-3x slower at load 8-11, docs/decisions/065-world-speed.md)."""
    return os.environ.get("GCAC_NUMBA_PARALLEL", "0") not in ("", "0")


def alongside(pool, there, here):
    """``here()`` on the calling thread while the executor ``pool`` runs ``there()``:
    ``(here's result, there's result)`` once both are done. An error of ``here`` is raised
    after ``there`` has finished (they share buffers), else one of ``there``'s."""
    future = pool.submit(there)
    try:
        mine = here()
    except BaseException:
        future.exception()   # waits
        raise
    return mine, future.result()


def in_bands(band, rows: int, pool=None, cost=None) -> None:
    """``band(v0, v1)`` over rows ``0 .. rows - 1``: in one call, or with an executor
    ``pool`` (``concurrent.futures``) the top part on the calling thread while the pool
    runs the bottom part (the kernels release the GIL: two cores, about half the time;
    :func:`alongside`). The parts hold the same number of rows, or with ``cost`` (per row,
    >= 0) about the same total cost (a ground world's sky needs no texture lookups, a
    drive's bottom rows blur longest)."""
    if pool is None or rows < 2:
        band(0, rows)
        return
    mid = rows // 2
    if cost is not None:
        total = np.cumsum(cost, dtype=np.float64)
        if total[-1] > 0:
            mid = int(np.searchsorted(total, total[-1] / 2.0)) + 1
        mid = min(max(mid, 1), rows - 1)
    alongside(pool, lambda: band(mid, rows), lambda: band(0, mid))
