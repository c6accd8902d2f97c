"""numba kernel of :func:`gcac._image.downsample` for uint8 frames shrunk 4x or 8x.

``cv2.resize(..., INTER_AREA)`` of a uint8 image by an integer factor is the mean of each
``f x f`` block rounded half to even; OpenCV has a SIMD path for ``f = 2`` only, and the
generic one takes 134 us for 640x480 -> 160x120 (GT's seed, every frame) against 18 us
here, the same values (tests/test_fast_decision.py checks equality with OpenCV). Loaded lazily by :func:`gcac._accel.kernels`.
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ["area_mean_u8", "FACTORS", "warmup"]

#: The block sizes with a kernel here.
FACTORS = (4, 8)

_JIT = {"cache": True, "nogil": True, "boundscheck": False}


@numba.njit(**_JIT)
def _area4(img, out, acc):
    h, w = out.shape
    for y in range(h):
        r0 = img[4 * y]
        r1 = img[4 * y + 1]
        r2 = img[4 * y + 2]
        r3 = img[4 * y + 3]
        for x in range(4 * w):            # column sums of the block rows (vectorised)
            acc[x] = (np.uint16(r0[x]) + np.uint16(r1[x])) + (np.uint16(r2[x])
                                                               + np.uint16(r3[x]))
        row = out[y]
        for x in range(w):
            s = (np.int32(acc[4 * x]) + np.int32(acc[4 * x + 1]) + np.int32(acc[4 * x + 2])
                 + np.int32(acc[4 * x + 3]))
            q = s >> 4
            rem = s & 15
            q += (rem > 8) | ((rem == 8) & ((q & 1) == 1))     # half to even, as OpenCV
            row[x] = q


@numba.njit(**_JIT)
def _area8(img, out, acc):
    h, w = out.shape
    for y in range(h):
        for x in range(8 * w):
            acc[x] = 0
        for dy in range(8):
            r = img[8 * y + dy]
            for x in range(8 * w):
                acc[x] = np.uint16(acc[x] + np.uint16(r[x]))
        row = out[y]
        for x in range(w):
            s = np.int32(0)
            for dx in range(8):
                s += np.int32(acc[8 * x + dx])
            q = s >> 6
            rem = s & 63
            q += (rem > 32) | ((rem == 32) & ((q & 1) == 1))
            row[x] = q


def area_mean_u8(image: np.ndarray, factor: int) -> np.ndarray:
    """Mean of every ``factor x factor`` block of a 2-D uint8 image, rounded half to even.

    Parameters
    ----------
    image : ndarray of shape (H, W), uint8
        H and W multiples of ``factor`` (the caller checks).
    factor : {4, 8}

    Returns
    -------
    ndarray of shape (H / factor, W / factor), uint8
    """
    h, w = image.shape
    if not (image.flags.c_contiguous and image.flags.writeable):
        image = np.array(image, order="C")  # the one compiled type: no compile in the loop
    out = np.empty((h // factor, w // factor), np.uint8)
    acc = np.empty(w, np.uint16)
    (_area4 if factor == 4 else _area8)(image, out, acc)
    return out


def warmup() -> None:
    """Compile (or load from the cache) both kernels."""
    for f in FACTORS:
        area_mean_u8(np.zeros((f, f), np.uint8), f)
