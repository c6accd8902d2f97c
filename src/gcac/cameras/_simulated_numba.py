"""numba kernels of :class:`gcac.cameras.simulated.SimulatedCamera` (module docstring
there): the sensor's steps 3-7 in one pass, its N(0, 1) draws, and the upsampling of a
world frame's image motion for its blur.

``expose`` turns radiance into output codes without temporaries (electrons, shot and read
noise from a N(0, 1) buffer, full well, gain, ADC, response lookup table): the same float32
operations, in the same order, as the NumPy / OpenCV path of ``SimulatedCamera._expose``.
A row's codes are formed in a vectorised loop, then looked up. ``expose_parallel`` runs
bands of rows on numba's threads. ``normal`` is a counter-based Box-Muller generator
(splitmix64 bits, float32 polynomials: vectorised, 4x faster than ``cv2.randn``).
``upsample_flow`` interpolates the renderer's coarse image motion to every pixel.
Loaded lazily by :func:`gcac._accel.kernels`.
"""
from __future__ import annotations

import numba
import numpy as np

from .._accel import numba_parallel
from ..scenes._world_numba import FLOW_STEP

__all__ = ["expose", "expose_parallel", "normal", "normal_band", "normal_parallel",
           "upsample_flow", "upsample_flow_parallel", "warmup"]

_JIT = {"cache": True, "nogil": True, "boundscheck": False, "error_model": "numpy"}


@numba.njit(**_JIT)
def _expose_row(v, rad, noise, e_per_unit, dark_e, read2, with_noise, well, gain, white, lut,
                codes, out):
    """Row ``v``: ADC codes into ``codes`` (a vectorised loop), then the lookup table."""
    for u in range(rad.shape[1]):
        mu = rad[v, u] * e_per_unit + dark_e
        if with_noise:
            mu = mu + np.sqrt(mu + read2) * noise[v, u]
        e = min(mu, well) * gain
        e = min(e if e > 0 else np.float32(0.0), white)   # NaN: 0
        codes[u] = np.uint16(np.rint(e))
    for u in range(rad.shape[1]):
        out[v, u] = lut[codes[u]]


@numba.njit(**_JIT)
def expose(rad, noise, e_per_unit, dark_e, read2, with_noise, well, gain, white, lut, out):
    """``out = lut[rint(clip(min(mu + sqrt(mu + read2) n, well) gain, 0, white))]`` with
    ``mu = rad e_per_unit + dark_e`` (``n`` from ``noise`` when ``with_noise``); float32
    scalars."""
    codes = np.empty(rad.shape[1], np.uint16)
    for v in range(rad.shape[0]):
        _expose_row(v, rad, noise, e_per_unit, dark_e, read2, with_noise, well, gain, white,
                    lut, codes, out)


