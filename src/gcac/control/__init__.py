"""Exposure/gain controllers behind one interface: ``step(frame) -> Command``.

``gcac.control.get("GT", **options)`` builds one by (case-insensitive) name from
:data:`CONTROLLER_METHODS`; :func:`names` lists them. Options are checked when the
controller is built: a bad one is a ValueError naming it.
"""
from __future__ import annotations

import importlib

from .._registry import validate_method
from .base import Controller, ControllerBase, StepRecord

__all__ = ["Controller", "ControllerBase", "StepRecord", "get", "names", "controller_class",
           "CONTROLLER_METHODS"]

#: name -> (module of this package, class name); imported on first use.
CONTROLLER_METHODS = {
    "GT": ("gt", "GTController"),
    "T": ("t", "TController"),
    "AE": ("ae", "AEController"),
    "camera-AE": ("camera_ae", "CameraAEController"),
    "shim2014": ("shim2014", "Shim2014Controller"),
    "zhang2017": ("zhang2017", "Zhang2017Controller"),
    "fixed": ("fixed", "FixedController"),
}


def names() -> list[str]:
    """Names accepted by :func:`get`."""
    return list(CONTROLLER_METHODS)


def controller_class(name: str) -> type:
    """The class registered under ``name`` (case-insensitive; ValueError listing the names)."""
    module, cls = CONTROLLER_METHODS[validate_method(name, CONTROLLER_METHODS, "controller",
                                                     ignore_case=True)]
    return getattr(importlib.import_module(f"{__name__}.{module}"), cls)


def get(name: str, *, preset: str | None = None, **options) -> Controller:
    """A new controller by (case-insensitive) name, e.g. ``get("GT", bounds=cam.bounds)``.

    ``preset`` names an option set of the controller's class (``PRESETS``, e.g.
    ``get("GT", preset="paper")``: Kim et al.'s GT as published); ``options`` given as well
    override the preset's. A controller without presets, or an unknown preset, is a
    ValueError listing the accepted ones.
    """
    cls = controller_class(name)
    if preset is not None:
        presets = getattr(cls, "PRESETS", {})
        key = validate_method(preset, presets, f"{cls.name} preset")
        options = {**presets[key], **options}
    return cls(**options)
