"""A flat, snake_case configuration using the parameter names of the ROS camera drivers.

ROS 2 camera drivers (spinnaker_camera_driver, camera_aravis2, pylon_ros2_camera, ...)
call their settings ``exposure_time`` (us), ``gain`` (dB), ``exposure_auto`` /
``gain_auto`` (``"Off"``, ``"Once"``, ``"Continuous"``). :class:`Config` uses the same
names, plus the controller's options, so a ROS 2 node can do::

    node.declare_parameters("", list(Config().to_dict().items()))
    cfg = Config.from_dict({n: node.get_parameter(n).value for n in Config.names()})

Every value is a plain bool/int/float/str (ROS parameters cannot be None: 0 means "off"
for the damping limits).
"""
from __future__ import annotations

import dataclasses
import inspect
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ._files import read_text
from .types import Bounds, Command

__all__ = ["Config", "AUTO_MODES"]

#: accepted values of exposure_auto / gain_auto ("Off": gcac controls it)
AUTO_MODES = ("Off", "Once", "Continuous")


@dataclass(frozen=True)
class Config:
    """Camera and controller settings.

    Attributes
    ----------
    camera : str
        Camera spec for :func:`gcac.cameras.open_camera` ("sim", "opencv:0", ...).
    exposure_time : float
        Initial exposure time, microseconds.
    gain : float
        Initial gain, dB.
    exposure_auto, gain_auto : {"Off", "Once", "Continuous"}
        ``"Off"``: gcac controls the setting; otherwise the device's own auto mode is
        left in charge (a ROS node then does not command it).
    exposure_time_min, exposure_time_max : float
        Exposure range the controller may use, microseconds (paper: 1,000..20,000).
    gain_min, gain_max : float
        Gain range the controller may use, dB (paper: 0..12).
    controller : str
        Controller name for :func:`gcac.control.get` ("GT", "T", "AE", ...).
    metric : str
        Image-quality metric of GT/T ("newg", "ewg").
    kappa : float
        NEWG's SNR weight (SPEC 1, default 5).
    max_side : int
        Working size of metrics on real frames, pixels (320).
    synth_max_side : int
        Working size of synthesized candidates, pixels (160).
    n_max : int
        Metric evaluations per decision (15).
    var_tol : float
        Stop when max posterior variance / s_f^2 falls below this (0.05).
    settle_frames : int
        Frames to wait after a decision before deciding again (1).
    max_step_stops : float
        Damping: largest exposure change per decision, stops (log2); 0 = off.
    max_step_db : float
        Damping: largest gain change per decision, dB; 0 = off.
    """

    camera: str = "sim"
    exposure_time: float = 5_000.0
    gain: float = 0.0
    exposure_auto: str = "Off"
    gain_auto: str = "Off"
    exposure_time_min: float = 1_000.0
    exposure_time_max: float = 20_000.0
    gain_min: float = 0.0
    gain_max: float = 12.0
    controller: str = "GT"
    metric: str = "newg"
    kappa: float = 5.0
    max_side: int = 320
    synth_max_side: int = 160
    n_max: int = 15
    var_tol: float = 0.05
    settle_frames: int = 1
    max_step_stops: float = 0.0
    max_step_db: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("exposure_auto", "gain_auto") and isinstance(value, bool):
                value = "Continuous" if value else "Off"  # usb_cam-style booleans
                object.__setattr__(self, f.name, value)
            object.__setattr__(self, f.name, _check_type(f.name, value, f.type))
        for name in ("exposure_auto", "gain_auto"):
            if getattr(self, name) not in AUTO_MODES:
                raise ValueError(f"{name} must be one of {AUTO_MODES}, got {getattr(self, name)!r}")
        positive = ("kappa", "var_tol", "max_side", "synth_max_side", "n_max", "exposure_time")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("settle_frames", "max_step_stops", "max_step_db"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0 = off), got {getattr(self, name)!r}")
        self.bounds()  # validates the ranges

    # -- construction -------------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The accepted keys, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, values: dict) -> "Config":
        """Build from a flat dict; missing keys keep their defaults.

        Raises
        ------
        ValueError
            Unknown keys (the message lists the accepted ones), wrong types, or values
            out of range.
        """
        if not isinstance(values, dict):
            raise ValueError(f"a config must be a mapping of names to values, got "
                             f"{type(values).__name__}")
        unknown = sorted(set(values) - set(cls.names()))
        if unknown:
            raise ValueError(f"unknown config key(s) {', '.join(map(repr, unknown))}; accepted: "
                             f"{', '.join(cls.names())}")
        return cls(**values)

    @classmethod
    def from_file(cls, path) -> "Config":
        """Load a JSON file (or YAML when PyYAML is installed) of flat keys.

        A ROS 2 parameter file (``node: {ros__parameters: {...}}``) is unwrapped.

        Raises
        ------
        ValueError
            Unreadable or malformed file, or bad contents; the message names the file.
        FileNotFoundError
            If ``path`` does not exist.
        """
        path = Path(path)
        text = read_text(path, what="config file")
        try:
            if path.suffix.lower() in (".yaml", ".yml"):
                try:
                    import yaml
                except ImportError:
                    raise ValueError("reading YAML needs PyYAML (pip install pyyaml); or use "
                                     "a .json file") from None
                data = yaml.safe_load(text)
            else:
                data = json.loads(text)
            return cls.from_dict(_unwrap_ros(data))
        except (ValueError, TypeError) as exc:  # json.JSONDecodeError is a ValueError
            raise ValueError(f"config file {path}: {exc}") from exc

    def replace(self, **changes) -> "Config":
        """A copy with some values changed (validated)."""
        return Config.from_dict({**self.to_dict(), **changes})

    # -- views ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Flat dict of plain values, in declaration order (ROS ``declare_parameters``)."""
        return {name: getattr(self, name) for name in self.names()}

    def bounds(self) -> Bounds:
        """The controller's settings box, :class:`~gcac.types.Bounds`."""
        return Bounds(self.exposure_time_min, self.exposure_time_max, self.gain_min, self.gain_max)

    def initial_command(self) -> Command:
        """``Command(exposure_time, gain)`` clipped to :meth:`bounds`."""
        return self.bounds().clip(Command(self.exposure_time, self.gain))

    def controller_options(self, name: str | None = None) -> dict:
        """Keyword options for ``gcac.control.get(name, **options)``.

        Only options set away from their defaults are returned (each controller keeps
        its own defaults otherwise: T's metric is EWG), and of those only the ones the
        named controller (default :attr:`controller`) accepts, so one config serves
        GT, T and AE alike. Bounds are not included (intersect :meth:`bounds` with the
        camera's).
        """
        names = ("metric", "kappa", "max_side", "synth_max_side", "n_max", "var_tol",
                 "settle_frames", "max_step_stops", "max_step_db")
        default = Config()
        options = {k: getattr(self, k) for k in names if getattr(self, k) != getattr(default, k)}
        accepted = _accepted_options(name or self.controller)
        return {k: v for k, v in options.items() if accepted is None or k in accepted}


def _check_type(name: str, value, kind: str):
    kind = str(kind)
    if kind == "str":
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string, got {type(value).__name__} {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    if kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return int(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def _unwrap_ros(data):
    if isinstance(data, dict) and len(data) == 1:
        (key, inner), = data.items()
        if key == "ros__parameters":
            return inner
        if isinstance(inner, dict) and set(inner) == {"ros__parameters"}:
            return inner["ros__parameters"]
    return data


def _accepted_options(name: str) -> set | None:
    """Keyword names the controller class accepts (its __init__ and its bases'), or None
    when the controller package or name is unknown (then nothing is filtered)."""
    try:
        from . import control
        cls = control.controller_class(str(name))
    except (ImportError, ValueError, AttributeError):
        return None
    accepted = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is not None:
            accepted |= {p.name for p in inspect.signature(init).parameters.values()
                         if p.kind is inspect.Parameter.KEYWORD_ONLY}
    return accepted
