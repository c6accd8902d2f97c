"""``camera-AE``: the auto exposure a machine-vision camera runs in its own firmware.

Machine-vision cameras (Basler pylon "Auto Functions", FLIR Spinnaker "Auto Exposure",
Allied Vision "ExposureAuto") regulate the mean grey level of a metering region to a target
with exposure and gain run together. This controller models that loop as the vendors
document it, so a benchmark can compare against what a user's camera does when left on
auto, not against an idealised AE (``AE``). Per calculation cycle::

    m      = mean grey of the metering ROI in the image metered delay_frames ago, [0, 1]
    A_new  = A_m * (target / max(m, 1e-3)) ** step_fraction      (A = t * 10**(g / 20))

``A_m`` is the exposure amount of that metered image, so an image captured before an earlier
adjustment took effect repeats the same request instead of compounding it. ``A_new`` is
spent by the auto function profile: ``"MinimizeGain"`` (exposure up to its upper limit,
then gain; falling light is met by exposure first, rising light lowers gain first) or
``"MinimizeExposureTime"`` (gain first, then exposure); the result is clipped to the auto
limits and to :attr:`bounds`.

What is taken from where (decision record: docs/decisions/070-camera-ae.md):

- target 0.3 of full scale, measured before gamma: the pylon SDK sample
  ``ParametrizeCamera_AutoFunctions`` (``AutoTargetBrightness.SetValue(0.3)``, "30 % of
  the maximum brightness of the raw pixel value"); Basler dart manual: 0.5 is grey 128 of
  8 bits, the target "does not include gamma correction".
- ``step_fraction`` 0.6836: Basler ace GigE ``GrayValueAdjustmentDampingAbs`` (range
  0..0.78125, default 0.6836, "higher values: the target value is reached sooner",
  docs.baslerweb.com/gray-value-adjustment-damping). Basler documents the direction and
  the default, not the law: reading it as the fraction of the error (in stops) closed per
  cycle is this model's assumption. The ``"flir"`` preset uses 1 - 0.5: FLIR's
  AutoExposureDamping 0.0..1.0, default 0.5, "a small damping value may result in the
  system being unstable" (softwareservices.flir.com, BFS-U3-51S5P Auto Algorithm Control).
- one calculation every other image (``settle_frames=1``): pylon's sample, "adjustments
  will usually be carried out for every or every other image"; ``delay_frames=1``: Basler
  "the auto function takes effect with a short delay. The first few images may not be
  affected" (docs.baslerweb.com/exposure-auto), on top of the camera's own settings latency.
- profile ``"MinimizeGain"`` by default (docs.baslerweb.com, Auto Function Profile:
  "MinimizeGain (default)"); limits ``AutoExposureTimeLower/UpperLimit``,
  ``AutoGainLower/UpperLimit`` ("the gain value will never be lower than ... and never be
  higher than ..."); the ``"flir"`` preset's 100..15,000 us and 0..18 dB are FLIR's AE
  defaults on the FFY-U3-04S2 Auto Algorithm Control page.
- metering ROI (``AutoFunctionROIOffsetX/Y``, ``Width``, ``Height``, pixels; default the
  whole image); an ROI that does not overlap the image is not used and the settings are
  held (Basler ace: "the pixel data from the Auto Function ROI will not be used ... the
  current manual setting ... will control the exposure time").
"""
from __future__ import annotations

import math
from collections import deque
from numbers import Integral

from .._image import to_float, to_gray
from ..types import Bounds, Command, Frame, exposure_amount_us
from ._options import check_choice, check_int, check_number
from .base import ControllerBase, StepRecord

__all__ = ["CameraAEController", "PROFILES"]

#: Auto function profiles (Basler's names): which setting is kept as low as possible.
PROFILES = ("MinimizeGain", "MinimizeExposureTime")

_MEAN_FLOOR = 1e-3


