"""Rendering a :class:`~gcac.scenes.world.World`: per-pixel ray / proxy intersection, map and
texture lookups, z-depth and the image motion over an exposure.

For pixel ``(u, v)`` of a camera at ``pose_wc = [R, c]`` with intrinsics ``K``, the ray is
``d = R K^-1 (u, v, 1)`` (camera z component 1, so the hit parameter ``t`` *is* the z-depth)
and the surface point ``P = c + t d``:

- in a :class:`~gcac.scenes.world.Room`, ``t`` is the nearest of the three box planes the
  ray points at;
- over a :class:`~gcac.scenes.world.Ground`, the ground plane ``y = capture_height_m`` if
  the ray meets it inside the dome, else the dome sphere ``|P| = dome_radius_m``.

The map radiance ``L`` is the cube-map texel in direction ``P`` (seen from the capture
point; :mod:`gcac.scenes.cubemap`), the modulation ``M`` the surface's texture at ``P``'s two
in-plane coordinates (1 on the dome), mip-mapped so distant or grazing surfaces do not
alias (a moving camera would see the moire crawl, which breaks feature tracking): the
pixel's footprint on the surface is ``t |d| / (f |d_n|)`` metres (``d_n`` the ray's
component along the surface normal), ``r = footprint / texel``; ``M`` blends level
``l = floor(log2 r)`` (clamped to ``[0, MIP_LEVELS]``) and ``l + 1`` with weight
``r / 2**l - 1`` (linear in the footprint within an octave: no logarithm per pixel). Per map layer of weight ``w`` (light script)::

    radiance = sum_layers  w (min(L, knee) M + max(L - knee, 0))

The image motion of ``P`` between two other poses (an exposure's start and end) is
``pi(K, pose_end^-1 P) - pi(K, pose_start^-1 P)``, computed every ``FLOW_STEP`` pixels
and upsampled bilinearly (it is smooth but at the horizon of a ground world), for the
motion blur
(:class:`~gcac.cameras.simulated.SimulatedCamera`). All of it is one numba kernel
(``gcac.scenes._world_numba``) or, without numba, the NumPy / ``cv2.remap`` code here (the
reference the kernel is tested against).
"""
from __future__ import annotations

import copy
import threading

import numpy as np
import cv2

from .._accel import in_bands, kernels, numba_parallel
from .cubemap import cube_coordinates
from .panorama import intrinsics
from .textures import modulation
from .world import Room, World

__all__ = ["Renderer", "upsample_flow", "COL_AXIS", "ROW_AXIS", "MIP_LEVELS", "FLOW_STEP"]

#: The image motion is computed every FLOW_STEP pixels (it is smooth) and upsampled
#: bilinearly (the kernel's constant of the same name).
FLOW_STEP = 4

#: Texture column / row axes of each box surface (walls: horizontal, y down; floors: x, z).
COL_AXIS = np.array([2, 2, 0, 0, 0, 0, 0], dtype=np.int64)
ROW_AXIS = np.array([1, 1, 2, 2, 1, 1, 1], dtype=np.int64)
_ROOM_KINDS = ("walls", "walls", "ceiling", "floor", "walls", "walls")


#: Tile sizes are a multiple of ``2**MIP_LEVELS`` texels: levels 0..MIP_LEVELS halve it.
MIP_LEVELS = 6


def _tiles(world: World):
    """The texture atlas: per texture, its mip levels (tile ``tile_px >> l`` texels, wrap
    padded) stacked vertically, then the same for a constant 1 (untextured surfaces, the
    dome); each surface's first atlas row, and each level's row offset inside a stack."""
    unit = 1 << MIP_LEVELS
    tile_px = max(unit, int(round(world.tile_m / world.texel_m / unit)) * unit)
    kinds = _ROOM_KINDS if isinstance(world.proxy, Room) else (None, None, None, "ground",
                                                               None, None)
    names = list(dict.fromkeys(world.surfaces[k] for k in kinds
                               if k and world.surfaces.get(k) is not None))
    sizes = [tile_px >> level for level in range(MIP_LEVELS + 1)]
    offsets = np.cumsum([0] + [n + 2 for n in sizes[:-1]]).astype(np.int64)
    stack = int(offsets[-1] + sizes[-1] + 2)
    rows = np.full(7, len(names) * stack, dtype=np.int64)
    for s, kind in enumerate(kinds):
        tex = world.surfaces.get(kind) if kind else None
        if tex is not None:
            rows[s] = names.index(tex) * stack
    atlas = np.ones(((len(names) + 1) * stack, tile_px + 2), np.float32)
    for i, name in enumerate(names):
        for level, n in enumerate(sizes):
            r0 = i * stack + int(offsets[level])
            atlas[r0:r0 + n + 2, :n + 2] = modulation(name, n)
    return atlas, rows, offsets, tile_px


