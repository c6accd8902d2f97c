"""GenICam feature handling shared by the harvesters and pypylon backends.

SFNC names, newest first: exposure ``ExposureTime`` (us) or the older ``ExposureTimeAbs``
(us); gain ``Gain`` (dB), ``GainAbs`` (dB) or the older ``GainRaw`` (device units,
mapped to dB by a :class:`~gcac.cameras.gain.GainCalibration`). ``ExposureAuto`` and
``GainAuto`` are set to ``"Off"``; a read-only auto node that is not ``"Off"`` is an
error (the firmware would fight the controller). Chunk data (``ChunkExposureTime``,
``ChunkGain``) is enabled when the device has it, so each frame carries the settings it
was really captured with; otherwise they are tracked with a fixed latency.

The SDKs differ only in how a node is reached; :class:`HarvestersNodes` and
:class:`PylonNodes` adapt them to one small interface, and :class:`GenApiCamera`
implements the :class:`~gcac.cameras.base.Camera` protocol on top.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np

from ..buffers import demosaic
from ..types import Bounds, Command, Frame
from ._common import SettingIgnoredWarning, SettingsTracker, UncalibratedGainWarning
from .base import CameraBase, CameraDisconnected, CameraError
from .gain import GainCalibration

__all__ = ["HarvestersNodes", "PylonNodes", "GenApiSettings", "GenApiCamera", "decode_pixels"]

EXPOSURE_NODES = ("ExposureTime", "ExposureTimeAbs")
GAIN_DB_NODES = ("Gain", "GainAbs")
GAIN_RAW_NODES = ("GainRaw",)
# GenApi EAccessMode: NI, NA, WO, RO, RW
_NI, _NA, _WO, _RO, _RW = range(5)


class HarvestersNodes:
    """Node access for a harvesters ``remote_device.node_map`` (genicam.genapi nodes)."""

    def __init__(self, node_map):
        self._map = node_map

    def node(self, name: str):
        try:
            node = getattr(self._map, name)
        except Exception:  # noqa: BLE001 - a missing feature raises SDK-specific errors
            return None
        try:
            if node.get_access_mode() in (_NI, _NA):
                return None
        except Exception:  # noqa: BLE001
            return None
        return node

    def get(self, node):
        return node.value

    def put(self, node, value) -> None:
        node.value = value

    def limits(self, node) -> tuple[float, float, float]:
        inc = 0.0
        try:
            if not hasattr(node, "has_inc") or node.has_inc():
                inc = float(node.inc)
        except Exception:  # noqa: BLE001 - floats without an increment
            inc = 0.0
        return float(node.min), float(node.max), inc

    def writable(self, node) -> bool:
        return node.get_access_mode() in (_WO, _RW)


class PylonNodes:
    """Node access for a ``pypylon.pylon.InstantCamera`` (or a grab result)."""

    def __init__(self, camera, genicam):
        self._cam = camera
        self._genicam = genicam

    def node(self, name: str):
        try:
            node = getattr(self._cam, name)
            return node if self._genicam.IsAvailable(node) else None
        except Exception:  # noqa: BLE001 - LogicalErrorException for unknown features
            return None

    def get(self, node):
        return node.Value

    def put(self, node, value) -> None:
        node.Value = value

    def limits(self, node) -> tuple[float, float, float]:
        inc = 0.0
        try:
            if not hasattr(node, "HasInc") or node.HasInc():
                inc = float(node.Inc)
        except Exception:  # noqa: BLE001
            inc = 0.0
        return float(node.Min), float(node.Max), inc

    def writable(self, node) -> bool:
        return bool(self._genicam.IsWritable(node))


def _try_put(nodes, name: str, value) -> bool:
    node = nodes.node(name)
    if node is None or not nodes.writable(node):
        return False
    try:
        nodes.put(node, value)
        return True
    except Exception:  # noqa: BLE001 - best-effort optional features
        return False


class GenApiSettings:
    """Exposure/gain features of one GenICam device: names, auto off, range, apply.

    Parameters
    ----------
    nodes : HarvestersNodes or PylonNodes
    gain_calibration : GainCalibration, optional
        Needed only when the device has ``GainRaw`` and no dB gain node; without it the
        raw range is spread over 0..12 dB with an :class:`UncalibratedGainWarning`.
    name : str
        Device name for messages.

    Raises
    ------
    CameraError
        No exposure node, or an auto feature stuck on (read-only and not ``"Off"``).
    """

    def __init__(self, nodes, *, gain_calibration: GainCalibration | None = None,
                 name: str = "camera"):
        self.nodes = nodes
        self.name = name
        self.exposure_node = self._first(EXPOSURE_NODES)
        if self.exposure_node is None:
            raise CameraError(f"{name}: no exposure feature ({' / '.join(EXPOSURE_NODES)})")
        _try_put(nodes, "ExposureMode", "Timed")
        for selector in ("All", "AnalogAll"):
            if _try_put(nodes, "GainSelector", selector):
                break
        self.gain_node = self._first(GAIN_DB_NODES)
        self.calibration = None
        if self.gain_node is None:
            self.gain_node = self._first(GAIN_RAW_NODES)
            if self.gain_node is None:
                raise CameraError(f"{name}: no gain feature ({' / '.join(GAIN_DB_NODES + GAIN_RAW_NODES)})")
            self.calibration = gain_calibration or self._guess_calibration()
        for auto in ("ExposureAuto", "GainAuto"):
            self._auto_off(auto)
        self.read_only = {axis for axis, n in (("exposure", self.exposure_node),
                                                ("gain", self.gain_node))
                          if not nodes.writable(nodes.node(n))}
        self._altered: set = set()     # axes whose read-back differed (reported once)
        for axis in sorted(self.read_only):
            warnings.warn(f"{name}: the {axis} feature is not writable; it stays at its current "
                          "value and frames report that value", SettingIgnoredWarning, stacklevel=4)

    def _first(self, names):
        return next((n for n in names if self.nodes.node(n) is not None), None)

    def _guess_calibration(self) -> GainCalibration:
        lo, hi, inc = self.nodes.limits(self.nodes.node(self.gain_node))
        warnings.warn(f"{self.name}: gain is {self.gain_node} (device units {lo:g}..{hi:g}) and "
                      "no GainCalibration was given; assuming it spans 0..12 dB linearly",
                      UncalibratedGainWarning, stacklevel=5)
        return GainCalibration.guess(lo, hi, raw_step=inc)

    def _auto_off(self, name: str) -> None:
        node = self.nodes.node(name)
        if node is None:
            return
        if self.nodes.writable(node):
            self.nodes.put(node, "Off")
        value = str(self.nodes.get(node))
        if value != "Off":
            raise CameraError(f"{self.name}: {name} is {value!r} and cannot be set to 'Off' (the "
                              "node is not writable); the camera's own auto mode would fight "
                              "the controller")

    def _to_db(self, value: float) -> float:
        return self.calibration.to_db(value) if self.calibration else float(value)

    def _to_device(self, gain_db: float) -> float:
        return self.calibration.to_raw(gain_db) if self.calibration else gain_db

    def bounds(self, user: Bounds | None = None) -> Bounds:
        """The device's box (min, max, increment), intersected with ``user``."""
        e_lo, e_hi, e_inc = self.nodes.limits(self.nodes.node(self.exposure_node))
        g_lo, g_hi, g_inc = self.nodes.limits(self.nodes.node(self.gain_node))
        if self.calibration:
            g_lo, g_hi = self.calibration.gain_db_min, self.calibration.gain_db_max
            g_inc = self.calibration.gain_db_step
        if user is not None:
            # keep the device's grid: move the user's limits onto it
            e_lo, e_hi = _onto_grid(user.exposure_us_min, user.exposure_us_max, e_lo, e_hi, e_inc)
            g_lo, g_hi = _onto_grid(user.gain_db_min, user.gain_db_max, g_lo, g_hi, g_inc)
            e_inc = max(e_inc, user.exposure_us_step)
            g_inc = max(g_inc, user.gain_db_step)
        try:
            return Bounds(e_lo, e_hi, g_lo, g_hi, exposure_us_step=e_inc, gain_db_step=g_inc)
        except ValueError as exc:
            raise ValueError(f"{self.name}: requested bounds {user} do not fit the device's "
                             f"range: {exc}") from exc

    def read(self) -> Command:
        """The settings in force now, as the device reports them."""
        return Command(float(self.nodes.get(self.nodes.node(self.exposure_node))),
                       self._to_db(float(self.nodes.get(self.nodes.node(self.gain_node)))))

    def apply(self, command: Command) -> Command:
        """Write ``command`` (already clipped); return the read-back values."""
        exposure = self._write("exposure", self.exposure_node, command.exposure_us)
        gain = self._write("gain", self.gain_node, self._to_device(command.gain_db))
        return Command(exposure, self._to_db(gain))

    def _write(self, axis: str, name: str, value: float) -> float:
        node = self.nodes.node(name)
        if node is None:
            raise CameraDisconnected(f"{self.name}: feature {name} vanished (device lost?)")
        if axis not in self.read_only:
            try:
                if not self.nodes.writable(node):
                    raise PermissionError("not writable now")
                self.nodes.put(node, value)
            except Exception as exc:  # noqa: BLE001 - SDK errors differ per vendor
                warnings.warn(f"{self.name}: writing {name} = {value:g} failed ({exc}); keeping "
                              "the device's value", SettingIgnoredWarning, stacklevel=4)
        got = float(self.nodes.get(node))
        inc = self.nodes.limits(node)[2]
        # a continuous float node may store a rounded value (pylon's emulator: Gain 3.3 reads
        # back 3.299978): differences under 1e-4 relative are not a changed setting; a
        # device that alters what it is sent (a coarser grid than it advertises, a register
        # that truncates) is reported once per axis, and its read-back values are used
        if (axis not in self.read_only and axis not in self._altered
                and abs(got - value) > max(inc / 2, 1e-4 * abs(value), 1e-9)):
            self._altered.add(axis)
            warnings.warn(f"{self.name}: {name} set to {value:g} reads back {got:g}; using the "
                          "read-back value (further differences on this axis are not "
                          "reported)", SettingIgnoredWarning, stacklevel=4)
        return got

    def enable_chunks(self) -> set[str]:
        """Ask for ``ChunkExposureTime`` / ``ChunkGain`` per frame; returns what was enabled."""
        if not _try_put(self.nodes, "ChunkModeActive", True):
            return set()
        enabled = set()
        for selector in ("ExposureTime", "Gain"):
            if _try_put(self.nodes, "ChunkSelector", selector) and \
                    _try_put(self.nodes, "ChunkEnable", True):
                enabled.add(selector)
        if not enabled:
            # ChunkModeActive without any chunk (pylon's camera emulator has the switch but
            # no ChunkSelector): left on, pylon fails at StartGrabbing ("Cannot create chunk
            # parser"), so switch it back off and track the settings instead
            _try_put(self.nodes, "ChunkModeActive", False)
        if self.calibration is not None:
            enabled.discard("Gain")  # ChunkGain would be in raw units of another selector
        return enabled


