"""numba kernels of the gradient metrics (numba is a default dependency of gcac).

This module imports numba at its top, so nothing imports it eagerly: ``_filters`` and
``ewg`` load it on first use through :func:`gcac.metrics._filters.numba_kernels`, which
falls back to the OpenCV path when numba is missing, when ``GCAC_NO_NUMBA=1``, or when
compiling fails (remembered for the process). Compiled code is cached on disk
(``cache=True``), so the compile cost (~3 s here) is paid once per machine; loading
the cache takes ~0.3-0.5 s at the first use in a process.

Kernels (inputs are *prepared* images: 2-D float32 in [0, 1], C-contiguous):

- :func:`entropy_map`: the normalised local entropy ``H_i`` of SPEC 1 (``bins``-bin
  histogram of the reflect-bordered ``window x window`` neighbourhood), by a sliding
  histogram along four rows at once (four independent dependency chains), skipping a
  leaving/entering pixel pair of the same bin (common: flat and saturated areas). The running
  ``S = sum_b c_b log2 c_b`` is kept in fixed point (``c log2 c`` scaled by 2^32, int64),
  so it never drifts and a constant window gives ``H = 0`` exactly; ``H`` is within
  ~1e-9 of the exact value (the OpenCV path: ~1e-7, float32 sums). It also forces
  ``H = 0`` on ``saturated`` pixels and returns ``sum H`` and ``sum H^2`` (float64).
- :func:`combine`: the EWG sums in one pass over the pixels -- the Sobel / 8 gradient
  energy on the fly (reflect border), ``sum e``, ``sum phi e`` and the saturation
  penalty ``sum_{H < h_sat} pi(H) phi`` -- from the entropy map and its Gaussian weight
  ``phi`` (exponentials by ``cv2.exp`` beforehand: SIMD, 0.003 ms at 160x120 against
  0.046 ms for a scalar float32 ``math.exp`` loop in numba, which has no vector ``exp``
  without SVML).
"""
from __future__ import annotations

import math
import threading
from functools import lru_cache

import cv2
import numba
import numpy as np

__all__ = ["local_entropy", "ewg_terms", "weighted_terms", "bool_mask", "warmup",
           "entropy_map", "entropy_map_parallel", "combine", "tables", "lut_table",
           "lut_entropy", "lut_entropy_parallel", "gauss_exponent", "SHIFT"]

#: Fixed-point scale of ``c log2 c`` in :func:`entropy_map`: 2^SHIFT.
SHIFT = 32

_JIT = {"cache": True, "nogil": True, "boundscheck": False, "error_model": "numpy"}


@lru_cache(maxsize=16)
def tables(bins: int, window: int):
    """``(up, down, scale)`` for :func:`entropy_map`.

    ``up[c]`` / ``down[c]``: change of the fixed-point ``S`` when a count goes from ``c``
    to ``c + 1`` / ``c - 1`` (int64, exact telescoping sums); ``scale`` turns
    ``T[n] - S`` into ``H`` (``n = window^2``).
    """
    n = window * window
    t = np.array([round(c * math.log2(c) * 2.0 ** SHIFT) if c > 1 else 0
                  for c in range(n + 2)], dtype=np.int64)
    up = np.zeros(n + 2, np.int64)
    up[:n + 1] = t[1:] - t[:-1]
    down = np.zeros(n + 2, np.int64)
    down[1:] = t[:-1] - t[1:]
    scale = 1.0 / (math.log2(min(n, bins)) * n * 2.0 ** SHIFT)
    up.setflags(write=False)
    down.setflags(write=False)
    return up, down, int(t[n]), scale


_LOCAL = threading.local()
_NO_SATURATED = np.zeros((1, 1), np.bool_)


def _workspace(h: int, w: int, r: int):
    """Per-thread scratch (padded bins, column map, histograms, H and phi maps)."""
    key = (h, w, r)
    cached = getattr(_LOCAL, "buffers", None)
    if cached is None or cached[0] != key:
        cached = (key, (np.empty((h + 2 * r, w + 2 * r), np.uint8),
                        np.empty(w + 2 * r, np.int64), np.zeros((8, 256), np.int32),
                        np.empty((h, w), np.float32), np.empty((h, w), np.float32)))
        _LOCAL.buffers = cached
    return cached[1]


