"""6-DoF camera paths through a world: ``path(t_s) -> pose_wc``, a float64 (4, 4) matrix.

``pose_wc`` is the camera-to-world transform (metres) in OpenCV camera axes (x right, y down,
z forward); the world axes are the panorama's (:mod:`gcac.scenes.panorama`: x east, y down,
z north, origin at the radiance map's capture point). A camera at yaw 0, pitch 0 looks north
(+z); yaw turns right, pitch up, roll clockwise: ``R = R_y(yaw) R_x(-pitch) R_z(roll)``.

Every path is periodic and bounded (it walks out and back, drives a loop, turns or shakes in
place), so a run of any length stays inside the world's proxy geometry
(:func:`gcac.scenes.world.check_path`), and it is a pure function of time: every controller
of a run sees the same path.

===========  ========================================================================
kind         motion
===========  ========================================================================
``walk``     forward at ``speed_m_s`` for ``duration_s``, a 180-degree turn on the spot,
             back; vertical step bob, lateral sway and a slight head nod at the step rate
``drive``    a stadium loop: ``duration_s`` of straight at ``speed_m_s``, a half turn of
             radius ``radius_m``, back; engine vibration of 2 mm
``turn``     in place: yaw ``amplitude_deg sin(2 pi t / period)``, peak rate ``speed_deg_s``
``shake``    handheld, standing: centimetre tremor and a degree of wobble at 1-7 Hz over a
             slow look-around of ``amplitude_deg``
===========  ========================================================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PATH_KINDS", "pose", "Walk", "Drive", "Turn", "Shake", "check_kind", "make_path"]


def pose(position, yaw_deg: float, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """Camera-to-world ``[[R, c], [0, 1]]`` with ``R = R_y(yaw) R_x(-pitch) R_z(roll)``
    (module docstring), float64 (4, 4)."""
    y, p, r = (math.radians(a) for a in (yaw_deg, pitch_deg, roll_deg))
    ry = np.array([[math.cos(y), 0.0, math.sin(y)], [0.0, 1.0, 0.0],
                   [-math.sin(y), 0.0, math.cos(y)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(p), -math.sin(p)],
                   [0.0, math.sin(p), math.cos(p)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0.0], [math.sin(r), math.cos(r), 0.0],
                   [0.0, 0.0, 1.0]])
    out = np.eye(4)
    out[:3, :3] = ry @ rx @ rz
    out[:3, 3] = np.asarray(position, dtype=np.float64)
    return out


def _check(**values) -> None:
    for name, value in values.items():
        if not (isinstance(value, (int, float, np.number)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")


def _positive(**values) -> None:
    _check(**values)
    for name, value in values.items():
        if value <= 0:
            raise ValueError(f"{name} must be > 0, got {value!r}")


def _start(start) -> tuple:
    arr = np.asarray(start, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"start must be a finite (x, y, z) position in metres, got {start!r}")
    return tuple(float(v) for v in arr)


def _ground_axes(heading_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors forward and to the right of a heading, in the ground plane."""
    h = math.radians(heading_deg)
    return np.array([math.sin(h), 0.0, math.cos(h)]), np.array([math.cos(h), 0.0, -math.sin(h)])


def _smoothstep(a: float) -> float:
    a = min(max(a, 0.0), 1.0)
    return a * a * (3.0 - 2.0 * a)


