"""numba kernels of :class:`gcac.scenes.world_render.Renderer`.

``coordinates`` computes, per pixel and without branches (so LLVM vectorises it; one loop
per proxy kind), the ray / proxy hit, the cube-map texel of the hit's direction, its texture
texel, and on request its z-depth and image motion between two poses; ``cv2.remap`` then
samples the atlases and ``combine`` (``combine_two``: two map layers) forms the radiance (``*_parallel``: the same over
numba's threads, in bands of rows). Same formulas as the NumPy reference in
:mod:`gcac.scenes.world_render` (``tests/test_world.py`` compares them). Loaded lazily by
:func:`gcac._accel.kernels`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["FLOW_STEP", "combine", "combine_parallel", "combine_two", "combine_two_parallel",
           "coordinate_band", "coordinates", "coordinates_parallel", "warmup"]

_JIT = {"cache": True, "nogil": True, "boundscheck": False, "error_model": "numpy"}
#: Fast-math flags of the coordinate loop: reassociation, reciprocals, contraction, no signed
#: zeros (23 % less time, docs/decisions/065-world-speed.md); infinities and NaNs keep their
#: meaning (no "ninf" / "nnan": a ray parallel to a plane has t = inf).
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}
#: The image motion is computed every FLOW_STEP pixels (it is smooth) and upsampled.
FLOW_STEP = 4


@numba.njit(inline="always", **_JIT)
def _project(m, f, cx, cy, px, py, pz):
    dx, dy, dz = px - m[0, 3], py - m[1, 3], pz - m[2, 3]
    x = m[0, 0] * dx + m[1, 0] * dy + m[2, 0] * dz
    y = m[0, 1] * dx + m[1, 1] * dy + m[2, 1] * dz
    z = m[0, 2] * dx + m[1, 2] * dy + m[2, 2] * dz
    return f * x / z + cx, f * y / z + cy


def _row_for(room: bool):
    """The row kernel of one proxy (``room``: a box, else a ground under a dome), compiled
    with the other's hit pruned (a loop holding both computes both: 17-28 % of the time,
    docs/decisions/065-world-speed.md)."""
    @numba.njit(fastmath=_FAST, **_JIT)
    def _row(v, pose, xs, f, cy, lo, hi, ground_y, dome_r, n, rows, levels, tile_px, inv_tile,
             mx, my, tx0, ty0, tx1, ty1, blend, depth):
        """One image row: texel coordinates, and the z-depth into ``depth`` (float64 (W,));
        ``xs`` the columns' ``(u - cx) / f``. (Divisions bound this vectorised loop: powers of
        two are multiplied by their exact inverses, one reciprocal per ray axis.)"""
        w = mx.shape[1]
        c0, c1, c2 = pose[0, 3], pose[1, 3], pose[2, 3]
        cc = c0 * c0 + c1 * c1 + c2 * c2 - dome_r * dome_r
        r00, r01, r02 = pose[0, 0], pose[0, 1], pose[0, 2]
        r10, r11, r12 = pose[1, 0], pose[1, 1], pose[1, 2]
        r20, r21, r22 = pose[2, 0], pose[2, 1], pose[2, 2]
        lo0, lo1, lo2 = lo[0] - c0, lo[1] - c1, lo[2] - c2
        hi0, hi1, hi2 = hi[0] - c0, hi[1] - c1, hi[2] - c2
        g1 = ground_y - c1
        q0, q1, q2, q3, q4, q5, q6 = (float(rows[0]), float(rows[1]), float(rows[2]),
                                      float(rows[3]), float(rows[4]), float(rows[5]),
                                      float(rows[6]))
        y = (v - cy) / f
        half = 0.5 * n
        stride = float(n + 2)
        inf = np.inf
        inv_texel = inv_tile * tile_px / f   # 1 / (f texel_m)
        for u in range(w):
            x = xs[u]
            d0 = r00 * x + r01 * y + r02
            d1 = r10 * x + r11 * y + r12
            d2 = r20 * x + r21 * y + r22
            if room:
                i0 = 1.0 / d0
                i1 = 1.0 / d1
                i2 = 1.0 / d2
                t0 = (hi0 if d0 > 0 else lo0) * i0
                t1 = (hi1 if d1 > 0 else lo1) * i1
                t2 = (hi2 if d2 > 0 else lo2) * i2
                t0 = t0 if t0 > 0 else inf
                t1 = t1 if t1 > 0 else inf
                t2 = t2 if t2 > 0 else inf
                on0 = (t0 <= t1) & (t0 <= t2)
                on1 = (not on0) & (t1 <= t2)
                t = min(t0, min(t1, t2))
                row0 = ((q1 if d0 > 0 else q0) if on0 else
                        ((q3 if d1 > 0 else q2) if on1 else (q5 if d2 > 0 else q4)))
                rn = abs(i0) if on0 else (abs(i1) if on1 else abs(i2))   # 1 / |d_n|
                sd = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            else:
                i1 = 1.0 / d1
                tg = g1 * i1
                tg = tg if tg > 0 else inf
                a = d0 * d0 + d1 * d1 + d2 * d2
                sd = math.sqrt(a)
                b = c0 * d0 + c1 * d1 + c2 * d2
                ts = (-b + math.sqrt(b * b - a * cc)) / a
                on0 = False
                on1 = tg < ts
                t = min(tg, ts)
                row0 = q3 if on1 else q6
                rn = abs(i1) if on1 else 0.0
            p0 = c0 + t * d0
            p1 = c1 + t * d1
            p2 = c2 + t * d2
            # cube-map texel of the direction P (gcac.scenes.cubemap)
            a0, a1, a2 = abs(p0), abs(p1), abs(p2)
            kx = (a0 >= a1) & (a0 >= a2)
            ky = (not kx) & (a1 >= a2)
            major = a0 if kx else (a1 if ky else a2)
            ca = p1 if kx else p0
            cb = p2 if (kx | ky) else p1
            cf = ((1.0 if p0 > 0 else 0.0) if kx else
                  ((3.0 if p1 > 0 else 2.0) if ky else (5.0 if p2 > 0 else 4.0)))
            inv = 1.0 / major
            mx[v, u] = (ca * inv + 1.0) * half + 0.5
            my[v, u] = cf * stride + (cb * inv + 1.0) * half + 0.5
            # texture texel: walls (x normal) z / y, floors x / z, walls (z normal) x / y
            qc = (p2 if on0 else p0) * inv_tile
            qr = (p1 if on0 else (p2 if on1 else p1)) * inv_tile
            # level of detail from the pixel's footprint in texels (trilinear mip-mapping:
            # level floor(log2 r), blended linearly in r within the octave)
            r = t * sd * rn * inv_texel
            # l0 = floor(log2 r) in [0, 6] by comparisons (a loop here stops vectorisation)
            l0 = ((1.0 if r >= 2.0 else 0.0) + (1.0 if r >= 4.0 else 0.0)
                  + (1.0 if r >= 8.0 else 0.0) + (1.0 if r >= 16.0 else 0.0)
                  + (1.0 if r >= 32.0 else 0.0) + (1.0 if r >= 64.0 else 0.0))
            ip0 = ((0.5 if r >= 2.0 else 1.0) * (0.5 if r >= 4.0 else 1.0)
                   * (0.5 if r >= 8.0 else 1.0) * (0.5 if r >= 16.0 else 1.0)
                   * (0.5 if r >= 32.0 else 1.0) * (0.5 if r >= 64.0 else 1.0))   # 2**-l0
            full = l0 >= 6.0
            wl = 0.0 if full else min(max(r * ip0 - 1.0, 0.0), 1.0)
            s0 = tile_px * ip0
            s1 = s0 if full else 0.5 * s0
            fc = qc - np.floor(qc)
            fr = qr - np.floor(qr)
            tx0[v, u] = fc * s0 + 0.5
            ty0[v, u] = row0 + (2.0 * tile_px - 2.0 * s0 + 2.0 * l0) + fr * s0 + 0.5
            l1 = l0 if full else l0 + 1.0
            tx1[v, u] = fc * s1 + 0.5
            ty1[v, u] = row0 + (2.0 * tile_px - 2.0 * s1 + 2.0 * l1) + fr * s1 + 0.5
            blend[v, u] = wl
            depth[u] = t
    return _row


_row_room, _row_ground = _row_for(True), _row_for(False)


@numba.njit(**_JIT)
def _extras(v, pose, f, cx, cy, depth, pose_a, pose_b, want_flow, want_depth, dep, flow):
    """The row's z-depth, and on rows and columns that are multiples of ``FLOW_STEP`` the
    image motion from ``pose_a`` to ``pose_b`` into ``flow[:, v // step, u // step]``."""
    w = depth.shape[0]
    y = (v - cy) / f
    if want_depth:
        for u in range(w):
            dep[v, u] = depth[u]
    if not want_flow or v % FLOW_STEP != 0:
        return
    for u in range(0, w, FLOW_STEP):
        t = depth[u]
        x = (u - cx) / f
        p0 = pose[0, 3] + t * (pose[0, 0] * x + pose[0, 1] * y + pose[0, 2])
        p1 = pose[1, 3] + t * (pose[1, 0] * x + pose[1, 1] * y + pose[1, 2])
        p2 = pose[2, 3] + t * (pose[2, 0] * x + pose[2, 1] * y + pose[2, 2])
        xa, ya = _project(pose_a, f, cx, cy, p0, p1, p2)
        xb, yb = _project(pose_b, f, cx, cy, p0, p1, p2)
        flow[0, v // FLOW_STEP, u // FLOW_STEP] = xb - xa
        flow[1, v // FLOW_STEP, u // FLOW_STEP] = yb - ya


@numba.njit(**_JIT)
def _coordinate_rows(v0, v1, pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n, tile_rows,
                     tile_px, inv_tile, pose_a, pose_b, want_flow, want_depth, mx, my, tx0, ty0,
                     tx1, ty1, blend, dep, flow, textured):
    w = mx.shape[1]
    ones = np.float32(tile_rows[6])   # the untextured stack, last in the atlas
    depth = np.empty(w)
    xs = np.empty(w)
    for u in range(w):
        xs[u] = (u - cx) / f
    for v in range(v0, v1):
        if mode == 0:
            _row_room(v, pose, xs, f, cy, lo, hi, ground_y, dome_r, n, tile_rows, 6,
                      float(tile_px), inv_tile, mx, my, tx0, ty0, tx1, ty1, blend, depth)
        else:
            _row_ground(v, pose, xs, f, cy, lo, hi, ground_y, dome_r, n, tile_rows, 6,
                        float(tile_px), inv_tile, mx, my, tx0, ty0, tx1, ty1, blend, depth)
        hits = 0
        for u in range(w):
            hits += 1 if ty0[v, u] < ones else 0
        textured[v] = hits > 0
        if want_flow or want_depth:
            _extras(v, pose, f, cx, cy, depth, pose_a, pose_b, want_flow, want_depth, dep, flow)


@numba.njit(**_JIT)
def coordinates(pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n, tile_rows, mip_rows,
                tile_px, tile_m, pose_a, pose_b, want_flow, want_depth, mx, my, tx0, ty0, tx1,
                ty1, blend, dep, flow, textured):
    """Fill the cube (``mx``, ``my``) and the two mip levels' texture (``tx*``, ``ty*``)
    texel coordinates and ``blend`` of every pixel, and ``dep`` / ``flow`` when asked
    (module docstring); ``textured[v]`` (bool (H,)): row ``v`` holds a textured surface
    (else its texture lookups are all the untextured 1)."""
    coordinate_band(0, mx.shape[0], pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n,
                    tile_rows, mip_rows, tile_px, tile_m, pose_a, pose_b, want_flow, want_depth,
                    mx, my, tx0, ty0, tx1, ty1, blend, dep, flow, textured)


@numba.njit(**_JIT)
def coordinate_band(v0, v1, pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n, tile_rows,
                    mip_rows, tile_px, tile_m, pose_a, pose_b, want_flow, want_depth, mx, my,
                    tx0, ty0, tx1, ty1, blend, dep, flow, textured):
    """:func:`coordinates` on rows ``v0 .. v1 - 1`` only (two threads can fill two bands
    of the same arrays at once)."""
    if mip_rows.shape[0] - 1 != 6:   # level l starts 2 tile_px - 2 (tile_px >> l) + 2 l
        raise ValueError("the kernel is unrolled for MIP_LEVELS = 6")
    _coordinate_rows(v0, v1, pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n, tile_rows,
                     tile_px, 1.0 / tile_m, pose_a, pose_b, want_flow, want_depth, mx, my, tx0,
                     ty0, tx1, ty1, blend, dep, flow, textured)


@numba.njit(parallel=True, **_JIT)
def coordinates_parallel(pose, f, cx, cy, mode, lo, hi, ground_y, dome_r, n, tile_rows,
                         mip_rows, tile_px, tile_m, pose_a, pose_b, want_flow, want_depth, mx,
                         my, tx0, ty0, tx1, ty1, blend, dep, flow, textured):
    """:func:`coordinates` over numba's threads, in bands of rows."""
    if mip_rows.shape[0] - 1 != 6:
        raise ValueError("the kernel is unrolled for MIP_LEVELS = 6")
    h = mx.shape[0]
    band = 8 * FLOW_STEP
    for b in numba.prange((h + band - 1) // band):
        _coordinate_rows(b * band, min(h, (b + 1) * band), pose, f, cx, cy, mode, lo, hi,
                         ground_y, dome_r, n, tile_rows, tile_px, 1.0 / tile_m, pose_a, pose_b,
                         want_flow, want_depth, mx, my, tx0, ty0, tx1, ty1, blend, dep, flow,
                         textured)


@numba.njit(**_JIT)
def _combine_row(v, out, lum, mod0, mod1, blend, wk, k, add):
    for u in range(out.shape[1]):
        lv = lum[v, u]
        lit = min(lv, k)
        m0 = mod0[v, u]
        mod = m0 + blend[v, u] * (mod1[v, u] - m0)
        val = wk * (lit * mod + (lv - lit))
        out[v, u] = out[v, u] + val if add else val


@numba.njit(**_JIT)
def combine(out, lum, mod0, mod1, blend, weight, knee, add):
    """``out (+)= weight (min(lum, knee) mod + max(lum - knee, 0))`` with ``mod = mod0 +
    blend (mod1 - mod0)``, float32 in place."""
    for v in range(out.shape[0]):
        _combine_row(v, out, lum, mod0, mod1, blend, np.float32(weight), np.float32(knee), add)


@numba.njit(parallel=True, **_JIT)
def combine_parallel(out, lum, mod0, mod1, blend, weight, knee, add):
    """:func:`combine` over numba's threads."""
    for v in numba.prange(out.shape[0]):
        _combine_row(v, out, lum, mod0, mod1, blend, np.float32(weight), np.float32(knee), add)


@numba.njit(**_JIT)
def _combine_two_row(v, out, lum, mod0, mod1, blend, w0, w1, k, la, lb):
    """Row ``v`` of :func:`combine_two`: the two layers' samples copied out of the
    4-channel rows into ``la`` / ``lb`` first (the strided reads stop the vectorised loop:
    0.48 -> 0.31 ms a frame)."""
    for u in range(out.shape[1]):
        la[u] = lum[v, u, 0]
        lb[u] = lum[v, u, 1]
    for u in range(out.shape[1]):
        m0 = mod0[v, u]
        mod = m0 + blend[v, u] * (mod1[v, u] - m0)
        a = la[u]
        lit = min(a, k)
        val = w0 * (lit * mod + (a - lit))
        b = lb[u]
        lit = min(b, k)
        out[v, u] = val + w1 * (lit * mod + (b - lit))


@numba.njit(**_JIT)
def combine_two(out, lum, mod0, mod1, blend, w0, w1, knee):
    """:func:`combine` of two map layers in one pass, their samples ``lum[..., 0]`` and
    ``lum[..., 1]`` (float32 (H, W, 4)): the same operations in the same order as two
    passes of :func:`combine`."""
    la = np.empty(out.shape[1], np.float32)
    lb = np.empty(out.shape[1], np.float32)
    for v in range(out.shape[0]):
        _combine_two_row(v, out, lum, mod0, mod1, blend, np.float32(w0), np.float32(w1),
                         np.float32(knee), la, lb)


@numba.njit(parallel=True, **_JIT)
def combine_two_parallel(out, lum, mod0, mod1, blend, w0, w1, knee):
    """:func:`combine_two` over numba's threads, in bands of rows."""
    h = out.shape[0]
    band = 16
    for i in numba.prange((h + band - 1) // band):
        la = np.empty(out.shape[1], np.float32)
        lb = np.empty(out.shape[1], np.float32)
        for v in range(i * band, min(h, (i + 1) * band)):
            _combine_two_row(v, out, lum, mod0, mod1, blend, np.float32(w0), np.float32(w1),
                             np.float32(knee), la, lb)


def warmup() -> None:
    """Compile (or load from the cache) the kernels on a tiny frame (the parallel variants
    when :func:`gcac._accel.numba_parallel` asks for them)."""
    from .._accel import numba_parallel
    parallel = numba_parallel()
    pose = np.eye(4)
    rows = np.zeros(7, np.int64)
    a = [np.zeros((4, 4), np.float32) for _ in range(8)]
    coords = coordinates_parallel if parallel else coordinates
    for mode in (0, 1):
        coords(pose, 4.0, 1.5, 1.5, mode, -np.ones(3), np.ones(3), 1.0, 100.0, 4, rows,
               np.zeros(7, np.int64), 64, 1.0, pose, pose, True, True, *a,
               np.empty((2, 1, 1), np.float32), np.zeros(4, np.bool_))
        coordinate_band(0, 2, pose, 4.0, 1.5, 1.5, mode, -np.ones(3), np.ones(3), 1.0, 100.0,
                        4, rows, np.zeros(7, np.int64), 64, 1.0, pose, pose, True, True, *a,
                        np.empty((2, 1, 1), np.float32), np.zeros(4, np.bool_))
    for add in (False, True):
        (combine_parallel if parallel else combine)(a[0], a[1], a[2], a[3], a[4], 1.0, 1.0, add)
    (combine_two_parallel if parallel else combine_two)(a[0], np.zeros((4, 4, 4), np.float32),
                                                        a[2], a[3], a[4], 1.0, 1.0, 1.0)