def _check_roi(roi_px):
    if roi_px is None:
        return None
    try:
        values = tuple(roi_px)
    except TypeError:
        values = ()
    if len(values) != 4 or not all(isinstance(v, Integral) and not isinstance(v, bool)
                                   for v in values):
        raise ValueError(f"roi_px must be (x, y, width, height), four integers in pixels, or "
                         f"None for the whole image, got {roi_px!r}")
    x, y, w, h = (int(v) for v in values)
    if x < 0 or y < 0 or w < 1 or h < 1:
        raise ValueError(f"roi_px must have x, y >= 0 and width, height >= 1 pixels, "
                         f"got {roi_px!r}")
    return x, y, w, h


def _limits(name_lo, lo, name_hi, hi, box_lo, box_hi, unit):
    """The auto limits intersected with the box (a limit beyond the box is the box's edge,
    as a camera caps its auto limits at its own range); ValueError if nothing is left."""
    lo_eff = box_lo if lo is None else min(max(lo, box_lo), box_hi)
    hi_eff = box_hi if hi is None else min(max(hi, box_lo), box_hi)
    if not lo_eff < hi_eff:
        raise ValueError(f"{name_lo} and {name_hi} leave no range inside the bounds "
                         f"[{box_lo:g}, {box_hi:g}] {unit}: got {lo!r} and {hi!r}")
    return lo_eff, hi_eff


