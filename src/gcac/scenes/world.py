"""Worlds: a 2:1 HDR map projected from its capture point onto proxy geometry, a 6-DoF path.

A panorama holds the light arriving at one point from every direction. Projected back from
that point (the world's origin) onto a proxy of the surroundings, it becomes a 3-D scene a
camera can move through: every surface point ``P`` has the radiance of the map's texel in
direction ``P`` (the light the capture point saw there), times a tiling albedo modulation
from a real surface photograph (:mod:`gcac.scenes.textures`) for fine detail. Two proxies:

- :class:`Room`: a box (indoor maps): walls, floor, ceiling;
- :class:`Ground`: a ground plane under a distant dome (outdoor maps): the sky and the far
  scene are on a sphere of ``dome_radius_m``.

World axes are the panorama's (x east, y down, z north; the capture point at the origin,
:mod:`gcac.scenes.panorama`); the camera moves along a path ``t_s -> pose_wc``
(:mod:`gcac.scenes.trajectories`) and is a pinhole of ``hfov_deg``.

Map radiance up to ``knee`` (1 = a white diffuser under the world's lux) is lit surface and
gets the albedo modulation; above it, light sources (windows, lamps, the sun, the sky),
which do not. A second map ``emission`` (same shape, e.g. lamps added for a night street)
is scaled by ``emit(t)`` as a :class:`~gcac.scenes.Scene`'s.

Rendering: :mod:`gcac.scenes.world_render`.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from . import trajectories
from .cubemap import build_cube
from .light import Constant
from .panorama import is_panorama

__all__ = ["Room", "Ground", "World", "check_pose", "check_path", "from_map", "MAP_DEFAULTS",
           "SURFACES"]

#: Surface ids of the proxy (kernel order): the box faces by axis and sign, then the dome.
SURFACES = ("west", "east", "ceiling", "floor", "south", "north", "dome")
#: Closest a path may come to a wall, floor or ceiling, metres.
WALL_MARGIN_M = 0.2


def _finite_positive(**values) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float, np.number)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")


@dataclass(frozen=True)
class Room:
    """A box room around the capture point (indoor maps).

    Parameters
    ----------
    width_m, length_m, height_m : float
        Extent along x (east-west), z (north-south) and y (floor to ceiling), metres.
    capture_height_m : float
        Height of the map's capture point above the floor, metres (< height_m).
    centre_x_m, centre_z_m : float
        The room's centre relative to the capture point, metres.
    """

    width_m: float = 8.0
    length_m: float = 12.0
    height_m: float = 3.5
    capture_height_m: float = 1.6
    centre_x_m: float = 0.0
    centre_z_m: float = 0.0

    def __post_init__(self) -> None:
        _finite_positive(width_m=self.width_m, length_m=self.length_m, height_m=self.height_m,
                         capture_height_m=self.capture_height_m)
        if self.capture_height_m >= self.height_m:
            raise ValueError(f"capture_height_m ({self.capture_height_m}) must be below the "
                             f"ceiling, height_m = {self.height_m}")
        for name in ("centre_x_m", "centre_z_m"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
        if abs(self.centre_x_m) >= self.width_m / 2 or abs(self.centre_z_m) >= self.length_m / 2:
            raise ValueError("centre_x_m / centre_z_m: the capture point must lie inside the room")

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``: the box's corners, metres, float64 (3,) each."""
        lo = np.array([self.centre_x_m - self.width_m / 2, self.capture_height_m - self.height_m,
                       self.centre_z_m - self.length_m / 2])
        hi = np.array([self.centre_x_m + self.width_m / 2, self.capture_height_m,
                       self.centre_z_m + self.length_m / 2])
        return lo, hi

    def why_outside(self, c: np.ndarray) -> str:
        """Why a camera at ``c`` is not inside the room (``WALL_MARGIN_M`` inside), or ``""``."""
        lo, hi = self.bounds
        if np.all(c > lo + WALL_MARGIN_M) and np.all(c < hi - WALL_MARGIN_M):
            return ""
        return (f"position {np.round(c, 2).tolist()} m is not {WALL_MARGIN_M} m inside the "
                f"room [{lo.round(2).tolist()}, {hi.round(2).tolist()}]")


