"""Plain value types that cross module boundaries, and unit helpers.

Every arrow of the data flow carries these: a :class:`Frame` from a camera to a
controller, a :class:`Command` back, the camera's :class:`Bounds`. Units are in the
names: exposure in microseconds (``exposure_us``), gain in decibels of amplitude
(``gain_db``; a factor ``10 ** (gain_db / 20)``, so +6.02 dB doubles the signal).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Frame",
    "Command",
    "Bounds",
    "exposure_amount_us",
    "check_exposure_us",
    "check_gain_db",
    "db_to_linear",
    "linear_to_db",
    "us_to_v4l2",
    "v4l2_to_us",
    "db_to_iso",
    "iso_to_db",
]


@dataclass(frozen=True)
class Frame:
    """One captured image and the settings it was actually captured with.

    Attributes
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        uint8, uint16 (holding ``bits``-bit values) or float in [0, 1].
    exposure_us : float
        Exposure time the frame was captured with, microseconds.
    gain_db : float
        Analog gain the frame was captured with, dB (amplitude).
    stamp_ns : int
        Capture time stamp, nanoseconds.
    bits : int
        Significant bits of integer image data (8 for uint8; 10, 12 or 16 for uint16).
    meta : dict
        Free-form extras (scene light level, ground-truth pose, ...). Controllers read
        only GT's optional IMU keys: ``angular_rate_rad_s`` (3-vector in the camera frame,
        or a scalar) with ``focal_px`` (the image motion of its motion-blur term,
        :class:`~gcac.control.gt.blur.MotionBlur`); the rest is for benchmarks.
    """

    image: np.ndarray
    exposure_us: float
    gain_db: float
    stamp_ns: int = 0
    bits: int = 8
    meta: dict = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class Command:
    """Settings a controller asks the camera for.

    Attributes
    ----------
    exposure_us : float
        Exposure time, microseconds.
    gain_db : float
        Analog gain, dB (amplitude).
    """

    exposure_us: float
    gain_db: float


def _snap(value: float, lo: float, hi: float, step: float) -> float:
    value = min(max(value, lo), hi)
    if step > 0:
        value = lo + round((value - lo) / step) * step
        value = min(max(value, lo), hi)
        if value > hi + 1e-9:  # pragma: no cover - guarded by the min above
            value -= step
    return float(value)


@dataclass(frozen=True)
class Bounds:
    """The box of settings a camera accepts.

    Defaults are the paper's experiments: exposure 1,000..20,000 us, gain 0..12 dB.
    A step of 0 means continuous.

    Raises
    ------
    ValueError
        If a minimum is not below its maximum, a value is not finite, the exposure
        minimum is not positive or a step is negative.
    """

    exposure_us_min: float = 1_000.0
    exposure_us_max: float = 20_000.0
    gain_db_min: float = 0.0
    gain_db_max: float = 12.0
    exposure_us_step: float = 0.0
    gain_db_step: float = 0.0

    def __post_init__(self) -> None:
        values = (self.exposure_us_min, self.exposure_us_max, self.gain_db_min,
                  self.gain_db_max, self.exposure_us_step, self.gain_db_step)
        if not all(isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v)
                   for v in values):
            raise ValueError(f"Bounds must be finite numbers, got {values}")
        if not self.exposure_us_min > 0:
            raise ValueError(f"exposure_us_min must be > 0 us, got {self.exposure_us_min}")
        if not self.exposure_us_min < self.exposure_us_max:
            raise ValueError("exposure_us_min must be < exposure_us_max, got "
                             f"{self.exposure_us_min} >= {self.exposure_us_max}")
        if not self.gain_db_min < self.gain_db_max:
            raise ValueError("gain_db_min must be < gain_db_max, got "
                             f"{self.gain_db_min} >= {self.gain_db_max}")
        if self.exposure_us_step < 0 or self.gain_db_step < 0:
            raise ValueError("steps must be >= 0 (0 = continuous)")
        for name in ("exposure_us_min", "exposure_us_max", "gain_db_min", "gain_db_max",
                     "exposure_us_step", "gain_db_step"):
            # Python floats: the box's arithmetic in float64 whatever the caller's type
            # (a float32 field would make NumPy 2 compute to_unit / from_unit in float32)
            object.__setattr__(self, name, float(getattr(self, name)))

    def clip(self, command: Command) -> Command:
        """Return ``command`` clipped into the box and snapped to the increments.

        A non-finite request is replaced by the box's lower corner for that axis
        (the safe setting), never passed on.
        """
        exp = command.exposure_us if math.isfinite(command.exposure_us) else self.exposure_us_min
        gain = command.gain_db if math.isfinite(command.gain_db) else self.gain_db_min
        return Command(
            exposure_us=_snap(exp, self.exposure_us_min, self.exposure_us_max,
                              self.exposure_us_step),
            gain_db=_snap(gain, self.gain_db_min, self.gain_db_max, self.gain_db_step),
        )

    def contains(self, command: Command, *, tol: float = 1e-6) -> bool:
        """True if ``command`` lies inside the box (within ``tol``)."""
        return (self.exposure_us_min - tol <= command.exposure_us <= self.exposure_us_max + tol
                and self.gain_db_min - tol <= command.gain_db <= self.gain_db_max + tol)

    def to_unit(self, exposure_us, gain_db, *, log_exposure: bool = False):
        """Map settings to the unit square ``(u, v)`` used by the optimizer.

        Raises ValueError for non-finite settings (or exposures <= 0 with
        ``log_exposure``): a NaN must not reach the optimizer."""
        if type(exposure_us) is float and type(gain_db) is float and not log_exposure:
            # a controller's scalar call (each decision): the same IEEE arithmetic as below
            u = (exposure_us - self.exposure_us_min) / (self.exposure_us_max
                                                        - self.exposure_us_min)
            v = (gain_db - self.gain_db_min) / (self.gain_db_max - self.gain_db_min)
            if math.isfinite(u) and math.isfinite(v):
                return u, v
        e, g = np.asarray(exposure_us, dtype=float), np.asarray(gain_db, dtype=float)
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(g))) or (
                log_exposure and np.any(e <= 0)):
            raise ValueError(f"to_unit needs finite settings (exposure > 0 for log_exposure), "
                             f"got exposure_us={exposure_us!r}, gain_db={gain_db!r}")
        if log_exposure:
            u = (np.log(exposure_us) - math.log(self.exposure_us_min)) / (
                math.log(self.exposure_us_max) - math.log(self.exposure_us_min))
        else:
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                u = (np.asarray(exposure_us, dtype=float) - self.exposure_us_min) / (
                    self.exposure_us_max - self.exposure_us_min)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            v = (np.asarray(gain_db, dtype=float) - self.gain_db_min) / (
                self.gain_db_max - self.gain_db_min)
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
            raise ValueError(f"to_unit: the box {self} is too narrow (or the settings too far "
                             "outside it) for a finite unit-square position")
        return u, v

    def from_unit(self, u, v, *, log_exposure: bool = False):
        """Inverse of :meth:`to_unit`: ``(exposure_us, gain_db)`` from ``(u, v)``
        (ValueError for non-finite ``u`` or ``v``)."""
        if type(u) is float and type(v) is float and not log_exposure:
            # the optimizer's scalar call (16 a decision): the same IEEE arithmetic as below
            if not (math.isfinite(u) and math.isfinite(v)):
                raise ValueError(f"from_unit needs finite (u, v), got {u!r}, {v!r}")
            return (self.exposure_us_min + u * (self.exposure_us_max - self.exposure_us_min),
                    self.gain_db_min + v * (self.gain_db_max - self.gain_db_min))
        u = np.asarray(u, dtype=float)
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(np.asarray(v, dtype=float)))):
            raise ValueError(f"from_unit needs finite (u, v), got {u!r}, {v!r}")
        if log_exposure:
            exposure_us = np.exp(math.log(self.exposure_us_min) + u * (
                math.log(self.exposure_us_max) - math.log(self.exposure_us_min)))
        else:
            exposure_us = self.exposure_us_min + u * (self.exposure_us_max - self.exposure_us_min)
        gain_db = self.gain_db_min + np.asarray(v, dtype=float) * (self.gain_db_max - self.gain_db_min)
        return exposure_us, gain_db


_NUMBER = (int, float, np.integer, np.floating)


def check_exposure_us(name: str, value) -> None:
    """ValueError unless ``value`` is a finite exposure time > 0 (us); ``name`` names it."""
    if not (isinstance(value, _NUMBER) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite exposure time > 0 us, got {value!r}")


def check_gain_db(name: str, value) -> None:
    """ValueError unless ``value`` is a finite gain in dB; ``name`` names it."""
    if not (isinstance(value, _NUMBER) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite gain in dB, got {value!r}")


def exposure_amount_us(exposure_us: float, gain_db: float) -> float:
    """Exposure amount of a setting: ``exposure_us * 10 ** (gain_db / 20)``, us at 0 dB (the
    brightness a setting gives, what the controllers trade exposure against gain along)."""
    return float(exposure_us) * 10.0 ** (float(gain_db) / 20.0)


def db_to_linear(gain_db):
    """Amplitude factor of a gain in dB: ``10 ** (gain_db / 20)``."""
    return np.power(10.0, np.asarray(gain_db, dtype=float) / 20.0)


def linear_to_db(factor):
    """Gain in dB of an amplitude factor (> 0): ``20 log10(factor)``."""
    factor = np.asarray(factor, dtype=float)
    if np.any(~(factor > 0)):
        raise ValueError("a linear gain factor must be > 0")
    return 20.0 * np.log10(factor)


def us_to_v4l2(exposure_us: float) -> int:
    """V4L2 ``exposure_time_absolute`` units (100 us steps) nearest to ``exposure_us``, >= 1."""
    if not math.isfinite(exposure_us) or exposure_us <= 0:
        raise ValueError(f"exposure_us must be a positive finite number, got {exposure_us}")
    return max(1, int(round(exposure_us / 100.0)))


def v4l2_to_us(steps: int) -> float:
    """Exposure in microseconds of a V4L2 ``exposure_time_absolute`` value (100 us units)."""
    return float(steps) * 100.0


def db_to_iso(gain_db, *, base_iso: float = 100.0):
    """ISO-style speed of a gain: ``base_iso * 10 ** (gain_db / 20)`` (base at 0 dB)."""
    return base_iso * db_to_linear(gain_db)


def iso_to_db(iso, *, base_iso: float = 100.0):
    """Gain in dB of an ISO-style speed relative to ``base_iso`` at 0 dB."""
    return linear_to_db(np.asarray(iso, dtype=float) / base_iso)
