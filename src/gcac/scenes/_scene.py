"""The :class:`Scene` value: a linear HDR radiance map, an illumination script, a path.

Photometric units. Both layers of a scene are in units of *a white (100 %) diffuser
lit by the scene's illuminance* ``lux``:

- ``reflectance`` (H, W): surfaces lit by the scene's light; scaled by ``light(t)``;
- ``emission`` (H, W), optional: light sources seen directly (windows, lamps, screens,
  the sun); scaled by ``emit(t)``, so lamps can switch off with the room lights or stay
  on while the daylight fades.

A pixel of value ``r`` collects ``r * lux * PHOTONS_PER_LUX_S`` photons per second.

``PHOTONS_PER_LUX_S = 26,000`` photons per pixel per second per lux, for a white diffuser:
a 5.86 um pixel (IMX174) behind an f/1.4 lens, image-plane illuminance ``E / (4 N^2)``
= E / 7.84; 1 lux at 555 nm is 4.09e15 photons / (s m^2), x (5.86 um)^2 -> 1.40e5
photons / (s lux) per pixel at the image plane, / 7.84 -> 17,900; broadband white light
carries about 1.5 x the photons per lux of 555-nm light -> ~26,000. With the IMX174's QE
of 0.77 an 18 % grey card under 320 lux for 7 ms at 0 dB collects 8,070 e- (25 % of the
32,691 e- full well), a white one saturates: the paper's NEWG optimum (320 lux: 7.0 ms,
1 dB) is a sensible exposure for an office-like scene here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .light import Constant
from .panorama import is_panorama
from .paths import Still, Sweep

__all__ = ["Scene", "PHOTONS_PER_LUX_S"]

#: Photons per pixel per second per lux of a white diffuser (module docstring).
PHOTONS_PER_LUX_S = 26_000.0


def _layer(array, name: str) -> np.ndarray:
    arr = np.asarray(array)
    if arr.ndim != 2 or min(arr.shape) < 16:
        raise ValueError(f"scene {name} must be a 2-D map of at least 16x16 pixels, "
                         f"got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.floating):
        raise ValueError(f"scene {name} must be float (linear radiance), got {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    if not np.all(np.isfinite(arr)) or float(arr.min()) < 0:
        raise ValueError(f"scene {name} must be finite and >= 0")
    return arr


@dataclass(frozen=True, eq=False)
class Scene:
    """A linear HDR scene for :class:`~gcac.cameras.simulated.SimulatedCamera`.

    Parameters
    ----------
    name : str
    reflectance : ndarray of shape (H, W), float
        Linear radiance of lit surfaces, 1 = white diffuser under ``lux`` (module docstring).
    lux : float
        Illuminance the scene is lit with, lux (> 0); scales both layers.
    light : callable ``t_s -> factor``
        Illumination script of the surfaces (:mod:`gcac.scenes.light`).
    path : callable ``t_s -> (x, y, zoom)``
        Camera path over the map (:mod:`gcac.scenes.paths`); default: still at the centre.
    emission : ndarray of shape (H, W), float, optional
        Light sources seen directly, same units as ``reflectance``.
    emit : callable ``t_s -> factor``
        Script of the emitters.
    projection : {"flat", "equirect"}
        ``"flat"``: the map is a picture the camera pans over (``path -> (x, y, zoom)``);
        ``"equirect"``: a 2:1 equirectangular panorama seen by a rotating pinhole
        (``path -> (yaw_deg, pitch_deg, hfov_deg)``, :mod:`gcac.scenes.panorama`; default
        path :class:`~gcac.scenes.paths.Sweep`). On a panorama ``emission`` may hold a second
        map (a transition, :func:`gcac.scenes.real.transition`).
    """

    name: str
    reflectance: np.ndarray
    lux: float = 320.0
    light: Callable = Constant()
    path: Callable | None = None
    emission: np.ndarray | None = None
    emit: Callable = Constant()
    projection: str = "flat"

    def __post_init__(self) -> None:
        refl = _layer(self.reflectance, "reflectance")
        object.__setattr__(self, "reflectance", refl)
        if self.projection not in ("flat", "equirect"):
            raise ValueError(f'projection must be "flat" or "equirect", got {self.projection!r}')
        if self.projection == "equirect":
            h, w = refl.shape
            if not is_panorama(refl.shape):
                raise ValueError(f"reflectance: an equirectangular panorama must be 2:1 "
                                 f"(width = 2 x height), got {w}x{h}; accepted: a 2:1 map, or "
                                 f'projection="flat" for a picture')
            if not float(refl.max()) > 0:
                raise ValueError("reflectance: the panorama holds no positive radiance; "
                                 "accepted: finite radiance >= 0, not all zero")
        if not (isinstance(self.lux, (int, float, np.number)) and math.isfinite(self.lux)
                and self.lux > 0):
            raise ValueError(f"lux must be a finite number > 0, got {self.lux!r}")
        if self.path is None:
            h, w = refl.shape
            object.__setattr__(self, "path", Sweep() if self.projection == "equirect"
                               else Still(w / 2.0, h / 2.0, 1.0))
        if not (callable(self.light) and callable(self.emit) and callable(self.path)):
            raise ValueError("light, emit and path must be callables of time in seconds")
        refl.setflags(write=False)
        if self.emission is not None:
            emis = _layer(self.emission, "emission")
            if emis.shape != refl.shape:
                raise ValueError(f"emission shape {emis.shape} differs from reflectance "
                                 f"shape {refl.shape}")
            emis.setflags(write=False)
            object.__setattr__(self, "emission", emis)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the radiance map."""
        return self.reflectance.shape

    def replace(self, **changes) -> "Scene":
        """A copy with some fields changed (``lux=``, ``light=``, ``path=`` ...)."""
        return dataclasses.replace(self, **changes)

    def view(self, t_s: float) -> tuple[float, float, float]:
        """``(x, y, zoom)`` of the camera path at time ``t_s`` (seconds); on a panorama
        ``(yaw_deg, pitch_deg, hfov_deg)``."""
        x, y, zoom = self.path(t_s)
        return float(x), float(y), float(zoom)

    def factors(self, t_s: float) -> tuple[float, float]:
        """``(light(t), emit(t))``."""
        return float(self.light(t_s)), float(self.emit(t_s))

    def radiance(self, t_s: float = 0.0) -> np.ndarray:
        """The whole map at time ``t_s``, float32 (H, W), in white-diffuser units."""
        a, b = self.factors(t_s)
        out = self.reflectance * np.float32(a)
        if self.emission is not None:
            out += self.emission * np.float32(b)
        return out
