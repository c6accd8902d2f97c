"""UVC / V4L2 cameras through ``cv2.VideoCapture(..., cv2.CAP_V4L2)``.

What OpenCV's V4L2 backend passes through, raw (no unit conversion):

- ``CAP_PROP_AUTO_EXPOSURE`` -> ``V4L2_CID_EXPOSURE_AUTO``, a menu: **1 = manual**,
  3 = aperture priority (the usual UVC "auto"). The old advice "set 0.25 for manual"
  dates from a normalisation OpenCV no longer applies; 0.25 now truncates to 0 (= full
  auto on drivers that have it) or is rejected.
- ``CAP_PROP_EXPOSURE`` -> ``V4L2_CID_EXPOSURE_ABSOLUTE`` in **100 us units**
  (:func:`gcac.types.us_to_v4l2` / :func:`~gcac.types.v4l2_to_us`).
- ``CAP_PROP_GAIN`` -> ``V4L2_CID_GAIN``, unitless and device specific: mapped to dB by
  a :class:`~gcac.cameras.gain.GainCalibration` you give per camera.

OpenCV cannot report control ranges nor switch auto gain off, so on Linux the device
node is also queried through ``ioctl`` (:mod:`gcac.cameras._v4l2`). Every setting is
read back after it is written; a driver that ignored or altered it triggers a
:class:`~gcac.cameras._common.SettingIgnoredWarning` and the frame carries what the
device reports, not what was asked. UVC has no per-frame metadata for exposure, so
the settings of each frame are tracked with a fixed latency (``latency_frames``).
"""
from __future__ import annotations

import glob
import math
import os
import sys
import time
import warnings

import cv2
import numpy as np

from ..types import Bounds, Command, Frame, us_to_v4l2, v4l2_to_us
from . import _v4l2
from ._common import SettingIgnoredWarning, SettingsTracker, TimedCall, UncalibratedGainWarning
from .base import CameraBase, CameraDisconnected, CameraError, CameraTimeout
from .gain import GainCalibration

__all__ = ["OpenCVCamera", "GainCalibration", "SettingIgnoredWarning", "UncalibratedGainWarning",
           "AUTO_EXPOSURE_MANUAL", "AUTO_EXPOSURE_APERTURE_PRIORITY"]

AUTO_EXPOSURE_MANUAL = _v4l2.EXPOSURE_MANUAL
AUTO_EXPOSURE_APERTURE_PRIORITY = _v4l2.EXPOSURE_APERTURE_PRIORITY


