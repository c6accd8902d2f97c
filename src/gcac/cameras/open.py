"""``open_camera(spec)``: one string names any camera gcac can drive.

=================================  ==================================================
spec                               camera
=================================  ==================================================
``sim``                            simulated camera, default scene
``sim:<scene>``                    simulated camera on a named scene (``sim:corridor``)
``bracketed:borealhdr``            emulation from a real bracketed data set
``bracketed:memorial``             (``borealhdr`` or ``memorial``)
``opencv:<index>``                 V4L2 device ``/dev/video<index>`` through OpenCV
``opencv:/dev/video2``             V4L2 device by path
``genicam:<cti path>[#serial]``    GenICam device through harvesters and a GenTL producer
``pylon[:serial]``                 Basler camera through pypylon
``aravis[:<device id>]``           GenICam device through Aravis (PyGObject)
``aravis:fake``                    Aravis's in-process fake camera
=================================  ==================================================

``pylon`` on pylon's camera emulator (``PYLON_CAMEMU=1``) opens
:class:`~gcac.cameras.pylon_emulator.PylonEmulatorCamera`: the real SDK and device
node map, fed with frames of the simulated scene (``scene=``, ``seed=``, ``lux=``) for
the settings the device holds; for a real camera those three keywords are ignored.

Keyword arguments go to the backend's constructor. The simulated and bracketed
backends are imported only when asked for, so real devices work without them.
"""
from __future__ import annotations

from .base import Camera

__all__ = ["open_camera", "SPECS"]

SPECS = ("sim", "sim:<scene>", "bracketed:borealhdr", "bracketed:memorial", "opencv:<index>",
         "opencv:<device path>", "genicam:<cti path>[#serial]", "pylon[:serial]",
         "aravis[:<device id>]", "aravis:fake")


def _bad(spec: str, why: str) -> ValueError:
    return ValueError(f"bad camera spec {spec!r}: {why}; accepted: {', '.join(SPECS)}")


def open_camera(spec: str, **kwargs) -> Camera:
    """Open the camera named by ``spec`` (see the module table).

    Parameters
    ----------
    spec : str
        Camera spec.
    **kwargs
        Passed to the backend (e.g. ``bounds=``, ``gain_calibration=``, ``scene=``).

    Returns
    -------
    Camera

    Raises
    ------
    ValueError
        Malformed spec (the message lists the accepted forms).
    CameraError
        The device does not exist or cannot be opened, or the backend's optional
        package is missing (the message gives the ``pip install`` command).
    """
    if not isinstance(spec, str) or not spec.strip():
        raise _bad(str(spec), "empty")
    kind, _, arg = spec.strip().partition(":")
    kind = kind.lower()
    if kind == "sim":
        return _simulated(arg, kwargs)
    if kind == "bracketed":
        if not arg:
            raise _bad(spec, "name the data set, e.g. bracketed:borealhdr")
        from .bracketed import BracketedCamera
        return BracketedCamera.open(arg, **kwargs)
    if kind == "opencv":
        if not arg:
            raise _bad(spec, "give a device index or path, e.g. opencv:0")
        from .opencv import OpenCVCamera
        source = int(arg) if arg.isdigit() else arg
        if isinstance(source, str) and not source.startswith("/"):
            raise _bad(spec, f"{arg!r} is neither a device index nor a path")
        return OpenCVCamera(source, **kwargs)
    if kind == "genicam":
        cti, _, serial = arg.partition("#")
        if not cti:
            raise _bad(spec, "give the GenTL producer path, e.g. genicam:/path/to/producer.cti")
        from .genicam import GenICamCamera
        return GenICamCamera(cti, serial=serial or None, **kwargs)
    if kind == "pylon":
        return _pylon(arg or None, kwargs)
    if kind == "aravis":
        from .aravis import AravisCamera
        return AravisCamera(arg or None, **kwargs)
    raise _bad(spec, f"unknown camera kind {kind!r}")


def _simulated(scene: str, kwargs: dict) -> Camera:
    from .simulated import SimulatedCamera
    if scene:
        if "scene" in kwargs and kwargs["scene"] not in (None, scene):
            raise ValueError(f"camera spec names scene {scene!r} but scene={kwargs['scene']!r} "
                             "was also given")
        kwargs = {**kwargs, "scene": scene}
    name = kwargs.pop("scene", None)
    if name is None:
        return SimulatedCamera(**kwargs)
    return SimulatedCamera(name, **kwargs)  # a name is resolved by gcac.scenes.get


def _pylon(serial: str | None, kwargs: dict) -> Camera:
    from ._common import import_optional
    from .pylon import EMULATOR_CLASS, PylonCamera, find_device
    pylon = import_optional("pypylon.pylon", extra="pylon", what="PylonCamera")
    sim = {k: kwargs.pop(k) for k in ("scene", "seed", "lux") if k in kwargs}
    if str(find_device(pylon, serial).GetDeviceClass()) == EMULATOR_CLASS:
        from .pylon_emulator import PylonEmulatorCamera
        sim = {k: v for k, v in sim.items() if v is not None}
        return PylonEmulatorCamera(serial=serial, **sim, **kwargs)
    return PylonCamera(serial, **kwargs)
