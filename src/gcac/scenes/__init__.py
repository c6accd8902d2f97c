"""HDR scenes for the simulated camera, their illumination scripts and paths.

Procedural scenes (office, corridor, sunset, tunnel, static, flat) and real-map scenes
(:mod:`gcac.scenes.real`: Poly Haven panoramas seen by a rotating camera, hall, sunrise,
cloud, lights, entrance, dusk, night).

A :class:`Scene` is a linear HDR radiance map (float32, a few times larger than the view,
textured, with a dynamic range no single exposure holds) plus an illumination script
``light(t_s) -> factor`` and a camera path ``path(t_s) -> (x, y, zoom)`` (on a panorama
``(yaw_deg, pitch_deg, hfov_deg)``). Photometric units and the lux constant:
:mod:`gcac.scenes._scene`.

>>> import gcac.scenes
>>> scene = gcac.scenes.get("corridor", lux=50)       # doctest: +SKIP
>>> gcac.scenes.names()                               # doctest: +SKIP
('cloud', 'corridor', 'dusk', 'entrance', 'flat', 'hall', 'lights', 'memorial', 'night',
 'office', 'static', 'sunrise', 'sunset', 'tunnel')

Any path ending in ``.hdr`` / ``.pic`` / ``.exr`` given to :func:`get` is read with
:func:`from_file`: a 2:1 map is a panorama (:mod:`gcac.scenes.panorama`), any other a
flat picture. ``"MAP.hdr:walk"`` (or ``get("MAP.hdr", path="walk")``) is a
:class:`~gcac.scenes.world.World` instead: the map projected onto a proxy room or ground,
seen by a camera moving along a path kind (``walk``, ``drive``, ``turn``, ``shake``:
:mod:`gcac.scenes.trajectories`); :func:`world_spec` writes such a name. The moving-world
scenarios (:mod:`gcac.scenes.scenarios`) are registered by name beside the scenes.
"""
from __future__ import annotations

import math
import numbers
from pathlib import Path

from .._registry import validate_method
from . import light, panorama, paths, trajectories
from ._scene import PHOTONS_PER_LUX_S, Scene
from .corridor import corridor
from .office import office
from .radiance import from_file, load_hdr
from .real import DATA as _DATA, REAL_SCENES, transition
from .scenarios import SCENARIOS
from .static import flat, static
from .sunset import sunset
from .tunnel import tunnel
from .world import World, from_map

_MAP_SUFFIXES = (".hdr", ".pic", ".exr")

__all__ = ["Scene", "PHOTONS_PER_LUX_S", "SCENE_METHODS", "get", "names", "from_file", "load_hdr",
           "memorial", "office", "corridor", "sunset", "tunnel", "static", "flat", "light", "paths",
           "panorama", "transition", "REAL_SCENES", "World", "from_map", "trajectories",
           "world_spec", "SCENARIOS"]


def memorial(*, lux: float = 100.0, path: str | Path | None = None, **kwargs) -> Scene:
    """Debevec's Stanford Memorial Church radiance map (``memorial/memorial.hdr`` in the
    shared data folder, or ``path``): the byte-exact original, whose header starts with a
    ``VIEW=`` line before ``#?RADIANCE`` (read by :func:`load_hdr`)."""
    file = Path(path) if path is not None else _DATA / "memorial" / "memorial.hdr"
    return from_file(file, lux=lux, name="memorial", **kwargs)


#: name -> scene builder ``fn(**params) -> Scene``.
SCENE_METHODS = {"office": office, "corridor": corridor, "sunset": sunset, "tunnel": tunnel,
                 "static": static, "flat": flat, "memorial": memorial, **REAL_SCENES,
                 **SCENARIOS}


#: Path options a world name may carry after its kind (``"MAP.hdr:walk,speed=1.2"``).
WORLD_PATH_OPTIONS = ("speed", "duration_s")


def world_spec(map_file, path: str, *, speed: float | None = None,
               duration_s: float | None = None) -> str:
    """The scene name of the world ``map_file`` seen along path kind ``path``, with its
    ``speed`` and ``duration_s`` when given (:func:`gcac.scenes.trajectories.make_path`):
    ``"MAP.hdr:walk"``, ``"MAP.hdr:walk,speed=1.2,duration_s=8"``; a string, so a bench
    task carries it."""
    trajectories.check_kind(path)
    opts = [f"{key}={_path_option(key, value)!r}"
            for key, value in (("speed", speed), ("duration_s", duration_s)) if value is not None]
    return ",".join([f"{map_file}:{path}", *opts])


def _path_option(key: str, value) -> float:
    """``value`` of path option ``key`` as a float; ValueError naming ``key`` unless it is
    a finite number > 0."""
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not (math.isfinite(value) and value > 0)):
        raise ValueError(f"{key} must be a finite number > 0, got {value!r}")
    return float(value)


def _split_world(key: str):
    """``(map file, path kind, path options)`` of a world name (:func:`world_spec`), or
    None."""
    head, sep, tail = key.rpartition(":")
    kind, *pairs = tail.split(",")
    if not (sep and kind in trajectories.PATH_KINDS and Path(head).suffix.lower() in _MAP_SUFFIXES):
        return None
    opts = {}
    for pair in pairs:
        name, eq, value = pair.partition("=")
        if name not in WORLD_PATH_OPTIONS or not eq or name in opts:
            raise ValueError(f"world {key!r}: path options are {', '.join(WORLD_PATH_OPTIONS)}"
                             f", each once as name=value, got {pair!r}")
        try:
            opts[name] = _path_option(name, float(value))
        except ValueError as exc:
            raise ValueError(f"world {key!r}: {name} must be a finite number > 0, got "
                             f"{value!r}") from exc
    return head, kind, opts


def names() -> tuple[str, ...]:
    """Names :func:`get` accepts (sorted)."""
    return tuple(sorted(SCENE_METHODS))


def get(name: str | Path, **params) -> Scene:
    """The scene called ``name`` built with ``params`` (e.g. ``lux=``, ``seed=``), or the
    radiance map file ``name`` (:func:`from_file`).

    Raises
    ------
    ValueError
        If ``name`` is neither a registered scene nor an existing radiance-map file, or a
        parameter is not accepted by that scene.
    """
    if isinstance(name, (Scene, World)):
        return name.replace(**params) if params else name
    key = str(name)
    world = _split_world(key)
    if world is not None:
        return from_map(world[0], **{"path": world[1], **world[2], **params})
    if key not in SCENE_METHODS and (Path(key).suffix.lower() in _MAP_SUFFIXES
                                     or Path(key).is_file()):
        if isinstance(params.get("path"), str) or callable(params.get("path")):
            return from_map(key, **params)
        return from_file(key, **params)
    try:
        key = validate_method(key, names(), "scene")
    except ValueError as exc:
        raise ValueError(f"{exc}; or the path of a radiance map (.hdr, .exr)") from None
    try:
        return SCENE_METHODS[key](**params)
    except TypeError as exc:
        raise ValueError(f"scene {key!r}: {exc}") from exc
