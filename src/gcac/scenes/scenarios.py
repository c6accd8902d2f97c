"""Moving-world scenarios: real HDR maps on proxy geometry, 6-DoF paths, light scripts.

Each scenario is a :class:`~gcac.scenes.world.World` (:mod:`gcac.scenes.world`) from a map
in ``../shared/data/hdri``; times fit the bench's runs (300-450 frames at up to 60 fps:
5-7.5 s; ``--quick``'s 200 frames see every first change). A map's median is an 18 % grey
under the stated lux. Where the light of surfaces and of light sources (windows, openings,
the sky) change apart, the map is split at the knee (1 = a white diffuser) into a lit layer
(``light``) and an emitter layer (``emit``): :func:`split_emitters`.

==============  =====================  =====  ==================================================
scenario        map                    lux    what happens
==============  =====================  =====  ==================================================
hall-lights     royal_esplanade_2k     150    a hall at night, walking; the lights go off
                                              (-4.6 stops) at 2 s and on at 4 s, every 6 s
night-walk      san_giuseppe_bridge    40     right after sunset: a brisk walk (1.6 m/s),
                _2k                           the light fading 1 stop over 8 s: blur vs noise
dusk-drive      venice_sunset_1k       60     a drive at 8 m/s at dusk, -3 stops over 6 s
tunnel-drive    noon_grass_1k          2000   driving into a tunnel: -6.5 stops in 0.4 s at
                                              1.5 s, out again at 4.5 s (the sky too)
cellar-walk     drachenfels_cellar_1k  30     from the sunlit entrance into the cellar: the
                                              walls -6 stops over 1 s at 1.5 s, the daylight
                                              openings stay; out again at 5 s
window-turn     peppermint_powerplant  80     turning from the dark machinery to the large
                _1k                           windows and back, 45 deg/s
sun-walk        noon_grass_1k          1500   walking out of a building's shade into the sun:
                                              the ground +5 stops over 1 s at 2 s
sun-glare       spruit_sunrise_4k      1500   a fast turn across the low sun, 80 deg/s
steady-walk     royal_esplanade_2k     150    the control case: an indoor walk, constant light
night-street    moonless_golf_2k       3      a night walk between street lamps: pools of
                                              light on the ground, lamp heads, distant lights
==============  =====================  =====  ==================================================

Street lamps (:func:`add_lamps`) are added to the emitter layer: each lights the ground
below it (``cos / r^2`` falloff) and shows a glowing head; the heads are drawn on the
proxy where the map ray through them lands (the dome), so they lack parallax: the pools
on the ground have it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import trajectories
from .._files import data_dir
from .light import Constant, Product, Ramp, Steps
from .world import Ground, World, from_map

__all__ = ["SCENARIOS", "split_emitters", "add_lamps"]


def _hdri(file: str, folder=None):
    return (data_dir() / "hdri" if folder is None else Path(folder)) / file


def split_emitters(world: World) -> World:
    """The world with its map split at the knee: lit surfaces (``min(L, knee)``) in
    ``radiance``, light sources (``L - knee`` above it) in ``emission``."""
    lit = np.minimum(world.radiance, np.float32(world.knee))
    return world.replace(radiance=lit, emission=world.radiance - lit)


def _directions(shape) -> np.ndarray:
    """Unit directions (3, H, W) of the texel centres of an equirectangular map."""
    h, w = shape
    lon = (np.arange(w) + 0.5) / w * 2 * np.pi - np.pi
    lat = np.pi / 2 - (np.arange(h) + 0.5) / h * np.pi
    lon, lat = np.meshgrid(lon, lat)
    return np.stack([np.cos(lat) * np.sin(lon), -np.sin(lat), np.cos(lat) * np.cos(lon)])


def add_lamps(world: World, lamps, *, pool: float = 1.0, head: float = 200.0,
              head_radius_m: float = 0.15, beam: float = 3.0) -> World:
    """Street lamps at world positions ``lamps`` (N, 3), metres, over a Ground world.

    A lamp at height ``h`` over the ground gives the ground below it ``pool`` (white-
    diffuser units, i.e. ``pool`` x the world's lux) falling off as ``cos^(3 + beam)``
    (``cos / r^2`` of a point source, times a downward beam ``cos^beam``); its head is a
    disc of ``head`` radiance. Both go to the emitter layer (``emit`` script).

    Raises
    ------
    ValueError
        If the world's proxy is not a Ground, or a lamp is not above the ground.
    """
    if not isinstance(world.proxy, Ground):
        raise ValueError("add_lamps: lamps stand on a Ground world's ground plane")
    lamps = np.asarray(lamps, dtype=np.float64).reshape(-1, 3)
    ground_y = world.proxy.capture_height_m
    if not np.all(np.isfinite(lamps)) or np.any(lamps[:, 1] >= ground_y):
        raise ValueError("lamps must be finite positions above the ground (y < "
                         f"{ground_y} m, y down)")
    d = _directions(world.shape)
    with np.errstate(divide="ignore"):
        t = np.where(d[1] > 1e-6, ground_y / d[1], np.inf)
    p = d * np.where(np.isfinite(t), t, world.proxy.dome_radius_m)
    extra = np.zeros(world.shape, np.float32)
    on_ground = np.isfinite(t)
    for lamp in lamps:
        height = ground_y - lamp[1]
        r2 = (p[0] - lamp[0]) ** 2 + (p[2] - lamp[2]) ** 2 + height ** 2
        cos = height / np.sqrt(r2)
        extra += np.where(on_ground, pool * cos ** (3.0 + beam), 0.0).astype(np.float32)
        # the head: texels whose direction passes within head_radius_m of the lamp
        dist = np.linalg.norm(lamp)
        along = np.einsum("ihw,i->hw", d, lamp / dist)
        miss = dist * np.sqrt(np.maximum(1.0 - along ** 2, 0.0))
        extra += np.where((along > 0) & (miss < head_radius_m), head, 0.0).astype(np.float32)
    base = world.emission if world.emission is not None else np.zeros(world.shape, np.float32)
    return world.replace(emission=base + extra)


def _map_world(file, *, lux, path, folder=None, **kw) -> World:
    return from_map(_hdri(file, folder), path=path, lux=lux, **kw)


def hall_lights(*, lux: float = 150.0, folder=None, path=None) -> World:
    """A hall at night, walking; the lights go off and on (module table)."""
    light = Steps((2.0, 4.0), (1.0, 0.04, 1.0), period_s=6.0)
    return _map_world("royal_esplanade_2k.hdr", lux=lux, path=path or "walk", folder=folder,
                      light=light, emit=light, name="hall-lights")


def night_walk(*, lux: float = 40.0, folder=None, path=None) -> World:
    """Right after sunset: a brisk walk in a fading light (module table)."""
    light = Ramp(0.0, 8.0, 1.0, 0.5)
    return _map_world("san_giuseppe_bridge_2k.hdr", lux=lux, folder=folder, light=light,
                      emit=light, name="night-walk",
                      path=path or trajectories.Walk(start=(0.0, 0.0, -6.0), speed_m_s=1.6,
                                                     duration_s=6.0))


def dusk_drive(*, lux: float = 60.0, folder=None, path=None) -> World:
    """A drive at dusk, -3 stops over 6 s (module table)."""
    light = Ramp(0.0, 6.0, 1.0, 0.125)
    return _map_world("venice_sunset_1k.hdr", lux=lux, folder=folder, light=light, emit=light,
                      name="dusk-drive",
                      path=path or trajectories.Drive(start=(-4.0, 0.5, -14.0), speed_m_s=8.0,
                                                      duration_s=2.5))


def tunnel_drive(*, lux: float = 2000.0, folder=None, path=None) -> World:
    """Into a tunnel and out again by car, 6.5 stops (module table)."""
    drop = 2.0 ** -6.5
    light = Product((Ramp(1.5, 1.9, 1.0, drop), Ramp(4.5, 4.9, 1.0, 1.0 / drop)))
    return _map_world("noon_grass_1k.hdr", lux=lux, folder=folder, light=light, emit=light,
                      name="tunnel-drive",
                      path=path or trajectories.Drive(start=(-4.0, 0.5, -14.0), speed_m_s=7.0,
                                                      duration_s=3.0))


def cellar_walk(*, lux: float = 30.0, folder=None, path=None) -> World:
    """From the sunlit entrance into the cellar and out (module table)."""
    sun = 64.0
    light = Product((Ramp(1.5, 2.5, sun, 1.0), Ramp(5.0, 6.0, 1.0, sun)))
    world = _map_world("drachenfels_cellar_1k.hdr", lux=lux, folder=folder,
                       path=path or "walk", name="cellar-walk")
    return split_emitters(world).replace(light=light, emit=Constant())


def window_turn(*, lux: float = 80.0, folder=None, path=None) -> World:
    """Turning towards the bright windows and back (module table)."""
    return _map_world("peppermint_powerplant_1k.hdr", lux=lux, folder=folder,
                      name="window-turn",
                      path=path or trajectories.Turn(start=(0.0, 0.0, 0.0), heading_deg=-20.0,
                                                     amplitude_deg=70.0, speed_deg_s=45.0))


def sun_walk(*, lux: float = 1500.0, folder=None, path=None) -> World:
    """Out of the shade into the sun (module table)."""
    light = Ramp(2.0, 3.0, 2.0 ** -5, 1.0)
    world = _map_world("noon_grass_1k.hdr", lux=lux, folder=folder, name="sun-walk",
                       path=path or trajectories.Walk(start=(0.0, 0.0, -4.0), speed_m_s=1.3,
                                                      duration_s=6.0, pitch_deg=-10.0))
    return split_emitters(world).replace(light=light, emit=Constant())


def sun_glare(*, lux: float = 1500.0, folder=None, path=None) -> World:
    """A fast turn across the low sun (module table)."""
    return _map_world("spruit_sunrise_4k_from_gainmap.hdr", lux=lux, folder=folder,
                      name="sun-glare",
                      path=path or trajectories.Turn(start=(0.0, 0.0, 0.0), heading_deg=-20.0,
                                                     amplitude_deg=70.0, speed_deg_s=80.0,
                                                     pitch_deg=3.0))


def steady_walk(*, lux: float = 150.0, folder=None, path=None) -> World:
    """The control case: an indoor walk in constant light (module table)."""
    return _map_world("royal_esplanade_2k.hdr", lux=lux, path=path or "walk", folder=folder,
                      name="steady-walk")


def night_street(*, lux: float = 3.0, folder=None, path=None) -> World:
    """A night walk between street lamps (module table)."""
    walk = path or trajectories.Walk(start=(0.0, 0.0, -8.0), speed_m_s=1.4, duration_s=8.0)
    world = _map_world("moonless_golf_2k.hdr", lux=lux, folder=folder, name="night-street",
                       path=walk)
    lamps = [(side * 3.5, -3.3, z) for z in (-6.0, 2.0, 10.0) for side in (-1, 1)]
    return add_lamps(world, lamps)


#: name -> scenario builder ``fn(**params) -> World`` (registered in :func:`gcac.scenes.get`).
SCENARIOS = {"hall-lights": hall_lights, "night-walk": night_walk, "dusk-drive": dusk_drive,
             "tunnel-drive": tunnel_drive, "cellar-walk": cellar_walk,
             "window-turn": window_turn, "sun-walk": sun_walk, "sun-glare": sun_glare,
             "steady-walk": steady_walk, "night-street": night_street}