@dataclass(frozen=True)
class Ground:
    """A ground plane under a distant dome (outdoor maps).

    Parameters
    ----------
    capture_height_m : float
        Height of the capture point above the ground, metres.
    dome_radius_m : float
        Radius of the sky / far-scene sphere around the capture point, metres.
    extent_m : float
        Farthest a camera may move from the capture point horizontally, metres: beyond a
        few tens of metres the map's view of the ground (seen from the capture point) no
        longer holds.
    """

    capture_height_m: float = 1.7
    dome_radius_m: float = 300.0
    extent_m: float = 40.0

    def __post_init__(self) -> None:
        _finite_positive(capture_height_m=self.capture_height_m,
                         dome_radius_m=self.dome_radius_m, extent_m=self.extent_m)
        if self.extent_m >= 0.8 * self.dome_radius_m:
            raise ValueError(f"extent_m ({self.extent_m}) must be below 0.8 x the dome radius "
                             f"({self.dome_radius_m})")

    def why_outside(self, c: np.ndarray) -> str:
        """Why a camera at ``c`` is not over the ground inside ``extent_m``, or ``""``."""
        if c[1] >= self.capture_height_m - 0.1:
            return (f"position {np.round(c, 2).tolist()} m is at or below the ground "
                    f"(y = {self.capture_height_m} m, y down)")
        if math.hypot(c[0], c[2]) > self.extent_m:
            return (f"position {np.round(c, 2).tolist()} m is farther than extent_m = "
                    f"{self.extent_m} m from the capture point")
        return ""


_EYE3, _LAST_ROW = np.eye(3), np.array([0.0, 0.0, 0.0, 1.0])


