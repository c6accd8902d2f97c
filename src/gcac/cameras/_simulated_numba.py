"""numba kernels of :class:`gcac.cameras.simulated.SimulatedCamera`: the sensor's steps 3-7
in one pass (module docstring there).

``expose`` turns radiance into output codes without temporaries (electrons, shot and read
noise from a N(0, 1) buffer, full well, gain, ADC, response lookup table): the same float32
operations, in the same order, as the NumPy / OpenCV path of ``SimulatedCamera._expose``.
A row's codes are formed in a vectorised loop, then looked up. ``expose_parallel`` runs
bands of rows on numba's threads.
Loaded lazily by :func:`gcac._accel.kernels`.
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ["expose", "expose_parallel", "warmup"]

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


def warmup() -> None:
    """Compile (or load from the cache) the kernels on a tiny frame."""
    rad = np.ones((8, 8), np.float32)
    f32 = np.float32(1.0)
    for lut in (np.zeros(4096, np.uint8), np.zeros(4096, np.uint16)):
        for fn in (expose, expose_parallel):
            fn(rad, rad, f32, f32, f32, True, f32, f32, f32, lut, np.empty(rad.shape, lut.dtype))