@dataclass(frozen=True)
class Walk:
    """Walk forward, turn round on the spot, walk back (module table).

    Parameters
    ----------
    start : (x, y, z)
        Position at t = 0, metres (y down: 0 is the map's capture height).
    heading_deg : float
        Direction of the first leg (yaw, degrees).
    speed_m_s : float
        Walking speed, m/s (> 0; 1.4 is a brisk walk).
    duration_s : float
        Time of one leg, s (> 0): the leg is ``speed_m_s * duration_s`` metres long.
    turn_s : float
        Time of the 180-degree turn, s (> 0).
    bob_m, sway_m : float
        Vertical bob (once per step) and lateral sway (once per stride) amplitudes, metres.
    step_hz : float
        Steps per second (> 0), rounded to whole strides (two steps) per cycle.
    pitch_deg : float
        Mean pitch, degrees (up positive).
    look_deg : float
        The camera's yaw relative to the walking direction, degrees (90: looking right,
        as a side camera of a robot).
    """

    start: tuple = (0.0, 0.0, -2.0)
    heading_deg: float = 0.0
    speed_m_s: float = 1.2
    duration_s: float = 4.0
    turn_s: float = 2.0
    bob_m: float = 0.02
    sway_m: float = 0.01
    step_hz: float = 1.8
    pitch_deg: float = 0.0
    look_deg: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _start(self.start))
        _positive(speed_m_s=self.speed_m_s, duration_s=self.duration_s, turn_s=self.turn_s,
                  step_hz=self.step_hz)
        _check(heading_deg=self.heading_deg, bob_m=self.bob_m, sway_m=self.sway_m,
               pitch_deg=self.pitch_deg, look_deg=self.look_deg)

    @property
    def period_s(self) -> float:
        """Time of one out-and-back cycle, s."""
        return 2.0 * (self.duration_s + self.turn_s)

    def __call__(self, t_s: float) -> np.ndarray:
        leg, turn = self.duration_s, self.turn_s
        u = t_s % self.period_s
        length = self.speed_m_s * leg
        if u < leg:
            s, yaw, walking = self.speed_m_s * u, 0.0, True
        elif u < leg + turn:
            s, yaw, walking = length, 180.0 * _smoothstep((u - leg) / turn), False
        elif u < 2 * leg + turn:
            s, yaw, walking = length - self.speed_m_s * (u - leg - turn), 180.0, True
        else:
            s, yaw, walking = 0.0, 180.0 + 180.0 * _smoothstep((u - 2 * leg - turn) / turn), False
        fwd, right = _ground_axes(self.heading_deg)
        # whole strides per cycle, so the path repeats exactly with period_s
        strides = max(1.0, round(self.step_hz * self.period_s / 2.0))
        phase = 2.0 * math.pi * (2.0 * strides / self.period_s) * t_s
        gait = 1.0 if walking else 0.2
        bob = -self.bob_m * gait * abs(math.sin(phase / 2.0)) * 2.0 + self.bob_m * gait
        sway = self.sway_m * gait * math.sin(phase / 2.0)
        pos = np.array(self.start) + s * fwd + sway * right + np.array([0.0, bob, 0.0])
        nod = 0.4 * gait * math.sin(phase)
        return pose(pos, self.heading_deg + self.look_deg + yaw
                    + 0.5 * gait * math.sin(phase / 2.0), self.pitch_deg + nod)


@dataclass(frozen=True)
class Drive:
    """Drive a stadium loop: a straight, a half turn, the straight back, a half turn.

    Parameters
    ----------
    start : (x, y, z)
        Position at t = 0 (the start of the first straight), metres.
    heading_deg : float
        Direction of the first straight, degrees.
    speed_m_s : float
        Speed, m/s (> 0; 8 m/s = 29 km/h).
    duration_s : float
        Time on one straight, s (> 0).
    radius_m : float
        Radius of the turns, metres (> 0); the loop turns right.
    vibration_m : float
        Engine vibration amplitude (vertical, about 11 Hz: whole cycles per lap), metres.
    pitch_deg : float
        Mean pitch, degrees.
    """

    start: tuple = (0.0, 0.4, -12.0)
    heading_deg: float = 0.0
    speed_m_s: float = 6.0
    duration_s: float = 3.0
    radius_m: float = 6.0
    vibration_m: float = 0.002
    pitch_deg: float = -3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _start(self.start))
        _positive(speed_m_s=self.speed_m_s, duration_s=self.duration_s, radius_m=self.radius_m)
        _check(heading_deg=self.heading_deg, vibration_m=self.vibration_m,
               pitch_deg=self.pitch_deg)

    @property
    def period_s(self) -> float:
        """Time of one lap, s."""
        return 2.0 * self.duration_s + 2.0 * math.pi * self.radius_m / self.speed_m_s

    def __call__(self, t_s: float) -> np.ndarray:
        straight, r = self.speed_m_s * self.duration_s, self.radius_m
        arc = math.pi * r
        s = (self.speed_m_s * t_s) % (2 * straight + 2 * arc)
        # Local frame: forward along +b, right along +a; the loop's centre line at a = r.
        if s < straight:
            a, b, yaw = 0.0, s, 0.0
        elif s < straight + arc:
            phi = (s - straight) / r
            a, b, yaw = r - r * math.cos(phi), straight + r * math.sin(phi), math.degrees(phi)
        elif s < 2 * straight + arc:
            a, b, yaw = 2 * r, straight - (s - straight - arc), 180.0
        else:
            phi = (s - 2 * straight - arc) / r
            a, b, yaw = r + r * math.cos(phi), -r * math.sin(phi), 180.0 + math.degrees(phi)
        fwd, right = _ground_axes(self.heading_deg)
        cycles = max(1.0, round(11.0 * self.period_s))   # ~11 Hz, whole cycles per lap
        shake = self.vibration_m * math.sin(2.0 * math.pi * cycles / self.period_s * t_s)
        pos = np.array(self.start) + b * fwd + a * right + np.array([0.0, shake, 0.0])
        return pose(pos, self.heading_deg + yaw, self.pitch_deg)


