"""Fast path of the EWG terms of a look-up-table render ``table[codes]`` (GT's objective).

A candidate of a GT decision is the 8-bit seed ``codes`` rendered through
``T_k[z] = f(k f^-1(z))`` (:meth:`gcac.synthesis.Seed.table`). Here the table, the
render and the local entropy run in one kernel call (:func:`lut_entropy`), then the
Gaussian weight and the sums exactly as :func:`gcac.metrics._entropy_numba.ewg_terms`
does, on the same buffers: the values are bit-identical to rendering with
:meth:`~gcac.synthesis.Seed.render` and scoring with
:func:`~gcac.metrics.newg.newg_prepared` (tests/test_fast_decision.py), without the
~40 us of Python and NumPy calls between them per evaluation
(``python bench/profile_decision.py``). ``np.interp`` is reproduced operation for operation
(binary search, ``slope * (x - x_j) + y_j``), so the table is the same to the bit.
"""
from __future__ import annotations

import threading

import numpy as np

from ._entropy_numba import (_workspace, bool_mask, lut_entropy, lut_entropy_parallel,
                             tables, weighted_terms)

__all__ = ["ewg_terms_lut", "LutTerms", "warmup", "warmup_parallel"]


_NO_SATURATED = np.zeros((1, 1), np.bool_)


def ewg_terms_lut(seed, k: float, saturated, bins: int, window: int, h_sat: float,
                  alpha: float, tau: float, sigma_min: float,
                  threads: int = 1) -> tuple[float, float]:
    """``(G_t, e_bar)`` of ``seed`` (an 8-bit :class:`~gcac.synthesis.Seed`) rendered at
    exposure ratio ``k`` (> 0); ``saturated`` (H, W) bool or None: pixels whose entropy
    is forced to 0 (the render's unknown mask). ``threads >= 2`` runs the rows in that
    many parallel bands (numba's thread pool; the same values)."""
    return LutTerms(seed, bins, window, h_sat, alpha, tau, sigma_min, threads)(k, saturated)


class LutTerms:
    """:func:`ewg_terms_lut` of one seed, its arguments gathered once: a decision scores
    15 renders of the same seed, so the per-call Python is the kernel calls alone.

    Calling it, ``terms(k, saturated) -> (G_t, e_bar)``, is :func:`ewg_terms_lut` with
    the parameters given here. The scratch buffers are those of the thread that built it;
    called from another thread it takes that thread's own (the same values, at the cost of
    gathering the arguments again)."""

    __slots__ = ("_head", "_tail", "_parallel", "_sums", "_entropy", "_phi", "_thread",
                 "_args")

    def __init__(self, seed, bins: int, window: int, h_sat: float, alpha: float, tau: float,
                 sigma_min: float, threads: int = 1):
        self._thread = threading.get_ident()
        self._args = (seed, bins, window, h_sat, alpha, tau, sigma_min, threads)
        up, down, t_n, scale = tables(bins, window)
        codes = seed.codes
        h, w = codes.shape
        r = window // 2
        qp, cols, hist, entropy, phi = _workspace(h, w, r)
        image, table, hists = _render_buffers(h, w, threads)
        self._parallel = threads > 1
        self._head = (codes, seed.inverse_table, seed._forward_x, seed._forward_y,
                      seed.sat_code, table, image, np.float32(bins), bins, r, up, down,
                      t_n, scale)
        self._tail = (qp, cols, hists if self._parallel else hist, entropy, phi,
                      float(sigma_min))
        self._sums = (h_sat, alpha, tau)
        self._entropy, self._phi = entropy, phi

    def __call__(self, k: float, saturated) -> tuple[float, float]:
        if threading.get_ident() != self._thread:       # another thread's scratch
            return LutTerms(*self._args)(k, saturated)
        (codes, inverse, fx, fy, sat_code, table, image, bins_f, bins, r, up, down, t_n,
         scale) = self._head
        saturated = bool_mask(saturated)
        has = saturated is not None
        kernel = lut_entropy_parallel if self._parallel else lut_entropy
        _, _, weighted = kernel(codes, inverse, float(k), fx, fy, sat_code, table, image,
                                bins_f, bins, r, up, down, t_n, scale,
                                saturated if has else _NO_SATURATED, has, *self._tail)
        # the sums stay on one thread: in two bands they took 26.5 us against 27.8 (the
        # parallel region's start-up eats the gain at 160x120)
        return weighted_terms(image, self._entropy, self._phi, weighted, *self._sums)


_LOCAL = threading.local()


def _render_buffers(h: int, w: int, threads: int):
    """Per-thread scratch: the render (h, w) float32, the table (256,) float32 and one
    histogram set per parallel band (threads, 8, 256) int32."""
    key = (h, w, threads)
    cached = getattr(_LOCAL, "buffers", None)
    if cached is None or cached[0] != key:
        cached = (key, (np.empty((h, w), np.float32), np.empty(256, np.float32),
                        np.zeros((max(threads, 1), 8, 256), np.int32)))
        _LOCAL.buffers = cached
    return cached[1]


def _tiny_seed():
    from ..response.curve import ResponseCurve
    from ..synthesis import prepare_seed
    return prepare_seed(np.arange(42, dtype=np.uint8).reshape(6, 7) * 6,
                        ResponseCurve.linear())


def warmup() -> None:
    """Compile (or load from the cache) the kernels for the types the callers pass."""
    seed = _tiny_seed()
    ewg_terms_lut(seed, 1.5, None, 32, 5, 0.05, 16.0, 4.0, 1e-6)
    ewg_terms_lut(seed, 0.5, seed.saturated, 32, 3, 0.05, 16.0, 4.0, 1e-6)


def warmup_parallel() -> None:
    """Compile (or load) the two-band kernel: called when a ``threads >= 2`` user is
    built, not by :func:`warmup`, so that one-thread use never starts numba's thread
    pool (an OpenMP pool in this process makes a later ``fork`` child that uses it
    abort)."""
    seed = _tiny_seed()
    ewg_terms_lut(seed, 1.5, None, 32, 5, 0.05, 16.0, 4.0, 1e-6, threads=2)
    ewg_terms_lut(seed, 0.5, seed.saturated, 32, 5, 0.05, 16.0, 4.0, 1e-6, threads=2)
