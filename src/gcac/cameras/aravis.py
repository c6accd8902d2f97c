"""GenICam cameras (GigE Vision, USB3 Vision) through Aravis, the library ROS's
``camera_aravis`` driver uses.

Optional: the Aravis typelib and PyGObject, e.g. on Debian / Ubuntu
``apt-get install gir1.2-aravis-0.8 libgirepository1.0-dev libcairo2-dev`` then
``pip install 'gcac[aravis]'`` (PyGObject; built against the system's GObject
introspection, so on Debian 12 ``PyGObject<3.49``). Features follow SFNC as in
:mod:`gcac.cameras._genapi` (``ExposureTime`` / ``ExposureTimeAbs`` us, ``Gain`` dB or
``GainRaw`` with a :class:`~gcac.cameras.gain.GainCalibration`, auto modes off). Chunk
data, when the device has it, is read with Aravis's chunk parser; that path has not met a
device here (the fake camera has no chunks), the rest is tested against the fake.

Device ids are Aravis's (``arv-tool-0.8`` lists them, e.g. ``Basler-21234567``).
``aravis:fake`` enables Aravis's in-process "Fake" interface and opens its camera
(``Fake_1``: ``ExposureTimeAbs`` 10 .. 10,000,000 us, ``GainRaw`` 0 .. 10 in unitless
steps, Mono8 / Mono16 / Bayer / RGB8; its picture is a moving ramp whose brightness
follows exposure and gain, not a physical sensor).

Grabbing: buffers queued before a grab are dropped and the next complete frame is
returned (the frame started at most one frame period after the grab call), so a
setting written before a grab is seen ``latency_frames`` frames later by that count.
"""
from __future__ import annotations

import time

import numpy as np

from ..types import Bounds, Command
from ._genapi import GenApiCamera
from .base import CameraDisconnected, CameraError, CameraTimeout
from .gain import GainCalibration

__all__ = ["AravisCamera"]

_INSTALL = ("Aravis through PyGObject is missing: apt-get install gir1.2-aravis-0.8 "
            "libgirepository1.0-dev libcairo2-dev, then pip install 'gcac[aravis]'")
_FAKE = "fake"


def _import_aravis():
    try:
        import gi
        gi.require_version("Aravis", "0.8")
        from gi.repository import Aravis
    except (ImportError, ValueError) as exc:  # ValueError: typelib not installed
        raise CameraError(f"AravisCamera: {_INSTALL} ({exc})") from exc
    return Aravis


class AravisNodes:
    """Node access through an Aravis ``ArvDevice`` (the interface of ``PylonNodes``)."""

    def __init__(self, device, aravis):
        self._dev = device
        self._arv = aravis
        self._rw = (aravis.GcAccessMode.RW, aravis.GcAccessMode.WO)

    def node(self, name: str):
        try:
            node = self._dev.get_feature(name)
            if node is None or not node.is_implemented() or not node.is_available():
                return None
            return node
        except Exception:  # noqa: BLE001 - GLib.Error for features the device lacks
            return None

    def _kind(self, node) -> str:
        # enumerations also implement GcInteger: test them first
        for kind, iface in (("string", self._arv.GcEnumeration), ("string", self._arv.GcString),
                            ("boolean", self._arv.GcBoolean), ("float", self._arv.GcFloat),
                            ("integer", self._arv.GcInteger)):
            if isinstance(node, iface):
                return kind
        raise CameraError(f"feature {node.get_name()} has an unsupported type "
                          f"{type(node).__name__}")

    def get(self, node):
        return getattr(self._dev, f"get_{self._kind(node)}_feature_value")(node.get_name())

    def put(self, node, value) -> None:
        kind = self._kind(node)
        if kind == "integer":
            value = int(round(value))
        getattr(self._dev, f"set_{kind}_feature_value")(node.get_name(), value)

    def limits(self, node) -> tuple[float, float, float]:
        name = node.get_name()
        if self._kind(node) == "integer":
            lo, hi = self._dev.get_integer_feature_bounds(name)
            return float(lo), float(hi), float(self._dev.get_integer_feature_increment(name))
        lo, hi = self._dev.get_float_feature_bounds(name)
        try:
            inc = float(self._dev.get_float_feature_increment(name))
        except Exception:  # noqa: BLE001
            inc = 0.0
        return float(lo), float(hi), inc if inc > 1e-12 else 0.0  # DBL_MIN = no increment

    def writable(self, node) -> bool:
        return node.get_actual_access_mode() in self._rw