def _readback(value) -> float | None:
    """A ``cap.get`` value, or None when the backend reports nothing usable (-1, NaN)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) and value >= 0 else None


def _intersect(user: Bounds | None, device: Bounds) -> Bounds:
    if user is None:
        return device
    try:
        return Bounds(max(user.exposure_us_min, device.exposure_us_min),
                      min(user.exposure_us_max, device.exposure_us_max),
                      max(user.gain_db_min, device.gain_db_min),
                      min(user.gain_db_max, device.gain_db_max),
                      max(user.exposure_us_step, device.exposure_us_step),
                      max(user.gain_db_step, device.gain_db_step))
    except ValueError as exc:
        raise ValueError(f"the requested bounds {user} do not overlap the device's {device}") from exc


class OpenCVCamera(CameraBase):
    """A V4L2 camera through OpenCV, with exposure in us and gain in dB.

    Parameters
    ----------
    source : int or str
        Device index (``0`` -> ``/dev/video0``) or device path.
    bounds : Bounds, optional
        Settings box to use; intersected with the device's range when that can be
        probed. Default: the device's range (exposure) and the calibration's (gain),
        or :class:`~gcac.types.Bounds` defaults with a 100 us exposure step.
    gain_calibration : GainCalibration, optional
        Raw gain register -> dB for this camera. Default: the probed raw range spread
        over 0..12 dB, with an :class:`UncalibratedGainWarning`.
    latency_frames : int
        Frames between a setting and the first frame captured with it (UVC: typically
        1-3 with one driver buffer; measure yours). Default 2.
    timeout_s : float
        Longest wait for one frame before :class:`CameraTimeout`. Default 2 s.
    max_failures : int
        Consecutive failed reads (the backend returned no frame) treated as a lost
        device (:class:`CameraDisconnected`). Default 3.
    buffer_size : int
        Driver buffers (``CAP_PROP_BUFFERSIZE``); 1 keeps latency low. Default 1.
    initial : Command, optional
        Settings to apply at open. Default: the device's current ones, clipped.
    controls : V4L2Controls or None or "auto"
        ``ioctl`` access for ranges and auto gain; "auto" = the device node if it exists.
    capture_factory : callable, optional
        ``capture_factory(source, api) -> VideoCapture``; default ``cv2.VideoCapture``
        (tests inject a fake here).

    Raises
    ------
    CameraError
        If there is no such device or it cannot be opened.
    """

    def __init__(self, source=0, *, bounds: Bounds | None = None,
                 gain_calibration: GainCalibration | None = None, latency_frames: int = 2,
                 timeout_s: float = 2.0, max_failures: int = 3, buffer_size: int = 1,
                 initial: Command | None = None, controls="auto", capture_factory=None):
        if not (isinstance(source, (int, str)) and not isinstance(source, bool)):
            raise ValueError(f"source must be a device index or path, got {source!r}")
        if not (timeout_s > 0 and math.isfinite(timeout_s)):
            raise ValueError(f"timeout_s must be a positive number of seconds, got {timeout_s}")
        if not (isinstance(max_failures, int) and max_failures >= 1):
            raise ValueError(f"max_failures must be an integer >= 1, got {max_failures!r}")
        self.source = source
        self.timeout_s = float(timeout_s)
        self.max_failures = max_failures
        self._path = _v4l2.device_path(source)
        self._closed = False
        self._gone: str | None = None
        factory = capture_factory or cv2.VideoCapture
        if capture_factory is None:
            self._check_device_exists()
        cap = factory(source, cv2.CAP_V4L2)
        if not cap.isOpened():
            cap.release()
            raise CameraError(f"cannot open V4L2 camera {source!r} through OpenCV (no such device, "
                              "busy, or no permission: is the user in the 'video' group?)")
        self._cap = cap
        self._reader = TimedCall(cap.read, name=f"OpenCV read {source!r}")
        if controls == "auto":
            controls = (_v4l2.V4L2Controls(self._path)
                        if self._path and os.path.exists(self._path) else None)
        self._controls = controls
        try:
            cap.set(cv2.CAP_PROP_BUFFERSIZE, buffer_size)
            self._manual_mode()
            self._calibration = self._gain_calibration(gain_calibration)
            self._bounds = _intersect(bounds, self._device_bounds())
            start = initial or self._bounds.clip(self._read_settings(Command(
                self._bounds.exposure_us_min, self._bounds.gain_db_min)))
            self._tracker = SettingsTracker(start, latency_frames=latency_frames)
            self._tracker.current = self.set(start)
        except BaseException:
            cap.release()
            raise

    # -- opening -------------------------------------------------------------------
    def _check_device_exists(self) -> None:
        if self._path is None or not sys.platform.startswith("linux"):
            return
        if not os.path.exists(self._path):
            found = sorted(glob.glob("/dev/video*"))
            raise CameraError(f"no V4L2 device {self._path} (found: "
                              f"{', '.join(found) if found else 'no /dev/video* devices'})")

    def _manual_mode(self) -> None:
        """Auto exposure off (raw menu value 1), auto gain off, fixed frame rate."""
        cap = self._cap
        ok = cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, AUTO_EXPOSURE_MANUAL)
        mode = _readback(cap.get(cv2.CAP_PROP_AUTO_EXPOSURE))
        if not ok or mode is None or int(round(mode)) != AUTO_EXPOSURE_MANUAL:
            warnings.warn(f"camera {self.source!r}: auto exposure did not switch to manual "
                          f"(CAP_PROP_AUTO_EXPOSURE reads {mode} after setting "
                          f"{AUTO_EXPOSURE_MANUAL}); exposure commands may be ignored",
                          SettingIgnoredWarning, stacklevel=3)
        ctl = self._controls
        if ctl is None:
            return
        if ctl.query(_v4l2.CID_EXPOSURE_AUTO_PRIORITY) is not None:
            ctl.set(_v4l2.CID_EXPOSURE_AUTO_PRIORITY, 0)
        if ctl.query(_v4l2.CID_AUTOGAIN) is not None:
            ctl.set(_v4l2.CID_AUTOGAIN, 0)
            if ctl.get(_v4l2.CID_AUTOGAIN) not in (0, None):
                warnings.warn(f"camera {self.source!r}: auto gain stays on; gain commands may "
                              "be ignored", SettingIgnoredWarning, stacklevel=3)

    def _gain_calibration(self, given: GainCalibration | None) -> GainCalibration:
        probed = self._controls.query(_v4l2.CID_GAIN) if self._controls is not None else None
        if given is not None:
            return given
        lo, hi, step = (probed.minimum, probed.maximum, probed.step or 1) if probed else (0, 255, 1)
        if hi <= lo:
            hi = lo + 1
        warnings.warn(f"camera {self.source!r}: no GainCalibration given; gain register "
                      f"{lo}..{hi} is assumed to span 0..12 dB linearly (pass "
                      "gain_calibration= for real dB)", UncalibratedGainWarning, stacklevel=3)
        return GainCalibration.guess(lo, hi, raw_step=step)

    def _device_bounds(self) -> Bounds:
        cal = self._calibration
        rng = (self._controls.query(_v4l2.CID_EXPOSURE_ABSOLUTE)
               if self._controls is not None else None)
        if rng is not None and rng.maximum > rng.minimum:
            exp = (v4l2_to_us(max(rng.minimum, 1)), v4l2_to_us(rng.maximum),
                   v4l2_to_us(max(rng.step, 1)))
        else:
            default = Bounds()
            exp = (default.exposure_us_min, default.exposure_us_max, 100.0)
        return Bounds(exp[0], exp[1], cal.gain_db_min, cal.gain_db_max,
                      exposure_us_step=exp[2], gain_db_step=cal.gain_db_step)

    def _read_settings(self, fallback: Command) -> Command:
        steps = _readback(self._cap.get(cv2.CAP_PROP_EXPOSURE))
        raw = _readback(self._cap.get(cv2.CAP_PROP_GAIN))
        return Command(v4l2_to_us(steps) if steps else fallback.exposure_us,
                       self._calibration.to_db(raw) if raw is not None else fallback.gain_db)

    # -- Camera protocol ---------------------------------------------------------------
    @property
    def bounds(self) -> Bounds:
        return self._bounds

    @property
    def gain_calibration(self) -> GainCalibration:
        return self._calibration

    def _check_usable(self) -> None:
        if self._gone:
            raise CameraDisconnected(self._gone)
        if self._closed:
            raise CameraError(f"camera {self.source!r} is closed")

    def set(self, command: Command) -> Command:
        """Apply ``command`` (clipped); returns what the device reports it applied.

        Warns :class:`SettingIgnoredWarning` when the read-back differs from the request.
        """
        self._check_usable()
        want = self._bounds.clip(command)
        steps = us_to_v4l2(want.exposure_us)
        raw = self._calibration.to_raw(want.gain_db)
        ok_e = self._cap.set(cv2.CAP_PROP_EXPOSURE, steps)
        ok_g = self._cap.set(cv2.CAP_PROP_GAIN, raw)
        got_e = _readback(self._cap.get(cv2.CAP_PROP_EXPOSURE))
        got_g = _readback(self._cap.get(cv2.CAP_PROP_GAIN))
        previous = getattr(self, "_tracker", None)
        previous = previous.current if previous is not None else want
        exposure_us = self._check("exposure (100 us units)", steps, ok_e, got_e,
                                  v4l2_to_us, previous.exposure_us)
        gain_db = self._check("gain (raw)", raw, ok_g, got_g, self._calibration.to_db,
                              previous.gain_db)
        applied = Command(exposure_us, gain_db)
        if hasattr(self, "_tracker"):
            self._tracker.applied(applied)
        return applied

    def _check(self, what, asked, ok, got, convert, previous) -> float:
        if got is not None and abs(got - asked) <= 0.5:
            return float(convert(asked))
        if got is not None:
            warnings.warn(f"camera {self.source!r}: {what} set to {asked:g} but reads back "
                          f"{got:g}{'' if ok else ' (set was refused)'}; using the read-back "
                          "value", SettingIgnoredWarning, stacklevel=3)
            return float(convert(got))
        if ok:  # accepted but cannot be read back: trust the driver
            return float(convert(asked))
        warnings.warn(f"camera {self.source!r}: {what} set to {asked:g} was refused and cannot "
                      "be read back; keeping the previous value", SettingIgnoredWarning,
                      stacklevel=3)
        return previous

    def grab(self) -> Frame:
        """Next frame; :class:`CameraTimeout` after ``timeout_s``, :class:`CameraDisconnected`
        when the device node vanished or ``max_failures`` reads in a row returned nothing."""
        self._check_usable()
        deadline = time.monotonic() + self.timeout_s
        failures = 0
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise CameraTimeout(f"camera {self.source!r}: no frame within {self.timeout_s:g} s")
            try:
                ok, image = self._reader(remaining)
            except CameraTimeout:
                self._disconnect_if_gone()
                # the read's own message names the time left (0.199999 s under load)
                raise CameraTimeout(f"camera {self.source!r}: no frame within "
                                    f"{self.timeout_s:g} s") from None
            if ok and image is not None and image.size:
                break
            self._disconnect_if_gone()
            failures += 1
            if failures >= self.max_failures:
                self._gone = (f"camera {self.source!r} stopped delivering frames ({failures} "
                              "failed reads in a row): device lost?")
                raise CameraDisconnected(self._gone)
            time.sleep(min(0.01, max(0.0, deadline - time.monotonic())))
        settings = self._tracker.next_frame()
        image = np.ascontiguousarray(image)
        bits = 16 if image.dtype == np.uint16 else 8
        return Frame(image, settings.exposure_us, settings.gain_db, stamp_ns=time.time_ns(),
                     bits=bits, meta={"camera": f"opencv:{self.source}", "settings": "tracked",
                                      "latency_frames": self._tracker.latency_frames})

    def _disconnect_if_gone(self) -> None:
        gone = (self._path is not None and sys.platform.startswith("linux")
                and self._controls is not None and not os.path.exists(self._path))
        if gone or not self._cap.isOpened():
            self._gone = f"camera {self.source!r} disconnected (device node gone or capture closed)"
            raise CameraDisconnected(self._gone)

    def close(self) -> None:
        """Release the device (idempotent). A read still blocked in the driver is left
        to finish on its daemon thread rather than released under it."""
        if self._closed:
            return
        self._closed = True
        if not self._reader.busy:
            self._cap.release()
