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

__all__ = ["kernels", "numba_disabled", "numba_threads"]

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


def numba_threads() -> int:
    """numba's thread count (``NUMBA_NUM_THREADS``, default the cores; 1 without numba):
    kernels with a parallel variant use it above 1."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a default dependency
        return 1
    return int(numba.get_num_threads())
