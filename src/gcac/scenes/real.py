"""Real-map scenes: Poly Haven HDR panoramas seen by a rotating camera, with light scripts.

Each scene is a real equirectangular radiance map from ``../shared/data/hdri`` (CC0, see
its README) seen by the rotating pinhole of :mod:`gcac.scenes.panorama` along a
:class:`~gcac.scenes.paths.Sweep` (60 deg horizontal field of view), with a global light
script (:mod:`gcac.scenes.light`). A map's median is an 18 % grey under the stated lux
(:func:`gcac.scenes.from_file`). Times fit the bench's runs (300 frames at up to 60 fps:
5-6 s of scene time; ``--quick``'s 200 frames: 3.3-4 s, which see every first change).

=========  ==============================  =======  =================================================
scene      map                             lux      what happens
=========  ==============================  =======  =================================================
hall       st_fagans_interior              150      indoor hall, ceiling lights and bright doorways;
                                                    pan +-80 deg at 50 deg/s
sunrise    spruit_sunrise (4k)             1500     sun in view (8 deg up): a fast pan across it
                                                    and back, 88 deg/s
cloud      noon_grass                      1500     open field; a cloud takes 2 stops in 0.5 s at
                                                    1.5 s, gone again at 3.5 s (0.5 s); 24 deg/s
lights     peppermint_powerplant           100      industrial hall with large windows; the whole
                                                    map steps down 3 stops at 1.5 s, up at 3.5 s,
                                                    every 5 s; 16 deg/s
entrance   noon_grass -> drachenfels_      2000 ->  walking from the sunny field into the rock
           cellar                          25       cellar: a 0.75 s cross-fade at 2 s, 6.3 stops
                                                    down; its daylight opening stays in view;
                                                    31 deg/s
dusk       venice_sunset                   800      low sun over the water; -7 stops over 5 s
                                                    (a sunset sped up); 38 deg/s
night      moonless_golf                   20       dark field, distant lights, stars; a slow pan,
                                                    7.5 deg/s
=========  ==============================  =======  =================================================

One map holds one light state, so a script scales all of it (global illumination): the
"lights" windows dim with the room, as with blinds closing.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ._scene import Scene
from .light import Constant, Product, Ramp, Steps
from .paths import Sweep
from .._files import data_dir
from .radiance import from_file

__all__ = ["DATA", "HDRI", "REAL_SCENES", "transition", "hall", "sunrise", "cloud", "lights",
           "entrance", "dusk", "night"]

#: The real data beside the project (``../shared/data``).
DATA = data_dir()
#: The panoramas' folder.
HDRI = DATA / "hdri"


def _map(file: str, folder, lux: float, **kwargs) -> Scene:
    path = Path(folder) / file if folder is not None else HDRI / file
    return from_file(path, lux=lux, projection="equirect", **kwargs)


def transition(a: Scene, b: Scene, *, t_s: float, duration_s: float = 0.75,
               name: str | None = None) -> Scene:
    """Walk from panorama ``a`` into panorama ``b``: a linear cross-fade of their radiance
    between ``t_s`` and ``t_s + duration_s`` seconds, at their true relative brightness.

    Each map keeps its own lux (its median is an 18 % grey under ``a.lux`` and ``b.lux``);
    the result has ``lux = a.lux``, ``a`` in ``reflectance`` and ``b`` (resized to ``a``'s
    shape if needed, and scaled by ``b.lux / a.lux``) in the second layer (``emission``),
    each under its own light script times the fade. ``a``'s path is kept.

    Raises
    ------
    ValueError
        If ``a`` or ``b`` is not a panorama (projection ``"equirect"``), or ``t_s`` /
        ``duration_s`` is not finite (``duration_s`` > 0).
    """
    for label, s in (("a", a), ("b", b)):
        if not isinstance(s, Scene) or s.projection != "equirect":
            raise ValueError(f"transition: {label} must be an equirectangular Scene, got "
                             f"{getattr(s, 'projection', type(s).__name__)!r}")
    if not (math.isfinite(t_s) and math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"transition needs a finite t_s and duration_s > 0, got {t_s}, "
                         f"{duration_s}")
    second = b.reflectance
    if second.shape != a.shape:
        second = cv2.resize(second, (a.shape[1], a.shape[0]), interpolation=cv2.INTER_AREA)
    second = second * np.float32(b.lux / a.lux)
    fade_out = Ramp(t_s, t_s + duration_s, 1.0, 0.0, log=False)
    fade_in = Ramp(t_s, t_s + duration_s, 0.0, 1.0, log=False)
    return Scene(name or f"{a.name}->{b.name}", a.reflectance, lux=a.lux,
                 light=Product((a.light, fade_out)), path=a.path, emission=second,
                 emit=Product((b.light, fade_in)), projection="equirect")


def hall(*, lux: float = 150.0, folder=None, path=None) -> Scene:
    """Indoor hall with ceiling lights and bright doorways (module table)."""
    return _map("st_fagans_interior_1k.hdr", folder, lux, name="hall",
                path_fn=path or Sweep(0.0, 5.0, 80.0, 8.0, 10.0, 7.0))


def sunrise(*, lux: float = 1500.0, folder=None, path=None) -> Scene:
    """The sun in view: a fast pan across it (module table)."""
    return _map("spruit_sunrise_4k_from_gainmap.hdr", folder, lux, name="sunrise",
                path_fn=path or Sweep(-20.0, 3.0, 70.0, 4.0, 5.0, 9.0))


def cloud(*, lux: float = 1500.0, folder=None, path=None, light=None) -> Scene:
    """A cloud over the sun: -2 stops in 0.5 s at 1.5 s, back at 3.5 s (module table)."""
    light = light or Product((Ramp(1.5, 2.0, 1.0, 0.25), Ramp(3.5, 4.0, 1.0, 4.0)))
    return _map("noon_grass_1k.hdr", folder, lux, name="cloud", light=light,
                path_fn=path or Sweep(0.0, -5.0, 45.0, 4.0, 12.0, 9.0))


def lights(*, lux: float = 100.0, folder=None, path=None, light=None) -> Scene:
    """Lights off and on: -3 stop steps (module table)."""
    light = light or Steps((1.5, 3.5), (1.0, 0.125, 1.0), period_s=5.0)
    return _map("peppermint_powerplant_1k.hdr", folder, lux, name="lights", light=light,
                path_fn=path or Sweep(30.0, 3.0, 40.0, 5.0, 16.0, 11.0))


def entrance(*, lux: float = 2000.0, lux_inside: float = 25.0, t_s: float = 2.0,
             duration_s: float = 0.75, folder=None, path=None) -> Scene:
    """Outdoor into the cellar: 2000 -> 25 lux, 6.3 stops (module table)."""
    outside = _map("noon_grass_1k.hdr", folder, lux,
                   path_fn=path or Sweep(20.0, 0.0, 30.0, 4.0, 6.0, 9.0))
    inside = _map("drachenfels_cellar_1k.hdr", folder, lux_inside)
    return transition(outside, inside, t_s=t_s, duration_s=duration_s, name="entrance")


def dusk(*, lux: float = 800.0, folder=None, path=None, light=None) -> Scene:
    """Sunset: -7 stops over 5 s (module table)."""
    light = light or Ramp(0.0, 5.0, 1.0, 2.0 ** -7)
    return _map("venice_sunset_1k.hdr", folder, lux, name="dusk", light=light,
                path_fn=path or Sweep(0.0, 2.0, 60.0, 4.0, 10.0, 9.0))


def night(*, lux: float = 20.0, folder=None, path=None) -> Scene:
    """Night: dark field, distant lights, stars; a slow pan (module table)."""
    return _map("moonless_golf_1k.hdr", folder, lux, name="night", light=Constant(),
                path_fn=path or Sweep(0.0, 2.0, 30.0, 3.0, 25.0, 13.0))


#: The real-map scenes by name (registered in :func:`gcac.scenes.get`).
REAL_SCENES = {"hall": hall, "sunrise": sunrise, "cloud": cloud, "lights": lights,
               "entrance": entrance, "dusk": dusk, "night": night}