class CameraAEController(ControllerBase):
    """A machine-vision camera's own continuous auto exposure (module docstring).

    Parameters
    ----------
    target : float
        Mean grey level of the metering ROI to regulate to, fraction of full scale (0, 1);
        default 0.3 (pylon's sample ``AutoTargetBrightness``).
    step_fraction : float
        Fraction of the brightness error, in stops, closed per calculation cycle (0, 1];
        default 0.6836 (Basler's ``GrayValueAdjustmentDampingAbs`` default).
    delay_frames : int
        Images between the one metered and the step whose command uses it (>= 0).
    profile : {"MinimizeGain", "MinimizeExposureTime"}
        Which setting is kept as low as possible.
    exposure_lower_limit_us, exposure_upper_limit_us : float, optional
        Auto exposure-time limits, us (default: :attr:`bounds`; intersected with it).
    gain_lower_limit_db, gain_upper_limit_db : float, optional
        Auto gain limits, dB (default: :attr:`bounds`; intersected with it).
    roi_px : (int, int, int, int), optional
        Metering region ``(x, y, width, height)`` in pixels; its part inside the image is
        metered. None: the whole image.
    **kwargs
        :class:`~gcac.control.base.ControllerBase` options; ``settle_frames`` defaults to 1
        (one calculation every other image).

    Examples
    --------
    >>> import numpy as np
    >>> from gcac.types import Frame
    >>> ae = CameraAEController(settle_frames=0, delay_frames=0)
    >>> cmd = ae.step(Frame(np.full((8, 8), 0.075), 4000.0, 0.0))  # 2 stops too dark
    >>> round(cmd.exposure_us / 4000.0, 3)                           # 2 ** (2 * 0.6836)
    2.58
    """

    name = "camera-AE"
    #: Option sets named after the vendor whose documented values they take.
    PRESETS = {
        "basler": {},
        "flir": {"step_fraction": 0.5, "exposure_lower_limit_us": 100.0,
                 "exposure_upper_limit_us": 15_000.0, "gain_lower_limit_db": 0.0,
                 "gain_upper_limit_db": 18.0},
    }

    def __init__(self, *, target: float = 0.3, step_fraction: float = 0.6836,
                 delay_frames: int = 1, profile: str = "MinimizeGain",
                 exposure_lower_limit_us: float | None = None,
                 exposure_upper_limit_us: float | None = None,
                 gain_lower_limit_db: float | None = None,
                 gain_upper_limit_db: float | None = None,
                 roi_px=None, **kwargs):
        self.target = check_number("target", target, lo=0, hi=1, lo_open=True, hi_open=True)
        self.step_fraction = check_number("step_fraction", step_fraction, lo=0, hi=1,
                                          lo_open=True)
        self.delay_frames = check_int("delay_frames", delay_frames, lo=0)
        self.profile = check_choice("profile", profile, PROFILES)
        limits = {}
        for key, value in (("exposure_lower_limit_us", exposure_lower_limit_us),
                           ("exposure_upper_limit_us", exposure_upper_limit_us)):
            limits[key] = check_number(key, value, lo=0, lo_open=True, none_ok=True)
        for key, value in (("gain_lower_limit_db", gain_lower_limit_db),
                           ("gain_upper_limit_db", gain_upper_limit_db)):
            limits[key] = check_number(key, value, none_ok=True)
        self.roi_px = _check_roi(roi_px)
        kwargs.setdefault("settle_frames", 1)
        super().__init__(**kwargs)
        b: Bounds = self.bounds
        self.exposure_limits_us = _limits(
            "exposure_lower_limit_us", limits["exposure_lower_limit_us"],
            "exposure_upper_limit_us", limits["exposure_upper_limit_us"],
            b.exposure_us_min, b.exposure_us_max, "us")
        self.gain_limits_db = _limits(
            "gain_lower_limit_db", limits["gain_lower_limit_db"],
            "gain_upper_limit_db", limits["gain_upper_limit_db"],
            b.gain_db_min, b.gain_db_max, "dB")

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        super().reset()
        # metered images, newest last: (mean grey or None when the ROI misses, exposure amount)
        self._metered: deque = deque(maxlen=self.delay_frames + 1)

    # -- the pieces ------------------------------------------------------------------------
    def meter(self, frame: Frame):
        """Mean grey level in [0, 1] of the metering ROI of ``frame`` (None: the ROI lies
        outside the image)."""
        image = frame.image
        gray = to_gray(image)
        if self.roi_px is not None:
            x, y, w, h = self.roi_px
            gray = gray[y:y + h, x:x + w]
            if gray.size == 0:
                return None
        return float(to_float(gray, frame.bits if image.dtype.itemsize == 2 else None).mean())

    def split(self, amount_us: float) -> Command:
        """Spend an exposure amount (us at 0 dB) as the profile says, within the auto limits."""
        e_lo, e_hi = self.exposure_limits_us
        g_lo, g_hi = self.gain_limits_db
        if self.profile == "MinimizeGain":
            exposure_us = min(max(amount_us / 10.0 ** (g_lo / 20.0), e_lo), e_hi)
            gain_db = min(max(20.0 * math.log10(amount_us / exposure_us), g_lo), g_hi)
        else:
            gain_db = min(max(20.0 * math.log10(amount_us / e_lo), g_lo), g_hi)
            exposure_us = min(max(amount_us / 10.0 ** (gain_db / 20.0), e_lo), e_hi)
        return self.bounds.clip(Command(exposure_us, gain_db))

    # -- the loop ------------------------------------------------------------------------
    def _record_metering(self, frame: Frame) -> None:
        self._metered.append((self.meter(frame),
                              exposure_amount_us(frame.exposure_us, frame.gain_db)))

    def _between_decisions(self, frame: Frame) -> Command | None:
        self._record_metering(frame)   # the statistics run on every image
        return None

    def _decide(self, frame: Frame, image, record: StepRecord) -> Command | None:
        self._record_metering(frame)
        if len(self._metered) <= self.delay_frames:
            record.note = "auto function starting: the first images are not affected"
            return None
        mean, amount_us = self._metered[0]
        if mean is None:
            record.note = "metering ROI outside the image: holding"
            return None
        record.metric = abs(mean - self.target)
        factor = (self.target / max(mean, _MEAN_FLOOR)) ** self.step_fraction
        return self.split(amount_us * factor)
