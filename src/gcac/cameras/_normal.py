"""Counter-based N(0, 1) draws: the NumPy twin of ``gcac.cameras._simulated_numba.normal``.

Pixel pair ``(v, j)`` of a frame keyed ``key`` (uint64) takes the 64 bits of splitmix64's
finaliser of ``key + (v W / 2 + j) phi`` (``phi`` the 64-bit golden ratio): 24 bits give the
uniform ``u`` of the radius ``sqrt(-2 ln u)``, 2 a quarter of the circle and 24 the angle
within it (Box-Muller); the pair's two draws go to columns ``j`` and ``j + W / 2``. The
logarithm comes from the float's exponent and mantissa (an atanh series), sine and cosine
from Taylor polynomials on [-pi/4, pi/4]: float32 accuracy, and the same IEEE float32
operations in the same order as the numba kernel, so both give the same draws (why a
counter-based generator: docs/decisions/065-world-speed.md).
"""
from __future__ import annotations

import numpy as np

__all__ = ["normal"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(x: np.ndarray) -> np.ndarray:
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


def normal(key, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` (float32 (H, W), W even) with the draws of ``key`` (module docstring).

    Raises
    ------
    ValueError
        An odd width.
    """
    h, w = out.shape
    if w % 2:
        raise ValueError("normal: the width must be even (pairs of draws)")
    f32 = np.float32
    half = w // 2
    with np.errstate(over="ignore"):
        count = (np.arange(h, dtype=np.uint64)[:, None] * np.uint64(half)
                 + np.arange(half, dtype=np.uint64)[None, :])
        x = _mix(np.uint64(key) + count * _GOLDEN)
    uf = ((x >> np.uint64(40)).astype(np.int64).astype(f32) + f32(0.5)) * f32(2.0 ** -24)
    ui = uf.view(np.int32)
    m = ((ui & np.int32(0x7FFFFF)) | np.int32(0x3F800000)).view(f32)
    e = ((ui >> np.int32(23)) - np.int32(127)).astype(f32)
    big = m > f32(1.4142135)
    m = np.where(big, m * f32(0.5), m)
    e = np.where(big, e + f32(1.0), e)
    t = (m - f32(1.0)) / (m + f32(1.0))
    t2 = t * t
    ln = e * f32(0.6931472) + f32(2.0) * t * (f32(1.0) + t2 * (f32(1.0 / 3.0) + t2 * (
        f32(0.2) + t2 * (f32(1.0 / 7.0) + t2 * f32(1.0 / 9.0)))))
    radius = np.sqrt(f32(-2.0) * ln)
    swap = ((x >> np.uint64(38)) & np.uint64(1)).astype(np.int64).astype(f32)
    flip = f32(1.0) - f32(2.0) * ((x >> np.uint64(39)) & np.uint64(1)).astype(
        np.int64).astype(f32)
    phi = (((x >> np.uint64(14)) & np.uint64(0xFFFFFF)).astype(np.int64).astype(f32)
           + f32(0.5)) * f32(2.0 ** -24)
    phi = (phi - f32(0.5)) * f32(np.pi / 2)
    p2 = phi * phi
    sn = phi * (f32(1.0) - p2 * (f32(1.0 / 6) - p2 * (f32(1.0 / 120) - p2 * f32(1.0 / 5040))))
    cs = f32(1.0) - p2 * (f32(0.5) - p2 * (f32(1.0 / 24) - p2 * (
        f32(1.0 / 720) - p2 * f32(1.0 / 40320))))
    r = radius * flip
    out[:, :half] = r * (cs - swap * (sn + cs))
    out[:, half:] = r * (sn + swap * (cs - sn))
    return out