_LAYERED: dict = {}
_LAYERED_LOCK = threading.Lock()   # two eyes' first frames ask at once: one 45 MB build


def _layered(cubes) -> np.ndarray:
    """Two cube atlases as the first two channels of one float32 4-channel atlas, cached by
    the atlases' identity: one ``cv2.remap`` samples both, the same values in 0.7 of the
    time of two (OpenCV 5.1 vectorises 1, 3 and 4 channels; 16 bytes a texel, 45 MB for
    684-texel faces: docs/decisions/065-world-speed.md)."""
    key = (id(cubes[0]), id(cubes[1]))
    with _LAYERED_LOCK:
        hit = _LAYERED.get(key)
        if hit is None or hit[0] is not cubes[0] or hit[1] is not cubes[1]:
            if len(_LAYERED) > 4:
                _LAYERED.clear()
            four = np.zeros(cubes[0].shape + (4,), np.float32)
            four[..., 0], four[..., 1] = cubes
            four.setflags(write=False)
            hit = _LAYERED[key] = (cubes[0], cubes[1], four)
    return hit[2]


def upsample_flow(coarse: np.ndarray, width: int, height: int) -> np.ndarray:
    """Image motion on the ``FLOW_STEP`` grid (2, h', w') -> every pixel, float32 (2,
    height, width), bilinear: grid point ``(i, j)`` is pixel ``(FLOW_STEP j, FLOW_STEP i)``
    (a replicated border beyond the last one)."""
    up = np.array([[1.0 / FLOW_STEP, 0.0, 0.0], [0.0, 1.0 / FLOW_STEP, 0.0]])
    flags = dict(flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    return np.stack([cv2.warpAffine(np.ascontiguousarray(c), up, (width, height), **flags)
                     for c in coarse])


class Renderer:
    """Frames of one world at one image size (module docstring).

    Parameters
    ----------
    world : World
    width, height : int
        Image size, pixels.
    """

    def __init__(self, world: World, width: int, height: int):
        self.world = world
        self.width, self.height = int(width), int(height)
        self.K = intrinsics(world.hfov_deg, self.width, self.height)
        self.cubes = world.cubes()
        self.cube_n = self.cubes[0].shape[1] - 2
        self.tiles, self.tile_rows, self.mip_rows, self.tile_px = _tiles(world)
        proxy = world.proxy
        if isinstance(proxy, Room):
            self.mode = 0
            self.lo, self.hi = proxy.bounds
            self.ground_y, self.dome_r = 0.0, 0.0
        else:
            self.mode = 1
            self.lo = self.hi = np.zeros(3)
            self.ground_y, self.dome_r = float(proxy.capture_height_m), float(proxy.dome_radius_m)
        u, v = np.meshgrid(np.arange(self.width, dtype=np.float64),
                           np.arange(self.height, dtype=np.float64))
        k = self.K
        self._rays = np.stack([(u.ravel() - k[0, 2]) / k[0, 0], (v.ravel() - k[1, 2]) / k[1, 1],
                               np.ones(u.size)])
        self._shape = (self.height, self.width)
        self._empty = np.zeros((1, 1), np.float32)
        self._empty3 = np.zeros((2, 1, 1), np.float32)
        self._work = None
        self._lum4 = None   # two layers' cube samples (_layered)

    def twin(self) -> "Renderer":
        """A renderer of the same world and size sharing every atlas (read-only), with work
        arrays of its own: it can render on another thread at the same time."""
        other = copy.copy(self)
        other._work = other._lum4 = None
        return other

    # -- one frame -----------------------------------------------------------------------
    def render(self, pose_wc, weights, *, flow_poses=None, depth: bool = False,
               numba: bool = True, coarse_flow: bool = False, pool=None):
        """Radiance seen from ``pose_wc``, float32 (height, width), in white-diffuser units.

        Parameters
        ----------
        pose_wc : ndarray (4, 4)
            Camera-to-world pose.
        weights : sequence of float
            The map layers' factors (``light``, and ``emit`` when the world has emission).
        flow_poses : (pose_a, pose_b), optional
            Also return each pixel's image motion from ``pose_a`` to ``pose_b``, pixels,
            float32 (2, height, width).
        depth : bool
            Also return the z-depth, metres, float32 (height, width).
        numba : bool
            Use the numba kernels when available (False: the NumPy reference), over
            numba's threads when ``GCAC_NUMBA_PARALLEL`` is set
            (:func:`gcac._accel.numba_parallel`).
        coarse_flow : bool
            Return the image motion on the ``FLOW_STEP`` grid only, float32 (2,
            ceil(height / FLOW_STEP), ceil(width / FLOW_STEP)): grid point ``(i, j)`` is
            pixel ``(FLOW_STEP j, FLOW_STEP i)`` (:func:`upsample_flow` gives every pixel's).
        pool : concurrent.futures.Executor, optional
            Render the bottom half of the rows on it meanwhile (every stage but the image
            motion's upsampling is row by row; the same values). numba kernels only, not
            with ``GCAC_NUMBA_PARALLEL``.

        Returns
        -------
        radiance, depth or None, flow or None
        """
        fast = kernels("gcac.scenes._world_numba") if numba else None
        if fast is not None:
            rad, dep, flow = self._render_numba(fast, pose_wc, weights, flow_poses, depth,
                                                pool)
        else:
            rad, dep, flow = self._render_numpy(pose_wc, weights, flow_poses, depth)
        if flow is not None and not coarse_flow:
            flow = upsample_flow(flow, self.width, self.height)
        return rad, dep, flow

    def _buffers(self):
        """Per-frame work arrays, allocated once per renderer (fresh ones each frame cost
        page faults): cube / texture texel coordinates, blend, the two texture levels' and
        the cube map's samples, the coarse image motion, the rows holding a textured
        surface."""
        if self._work is None:
            h, w = self._shape
            coarse = (2, -(-h // FLOW_STEP), -(-w // FLOW_STEP))
            self._work = ([np.empty(self._shape, np.float32) for _ in range(10)],
                          np.empty(coarse, np.float32), np.zeros(h, np.bool_))
        return self._work

    def _render_numba(self, fast, pose_wc, weights, flow_poses, depth, pool=None):
        (mx, my, tx0, ty0, tx1, ty1, blend, *_), coarse, textured = self._buffers()
        dep = np.empty(self._shape, np.float32) if depth else self._empty
        flow = coarse if flow_poses is not None else self._empty3
        pa, pb = flow_poses if flow_poses is not None else (pose_wc, pose_wc)
        k = self.K
        args = (np.ascontiguousarray(pose_wc, dtype=np.float64), k[0, 0], k[0, 2], k[1, 2],
                self.mode, self.lo, self.hi, self.ground_y, self.dome_r, self.cube_n,
                self.tile_rows, self.mip_rows, self.tile_px, float(self.world.tile_m),
                np.ascontiguousarray(pa, dtype=np.float64),
                np.ascontiguousarray(pb, dtype=np.float64), flow_poses is not None, depth, mx,
                my, tx0, ty0, tx1, ty1, blend, dep, flow, textured)
        rad = np.empty(self._shape, np.float32)   # returned: the caller keeps it
        if len(self.cubes) == 2 and self._lum4 is None:
            self._lum4 = np.empty(self._shape + (4,), np.float32)

        def lookups(v0: int, v1: int) -> None:
            self._textures(v0, v1)
            self._cube_lookups(v0, v1)
            self._combine(fast, rad, weights, v0, v1)
        if numba_parallel():   # numba's threads inside the kernels, no halves
            fast.coordinates_parallel(*args)
            lookups(0, self.height)
        else:   # the lookups' halves balanced by cost: a textured row costs 3 lookups
            in_bands(lambda v0, v1: fast.coordinate_band(v0, v1, *args), self.height, pool)
            in_bands(lookups, self.height, pool, cost=1.0 + 2.0 * textured)
        return rad, (dep if depth else None), (flow.copy() if flow_poses is not None else None)

    def _cube_lookups(self, v0: int, v1: int) -> None:
        """The map layers' cube-map samples at the coordinate kernel's texels of rows ``v0
        .. v1 - 1``: two layers in one 4-channel lookup (:func:`_layered`), else one lookup
        into the ``lum`` buffer."""
        (mx, my, *_, lum), _, _ = self._buffers()
        flags = {"interpolation": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_REPLICATE}
        if len(self.cubes) == 2:
            cv2.remap(_layered(self.cubes), mx[v0:v1], my[v0:v1], dst=self._lum4[v0:v1],
                      **flags)
        else:
            cv2.remap(self.cubes[0], mx[v0:v1], my[v0:v1], dst=lum[v0:v1], **flags)

    def _combine(self, fast, rad, weights, v0: int, v1: int) -> None:
        """The radiance of rows ``v0 .. v1 - 1`` from the cube and texture samples into
        ``rad`` (module docstring): one pass of ``fast.combine_two`` for two layers, of
        ``fast.combine`` for one."""
        (*_, blend, mod0, mod1, lum), _, _ = self._buffers()
        parallel = numba_parallel()
        knee = float(self.world.knee)
        b = slice(v0, v1)
        if len(self.cubes) == 2:
            (fast.combine_two_parallel if parallel else fast.combine_two)(
                rad[b], self._lum4[b], mod0[b], mod1[b], blend[b], float(weights[0]),
                float(weights[1]), knee)
        else:
            (fast.combine_parallel if parallel else fast.combine)(
                rad[b], lum[b], mod0[b], mod1[b], blend[b], float(weights[0]), knee, False)

    def _textures(self, v0: int, v1: int) -> None:
        """The two mip levels' texture samples of rows ``v0 .. v1 - 1`` into their buffers
        from the coordinate kernel's texels; rows without a textured surface (a ground
        world's sky) hold the untextured 1 without a lookup (what the lookup gives there,
        for 45-50 % of a ground world's rows)."""
        (_, _, tx0, ty0, tx1, ty1, _, mod0, mod1, _), _, textured = self._buffers()
        rows = np.flatnonzero(textured[v0:v1]) + v0
        r0, r1 = (int(rows[0]), int(rows[-1]) + 1) if rows.size else (v0, v0)
        flags = {"interpolation": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_REPLICATE}
        for mod, tx, ty in ((mod0, tx0, ty0), (mod1, tx1, ty1)):
            if r1 > r0:
                cv2.remap(self.tiles, tx[r0:r1], ty[r0:r1], dst=mod[r0:r1], **flags)
            mod[v0:r0] = 1.0
            mod[r1:v1] = 1.0

    def _hit(self, pose_wc):
        """``(t, surface, P, d)`` of every pixel's ray: z-depth (N,), surface id (N,), the
        world point (3, N) and the ray (3, N)."""
        r, c = pose_wc[:3, :3], pose_wc[:3, 3]
        d = r @ self._rays
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.mode == 0:
                planes = np.where(d > 0, self.hi[:, None], self.lo[:, None])
                ts = (planes - c[:, None]) / d
                ts[~np.isfinite(ts) | (ts <= 0)] = np.inf
                axis = np.argmin(ts, axis=0)
                t = np.take_along_axis(ts, axis[None], 0)[0]
                side = np.take_along_axis(d, axis[None], 0)[0] > 0
                surface = 2 * axis + side
            else:
                tg = np.where(d[1] > 0, (self.ground_y - c[1]) / d[1], np.inf)
                a = np.einsum("ij,ij->j", d, d)
                b = c @ d
                cc = float(c @ c) - self.dome_r ** 2
                ts = (-b + np.sqrt(b * b - a * cc)) / a
                ground = tg < ts
                t = np.where(ground, tg, ts)
                surface = np.where(ground, 3, 6)
        return t, surface, c[:, None] + t * d, d

    def _render_numpy(self, pose_wc, weights, flow_poses, depth):
        pose_wc = np.asarray(pose_wc, dtype=np.float64)
        t, surface, p, d = self._hit(pose_wc)
        mx, my = cube_coordinates(p, self.cube_n)
        flags = dict(interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        mx = mx.reshape(self._shape).astype(np.float32)
        my = my.reshape(self._shape).astype(np.float32)
        # texture coordinates: the fractional tile position of P's in-plane coordinates
        n = p.shape[1]
        col = p[COL_AXIS[surface], np.arange(n)] / self.world.tile_m
        row = p[ROW_AXIS[surface], np.arange(n)] / self.world.tile_m
        normal = np.abs(d[np.minimum(surface // 2, 2), np.arange(n)])
        footprint = t * np.linalg.norm(d, axis=0) / (self.K[0, 0] * normal)
        texel = self.world.tile_m / self.tile_px
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.nan_to_num(footprint / texel, nan=0.0, posinf=0.0)
        ratio[surface == 6] = 0.0
        l0 = np.zeros(n, np.int64)
        for j in range(1, MIP_LEVELS + 1):
            l0 += ratio >= 2.0 ** j
        full = l0 >= MIP_LEVELS
        l1 = np.where(full, l0, l0 + 1)
        blend = np.where(full, 0.0, np.clip(ratio / 2.0 ** l0 - 1.0, 0.0, 1.0))
        blend = blend.reshape(self._shape).astype(np.float32)
        mods = []
        for level in (l0, l1):
            size = self.tile_px >> level
            tx = (col - np.floor(col)) * size + 0.5
            ty = self.tile_rows[surface] + self.mip_rows[level] + (row - np.floor(row)) * size + 0.5
            mods.append(cv2.remap(self.tiles, tx.reshape(self._shape).astype(np.float32),
                                  ty.reshape(self._shape).astype(np.float32), **flags))
        mod = mods[0] + blend * (mods[1] - mods[0])
        knee = np.float32(self.world.knee)
        rad = np.zeros(self._shape, np.float32)
        for cube, wgt in zip(self.cubes, weights):
            lum = cv2.remap(cube, mx, my, **flags)
            lit = np.minimum(lum, knee)
            rad += np.float32(wgt) * (lit * mod + (lum - lit))
        dep = t.reshape(self._shape).astype(np.float32) if depth else None
        flow = None
        if flow_poses is not None:
            ends = [self.project(q, p) for q in flow_poses]
            full = (ends[1] - ends[0]).reshape((2,) + self._shape).astype(np.float32)
            flow = np.ascontiguousarray(full[:, ::FLOW_STEP, ::FLOW_STEP])
        return rad, dep, flow

    def motion_bound_px(self, pose_a, pose_b) -> float:
        """An upper bound of any pixel's image motion from ``pose_a`` to ``pose_b``, pixels:
        ``f (1 + r^2) (theta + |dc| sqrt(1 + r^2) / d)`` with ``theta`` the rotation angle,
        ``r`` the corner's normalised radius and ``d`` the camera's distance to the nearest
        proxy surface (so a still or slow camera skips the motion pass)."""
        a, b = np.asarray(pose_a, dtype=np.float64), np.asarray(pose_b, dtype=np.float64)
        cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
        theta = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        c = a[:3, 3]
        if self.mode == 0:
            d = float(min(np.min(c - self.lo), np.min(self.hi - c)))
        else:
            d = float(self.ground_y - c[1])
        k = self.K
        r2 = ((self.width - 1 - k[0, 2]) ** 2 + (self.height - 1 - k[1, 2]) ** 2) / k[0, 0] ** 2
        shift = float(np.linalg.norm(b[:3, 3] - c))
        return k[0, 0] * (1.0 + r2) * (theta + shift * np.sqrt(1.0 + r2) / max(d, 1e-6))

    def project(self, pose_wc, points) -> np.ndarray:
        """Pixel coordinates (2, N) of world points (3, N) seen from ``pose_wc``."""
        pose_wc = np.asarray(pose_wc, dtype=np.float64)
        cam = pose_wc[:3, :3].T @ (np.asarray(points, dtype=np.float64)
                                   - pose_wc[:3, 3][:, None])
        uvw = self.K @ cam
        return uvw[:2] / uvw[2]