@dataclass(frozen=True)
class Turn:
    """Turn in place: ``yaw = heading + amplitude sin(2 pi t / period)``.

    Parameters
    ----------
    start : (x, y, z)
        Position, metres.
    heading_deg, amplitude_deg : float
        Centre and half swing of the yaw, degrees.
    speed_deg_s : float
        Peak angular rate, deg/s (> 0): period ``2 pi amplitude / speed``.
    pitch_deg : float
        Pitch, degrees.
    """

    start: tuple = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    amplitude_deg: float = 60.0
    speed_deg_s: float = 45.0
    pitch_deg: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _start(self.start))
        _positive(amplitude_deg=self.amplitude_deg, speed_deg_s=self.speed_deg_s)
        _check(heading_deg=self.heading_deg, pitch_deg=self.pitch_deg)

    @property
    def period_s(self) -> float:
        """Time of one swing there and back, s."""
        return 2.0 * math.pi * self.amplitude_deg / self.speed_deg_s

    def __call__(self, t_s: float) -> np.ndarray:
        yaw = self.amplitude_deg * math.sin(2.0 * math.pi * t_s / self.period_s)
        return pose(self.start, self.heading_deg + yaw, self.pitch_deg)


#: Handheld tremor: (amplitude scale, frequency Hz, phase) per axis (x, y, z, yaw, pitch, roll).
_TREMOR = ((0.010, 1.3, 0.0), (0.008, 2.1, 1.0), (0.006, 0.9, 2.0),
           (1.0, 1.7, 0.5), (0.8, 2.9, 1.5), (0.6, 1.1, 2.5))


@dataclass(frozen=True)
class Shake:
    """Handheld and standing: tremor over a slow look-around (module table).

    Parameters
    ----------
    start : (x, y, z)
        Mean position, metres.
    heading_deg : float
        Mean yaw, degrees.
    amplitude_deg : float
        Half swing of the slow look-around, degrees.
    duration_s : float
        Period of the look-around, s (> 0).
    speed : float
        Tremor scale (> 0): 1 is a steady hand (1 cm, 1 degree), 3 a shaky one; a 6 Hz
        jitter of a fifth of that rides on top.
    pitch_deg : float
        Mean pitch, degrees.
    """

    start: tuple = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    amplitude_deg: float = 20.0
    duration_s: float = 10.0
    speed: float = 1.0
    pitch_deg: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _start(self.start))
        _positive(duration_s=self.duration_s, speed=self.speed)
        _check(heading_deg=self.heading_deg, amplitude_deg=self.amplitude_deg,
               pitch_deg=self.pitch_deg)

    @property
    def period_s(self) -> float:
        """Period of the look-around, s (the tremor is quasi-periodic)."""
        return self.duration_s

    def __call__(self, t_s: float) -> np.ndarray:
        w = [self.speed * a * (math.sin(2 * math.pi * f * t_s + p)
                               + 0.2 * math.sin(2 * math.pi * 6.3 * f * t_s + 2 * p))
             for a, f, p in _TREMOR]
        look = self.amplitude_deg * math.sin(2.0 * math.pi * t_s / self.duration_s)
        pos = np.array(self.start) + np.array(w[:3])
        return pose(pos, self.heading_deg + look + w[3], self.pitch_deg + w[4], w[5])


#: Path kinds by name (``--path``).
PATH_KINDS = {"walk": Walk, "drive": Drive, "turn": Turn, "shake": Shake}


def check_kind(kind) -> str:
    """``kind``, or ValueError naming ``path`` unless it is one of :data:`PATH_KINDS`."""
    if kind not in PATH_KINDS:
        raise ValueError(f"path must be one of {', '.join(PATH_KINDS)}, got {kind!r}")
    return kind


def make_path(kind: str, *, speed: float | None = None, duration_s: float | None = None,
              **params):
    """The path ``kind`` (:data:`PATH_KINDS`) with ``speed`` (m/s for walk / drive, peak
    deg/s for turn, tremor scale for shake) and ``duration_s`` (a leg, a straight, -, the
    look-around) when given, and any other field of its class in ``params``.

    Raises
    ------
    ValueError
        An unknown ``kind`` or a bad parameter (named).
    """
    cls = PATH_KINDS[check_kind(kind)]
    if speed is not None:
        params[{"walk": "speed_m_s", "drive": "speed_m_s", "turn": "speed_deg_s",
                "shake": "speed"}[kind]] = speed
    if duration_s is not None:
        if kind == "turn":
            raise ValueError("duration_s: a turn's duration follows from its amplitude and "
                             "speed; give amplitude_deg instead")
        params["duration_s"] = duration_s
    try:
        return cls(**params)
    except TypeError as exc:
        raise ValueError(f"path {kind!r}: {exc}") from None
