"""An equirectangular map resampled to a cube map, looked up by direction without ``atan2``.

Face ``f = 2 k + s`` holds the directions whose largest component is axis ``k`` (0 x, 1 y,
2 z) with sign ``s`` (0 negative, 1 positive). On a face the two other axes ``i < j`` give
``a = d_i / |d_k|`` and ``b = d_j / |d_k|`` in [-1, 1]; the atlas stacks the six faces
vertically, each ``n + 2`` texels square (a one-texel border sampled from the map, so
bilinear lookups across a face edge read the true neighbours):

    col = (a + 1) n / 2 + 0.5,    row = f (n + 2) + (b + 1) n / 2 + 0.5

(texel centres at integers). Directions follow :mod:`gcac.scenes.panorama` (x east, y down,
z north; map column = longitude ``atan2(d_x, d_z)``, row = latitude). ``n`` defaults to
``W / 2`` of a ``W``-wide map: 1.6 cube texels per map texel at a face's centre, so the
second resampling adds little blur to the first.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["OTHER_AXES", "build_cube", "cube_coordinates"]

#: The two in-face axes ``(i, j)`` of each major axis ``k``.
OTHER_AXES = ((1, 2), (0, 2), (0, 1))


def _equirect_coords(d: np.ndarray, width: int, height: int):
    lon = np.arctan2(d[0], d[2])
    lat = np.arctan2(-d[1], np.hypot(d[0], d[2]))
    mx = (lon + math.pi) / (2 * math.pi) * width - 0.5
    my = (math.pi / 2 - lat) / math.pi * height - 0.5
    return mx.astype(np.float32), my.astype(np.float32)


def build_cube(equirect: np.ndarray, n: int | None = None) -> np.ndarray:
    """The cube-map atlas of a 2:1 map (module docstring), float32 (6 (n + 2), n + 2)."""
    h, w = equirect.shape
    n = int(n or w // 2)
    idx = (np.arange(n + 2, dtype=np.float64) - 0.5) * 2.0 / n - 1.0   # texel centre -> a
    a, b = np.meshgrid(idx, idx)
    # Polar rows: the map's row -0.5 / H - 0.5 lie outside; pad a wrapped copy for remap.
    src = np.vstack([np.roll(equirect[:1], w // 2, axis=1), equirect,
                     np.roll(equirect[-1:], w // 2, axis=1)])
    faces = []
    for f in range(6):
        k, s = divmod(f, 2)
        i, j = OTHER_AXES[k]
        d = np.empty((3,) + a.shape)
        d[k] = 1.0 if s else -1.0
        d[i], d[j] = a, b
        mx, my = _equirect_coords(d, w, h)
        faces.append(cv2.remap(src, mx, my + 1.0, cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_WRAP))
    return np.ascontiguousarray(np.vstack(faces), dtype=np.float32)


def cube_coordinates(d, n: int):
    """Atlas ``(col, row)`` of directions ``d`` (3, ...) (any length), float64 arrays."""
    d = np.asarray(d, dtype=np.float64)
    ad = np.abs(d)
    k = np.where((ad[0] >= ad[1]) & (ad[0] >= ad[2]), 0, np.where(ad[1] >= ad[2], 1, 2))
    major = np.take_along_axis(ad, k[None], 0)[0]
    s = (np.take_along_axis(d, k[None], 0)[0] > 0).astype(np.int64)
    i = np.where(k == 0, 1, 0)
    j = np.where(k == 2, 1, 2)
    a = np.take_along_axis(d, i[None], 0)[0] / major
    b = np.take_along_axis(d, j[None], 0)[0] / major
    face = 2 * k + s
    return (a + 1.0) * n / 2.0 + 0.5, face * (n + 2) + (b + 1.0) * n / 2.0 + 0.5
