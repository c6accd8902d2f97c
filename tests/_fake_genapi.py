"""Fakes at the SDK boundary for the GenICam (harvesters) and pylon backends.

A :class:`FakeDevice` holds GenApi-like nodes (ranges, increments, read-only nodes,
enumerations) and produces frames whose pixel value encodes the exposure they were
captured with, ``latency`` frames after it was set. Both SDK facades (harvesters'
``node.value`` / ``get_access_mode()`` and pypylon's ``node.Value`` / ``genicam.IsWritable``)
are served by the same :class:`FakeNode`.
"""
from __future__ import annotations

import math
import types

import numpy as np

RO, RW = 3, 4


class FakeNode:
    def __init__(self, value, *, lo=None, hi=None, inc=None, access=RW, entries=None, device=None,
                 name=""):
        self._value, self.lo, self.hi, self._inc = value, lo, hi, inc
        self.access, self.entries, self.device, self.name = access, entries, device, name
        self.writes = []

    # harvesters / genicam.genapi flavour
    def get_access_mode(self):
        self._check_alive()
        return self.access

    def has_inc(self):
        return self._inc is not None

    @property
    def value(self):
        self._check_alive()
        return self._value

    @value.setter
    def value(self, v):
        self._check_alive()
        if self.access != RW:
            raise RuntimeError(f"AccessException: {self.name} is not writable")
        if self.entries is not None:
            if v not in self.entries:
                raise RuntimeError(f"{v!r} is not an entry of {self.name}")
        elif self.lo is not None:
            if not (self.lo - 1e-9 <= v <= self.hi + 1e-9):
                raise RuntimeError(f"OutOfRangeException: {self.name}={v} not in [{self.lo}, "
                                   f"{self.hi}]")
            if self._inc:
                k = (v - self.lo) / self._inc
                if abs(k - round(k)) > 1e-6:
                    raise RuntimeError(f"{self.name}={v} is not on the increment {self._inc}")
        self.writes.append(v)
        self._value = v
        if self.device is not None:
            self.device.changed(self.name, v)

    @property
    def min(self):
        return self.lo

    @property
    def max(self):
        return self.hi

    @property
    def inc(self):
        if self._inc is None:
            raise RuntimeError("no increment")
        return self._inc

    # pypylon flavour
    Value = value
    Min = min
    Max = max
    Inc = inc

    def HasInc(self):  # noqa: N802 - SDK spelling
        return self.has_inc()

    def _check_alive(self):
        if self.device is not None and self.device.gone:
            raise RuntimeError("GenericException: device lost")


