"""Basler cameras through ``pypylon``.

Optional extra: ``pip install 'gcac[pylon]'`` (the wheel bundles the pylon runtime).
USB3 models use SFNC names (``ExposureTime`` us, ``Gain`` dB); older GigE models
``ExposureTimeAbs`` and ``GainRaw`` (give a :class:`~gcac.cameras.gain.GainCalibration`;
many GigE models are about 0.0359 dB per ``GainRaw`` step: check the datasheet).
Per-frame settings come from chunk data (``ChunkExposureTime``, ``ChunkGain``) when the
device has them (pylon's camera emulator does not: there they are tracked). Grabbing uses ``GrabStrategy_LatestImageOnly``: each grab is the newest frame.
"""
from __future__ import annotations

import time

import numpy as np

from ..types import Bounds, Command
from ._common import import_optional
from ._genapi import GenApiCamera, PylonNodes
from .base import CameraDisconnected, CameraError, CameraTimeout
from .gain import GainCalibration

__all__ = ["PylonCamera", "find_device", "EMULATOR_CLASS"]


#: ``DeviceClass`` of pylon's camera emulator (``PYLON_CAMEMU=N`` devices)
EMULATOR_CLASS = "BaslerCamEmu"


def find_device(pylon, serial: str | None = None):
    """The ``DeviceInfo`` of the camera with ``serial`` (default: the first one found).

    Raises
    ------
    CameraError
        No device, or none with that serial (the message lists the serials found).
    """
    devices = list(pylon.TlFactory.GetInstance().EnumerateDevices())
    if not devices:
        raise CameraError("no Basler camera found (pylon enumerated no devices; "
                          "PYLON_CAMEMU=1 adds pylon's camera emulator)")
    if serial is None:
        return devices[0]
    serials = [str(d.GetSerialNumber()) for d in devices]
    if str(serial) not in serials:
        raise CameraError(f"no Basler camera with serial {serial!r}; found: "
                          f"{', '.join(serials)}")
    return devices[serials.index(str(serial))]


class PylonCamera(GenApiCamera):
    """A Basler camera through ``pypylon.pylon.InstantCamera``.

    Parameters
    ----------
    serial : str, optional
        Serial number; default the first camera found.
    bounds, gain_calibration, latency_frames, timeout_s, use_chunks, initial, pixel_format
        As :class:`~gcac.cameras.genicam.GenICamCamera`.

    Raises
    ------
    CameraError
        pypylon missing (with the install command), no camera, unknown serial, or auto
        exposure that cannot be switched off.
    """

    def __init__(self, serial: str | None = None, *, bounds: Bounds | None = None,
                 gain_calibration: GainCalibration | None = None, latency_frames: int = 1,
                 timeout_s: float = 2.0, use_chunks: bool = True, initial: Command | None = None,
                 pixel_format: str | None = None):
        self._closed = True
        self._pylon = import_optional("pypylon.pylon", extra="pylon", what="PylonCamera")
        genicam = import_optional("pypylon.genicam", extra="pylon", what="PylonCamera")
        pylon = self._pylon
        factory = pylon.TlFactory.GetInstance()
        device = find_device(pylon, serial)
        self._cam = pylon.InstantCamera(factory.CreateDevice(device))
        name = f"pylon:{device.GetSerialNumber()}"
        try:
            self._cam.Open()
            self._setup(PylonNodes(self._cam, genicam), name=name, bounds=bounds,
                        gain_calibration=gain_calibration, latency_frames=latency_frames,
                        timeout_s=timeout_s, use_chunks=use_chunks, initial=initial,
                        pixel_format=pixel_format)
            self._cam.StartGrabbing(pylon.GrabStrategy_LatestImageOnly)
        except BaseException:
            self._release()
            raise

    def _removed(self) -> bool:
        try:
            return bool(self._cam.IsCameraDeviceRemoved())
        except Exception:  # noqa: BLE001
            return True

    def _fetch(self, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        while True:
            if self._removed():
                raise CameraDisconnected(f"{self.name}: camera removed")
            remaining_ms = int(max(0.0, deadline - time.monotonic()) * 1000)
            if remaining_ms <= 0:
                raise CameraTimeout(f"{self.name}: no frame within {timeout_s:g} s")
            try:
                result = self._cam.RetrieveResult(remaining_ms, self._pylon.TimeoutHandling_Return)
            except Exception as exc:  # noqa: BLE001 - genicam.RuntimeException and friends
                if self._removed():
                    raise CameraDisconnected(f"{self.name}: camera removed ({exc})") from exc
                raise CameraError(f"{self.name}: grab failed: {exc}") from exc
            if result is None or not result.IsValid():
                if self._removed():
                    raise CameraDisconnected(f"{self.name}: camera removed")
                raise CameraTimeout(f"{self.name}: no frame within {timeout_s:g} s")
            try:
                if not result.GrabSucceeded():  # incomplete frame: try the next one
                    continue
                array = np.array(result.Array, copy=True)
                chunks = {}
                if "ExposureTime" in self.chunks:
                    chunks["exposure_us"] = float(result.ChunkExposureTime.Value)
                if "Gain" in self.chunks:
                    chunks["gain_db"] = float(result.ChunkGain.Value)
            finally:
                result.Release()
            return array, self._pixel_format, chunks

    def _release(self) -> None:
        cam = getattr(self, "_cam", None)
        if cam is None:
            return
        for call in ("StopGrabbing", "Close"):
            try:
                getattr(cam, call)()
            except Exception:  # noqa: BLE001
                pass
