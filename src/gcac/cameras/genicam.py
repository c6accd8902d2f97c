"""GenICam cameras (GigE Vision, USB3 Vision, ...) through ``harvesters``.

Optional extra: ``pip install 'gcac[genicam]'``, plus a GenTL producer (``.cti`` file)
from the camera vendor or ``mvGenTLProducer.cti`` / Aravis. Features follow SFNC
(``ExposureTime`` in us, ``Gain`` in dB, ``ExposureAuto`` / ``GainAuto`` = ``"Off"``),
with the older ``ExposureTimeAbs`` / ``GainRaw`` names handled; see
:mod:`gcac.cameras._genapi`. Per-frame settings come from chunk data
(``ChunkExposureTime``, ``ChunkGain``) when the device supports it.
"""
from __future__ import annotations

import os

import numpy as np

from ..types import Bounds, Command
from ._common import import_optional
from ._genapi import GenApiCamera, HarvestersNodes
from .base import CameraDisconnected, CameraError, CameraTimeout
from .gain import GainCalibration

__all__ = ["GenICamCamera"]


class GenICamCamera(GenApiCamera):
    """A GenICam device through a harvesters ``ImageAcquirer``.

    Parameters
    ----------
    cti : str
        Path of the GenTL producer (``.cti``).
    serial : str, optional
        Serial number of the device; default the first one found.
    bounds : Bounds, optional
        Settings box, intersected with the device's range (kept on its increments).
    gain_calibration : GainCalibration, optional
        For devices with only ``GainRaw``.
    latency_frames : int
        Frames until a setting takes effect, used when there is no chunk data (1).
    timeout_s : float
        Longest wait for a frame (2 s); then :class:`CameraTimeout`.
    use_chunks : bool
        Enable ``ChunkExposureTime`` / ``ChunkGain`` when available (True).
    initial : Command, optional
        Settings to apply at open (default: the device's, clipped).
    pixel_format : str, optional
        ``PixelFormat`` to set (e.g. ``"Mono8"``, ``"Mono12"``); default: leave it.
    harvester : object, optional
        An already loaded ``harvesters.core.Harvester`` (tests pass a fake); then
        ``cti`` is only used in messages and the harvester is not reset on close.

    Raises
    ------
    CameraError
        harvesters missing (with the install command), no such .cti, no device,
        unknown serial, or auto exposure that cannot be switched off.
    """

    def __init__(self, cti: str, *, serial: str | None = None, bounds: Bounds | None = None,
                 gain_calibration: GainCalibration | None = None, latency_frames: int = 1,
                 timeout_s: float = 2.0, use_chunks: bool = True, initial: Command | None = None,
                 pixel_format: str | None = None, harvester=None):
        self._closed = True
        self._own = harvester is None
        if harvester is None:
            core = import_optional("harvesters.core", extra="genicam", what="GenICamCamera")
            if not os.path.isfile(cti):
                raise CameraError(f"GenTL producer file not found: {cti!r} (give the vendor's "
                                  ".cti path, e.g. genicam:/opt/mvIMPACT_Acquire/lib/x86_64/"
                                  "mvGenTLProducer.cti)")
            harvester = core.Harvester()
            harvester.add_file(cti)
            harvester.update()
        self._h = harvester
        name = f"genicam:{os.path.basename(str(cti))}" + (f"#{serial}" if serial else "")
        try:
            self._ia = self._create(harvester, serial, cti)
            self._setup(HarvestersNodes(self._ia.remote_device.node_map), name=name,
                        bounds=bounds, gain_calibration=gain_calibration,
                        latency_frames=latency_frames, timeout_s=timeout_s,
                        use_chunks=use_chunks, initial=initial, pixel_format=pixel_format)
            self._ia.start()
        except BaseException:
            self._release()
            raise

    @staticmethod
    def _create(harvester, serial, cti):
        infos = list(harvester.device_info_list)
        if not infos:
            raise CameraError(f"no GenICam device found through {cti!r}")
        index = 0
        if serial is not None:
            serials = [str(getattr(d, "serial_number", "")) for d in infos]
            if str(serial) not in serials:
                raise CameraError(f"no GenICam device with serial {serial!r}; found: "
                                  f"{', '.join(serials)}")
            index = serials.index(str(serial))
        create = getattr(harvester, "create", None) or harvester.create_image_acquirer
        return create(index)

    def _read_chunks(self) -> dict:
        nodes, out = self.settings.nodes, {}
        for selector, key in (("ExposureTime", "exposure_us"), ("Gain", "gain_db")):
            if selector in self.chunks:
                node = nodes.node(f"Chunk{selector}")
                try:
                    if node is not None:
                        out[key] = float(nodes.get(node))
                except Exception:  # noqa: BLE001 - frame without the chunk: fall back
                    pass
        return out

    def _fetch(self, timeout_s: float):
        try:
            with self._ia.fetch(timeout=timeout_s) as buffer:
                comp = buffer.payload.components[0]
                data = np.array(comp.data, copy=True)
                array = data.reshape(int(comp.height), int(comp.width), -1)
                if array.shape[2] == 1:
                    array = array[:, :, 0]
                fmt = str(comp.data_format)
                chunks = self._read_chunks()
        except (CameraError, ValueError):
            raise
        except Exception as exc:  # noqa: BLE001 - genicam.gentl exceptions
            if "timeout" in type(exc).__name__.lower():
                raise CameraTimeout(f"{self.name}: no frame within {timeout_s:g} s") from exc
            if not self._alive():
                raise CameraDisconnected(f"{self.name}: device lost ({exc})") from exc
            raise CameraError(f"{self.name}: fetch failed: {exc}") from exc
        return array, fmt, chunks

    def _release(self) -> None:
        ia = getattr(self, "_ia", None)
        if ia is not None:
            for call in ("stop", "destroy"):
                try:
                    getattr(ia, call)()
                except Exception:  # noqa: BLE001 - a lost device refuses politely or not
                    pass
        if self._own and getattr(self, "_h", None) is not None:
            self._h.reset()