def _onto_grid(lo: float, hi: float, dev_lo: float, dev_hi: float, inc: float):
    lo, hi = max(lo, dev_lo), min(hi, dev_hi)
    if inc > 0:
        lo = dev_lo + math.ceil((lo - dev_lo) / inc - 1e-9) * inc
        hi = dev_lo + math.floor((hi - dev_lo) / inc + 1e-9) * inc
    return lo, hi


_PFNC_BITS = {"8": 8, "10": 10, "12": 12, "14": 14, "16": 16}


def decode_pixels(array: np.ndarray, pixel_format: str) -> tuple[np.ndarray, int]:
    """Image and significant bits from a 2-D (or H, W, 3) unpacked GenICam buffer.

    Accepts ``Mono8/10/12/14/16``, ``Bayer{RG,BG,GB,GR}{8,10,12,16}`` (demosaiced to
    BGR), ``RGB8``, ``BGR8``. Packed formats (``...p``, ``...Packed``) raise ValueError:
    set ``PixelFormat`` to an unpacked one (or let the SDK convert).
    """
    fmt = str(pixel_format)
    if fmt.endswith("p") or "Packed" in fmt:
        raise ValueError(f"packed pixel format {fmt!r} is not supported; set PixelFormat to "
                         "Mono8/Mono12/Mono16 or Bayer..8/16 (unpacked)")
    if fmt in ("RGB8", "BGR8"):
        img = np.ascontiguousarray(array).reshape(array.shape[0], -1, 3)
        return (img[:, :, ::-1].copy() if fmt == "RGB8" else img), 8
    for prefix in ("Mono", "BayerRG", "BayerBG", "BayerGB", "BayerGR"):
        if fmt.startswith(prefix) and fmt[len(prefix):] in _PFNC_BITS:
            bits = _PFNC_BITS[fmt[len(prefix):]]
            img = np.ascontiguousarray(array, dtype=np.uint8 if bits == 8 else np.uint16)
            if prefix != "Mono":
                pattern = {"RG": "rggb", "BG": "bggr", "GB": "gbrg", "GR": "grbg"}[prefix[-2:]]
                img = demosaic(img, pattern)
            return img, bits
    raise ValueError(f"unsupported pixel format {fmt!r}; accepted: Mono8..16, Bayer??8..16, "
                     "RGB8, BGR8")


