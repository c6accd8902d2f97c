"""Equirectangular panoramas seen by a rotating pinhole camera.

A 2:1 radiance map covers the whole sphere of directions: map column ``j`` holds longitude
``lon = 2 pi (j + 0.5) / W - pi`` (0 at the map's centre column, east to the right) and
row ``i`` latitude ``lat = pi / 2 - pi (i + 0.5) / H`` (up positive). World axes follow
OpenCV's camera: ``x`` east (right), ``y`` down, ``z`` north (forward at yaw 0); a direction
``d`` has ``lon = atan2(d_x, d_z)``, ``lat = atan2(-d_y, hypot(d_x, d_z))``.

A view is ``(yaw_deg, pitch_deg, hfov_deg)`` (:class:`~gcac.scenes.paths.Sweep`): the camera
turns right by ``yaw`` and up by ``pitch``; camera-to-world rotation
``R = R_y(yaw) R_x(-pitch)``. The pinhole has ``f = (W / 2) / tan(hfov / 2)`` pixels and
its optical centre at ``((W - 1) / 2, (H - 1) / 2)`` (OpenCV's pixel-centre convention)::

    K = [[f, 0, cx], [0, f, cy], [0, 0, 1]],   pixel ~ K R^T d   (the "homography" A)

so the true motion between two frames is ``A_2 A_1^-1 = K R_2^T R_1 K^-1`` (``K R2 R1^T
K^-1`` in world-to-camera rotations), exact for a pure rotation:
:func:`gcac.evaluate.tracking.relative_homographies` of the per-frame ``A`` gives it.

Rendering (:class:`Renderer`): the map coordinates of every pixel come from the ray
directions on a coarse grid (exact ``atan2``) upsampled bilinearly (``cv2.warpAffine``);
the coordinate field is smooth (no pole in view, the longitude seam handled by a map
padded to 2 W). The grid spacing is ``f cos(reach) / 70`` pixels (2 to :data:`GRID_PX`;
``reach`` the view's highest latitude): about 0.8 deg of view, finer towards the poles,
where longitude bends fastest; the interpolation error then stays below 0.01 map pixel at
640 x 480 and 0.02 at 320 x 240 (``tests/test_panorama.py``), while exact per-pixel
``atan2`` in numpy costs ~45 ms a frame. The map is then sampled with ``cv2.remap``
(bilinear, float weights).

Views must stay clear of the poles, ``|pitch| + vfov / 2 < 90`` degrees (:func:`check_path`):
an equirectangular map's polar rows are a few source pixels stretched over the whole width.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["GRID_PX", "POLE_MARGIN_DEG", "is_panorama", "rotation", "intrinsics",
           "homography", "vertical_fov_deg", "check_view", "check_path", "Renderer"]

#: Widest spacing of the exactly computed ray grid, pixels (module docstring).
GRID_PX = 8
_GRID_PX_PER_F = 1.0 / 70.0
#: Closest a view's edge may come to a pole, degrees.
POLE_MARGIN_DEG = 0.5
#: Tolerance on the 2:1 aspect of an equirectangular map.
_ASPECT_TOL = 0.01


def is_panorama(shape) -> bool:
    """True when a map of ``shape`` (H, W) is 2:1 (an equirectangular panorama)."""
    h, w = shape[:2]
    return h > 0 and abs(w / h - 2.0) <= _ASPECT_TOL * 2.0


def rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Camera-to-world rotation ``R_y(yaw) R_x(-pitch)``, float64 (3, 3)."""
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    ry = np.array([[math.cos(y), 0.0, math.sin(y)], [0.0, 1.0, 0.0],
                   [-math.sin(y), 0.0, math.cos(y)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(p), -math.sin(p)],
                   [0.0, math.sin(p), math.cos(p)]])
    return ry @ rx


def intrinsics(hfov_deg: float, width: int, height: int) -> np.ndarray:
    """Pinhole matrix ``K`` of a ``width`` x ``height`` camera of horizontal field of view
    ``hfov_deg`` (square pixels), float64 (3, 3)."""
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0],
                     [0.0, 0.0, 1.0]])


def homography(view, width: int, height: int) -> np.ndarray:
    """``A = K R^T``: world direction -> pixel (homogeneous), float64 (3, 3)."""
    yaw, pitch, hfov = view
    return intrinsics(hfov, width, height) @ rotation(yaw, pitch).T


def vertical_fov_deg(hfov_deg: float, width: int, height: int) -> float:
    """Vertical field of view of a ``width`` x ``height`` pinhole of ``hfov_deg``, degrees."""
    return math.degrees(2.0 * math.atan(math.tan(math.radians(hfov_deg) / 2.0) * height / width))


def check_view(view, width: int, height: int) -> str:
    """Why ``view = (yaw_deg, pitch_deg, hfov_deg)`` cannot be rendered, or ``""``."""
    yaw, pitch, hfov = (float(v) for v in view)
    if not all(map(math.isfinite, (yaw, pitch, hfov))):
        return f"the view (yaw, pitch, hfov) = {view} is not finite"
    if not 0.0 < hfov < 180.0:
        return f"hfov_deg = {hfov} is outside (0, 180) degrees"
    reach = abs(pitch) + vertical_fov_deg(hfov, width, height) / 2.0
    if reach > 90.0 - POLE_MARGIN_DEG:
        return (f"pitch {pitch:.1f} deg with a vertical field of view of "
                f"{vertical_fov_deg(hfov, width, height):.1f} deg reaches {reach:.1f} deg, "
                f"outside the map's vertical range (|pitch| + vfov / 2 must stay below "
                f"{90.0 - POLE_MARGIN_DEG:g} deg)")
    return ""