class AravisCamera(GenApiCamera):
    """A GenICam device through Aravis (``Aravis.Camera`` and one ``Aravis.Stream``).

    Parameters
    ----------
    device_id : str, optional
        Aravis device id; ``"fake"`` for Aravis's in-process fake camera; default the
        first device found.
    bounds, gain_calibration, latency_frames, timeout_s, use_chunks, initial, pixel_format
        As :class:`~gcac.cameras.genicam.GenICamCamera`.
    n_buffers : int
        Stream buffers allocated (>= 2).

    Raises
    ------
    CameraError
        Aravis / PyGObject missing (with the install commands), no device, unknown id,
        or auto exposure that cannot be switched off.
    """

    def __init__(self, device_id: str | None = None, *, bounds: Bounds | None = None,
                 gain_calibration: GainCalibration | None = None, latency_frames: int = 1,
                 timeout_s: float = 2.0, use_chunks: bool = True, initial: Command | None = None,
                 pixel_format: str | None = None, n_buffers: int = 4):
        self._closed = True
        if not isinstance(n_buffers, int) or n_buffers < 2:
            raise ValueError(f"n_buffers must be an integer >= 2, got {n_buffers!r}")
        arv = self._arv = _import_aravis()
        if device_id is not None and device_id.lower() == _FAKE:
            arv.enable_interface("Fake")
            device_id = None
        arv.update_device_list()
        ids = [arv.get_device_id(i) for i in range(arv.get_n_devices())]
        if not ids:
            raise CameraError("no GenICam device found by Aravis (aravis:fake opens its "
                              "in-process fake camera)")
        if device_id is not None and device_id not in ids:
            raise CameraError(f"no Aravis device {device_id!r}; found: {', '.join(ids)}")
        device_id = device_id or ids[0]
        try:
            self._cam = arv.Camera.new(device_id)
        except Exception as exc:  # noqa: BLE001 - GLib.Error
            raise CameraError(f"aravis:{device_id}: cannot open: {exc}") from exc
        name = f"aravis:{device_id}"
        self._stream = None
        try:
            self._setup(AravisNodes(self._cam.get_device(), arv), name=name, bounds=bounds,
                        gain_calibration=gain_calibration, latency_frames=latency_frames,
                        timeout_s=timeout_s, use_chunks=use_chunks, initial=initial,
                        pixel_format=pixel_format)
            self._stream = self._cam.create_stream(None, None)
            payload = self._cam.get_payload()
            for _ in range(n_buffers):
                self._stream.push_buffer(arv.Buffer.new_allocate(payload))
            self._cam.start_acquisition()
        except BaseException:
            self._release()
            raise

    def _fetch(self, timeout_s: float):
        stream, ok = self._stream, self._arv.BufferStatus.SUCCESS
        while True:  # drop frames queued before this grab
            stale = stream.try_pop_buffer()
            if stale is None:
                break
            stream.push_buffer(stale)
        deadline = time.monotonic() + timeout_s
        while True:
            remaining_us = int((deadline - time.monotonic()) * 1e6)
            buffer = stream.timeout_pop_buffer(remaining_us) if remaining_us > 0 else None
            if buffer is None:
                if not self._alive():
                    raise CameraDisconnected(f"{self.name}: device lost")
                raise CameraTimeout(f"{self.name}: no frame within {timeout_s:g} s")
            try:
                if buffer.get_status() != ok:  # incomplete or corrupt: wait for the next
                    continue
                h, w = buffer.get_image_height(), buffer.get_image_width()
                dtype = np.uint8 if self._pixel_format.endswith("8") else np.uint16
                array = np.frombuffer(buffer.get_data(), dtype=dtype).reshape(h, w, -1)
                array = (array[:, :, 0] if array.shape[2] == 1 else array).copy()
                chunks = self._read_chunks(buffer)
            finally:
                stream.push_buffer(buffer)
            return array, self._pixel_format, chunks

    def _read_chunks(self, buffer) -> dict:
        out = {}
        if not self.chunks:
            return out
        if getattr(self, "_parser", None) is None:
            self._parser = self._cam.create_chunk_parser()
        for selector, key in (("ExposureTime", "exposure_us"), ("Gain", "gain_db")):
            if selector in self.chunks:
                try:
                    out[key] = float(self._parser.get_float_value(buffer, f"Chunk{selector}"))
                except Exception:  # noqa: BLE001 - frame without the chunk: tracked instead
                    pass
        return out

    def _release(self) -> None:
        cam = getattr(self, "_cam", None)
        if cam is not None:
            try:
                cam.stop_acquisition()
            except Exception:  # noqa: BLE001 - a lost device refuses
                pass
        self._stream = None
        self._cam = None