def _entropy_into(gray, bins, window, saturated, out):
    """Run :func:`entropy_map` into ``out``; return ``(sum H, sum H^2)``."""
    up, down, t_n, scale = tables(bins, window)
    r = window // 2
    h, w = gray.shape
    qp, cols, hist, _, _ = _workspace(h, w, r)
    if saturated is None:
        return entropy_map(gray, np.float32(bins), bins, r, up, down, t_n, scale,
                           _NO_SATURATED, False, qp, cols, hist, out)
    return entropy_map(gray, np.float32(bins), bins, r, up, down, t_n, scale,
                       saturated, True, qp, cols, hist, out)


def _as_gray(gray):
    """float32, C-contiguous and writeable: the one array type the kernels are compiled
    for (a read-only or strided array would trigger a new compilation at run time)."""
    if gray.dtype != np.float32 or not gray.flags.c_contiguous or not gray.flags.writeable:
        gray = np.array(gray, dtype=np.float32, order="C")
    return gray


def local_entropy(gray: np.ndarray, bins: int, window: int) -> np.ndarray:
    """:func:`gcac.metrics._filters.local_entropy` by the sliding-histogram kernel.

    Parameters
    ----------
    gray : ndarray of shape (H, W), float32 in [0, 1]
    bins, window : int
        Validated by the caller.

    Returns
    -------
    ndarray of shape (H, W), float32 (a new array)
    """
    gray = _as_gray(gray)
    out = np.empty(gray.shape, np.float32)
    _entropy_into(gray, int(bins), int(window), None, out)
    return out


