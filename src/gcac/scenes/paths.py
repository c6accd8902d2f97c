"""Camera paths: ``path(t_s) -> (x, y, zoom)`` over a scene's radiance map.

``(x, y)`` is the point of the map (pixels, x right, y down) at the image centre and
``zoom`` the magnification: image pixels per map pixel for a 640-pixel-wide image (a
camera of another width scales it, so the field of view does not depend on resolution).
The map-to-image transform is then ``u = s (X - x) + W/2``, ``v = s (Y - y) + H/2`` with
``s = zoom * W / 640``: a similarity, the ground truth a tracker can be scored against.

Paths are smooth (sinusoids), so consecutive frames overlap like a moving robot's.

On an equirectangular panorama (``Scene.projection == "equirect"``) a path gives
``(yaw_deg, pitch_deg, hfov_deg)`` instead: the rotating pinhole of
:mod:`gcac.scenes.panorama` (:class:`Sweep`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Still", "Lissajous", "Dolly", "Sweep"]


@dataclass(frozen=True)
class Still:
    """No motion: always ``(x, y, zoom)``."""

    x: float
    y: float
    zoom: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.x) and math.isfinite(self.y) and self.zoom > 0):
            raise ValueError(f"Still needs finite x, y and zoom > 0, got {self}")

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        return float(self.x), float(self.y), float(self.zoom)


@dataclass(frozen=True)
class Lissajous:
    """A smooth pan: ``x = cx + ax sin(2 pi t / px + phase)``, ``y = cy + ay sin(2 pi t / py)``.

    The zoom breathes as ``zoom (1 + zoom_amplitude sin(2 pi t / zoom_period_s))``.
    Peak image speed is about ``2 pi ax / px * zoom`` pixels per second.
    """

    cx: float
    cy: float
    ax: float = 300.0
    ay: float = 100.0
    period_x_s: float = 20.0
    period_y_s: float = 13.0
    phase: float = 0.0
    zoom: float = 1.0
    zoom_amplitude: float = 0.0
    zoom_period_s: float = 30.0

    def __post_init__(self) -> None:
        vals = (self.cx, self.cy, self.ax, self.ay, self.phase, self.zoom_amplitude)
        if not all(map(math.isfinite, vals)):
            raise ValueError(f"Lissajous parameters must be finite, got {self}")
        if min(self.period_x_s, self.period_y_s, self.zoom_period_s) <= 0 or self.zoom <= 0:
            raise ValueError("Lissajous periods and zoom must be > 0")
        if not 0 <= self.zoom_amplitude < 1:
            raise ValueError(f"zoom_amplitude must be in [0, 1), got {self.zoom_amplitude}")

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        x = self.cx + self.ax * math.sin(2 * math.pi * t_s / self.period_x_s + self.phase)
        y = self.cy + self.ay * math.sin(2 * math.pi * t_s / self.period_y_s)
        z = self.zoom * (1 + self.zoom_amplitude * math.sin(2 * math.pi * t_s / self.zoom_period_s))
        return x, y, z


@dataclass(frozen=True)
class Dolly:
    """Move towards a point: zoom goes from ``zoom_start`` to ``zoom_end`` (smoothstep)
    between ``t0_s`` and ``t1_s`` while the centre drifts from ``(x0, y0)`` to ``(x1, y1)``."""

    x0: float
    y0: float
    x1: float
    y1: float
    zoom_start: float = 1.0
    zoom_end: float = 2.0
    t0_s: float = 0.0
    t1_s: float = 10.0

    def __post_init__(self) -> None:
        if not (self.t1_s > self.t0_s and self.zoom_start > 0 and self.zoom_end > 0):
            raise ValueError(f"Dolly needs t0_s < t1_s and zooms > 0, got {self}")

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        a = min(max((t_s - self.t0_s) / (self.t1_s - self.t0_s), 0.0), 1.0)
        a = a * a * (3 - 2 * a)
        z = math.exp((1 - a) * math.log(self.zoom_start) + a * math.log(self.zoom_end))
        return (1 - a) * self.x0 + a * self.x1, (1 - a) * self.y0 + a * self.y1, z


@dataclass(frozen=True)
class Sweep:
    """A rotating camera on a panorama: ``(yaw_deg, pitch_deg, hfov_deg)`` over time.

    ``yaw = yaw_deg + yaw_amplitude_deg sin(2 pi t / yaw_period_s + phase)``,
    ``pitch = pitch_deg + pitch_amplitude_deg sin(2 pi t / pitch_period_s)``: a pan from one
    side to the other and back (shadow -> window or sun -> shadow), with a slow nod. Peak
    angular rates are ``2 pi amplitude / period`` (:attr:`peak_rate_deg_s`); a handheld or
    robot camera turns at 5-90 deg/s.

    Parameters
    ----------
    yaw_deg, pitch_deg : float
        Centre of the sweep, degrees (yaw 0 = the map's centre column, right positive; pitch
        up positive).
    yaw_amplitude_deg, pitch_amplitude_deg : float
        Half swings, degrees.
    yaw_period_s, pitch_period_s : float
        Periods, seconds (> 0).
    hfov_deg : float
        Horizontal field of view, degrees, in (0, 180) (default 60).
    phase : float
        Phase of the yaw swing, radians.
    """

    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_amplitude_deg: float = 60.0
    pitch_amplitude_deg: float = 5.0
    yaw_period_s: float = 8.0
    pitch_period_s: float = 11.0
    hfov_deg: float = 60.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        vals = (self.yaw_deg, self.pitch_deg, self.yaw_amplitude_deg, self.pitch_amplitude_deg,
                self.phase)
        if not all(map(math.isfinite, vals)):
            raise ValueError(f"Sweep angles must be finite, got {self}")
        if not (self.yaw_period_s > 0 and self.pitch_period_s > 0):
            raise ValueError(f"Sweep periods must be > 0 s, got yaw_period_s="
                             f"{self.yaw_period_s}, pitch_period_s={self.pitch_period_s}")
        if not (math.isfinite(self.hfov_deg) and 0 < self.hfov_deg < 180):
            raise ValueError(f"hfov_deg must be in (0, 180) degrees, got {self.hfov_deg}")

    @property
    def pitch_range_deg(self) -> tuple[float, float]:
        """Lowest and highest pitch of the sweep, degrees."""
        a = abs(self.pitch_amplitude_deg)
        return self.pitch_deg - a, self.pitch_deg + a

    @property
    def peak_rate_deg_s(self) -> float:
        """Upper bound of the angular speed, deg/s (yaw and pitch peaks combined)."""
        return math.hypot(2 * math.pi * self.yaw_amplitude_deg / self.yaw_period_s,
                          2 * math.pi * self.pitch_amplitude_deg / self.pitch_period_s)

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        yaw = self.yaw_deg + self.yaw_amplitude_deg * math.sin(
            2 * math.pi * t_s / self.yaw_period_s + self.phase)
        pitch = self.pitch_deg + self.pitch_amplitude_deg * math.sin(
            2 * math.pi * t_s / self.pitch_period_s)
        return yaw, pitch, float(self.hfov_deg)