class GenApiCamera(CameraBase):
    """Camera protocol over :class:`GenApiSettings`; subclasses supply the grab.

    Subclasses call ``_setup`` (which also sets ``pixel_format`` when given), implement
    ``_fetch(timeout_s) -> (array, pixel_format, chunks)`` (chunks:
    dict with optional ``"exposure_us"`` / ``"gain_db"``), raising CameraTimeout /
    CameraDisconnected, and ``_release()``.
    """

    def _setup(self, nodes, *, name: str, bounds: Bounds | None,
               gain_calibration: GainCalibration | None, latency_frames: int,
               timeout_s: float, use_chunks: bool, initial: Command | None,
               pixel_format: str | None = None) -> None:
        if not (timeout_s > 0 and math.isfinite(timeout_s)):
            raise ValueError(f"timeout_s must be a positive number of seconds, got {timeout_s}")
        if pixel_format and not _try_put(nodes, "PixelFormat", pixel_format):
            raise CameraError(f"{name}: cannot set PixelFormat to {pixel_format!r}")
        fmt = nodes.node("PixelFormat")
        self._pixel_format = "" if fmt is None else str(nodes.get(fmt))
        self.name = name
        self.timeout_s = float(timeout_s)
        self._closed = False
        self._gone = None
        self.settings = GenApiSettings(nodes, gain_calibration=gain_calibration, name=name)
        self._bounds = self.settings.bounds(bounds)
        self.chunks = self.settings.enable_chunks() if use_chunks else set()
        self._tracker = SettingsTracker(self.settings.read(), latency_frames=latency_frames)
        self._tracker.current = self.set(initial or self._bounds.clip(self._tracker.current))

    @property
    def bounds(self) -> Bounds:
        return self._bounds

    def _alive(self) -> bool:
        """Whether the device still answers (its settings can be read)."""
        try:
            self.settings.read()
            return True
        except Exception:  # noqa: BLE001 - any SDK error means no
            return False

    def _check_usable(self) -> None:
        if self._gone:
            raise CameraDisconnected(self._gone)
        if self._closed:
            raise CameraError(f"{self.name} is closed")

    def set(self, command: Command) -> Command:
        """Apply ``command`` clipped to the device's range and increments; returns the
        read-back settings (warns :class:`SettingIgnoredWarning` when they differ)."""
        self._check_usable()
        try:
            applied = self.settings.apply(self._bounds.clip(command))
        except CameraDisconnected as exc:
            self._gone = str(exc)
            raise
        self._tracker.applied(applied)
        return applied

    def grab(self) -> Frame:
        """Next frame, with chunk-reported settings when available, else tracked ones."""
        self._check_usable()
        try:
            array, pixel_format, chunks = self._fetch(self.timeout_s)
        except CameraDisconnected as exc:
            self._gone = str(exc)
            raise
        image, bits = decode_pixels(array, pixel_format)
        settings = self._tracker.next_frame()
        source = "tracked"
        if chunks:
            settings = Command(float(chunks.get("exposure_us", settings.exposure_us)),
                               float(chunks.get("gain_db", settings.gain_db)))
            self._tracker.observed(settings)
            source = "chunk"
        return Frame(image, settings.exposure_us, settings.gain_db, stamp_ns=time.time_ns(),
                     bits=bits, meta={"camera": self.name, "settings": source,
                                      "pixel_format": pixel_format})

    def close(self) -> None:
        """Stop acquisition and release the device (idempotent)."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        try:
            self._release()
        except Exception:  # noqa: BLE001 - releasing a lost device may fail; nothing to do
            pass