def ewg_terms(gray: np.ndarray, saturated, bins: int, window: int, h_sat: float,
              alpha: float, tau: float, sigma_min: float) -> tuple[float, float]:
    """``(G_t, e_bar)`` of :func:`gcac.metrics.ewg.ewg_terms`, in two kernel passes.

    Pass 1 (:func:`entropy_map`): quantize, local entropy, ``saturated`` forced to 0,
    ``sum H`` and ``sum H^2``; the Gaussian weight's exponent (:func:`gauss_exponent`).
    Then :func:`weighted_terms`: ``phi = exp(...)`` by OpenCV (SIMD exp) and pass 2
    (:func:`combine`): gradient energy and all the sums. ``saturated`` is (H, W) bool or
    None.
    """
    gray = _as_gray(gray)
    h, w = gray.shape
    _, _, _, entropy, phi = _workspace(h, w, int(window) // 2)
    total, total_sq = _entropy_into(gray, int(bins), int(window), bool_mask(saturated),
                                    entropy)
    weighted = gauss_exponent(entropy, total, total_sq, float(sigma_min), phi)
    return weighted_terms(gray, entropy, phi, weighted, h_sat, alpha, tau)


def bool_mask(mask):
    """``mask`` as the C-contiguous writeable bool array the kernels take (None stays)."""
    if mask is not None and (mask.dtype != np.bool_ or not mask.flags.c_contiguous
                             or not mask.flags.writeable):
        mask = np.array(mask, dtype=np.bool_, order="C")
    return mask


def weighted_terms(image, entropy, phi, weighted: bool, h_sat: float, alpha: float,
                   tau: float) -> tuple[float, float]:
    """``(G_t, e_bar)`` from the entropy map and the weight's exponent ``phi`` (taken
    in place when ``weighted``; else ``phi`` is already 1): :func:`combine`'s sums."""
    if weighted:
        cv2.exp(phi, dst=phi)         # OpenCV's SIMD exp (numba has none without SVML)
    sum_e, sum_p, sum_pe, penalty = combine(image, entropy, phi, float(h_sat), float(alpha),
                                            float(tau))
    e_bar = sum_e / image.size
    return sum_pe / sum_p + penalty / sum_p * e_bar, e_bar


def warmup() -> None:
    """Compile (or load from the cache) every kernel for the types the callers pass."""
    rng = np.random.default_rng(0)
    gray = rng.random((6, 7), dtype=np.float32)
    local_entropy(gray, 32, 5)
    ewg_terms(gray, None, 32, 5, 0.05, 16.0, 4.0, 1e-6)
    ewg_terms(gray, gray > 0.5, 32, 3, 0.05, 16.0, 4.0, 1e-6)


@numba.njit(**_JIT)
def _reflect(p, n):
    """``cv2.borderInterpolate(p, n, BORDER_REFLECT)``."""
    if n == 1:
        return 0
    while p < 0 or p >= n:
        if p < 0:
            p = -p - 1
        else:
            p = 2 * n - 1 - p
    return p


@numba.njit(**_JIT)
def _quantize_padded(gray, bins_f, bins, r, qp, cols):
    """``qp`` = bin indices of ``gray``, reflect-padded by ``r`` on every side."""
    h, w = gray.shape
    last = np.float32(bins - 1)
    for xx in range(w + 2 * r):
        cols[xx] = _reflect(xx - r, w) + r
    for yy in range(h + 2 * r):
        row = gray[_reflect(yy - r, h)]
        out = qp[yy]
        for x in range(w):
            v = row[x] * bins_f  # float32, as _filters.quantize
            if v > last:
                v = last
            out[x + r] = np.uint8(v)
        for xx in range(r):
            out[xx] = out[cols[xx]]
        for xx in range(w + r, w + 2 * r):
            out[xx] = out[cols[xx]]


@numba.njit(inline="always", **_JIT)
def _move(hist, a, b, up, down, s):
    """One pixel of bin ``a`` leaves, one of bin ``b`` enters; the new ``S``."""
    s += down[hist[a]]
    hist[a] -= 1
    s += up[hist[b]]
    hist[b] += 1
    return s


@numba.njit(inline="always", **_JIT)
def _first_window(qp, y, r, up, hist):
    """Clear ``hist`` and fill it with the window of padded rows ``y .. y + 2r``, columns
    ``0 .. 2r``; return its fixed-point ``S``."""
    ww = 2 * r + 1
    hist[:] = 0
    s = np.int64(0)
    for dy in range(ww):
        for dx in range(ww):
            b = qp[y + dy, dx]
            s += up[hist[b]]
            hist[b] += 1
    return s


@numba.njit(**_JIT)
def _band8(qp, y0, w, up, down, t_n, scale, hist, out):
    """Rows ``y0 .. y0 + 7`` of a 5x5 :func:`entropy_map` (padded rows ``y0 .. y0 + 11``).

    Eight rows at once: each of the 12 padded rows' leaving/entering pair is loaded
    and compared once per column for the up to five windows it belongs to (1.5
    compares per output pixel against 2 with four rows; ~10 % faster)."""
    h0 = hist[0]
    h1 = hist[1]
    h2 = hist[2]
    h3 = hist[3]
    h4 = hist[4]
    h5 = hist[5]
    h6 = hist[6]
    h7 = hist[7]
    s0 = _first_window(qp, y0 + 0, 2, up, h0)
    s1 = _first_window(qp, y0 + 1, 2, up, h1)
    s2 = _first_window(qp, y0 + 2, 2, up, h2)
    s3 = _first_window(qp, y0 + 3, 2, up, h3)
    s4 = _first_window(qp, y0 + 4, 2, up, h4)
    s5 = _first_window(qp, y0 + 5, 2, up, h5)
    s6 = _first_window(qp, y0 + 6, 2, up, h6)
    s7 = _first_window(qp, y0 + 7, 2, up, h7)
    out[y0 + 0, 0] = (t_n - s0) * scale
    out[y0 + 1, 0] = (t_n - s1) * scale
    out[y0 + 2, 0] = (t_n - s2) * scale
    out[y0 + 3, 0] = (t_n - s3) * scale
    out[y0 + 4, 0] = (t_n - s4) * scale
    out[y0 + 5, 0] = (t_n - s5) * scale
    out[y0 + 6, 0] = (t_n - s6) * scale
    out[y0 + 7, 0] = (t_n - s7) * scale
    r0 = qp[y0 + 0]
    r1 = qp[y0 + 1]
    r2 = qp[y0 + 2]
    r3 = qp[y0 + 3]
    r4 = qp[y0 + 4]
    r5 = qp[y0 + 5]
    r6 = qp[y0 + 6]
    r7 = qp[y0 + 7]
    r8 = qp[y0 + 8]
    r9 = qp[y0 + 9]
    r10 = qp[y0 + 10]
    r11 = qp[y0 + 11]
    for x in range(1, w):
        xa = x - 1
        xb = x + 4
        a = r0[xa]
        b = r0[xb]
        if a != b:
            s0 = _move(h0, a, b, up, down, s0)
        a = r1[xa]
        b = r1[xb]
        if a != b:
            s0 = _move(h0, a, b, up, down, s0)
            s1 = _move(h1, a, b, up, down, s1)
        a = r2[xa]
        b = r2[xb]
        if a != b:
            s0 = _move(h0, a, b, up, down, s0)
            s1 = _move(h1, a, b, up, down, s1)
            s2 = _move(h2, a, b, up, down, s2)
        a = r3[xa]
        b = r3[xb]
        if a != b:
            s0 = _move(h0, a, b, up, down, s0)
            s1 = _move(h1, a, b, up, down, s1)
            s2 = _move(h2, a, b, up, down, s2)
            s3 = _move(h3, a, b, up, down, s3)
        a = r4[xa]
        b = r4[xb]
        if a != b:
            s0 = _move(h0, a, b, up, down, s0)
            s1 = _move(h1, a, b, up, down, s1)
            s2 = _move(h2, a, b, up, down, s2)
            s3 = _move(h3, a, b, up, down, s3)
            s4 = _move(h4, a, b, up, down, s4)
        a = r5[xa]
        b = r5[xb]
        if a != b:
            s1 = _move(h1, a, b, up, down, s1)
            s2 = _move(h2, a, b, up, down, s2)
            s3 = _move(h3, a, b, up, down, s3)
            s4 = _move(h4, a, b, up, down, s4)
            s5 = _move(h5, a, b, up, down, s5)
        a = r6[xa]
        b = r6[xb]
        if a != b:
            s2 = _move(h2, a, b, up, down, s2)
            s3 = _move(h3, a, b, up, down, s3)
            s4 = _move(h4, a, b, up, down, s4)
            s5 = _move(h5, a, b, up, down, s5)
            s6 = _move(h6, a, b, up, down, s6)
        a = r7[xa]
        b = r7[xb]
        if a != b:
            s3 = _move(h3, a, b, up, down, s3)
            s4 = _move(h4, a, b, up, down, s4)
            s5 = _move(h5, a, b, up, down, s5)
            s6 = _move(h6, a, b, up, down, s6)
            s7 = _move(h7, a, b, up, down, s7)
        a = r8[xa]
        b = r8[xb]
        if a != b:
            s4 = _move(h4, a, b, up, down, s4)
            s5 = _move(h5, a, b, up, down, s5)
            s6 = _move(h6, a, b, up, down, s6)
            s7 = _move(h7, a, b, up, down, s7)
        a = r9[xa]
        b = r9[xb]
        if a != b:
            s5 = _move(h5, a, b, up, down, s5)
            s6 = _move(h6, a, b, up, down, s6)
            s7 = _move(h7, a, b, up, down, s7)
        a = r10[xa]
        b = r10[xb]
        if a != b:
            s6 = _move(h6, a, b, up, down, s6)
            s7 = _move(h7, a, b, up, down, s7)
        a = r11[xa]
        b = r11[xb]
        if a != b:
            s7 = _move(h7, a, b, up, down, s7)
        out[y0 + 0, x] = (t_n - s0) * scale
        out[y0 + 1, x] = (t_n - s1) * scale
        out[y0 + 2, x] = (t_n - s2) * scale
        out[y0 + 3, x] = (t_n - s3) * scale
        out[y0 + 4, x] = (t_n - s4) * scale
        out[y0 + 5, x] = (t_n - s5) * scale
        out[y0 + 6, x] = (t_n - s6) * scale
        out[y0 + 7, x] = (t_n - s7) * scale


@numba.njit(**_JIT)
def entropy_map(gray, bins_f, bins, r, up, down, t_n, scale, saturated, has_saturated,
                qp, cols, hist, out):
    """Fill ``out`` (H, W) float32 with ``H``; return ``(sum H, sum H^2)`` (float64).

    ``bins_f`` is ``np.float32(bins)`` (the bin index is ``min(floor(I * bins), bins - 1)``
    in float32, as :func:`gcac.metrics._filters.quantize`); ``qp`` (H + 2r, W + 2r)
    uint8, ``cols`` (W + 2r) int64 and ``hist`` (8, 256) int32 are scratch.
    ``saturated`` (H, W) bool is read only when ``has_saturated``.
    """
    _quantize_padded(gray, bins_f, bins, r, qp, cols)
    h, w = gray.shape
    entropy_rows(qp, 0, h, w, bins, r, up, down, t_n, scale, hist, out)
    return _finish(out, saturated, has_saturated)


@numba.njit(**_JIT)
def _finish(out, saturated, has_saturated):
    """Force ``H = 0`` on saturated pixels; ``(sum H, sum H^2)``."""
    if has_saturated:
        h, w = out.shape
        for y in range(h):
            for x in range(w):
                if saturated[y, x]:
                    out[y, x] = 0.0
    return _sums(out)


@numba.njit(parallel=True, **_JIT)
def entropy_map_parallel(gray, bins_f, bins, r, up, down, t_n, scale, saturated,
                         has_saturated, qp, cols, hists, out):
    """:func:`entropy_map` with its rows in ``hists.shape[0]`` bands run in parallel
    (``hists`` (bands, 8, 256) int32: one histogram set per band). The same ``H`` to
    the bit (each pixel's ``S`` is exact)."""
    _quantize_padded(gray, bins_f, bins, r, qp, cols)
    h, w = gray.shape
    bands = hists.shape[0]
    step = -(-h // bands)
    step = -(-step // 8) * 8                     # bands of whole 8-row blocks
    for b in numba.prange(bands):
        y0 = b * step
        y1 = min(h, y0 + step)
        if y0 < y1:
            entropy_rows(qp, y0, y1, w, bins, r, up, down, t_n, scale, hists[b], out)
    return _finish(out, saturated, has_saturated)


@numba.njit(**_JIT)
def entropy_rows(qp, y_begin, y_end, w, bins, r, up, down, t_n, scale, hist, out):
    """Rows ``y_begin .. y_end - 1`` of :func:`entropy_map` from the padded bins ``qp``."""
    h = y_end
    ww = 2 * r + 1
    start = y_begin
    if r == 2:
        while start + 8 <= h:
            _band8(qp, start, w, up, down, t_n, scale, hist, out)
            start += 8
    h0 = hist[0]
    h1 = hist[1]
    h2 = hist[2]
    h3 = hist[3]
    for y0 in range(start, h, 4):  # four rows at once: four independent dependency chains
        y1 = min(y0 + 1, h - 1)
        y2 = min(y0 + 2, h - 1)
        y3 = min(y0 + 3, h - 1)
        for b in range(bins):
            h0[b] = 0
            h1[b] = 0
            h2[b] = 0
            h3[b] = 0
        s0 = np.int64(0)
        s1 = np.int64(0)
        s2 = np.int64(0)
        s3 = np.int64(0)
        for dy in range(ww):
            for dx in range(ww):
                b = qp[y0 + dy, dx]
                s0 += up[h0[b]]
                h0[b] += 1
                b = qp[y1 + dy, dx]
                s1 += up[h1[b]]
                h1[b] += 1
                b = qp[y2 + dy, dx]
                s2 += up[h2[b]]
                h2[b] += 1
                b = qp[y3 + dy, dx]
                s3 += up[h3[b]]
                h3[b] += 1
        out[y0, 0] = (t_n - s0) * scale
        out[y1, 0] = (t_n - s1) * scale
        out[y2, 0] = (t_n - s2) * scale
        out[y3, 0] = (t_n - s3) * scale
        if r == 2 and y3 == y0 + 3:
            # 5x5 (the default), unrolled: padded row m (0..7) of this band enters the
            # windows of rows k = m-4..m (k in 0..3); its leaving and entering values
            # are loaded once per column, and skipped when equal (no change: 40-90 %
            # of pairs on real and synthesized frames; ~1.5-4x faster than always
            # updating, bench/metrics.py)
            r0 = qp[y0]
            r1 = qp[y0 + 1]
            r2 = qp[y0 + 2]
            r3 = qp[y0 + 3]
            r4 = qp[y0 + 4]
            r5 = qp[y0 + 5]
            r6 = qp[y0 + 6]
            r7 = qp[y0 + 7]
            for x in range(1, w):
                xa = x - 1
                xb = x + 4
                a = r0[xa]
                b = r0[xb]
                if a != b:
                    s0 = _move(h0, a, b, up, down, s0)
                a = r1[xa]
                b = r1[xb]
                if a != b:
                    s0 = _move(h0, a, b, up, down, s0)
                    s1 = _move(h1, a, b, up, down, s1)
                a = r2[xa]
                b = r2[xb]
                if a != b:
                    s0 = _move(h0, a, b, up, down, s0)
                    s1 = _move(h1, a, b, up, down, s1)
                    s2 = _move(h2, a, b, up, down, s2)
                a = r3[xa]
                b = r3[xb]
                if a != b:
                    s0 = _move(h0, a, b, up, down, s0)
                    s1 = _move(h1, a, b, up, down, s1)
                    s2 = _move(h2, a, b, up, down, s2)
                    s3 = _move(h3, a, b, up, down, s3)
                a = r4[xa]
                b = r4[xb]
                if a != b:
                    s0 = _move(h0, a, b, up, down, s0)
                    s1 = _move(h1, a, b, up, down, s1)
                    s2 = _move(h2, a, b, up, down, s2)
                    s3 = _move(h3, a, b, up, down, s3)
                a = r5[xa]
                b = r5[xb]
                if a != b:
                    s1 = _move(h1, a, b, up, down, s1)
                    s2 = _move(h2, a, b, up, down, s2)
                    s3 = _move(h3, a, b, up, down, s3)
                a = r6[xa]
                b = r6[xb]
                if a != b:
                    s2 = _move(h2, a, b, up, down, s2)
                    s3 = _move(h3, a, b, up, down, s3)
                a = r7[xa]
                b = r7[xb]
                if a != b:
                    s3 = _move(h3, a, b, up, down, s3)
                out[y0, x] = (t_n - s0) * scale
                out[y1, x] = (t_n - s1) * scale
                out[y2, x] = (t_n - s2) * scale
                out[y3, x] = (t_n - s3) * scale
        else:
            for x in range(1, w):
                xa = x - 1
                xb = x + ww - 1
                for dy in range(ww):
                    a = qp[y0 + dy, xa]
                    b = qp[y0 + dy, xb]
                    if a != b:
                        s0 = _move(h0, a, b, up, down, s0)
                    a = qp[y1 + dy, xa]
                    b = qp[y1 + dy, xb]
                    if a != b:
                        s1 = _move(h1, a, b, up, down, s1)
                    a = qp[y2 + dy, xa]
                    b = qp[y2 + dy, xb]
                    if a != b:
                        s2 = _move(h2, a, b, up, down, s2)
                    a = qp[y3 + dy, xa]
                    b = qp[y3 + dy, xb]
                    if a != b:
                        s3 = _move(h3, a, b, up, down, s3)
                out[y0, x] = (t_n - s0) * scale
                out[y1, x] = (t_n - s1) * scale
                out[y2, x] = (t_n - s2) * scale
                out[y3, x] = (t_n - s3) * scale


@numba.njit(fastmath=True, **_JIT)
def _sums(a):
    """``(sum a, sum a^2)`` in float64; fastmath lets the reduction vectorise."""
    h, w = a.shape
    total = 0.0
    total_sq = 0.0
    for y in range(h):
        row = a[y]
        for x in range(w):
            v = np.float64(row[x])
            total += v
            total_sq += v * v
    return total, total_sq


@numba.njit(**_JIT)
def _energy(gray, y, ym, yp, x, xm, xp):
    """Sobel / 8 squared gradient at (y, x) given the neighbour indices (float32)."""
    two = np.float32(2.0)
    dx = ((gray[ym, xp] - gray[ym, xm]) + two * (gray[y, xp] - gray[y, xm])
          + (gray[yp, xp] - gray[yp, xm])) * np.float32(0.125)
    dy = ((gray[yp, xm] - gray[ym, xm]) + two * (gray[yp, x] - gray[ym, x])
          + (gray[yp, xp] - gray[ym, xp])) * np.float32(0.125)
    return dx * dx + dy * dy


@numba.njit(fastmath=True, **_JIT)
def combine(gray, entropy, phi, h_sat, alpha, tau):
    """``(sum e, sum phi, sum phi e, sum_{H < h_sat} tanh((alpha H - tau) / 2) phi)``.

    ``e`` = squared Sobel / 8 gradient of ``gray`` (reflect border, as
    :func:`gcac.metrics._filters.gradient_energy`), computed on the fly in float32;
    sums in float64. The interior of each row is a branch-free loop (vectorised); the
    activation is evaluated once per distinct ``H`` run (masked pixels are mostly the
    ``H = 0`` of flat or saturated patches).
    """
    h, w = gray.shape
    sum_e = 0.0
    sum_p = 0.0
    sum_pe = 0.0
    penalty = 0.0
    hs = np.float32(h_sat)
    two = np.float32(2.0)
    eighth = np.float32(0.125)
    last_h = np.float32(-1.0)
    last_pi = 0.0
    for y in range(h):
        ym = _reflect(y - 1, h)
        yp = _reflect(y + 1, h)
        rm = gray[ym]
        r0 = gray[y]
        rp = gray[yp]
        prow = phi[y]
        se = 0.0
        sp = 0.0
        spe = 0.0
        for x in range(1, w - 1):
            dx = ((rm[x + 1] - rm[x - 1]) + two * (r0[x + 1] - r0[x - 1])
                  + (rp[x + 1] - rp[x - 1])) * eighth
            dy = ((rp[x - 1] - rm[x - 1]) + two * (rp[x] - rm[x])
                  + (rp[x + 1] - rm[x + 1])) * eighth
            e = np.float64(dx * dx + dy * dy)
            p = np.float64(prow[x])
            se += e
            sp += p
            spe += p * e
        ends = (0, w - 1) if w > 1 else (0, 0)
        for k in range(1 if w == 1 else 2):
            x = ends[k]
            e = np.float64(_energy(gray, y, ym, yp, x, _reflect(x - 1, w), _reflect(x + 1, w)))
            p = np.float64(prow[x])
            se += e
            sp += p
            spe += p * e
        sum_e += se
        sum_p += sp
        sum_pe += spe
        hrow = entropy[y]
        for x in range(w):
            hv = hrow[x]
            if hv < hs:
                if hv != last_h:
                    last_h = hv
                    last_pi = math.tanh((alpha * np.float64(hv) - tau) * 0.5)
                penalty += last_pi * np.float64(prow[x])
    return sum_e, sum_p, sum_pe, penalty


# -- a look-up-table render, rendered and mapped in one call (gcac.metrics._lut_numba) --

@numba.njit(**_JIT)
def lut_table(inverse, k, fx, fy, sat_code, out):
    """``out[z] = float32(interp(min(inverse[z] k, 1), fx, fy))`` as ``np.interp``; codes
    from ``sat_code`` on get 1 when ``k >= 1``, else the darkened saturation level."""
    n = fx.shape[0]
    last = fx[n - 1]
    for c in range(inverse.shape[0]):
        x = inverse[c] * k
        if x > 1.0:
            x = 1.0
        if x < fx[0]:
            v = fy[0]
        elif x > last:
            v = fy[n - 1]
        elif x == last:
            v = fy[n - 1]
        else:
            lo = 0
            hi = n - 1
            while hi - lo > 1:                 # largest j with fx[j] <= x
                mid = (lo + hi) >> 1
                if fx[mid] <= x:
                    lo = mid
                else:
                    hi = mid
            if fx[lo] == x:
                v = fy[lo]
            else:
                slope = (fy[lo + 1] - fy[lo]) / (fx[lo + 1] - fx[lo])
                v = slope * (x - fx[lo]) + fy[lo]
        out[c] = np.float32(v)
    if k >= 1.0:
        for c in range(sat_code, out.shape[0]):
            out[c] = 1.0
    else:
        s = out[sat_code]
        for c in range(sat_code, out.shape[0]):
            out[c] = s


@numba.njit(**_JIT)
def render_codes(codes, inverse, k, fx, fy, sat_code, table, image):
    """``table`` = :func:`lut_table`, then ``image = table[codes]``."""
    lut_table(inverse, k, fx, fy, sat_code, table)
    h, w = codes.shape
    for y in range(h):
        src = codes[y]
        dst = image[y]
        for x in range(w):
            dst[x] = table[src[x]]


@numba.njit(**_JIT)
def lut_entropy(codes, inverse, k, fx, fy, sat_code, table, image, bins_f, bins, r, up, down,
                t_n, scale, saturated, has_saturated, qp, cols, hist, entropy, phi, sigma_min):
    """Table, render ``image = table[codes]``, :func:`entropy_map` of it and the exponent
    of the Gaussian weight (:func:`gauss_exponent`) in one call; returns ``(sum H,
    sum H^2, exp needed)``."""
    render_codes(codes, inverse, k, fx, fy, sat_code, table, image)
    total, total_sq = entropy_map(image, bins_f, bins, r, up, down, t_n, scale, saturated,
                                  has_saturated, qp, cols, hist, entropy)
    return total, total_sq, gauss_exponent(entropy, total, total_sq, sigma_min, phi)


@numba.njit(**_JIT)
def lut_entropy_parallel(codes, inverse, k, fx, fy, sat_code, table, image, bins_f, bins, r,
                         up, down, t_n, scale, saturated, has_saturated, qp, cols, hists,
                         entropy, phi, sigma_min):
    """:func:`lut_entropy` with the entropy rows in ``hists.shape[0]`` parallel bands
    (:func:`~gcac.metrics._entropy_numba.entropy_map_parallel`; the same values to the
    bit). Not itself ``parallel=True``: numba runs a parallel function called from a
    parallel one serially (measured: no speed-up)."""
    render_codes(codes, inverse, k, fx, fy, sat_code, table, image)
    total, total_sq = entropy_map_parallel(image, bins_f, bins, r, up, down, t_n, scale,
                                           saturated, has_saturated, qp, cols, hists, entropy)
    return total, total_sq, gauss_exponent(entropy, total, total_sq, sigma_min, phi)


@numba.njit(**_JIT)
def gauss_exponent(entropy, total, total_sq, sigma_min, phi):
    """``phi = -(H - mu)^2 / (2 sigma^2)`` in float32, with ``mu`` and ``sigma`` from the
    sums as ``cv2.meanStdDev`` (the OpenCV path's NumPy subtract and ``cv2.multiply``
    with its scale, ``(scale * z) * z``, give the same bits); ``phi = 1`` and False (no
    exponential to take) when ``sigma < sigma_min``."""
    h, w = entropy.shape
    n = h * w
    mu = total / n
    sigma = math.sqrt(max(total_sq / n - mu * mu, 0.0))
    if sigma < sigma_min:
        phi[:] = 1.0
        return False
    m = np.float32(mu)
    s = np.float32(-0.5 / (sigma * sigma))
    for y in range(h):
        src = entropy[y]
        dst = phi[y]
        for x in range(w):
            z = src[x] - m
            dst[x] = (s * z) * z
    return True