def check_path(path, width: int, height: int, *, duration_s: float = 60.0,
               step_s: float = 0.02) -> None:
    """Raise ValueError naming ``path`` when its views leave the map (:func:`check_view`),
    sampled every ``step_s`` over ``[0, duration_s]`` (a path object may also bound
    itself with ``pitch_range_deg``)."""
    times = np.arange(0.0, duration_s + step_s / 2, step_s)
    for t in times:
        why = check_view(path(float(t)), width, height)
        if why:
            raise ValueError(f"path: at t = {t:.2f} s {why}; accepted: views with hfov_deg in "
                             "(0, 180) that stay clear of the poles")
    rng = getattr(path, "pitch_range_deg", None)
    if rng is not None:
        hfov = float(path(0.0)[2])
        for pitch in rng:
            why = check_view((0.0, pitch, hfov), width, height)
            if why:
                raise ValueError(f"path: {why}; accepted: views that stay clear of the poles")


def _safe_view(view, width: int, height: int) -> tuple[float, float, float]:
    """The view clamped into the renderable range (the control loop's safe fallback)."""
    yaw, pitch, hfov = (float(v) for v in view)
    yaw = yaw if math.isfinite(yaw) else 0.0
    hfov = min(max(hfov if math.isfinite(hfov) else 60.0, 1.0), 170.0)
    limit = 90.0 - POLE_MARGIN_DEG - vertical_fov_deg(hfov, width, height) / 2.0 - 1e-6
    pitch = min(max(pitch if math.isfinite(pitch) else 0.0, -limit), limit)
    return yaw, pitch, hfov


class Renderer:
    """Pinhole views of equirectangular layers at one image size (module docstring).

    Parameters
    ----------
    layers : sequence of ndarray of shape (H, 2 H), float32
        Radiance maps sharing one shape (reflectance, and optionally a second layer).
    width, height : int
        Image size, pixels.
    """

    def __init__(self, layers, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self.map_shape = layers[0].shape
        # Padded to 2 W: a view (no pole in it) spans less than 360 degrees of longitude
        # around its centre, so shifting its x into (0, 2 W) needs no per-pixel wrap.
        self._layers = [np.ascontiguousarray(np.hstack([m, m]), dtype=np.float32)
                        for m in layers]
        self._grids: dict = {}

    def _grid(self, hfov: float, pitch: float):
        """Pixel grid ``(uv (3, n), shape, upsampling matrix)`` for a view (module docstring)."""
        f = intrinsics(hfov, self.width, self.height)[0, 0]
        reach = min(abs(pitch) + vertical_fov_deg(hfov, self.width, self.height) / 2.0, 89.0)
        step = int(min(max(f * math.cos(math.radians(reach)) * _GRID_PX_PER_F, 2), GRID_PX))
        if step not in self._grids:
            gw = -(-(self.width - 1) // step) + 1
            gh = -(-(self.height - 1) // step) + 1
            u, v = np.meshgrid(np.arange(gw) * float(step), np.arange(gh) * float(step))
            self._grids[step] = (np.stack([u.ravel(), v.ravel(), np.ones(u.size)]), (gh, gw),
                                 np.array([[1.0 / step, 0.0, 0.0], [0.0, 1.0 / step, 0.0]]))
        return self._grids[step]

    def coordinates(self, view, *, offset_px=(0.0, 0.0), exact: bool = False):
        """Map coordinates ``(map_x, map_y)`` of every pixel, float32 (height, width) each,
        in the 2 W-padded map; pixel ``(u, v)`` looks along ``K^-1 (u + ox, v + oy, 1)``.
        ``exact=True`` computes every pixel's ``atan2`` (slow; for tests)."""
        yaw, pitch, hfov = _safe_view(view, self.width, self.height)
        h_map, w_map = self.map_shape
        k = intrinsics(hfov, self.width, self.height)
        k[0, 2] -= float(offset_px[0])
        k[1, 2] -= float(offset_px[1])
        if exact:
            u, v = np.meshgrid(np.arange(self.width, dtype=np.float64),
                               np.arange(self.height, dtype=np.float64))
            uv = np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
            shape = (self.height, self.width)
        else:
            uv, shape, up = self._grid(hfov, pitch)
        # K^-1 (u, v, 1), then pitch only: longitude relative to the view's yaw stays
        # inside (-pi, pi).
        rays = np.stack([(uv[0] - k[0, 2]) / k[0, 0], (uv[1] - k[1, 2]) / k[1, 1], uv[2]])
        d = rotation(0.0, pitch) @ rays
        lon = np.arctan2(d[0], d[2])
        lat = np.arctan2(-d[1], np.hypot(d[0], d[2]))
        centre = ((math.radians(yaw) + math.pi) / (2 * math.pi) * w_map) % w_map
        if centre < w_map / 2:
            centre += w_map
        mx = (centre + lon / (2 * math.pi) * w_map - 0.5).reshape(shape).astype(np.float32)
        my = ((math.pi / 2 - lat) / math.pi * h_map - 0.5).reshape(shape).astype(np.float32)
        if exact:
            return mx, my
        size = (self.width, self.height)
        flags = dict(flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                     borderMode=cv2.BORDER_REPLICATE)
        return cv2.warpAffine(mx, up, size, **flags), cv2.warpAffine(my, up, size, **flags)

    def render(self, view, weights, *, offset_px=(0.0, 0.0)) -> np.ndarray:
        """``sum_k weights[k] * layer_k`` seen from ``view``, float32 (height, width)."""
        mx, my = self.coordinates(view, offset_px=offset_px)
        flags = dict(interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        out = cv2.remap(self._layers[0], mx, my, **flags)
        out *= np.float32(weights[0])
        for layer, w in zip(self._layers[1:], weights[1:]):
            out = cv2.scaleAdd(cv2.remap(layer, mx, my, **flags), float(w), out)
        return out