@numba.njit(parallel=True, **_JIT)
def expose_parallel(rad, noise, e_per_unit, dark_e, read2, with_noise, well, gain, white, lut,
                    out):
    """:func:`expose` over numba's threads."""
    h = rad.shape[0]
    band = 16
    for b in numba.prange((h + band - 1) // band):
        codes = np.empty(rad.shape[1], np.uint16)
        for v in range(b * band, min(h, (b + 1) * band)):
            _expose_row(v, rad, noise, e_per_unit, dark_e, read2, with_noise, well, gain,
                        white, lut, codes, out)


@numba.njit(fastmath=True, **_JIT)
def _upsample_row(v, coarse, rx, ry, flow):
    """Row ``v`` of :func:`upsample_flow`: the two grid rows around it blended into ``rx`` /
    ``ry`` (one replicated point past the end), then interpolated along the row."""
    gh, gw = coarse.shape[1], coarse.shape[2]
    i0 = v // FLOW_STEP
    fy = np.float32((v - i0 * FLOW_STEP) * (1.0 / FLOW_STEP))
    i0 = min(i0, gh - 1)
    i1 = min(i0 + 1, gh - 1)
    for j in range(gw):
        rx[j] = coarse[0, i0, j] + fy * (coarse[0, i1, j] - coarse[0, i0, j])
        ry[j] = coarse[1, i0, j] + fy * (coarse[1, i1, j] - coarse[1, i0, j])
    rx[gw] = rx[gw - 1]
    ry[gw] = ry[gw - 1]
    w = flow.shape[2]
    full = w // FLOW_STEP
    for k in range(FLOW_STEP):
        fx = np.float32(k * (1.0 / FLOW_STEP))
        for j in range(full):
            flow[0, v, j * FLOW_STEP + k] = rx[j] + fx * (rx[j + 1] - rx[j])
            flow[1, v, j * FLOW_STEP + k] = ry[j] + fx * (ry[j + 1] - ry[j])
    for u in range(full * FLOW_STEP, w):
        fx = np.float32((u - full * FLOW_STEP) * (1.0 / FLOW_STEP))
        flow[0, v, u] = rx[full] + fx * (rx[full + 1] - rx[full])
        flow[1, v, u] = ry[full] + fx * (ry[full + 1] - ry[full])


@numba.njit(**_JIT)
def upsample_flow(coarse, flow):
    """Image motion on the ``FLOW_STEP`` grid ``coarse`` (2, h', w') -> every pixel of
    ``flow`` (2, H, W), bilinear with a replicated border, float32: as
    :func:`gcac.scenes.world_render.upsample_flow` (``cv2.warpAffine``) in a third of the
    time."""
    rx = np.empty(coarse.shape[2] + 1, np.float32)
    ry = np.empty(coarse.shape[2] + 1, np.float32)
    for v in range(flow.shape[1]):
        _upsample_row(v, coarse, rx, ry, flow)


@numba.njit(parallel=True, **_JIT)
def upsample_flow_parallel(coarse, flow):
    """:func:`upsample_flow` over numba's threads."""
    h = flow.shape[1]
    band = 16
    for b in numba.prange((h + band - 1) // band):
        rx = np.empty(coarse.shape[2] + 1, np.float32)
        ry = np.empty(coarse.shape[2] + 1, np.float32)
        for v in range(b * band, min(h, (b + 1) * band)):
            _upsample_row(v, coarse, rx, ry, flow)


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@numba.njit(inline="always", **_JIT)
def _mix(x):
    """splitmix64's finaliser: 64 well-mixed bits of a counter."""
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


@numba.njit(**_JIT)
def _normal_row(key, row, half, bits, uf, mf, out):
    """``2 half`` N(0, 1) draws into ``out[row]`` by Box-Muller on 64 hashed bits per pair
    (``key``, ``row``, column): 24 bits for the radius' uniform, 2 for the quadrant and 24
    for the angle within it; the logarithm from the float's exponent and mantissa (an
    atanh series), sine and cosine by Taylor polynomials on [-pi/4, pi/4] (float32
    accuracy, branch-free so the loops vectorise; IEEE float32 operations without
    fast-math, so ``gcac.cameras._normal.normal`` in NumPy gives the same draws)."""
    f32 = np.float32
    base = key + np.uint64(row) * np.uint64(half) * _GOLDEN
    ui = uf.view(np.int32)
    mi = mf.view(np.int32)
    for j in range(half):
        x = _mix(base + np.uint64(j) * _GOLDEN)
        bits[j] = x
        uf[j] = (f32(np.int64(x >> np.uint64(40))) + f32(0.5)) * f32(2.0 ** -24)
    for j in range(half):
        mi[j] = (ui[j] & np.int32(0x7FFFFF)) | np.int32(0x3F800000)
    for j in range(half):   # radius sqrt(-2 ln u), into uf
        e = f32((ui[j] >> np.int32(23)) - np.int32(127))
        m = mf[j]
        big = m > f32(1.4142135)
        m = m * f32(0.5) if big else m
        e = e + f32(1.0) if big else e
        t = (m - f32(1.0)) / (m + f32(1.0))
        t2 = t * t
        ln = e * f32(0.6931472) + f32(2.0) * t * (f32(1.0) + t2 * (f32(1.0 / 3.0) + t2 * (
            f32(0.2) + t2 * (f32(1.0 / 7.0) + t2 * f32(1.0 / 9.0)))))
        mf[j] = np.sqrt(f32(-2.0) * ln)
    lo = out[row, :half]
    hi = out[row, half:2 * half]
    for j in range(half):
        x = bits[j]
        swap = f32(np.int64((x >> np.uint64(38)) & np.uint64(1)))
        flip = f32(1.0) - f32(2.0) * f32(np.int64((x >> np.uint64(39)) & np.uint64(1)))
        phi = ((f32(np.int64((x >> np.uint64(14)) & np.uint64(0xFFFFFF))) + f32(0.5))
               * f32(2.0 ** -24) - f32(0.5)) * f32(np.pi / 2)
        p2 = phi * phi
        sn = phi * (f32(1.0) - p2 * (f32(1.0 / 6) - p2 * (f32(1.0 / 120) - p2 * f32(1.0 / 5040))))
        cs = f32(1.0) - p2 * (f32(0.5) - p2 * (f32(1.0 / 24) - p2 * (
            f32(1.0 / 720) - p2 * f32(1.0 / 40320))))
        # (cos, sin) turned by a quarter (swap) and a half (flip) turn: a uniform angle
        r = mf[j] * flip
        lo[j] = r * (cs - swap * (sn + cs))
        hi[j] = r * (sn + swap * (cs - sn))


@numba.njit(**_JIT)
def normal(key, out):
    """Fill ``out`` (float32 (H, W), W even) with N(0, 1) draws that depend only on ``key``
    (uint64) and the pixel: a counter-based generator (each row its own counters)."""
    normal_band(key, 0, out.shape[0], out)


@numba.njit(**_JIT)
def normal_band(key, v0, v1, out):
    """:func:`normal` on rows ``v0 .. v1 - 1`` of ``out`` only (the same draws there)."""
    if out.shape[1] % 2:
        raise ValueError("normal: the width must be even (pairs of draws)")
    half = out.shape[1] // 2
    bits = np.empty(half, np.uint64)
    uf = np.empty(half, np.float32)
    mf = np.empty(half, np.float32)
    for v in range(v0, v1):
        _normal_row(key, v, half, bits, uf, mf, out)


@numba.njit(parallel=True, **_JIT)
def normal_parallel(key, out):
    """:func:`normal` over numba's threads (the same draws)."""
    if out.shape[1] % 2:
        raise ValueError("normal: the width must be even (pairs of draws)")
    h = out.shape[0]
    half = out.shape[1] // 2
    band = 16
    for b in numba.prange((h + band - 1) // band):
        bits = np.empty(half, np.uint64)
        uf = np.empty(half, np.float32)
        mf = np.empty(half, np.float32)
        for v in range(b * band, min(h, (b + 1) * band)):
            _normal_row(key, v, half, bits, uf, mf, out)


def warmup() -> None:
    """Compile (or load from the cache) the kernels on a tiny frame (the parallel variants
    when :func:`gcac._accel.numba_parallel` asks for them)."""
    parallel = numba_parallel()
    rad = np.ones((8, 8), np.float32)
    f32 = np.float32(1.0)
    for lut in (np.zeros(4096, np.uint8), np.zeros(4096, np.uint16)):
        for fn in (expose_parallel if parallel else expose,):
            fn(rad, rad, f32, f32, f32, True, f32, f32, f32, lut, np.empty(rad.shape, lut.dtype))
    (normal_parallel if parallel else normal)(np.uint64(1), rad)
    normal_band(np.uint64(1), 0, 4, rad)
    (upsample_flow_parallel if parallel else upsample_flow)(np.zeros((2, 2, 2), np.float32),
                                                            np.empty((2, 8, 8), np.float32))