class FakeDevice:
    """Node map plus a frame source with settings latency."""

    def __init__(self, *, old_names=False, chunks=True, latency=2, gain_read_only=False,
                 auto_read_only=False, quantize_exposure=None, exposure_inc=10.0):
        self.gone = False
        self.stalled = False
        self.latency = latency
        self.quantize_exposure = quantize_exposure
        self.nodes = {}
        exp = "ExposureTimeAbs" if old_names else "ExposureTime"
        self.exp_name = exp
        self.add(exp, 5000.0, lo=20.0, hi=1_000_000.0, inc=exposure_inc)
        if old_names:
            self.gain_name = "GainRaw"
            self.add("GainRaw", 0, lo=0, hi=500, inc=1)
        else:
            self.gain_name = "Gain"
            self.add("Gain", 0.0, lo=0.0, hi=24.0, inc=0.1, access=RO if gain_read_only else RW)
        self.add("ExposureAuto", "Continuous", entries=("Off", "Once", "Continuous"),
                 access=RO if auto_read_only else RW)
        self.add("GainAuto", "Continuous", entries=("Off", "Once", "Continuous"))
        self.add("PixelFormat", "Mono8", entries=("Mono8", "Mono12", "BayerRG8"))
        if chunks == "switch only":  # pylon's emulator: the switch, no chunks behind it
            self.add("ChunkModeActive", False, entries=(False, True))
        elif chunks:
            self.add("ChunkModeActive", False, entries=(False, True))
            self.add("ChunkSelector", "ExposureTime", entries=("ExposureTime", "Gain", "Timestamp"))
            self.add("ChunkEnable", False, entries=(False, True))
            self.add("ChunkExposureTime", 0.0, access=RO)
            self.add("ChunkGain", 0.0, access=RO)
        self.frames = 0
        self.pending = []  # (first frame index, settings) waiting to take effect
        self._in_force = self.settings_now()

    def add(self, name, value, **kw):
        self.nodes[name] = FakeNode(value, device=self, name=name, **kw)

    def changed(self, name, value):
        if name in (self.exp_name, self.gain_name):
            if name == self.exp_name and self.quantize_exposure:
                q = self.quantize_exposure
                self.nodes[name]._value = math.floor(value / q) * q
            self.pending.append((self.frames + self.latency, self.settings_now()))

    def settings_now(self):
        return (float(self.nodes[self.exp_name]._value), float(self.nodes[self.gain_name]._value))

    def capture(self):
        """Settings in force for the next frame and a frame encoding them."""
        while self.pending and self.pending[0][0] <= self.frames:
            self._in_force = self.pending.pop(0)[1]
        self.frames += 1
        exp, gain = self._in_force
        if "ChunkExposureTime" in self.nodes:
            self.nodes["ChunkExposureTime"]._value = exp
            self.nodes["ChunkGain"]._value = gain
        fmt = self.nodes["PixelFormat"]._value
        dtype = np.uint16 if fmt == "Mono12" else np.uint8
        image = np.full((6, 8), int(exp // 100) % 256, dtype=dtype)
        return image, fmt, exp, gain


class _NodeMap:
    def __init__(self, device):
        self._device = device

    def __getattr__(self, name):
        try:
            return self._device.nodes[name]
        except KeyError:
            raise AttributeError(f"LogicalErrorException: node {name} does not exist") from None


class TimeoutException(Exception):
    """Named like genicam.gentl.TimeoutException."""


class _Buffer:
    def __init__(self, image, fmt):
        comp = types.SimpleNamespace(data=image.ravel(), width=image.shape[1],
                                     height=image.shape[0], data_format=fmt)
        self.payload = types.SimpleNamespace(components=[comp])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class FakeImageAcquirer:
    def __init__(self, device):
        self.device = device
        self.remote_device = types.SimpleNamespace(node_map=_NodeMap(device))
        self.started = False
        self.destroyed = False
        self.fetch_timeouts = []

    def start(self):
        self.started = True

    def stop(self):
        self.started = False

    def destroy(self):
        self.destroyed = True

    def fetch(self, *, timeout=0):
        self.fetch_timeouts.append(timeout)
        if self.device.gone:
            raise RuntimeError("IoException: device lost")
        if self.device.stalled:
            raise TimeoutException("no buffer")
        image, fmt, _, _ = self.device.capture()
        return _Buffer(image, fmt)


class FakeHarvester:
    def __init__(self, devices):
        self.devices = devices
        self.device_info_list = [types.SimpleNamespace(serial_number=s) for s in devices]
        self.acquirers = []
        self.was_reset = False

    def create(self, index=0):
        ia = FakeImageAcquirer(list(self.devices.values())[index])
        self.acquirers.append(ia)
        return ia

    def reset(self):
        self.was_reset = True


# ---- pypylon --------------------------------------------------------------------------
class _Result:
    def __init__(self, device, valid=True, ok=True):
        self._valid, self._ok = valid, ok
        self.released = False
        if valid and ok:
            self.Array, _, exp, gain = device.capture()
            self.ChunkExposureTime = types.SimpleNamespace(Value=exp)
            self.ChunkGain = types.SimpleNamespace(Value=gain)

    def IsValid(self):  # noqa: N802
        return self._valid

    def GrabSucceeded(self):  # noqa: N802
        return self._ok

    def Release(self):  # noqa: N802
        self.released = True


class FakeInstantCamera:
    def __init__(self, device):
        object.__setattr__(self, "_device", device)
        object.__setattr__(self, "calls", [])
        object.__setattr__(self, "incomplete", 0)

    def __getattr__(self, name):
        try:
            return self._device.nodes[name]
        except KeyError:
            raise AttributeError(f"LogicalErrorException: node {name} does not exist") from None

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)

    def Open(self):  # noqa: N802
        self.calls.append("Open")

    def Close(self):  # noqa: N802
        self.calls.append("Close")

    def StartGrabbing(self, strategy):  # noqa: N802
        self.calls.append(("StartGrabbing", strategy))

    def StopGrabbing(self):  # noqa: N802
        self.calls.append("StopGrabbing")

    def IsCameraDeviceRemoved(self):  # noqa: N802
        return self._device.gone

    def RetrieveResult(self, timeout_ms, handling):  # noqa: N802
        self.calls.append(("RetrieveResult", timeout_ms, handling))
        if self._device.gone:
            raise RuntimeError("RuntimeException: device removed")
        if self._device.stalled:
            return _Result(self._device, valid=False)
        if self.incomplete:
            object.__setattr__(self, "incomplete", self.incomplete - 1)
            return _Result(self._device, ok=False)
        return _Result(self._device)


def fake_pypylon(devices: dict):
    """Modules ``pypylon``, ``pypylon.pylon`` and ``pypylon.genicam`` over ``devices``."""
    pylon = types.ModuleType("pypylon.pylon")
    genicam = types.ModuleType("pypylon.genicam")
    package = types.ModuleType("pypylon")
    package.pylon, package.genicam = pylon, genicam
    package.__path__ = []
    cameras = []

    class Info:
        def __init__(self, serial):
            self.serial = serial

        def GetSerialNumber(self):  # noqa: N802
            return self.serial

        def GetDeviceClass(self):  # noqa: N802
            return "BaslerUsb"

    class Factory:
        def EnumerateDevices(self):  # noqa: N802
            return [Info(s) for s in devices]

        def CreateDevice(self, info):  # noqa: N802
            return devices[info.serial]

    class TlFactory:
        @staticmethod
        def GetInstance():  # noqa: N802
            return Factory()

    def instant_camera(device):
        cam = FakeInstantCamera(device)
        cameras.append(cam)
        return cam

    pylon.TlFactory = TlFactory
    pylon.InstantCamera = instant_camera
    pylon.GrabStrategy_LatestImageOnly = "LatestImageOnly"
    pylon.TimeoutHandling_Return = "Return"
    pylon.cameras = cameras
    genicam.IsAvailable = lambda node: node.access in (RO, RW)
    genicam.IsWritable = lambda node: node.access == RW
    return package, pylon, genicam