def check_pose(m, proxy, t_s: float, *, what: str = "path") -> np.ndarray:
    """``m`` as a float64 (4, 4) pose; ValueError naming ``what`` and ``t_s`` when it is not
    a finite rigid transform or its camera is outside the ``proxy``."""
    m = np.asarray(m, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise ValueError(f"{what}: at t = {t_s:.2f} s the pose is not a finite 4x4 matrix")
    r = m[:3, :3]
    if (np.abs(r @ r.T - _EYE3).max() > 1e-6 or abs(np.linalg.det(r) - 1) > 1e-6
            or np.abs(m[3] - _LAST_ROW).max() > 1e-8):
        raise ValueError(f"{what}: at t = {t_s:.2f} s the pose is not a rigid transform "
                         "(rotation block orthonormal with det 1, last row 0 0 0 1)")
    why = proxy.why_outside(m[:3, 3])
    if why:
        raise ValueError(f"{what}: at t = {t_s:.2f} s the camera leaves the world: {why}")
    return m


def check_path(path, proxy, *, duration_s: float | None = None, step_s: float = 0.02,
               what: str = "path") -> None:
    """Raise ValueError naming ``what`` when a pose is not a finite rigid transform or the
    camera leaves the ``proxy`` (:func:`check_pose`); sampled every ``step_s`` over one
    period of the path (its ``period_s``; else ``duration_s``, default 60 s). A pose past
    that horizon is checked when it is rendered (:meth:`World.pose`)."""
    horizon = duration_s or getattr(path, "period_s", None) or 60.0
    for t in np.arange(0.0, horizon + step_s / 2, step_s):
        check_pose(path(float(t)), proxy, float(t), what=what)


@dataclass(frozen=True, eq=False)
class World:
    """A moving-camera world for :class:`~gcac.cameras.simulated.SimulatedCamera`.

    Parameters
    ----------
    name : str
    radiance : ndarray of shape (H, 2 H), float32
        The equirectangular map, linear, 1 = a white diffuser under ``lux``.
    proxy : Room or Ground
    path : callable ``t_s -> pose_wc`` (4, 4)
        Camera-to-world pose over time (:mod:`gcac.scenes.trajectories`).
    lux : float
        Illuminance, lux (> 0).
    light, emit : callable ``t_s -> factor``
        Scripts of ``radiance`` and of ``emission`` (:mod:`gcac.scenes.light`).
    emission : ndarray of shape (H, 2 H), optional
        A second map (added light sources), scaled by ``emit``.
    surfaces : dict
        Texture name (:data:`gcac.scenes.textures.TEXTURES`) or None per surface kind:
        ``"floor"``, ``"ceiling"``, ``"walls"`` (Room) or ``"ground"`` (Ground).
    tile_m : float
        Size of one texture repeat on a surface, metres.
    texel_m : float
        Texture texel size, metres (about a pixel's footprint at 3 m for a 60-degree,
        640-pixel camera: 5 mm).
    knee : float
        Map radiance above which a texel is a light source (no albedo modulation).
    hfov_deg : float
        The camera's horizontal field of view, degrees.
    """

    name: str
    radiance: np.ndarray
    proxy: Room | Ground
    path: Callable
    lux: float = 100.0
    light: Callable = Constant()
    emit: Callable = Constant()
    emission: np.ndarray | None = None
    surfaces: dict = field(default_factory=dict)
    tile_m: float = 2.0
    texel_m: float = 0.005
    knee: float = 1.0
    hfov_deg: float = 60.0

    projection = "world"

    def __post_init__(self) -> None:
        rad = np.asarray(self.radiance)
        if rad.ndim != 2 or not is_panorama(rad.shape) or min(rad.shape) < 16:
            raise ValueError(f"radiance: a world needs a 2:1 equirectangular map (width = 2 x "
                             f"height, at least 32x16), got shape {rad.shape}")
        for label, arr in (("radiance", rad), ("emission", self.emission)):
            if arr is None:
                continue
            arr = np.asarray(arr)
            if arr.shape != rad.shape:
                raise ValueError(f"emission shape {arr.shape} differs from radiance {rad.shape}")
            if not np.issubdtype(arr.dtype, np.floating) or not np.all(np.isfinite(arr)) \
                    or float(arr.min()) < 0:
                raise ValueError(f"{label} must be finite float radiance >= 0")
        if not isinstance(self.proxy, (Room, Ground)):
            raise ValueError(f"proxy must be a Room or a Ground, got {type(self.proxy).__name__}")
        _finite_positive(lux=self.lux, tile_m=self.tile_m, texel_m=self.texel_m, knee=self.knee)
        if not 0 < self.hfov_deg < 170:
            raise ValueError(f"hfov_deg must be in (0, 170) degrees, got {self.hfov_deg}")
        if not (callable(self.light) and callable(self.emit) and callable(self.path)):
            raise ValueError("light, emit and path must be callables of time in seconds")
        kinds = ("floor", "ceiling", "walls") if isinstance(self.proxy, Room) else ("ground",)
        for key in self.surfaces:
            if key not in kinds:
                raise ValueError(f"surfaces: {key!r} is not a surface of a "
                                 f"{type(self.proxy).__name__} (accepted: {', '.join(kinds)})")
        object.__setattr__(self, "radiance", _readonly(rad))
        if self.emission is not None:
            object.__setattr__(self, "emission", _readonly(self.emission))
        check_path(self.path, self.proxy)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the map."""
        return self.radiance.shape

    def replace(self, **changes) -> "World":
        """A copy with some fields changed (``lux=``, ``light=``, ``path=`` ...)."""
        return dataclasses.replace(self, **changes)

    def pose(self, t_s: float) -> np.ndarray:
        """Camera-to-world pose at ``t_s``, float64 (4, 4); ValueError naming ``path`` when
        it is not a finite rigid transform inside the proxy (:func:`check_pose`: the path
        was sampled over one horizon when the world was made, a render may go past it)."""
        return check_pose(self.path(t_s), self.proxy, float(t_s))

    def factors(self, t_s: float) -> tuple[float, float]:
        """``(light(t), emit(t))``."""
        return float(self.light(t_s)), float(self.emit(t_s))

    def cubes(self) -> list:
        """Cube-map atlases of ``radiance`` (and ``emission``), built once per map."""
        return [_cube(self.radiance)] + ([] if self.emission is None else [_cube(self.emission)])


def _readonly(arr) -> np.ndarray:
    out = np.ascontiguousarray(arr, dtype=np.float32)
    if out.flags.writeable:
        out = out.copy() if out is arr else out
        out.setflags(write=False)
    return out


_CUBES: dict = {}


def _cube(arr: np.ndarray) -> np.ndarray:
    """The cube atlas of a read-only map, cached by the array's identity (maps are shared
    between the worlds of a run, e.g. one per controller)."""
    key = id(arr)
    hit = _CUBES.get(key)
    if hit is None or hit[0] is not arr:
        if len(_CUBES) > 8:
            _CUBES.clear()
        hit = (arr, build_cube(arr))
        _CUBES[key] = hit
    return hit[1]


#: Proxy and textures per known map (file stem without the resolution suffix).
MAP_DEFAULTS = {
    "peppermint_powerplant": (Room(16.0, 24.0, 8.0, 1.7), {"floor": "concrete",
                                                           "walls": "brick", "ceiling": None}),
    "st_fagans_interior": (Room(9.0, 12.0, 4.5, 1.6), {"floor": "planks", "walls": "plaster",
                                                      "ceiling": "wood"}),
    "drachenfels_cellar": (Room(5.0, 14.0, 3.0, 1.5), {"floor": "gravel", "walls": "rock",
                                                      "ceiling": "rock"}),
    "royal_esplanade": (Room(14.0, 40.0, 9.0, 1.7), {"floor": "paving", "walls": "concrete",
                                                    "ceiling": None}),
    "noon_grass": (Ground(1.7), {"ground": "grass"}),
    "venice_sunset": (Ground(1.8), {"ground": "paving"}),
    "moonless_golf": (Ground(1.7), {"ground": "grass"}),
    "san_giuseppe_bridge": (Ground(1.7), {"ground": "paving"}),
    "spruit_sunrise": (Ground(1.7), {"ground": "grass"}),
}


def _map_key(path) -> str:
    stem = Path(path).stem
    for suffix in ("_4k_from_gainmap", "_1k", "_2k", "_4k"):
        if stem.endswith(suffix):
            return stem[: -len(suffix)]
    return stem


@lru_cache(maxsize=8)
def _load_map(path: str, mtime: float) -> np.ndarray:
    from .radiance import load_hdr
    bgr = load_hdr(path)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    if not is_panorama(gray.shape):
        h, w = gray.shape
        raise ValueError(f"map: a world needs a 2:1 equirectangular map (width = 2 x height), "
                         f"{path} is {w}x{h}")
    med = float(np.median(gray[gray > 0])) if np.any(gray > 0) else 1.0
    gray *= np.float32(0.18 / med)
    gray.setflags(write=False)
    return gray


def _outdoor(gray: np.ndarray) -> bool:
    """A guess for an unknown map: its zenith (latitude above 60 deg) is sky, brighter than
    twice the map's median (0.18 after scaling), where a room's ceiling is darker."""
    top = gray[: max(1, gray.shape[0] // 6)]
    return float(np.median(top)) > 0.36


def from_map(file, *, path="walk", lux: float = 100.0, proxy=None, surfaces=None,
             name: str | None = None, speed: float | None = None,
             duration_s: float | None = None, **world) -> World:
    """A :class:`World` from a 2:1 radiance-map file.

    Parameters
    ----------
    file : str or Path
        The map (:func:`gcac.scenes.load_hdr`), scaled so its median is 0.18.
    path : str or callable
        A path kind (``walk``, ``drive``, ``turn``, ``shake``:
        :func:`gcac.scenes.trajectories.make_path`, started so it fits the proxy) or a
        callable ``t_s -> pose_wc``.
    lux : float
        Illuminance the map's median is an 18 % grey under, lux.
    proxy : Room, Ground or {"room", "ground"}, optional
        Default: :data:`MAP_DEFAULTS` for a known map, else a guess from its zenith.
    surfaces : dict, optional
        Textures per surface (:class:`World`); default per map, or concrete / plaster /
        grass.
    speed, duration_s : float, optional
        The path's speed and duration (:func:`~gcac.scenes.trajectories.make_path`).
    **world
        Other :class:`World` fields (``light``, ``emit``, ``tile_m``, ``hfov_deg`` ...).

    Raises
    ------
    ValueError
        A map that is not 2:1 (``map``), a path leaving the proxy (``path``), or a bad
        field (named).
    """
    file = Path(file)
    if not file.is_file():
        raise FileNotFoundError(f"radiance map {file} does not exist")
    gray = _load_map(str(file.resolve()), file.stat().st_mtime)
    known = MAP_DEFAULTS.get(_map_key(file))
    if proxy is None or isinstance(proxy, str):
        if proxy not in (None, "room", "ground"):
            raise ValueError(f'proxy must be a Room, a Ground, "room" or "ground", got {proxy!r}')
        kind = proxy or ("known" if known else ("ground" if _outdoor(gray) else "room"))
        proxy = known[0] if kind == "known" else (Room() if kind == "room" else Ground())
        if known and not isinstance(proxy, type(known[0])):
            proxy = Room() if isinstance(proxy, Room) else Ground()
    if surfaces is None:
        if known and isinstance(proxy, type(known[0])):
            surfaces = dict(known[1])
        else:
            surfaces = ({"floor": "concrete", "walls": "plaster", "ceiling": None}
                        if isinstance(proxy, Room) else {"ground": "grass"})
    if isinstance(path, str):
        path = default_path(path, proxy, speed=speed, duration_s=duration_s)
    elif speed is not None or duration_s is not None:
        raise ValueError("speed / duration_s apply to a path kind given by name")
    try:
        return World(name or file.stem, gray, proxy, path, lux=lux, surfaces=surfaces, **world)
    except TypeError as exc:
        raise ValueError(f"world: {exc}") from None


def default_path(kind: str, proxy, *, speed=None, duration_s=None, **params):
    """A path ``kind`` fitted to ``proxy``: along the room's long axis from near one end
    (a walk's leg shortened to fit), or from the capture point outdoors."""
    trajectories.check_kind(kind)
    if isinstance(proxy, Room):
        lo, hi = proxy.bounds
        cx = (lo[0] + hi[0]) / 2
        spare = (hi[2] - lo[2]) - 2 * WALL_MARGIN_M - 1.0
        y = 0.0 if proxy.capture_height_m > 0.6 else -0.3
        starts = {"walk": (cx, y, lo[2] + WALL_MARGIN_M + 0.5), "drive": (cx, y, 0.0),
                  "turn": (cx, y, 0.0), "shake": (cx, y, 0.0)}
        params.setdefault("start", starts[kind])
        if kind == "walk":
            v = speed or trajectories.Walk.speed_m_s
            leg = duration_s or trajectories.Walk.duration_s
            duration_s = min(leg, spare / v)
        if kind == "drive":
            raise ValueError("path: a drive needs an outdoor world (a Ground proxy); "
                             "accepted in a room: walk, turn, shake")
    else:
        params.setdefault("start", {"walk": (0.0, 0.0, -3.0), "drive": (-4.0, 0.5, -12.0)}
                          .get(kind, (0.0, 0.0, 0.0)))
    return trajectories.make_path(kind, speed=speed, duration_s=duration_s, **params)
