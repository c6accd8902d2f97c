"""``MotionBlur``: what a candidate's exposure time costs in motion blur (SPEC 6).

The image moves at ``rate`` pixels per second; an exposure of ``t`` smears every point
over ``b = rate * t`` pixels along the motion. The synthesis renders brightness only, so
without this a longer exposure at lower gain always looks better (less noise) and GT keeps
20 ms while the camera turns. Here every candidate's render is blurred by its own ``b``
(a line kernel along the motion direction, ``cv2.filter2D``) before the metric scores it:
the metric then trades the blur's lost gradients against the noise of more gain, as the
MIT Sensors 2022 controller balances them. The seed itself already carries the blur of its
own exposure; every candidate, the current settings included, gets its own on top, so the
ranking between exposures is kept.

The rate comes from ``frame.meta`` when the caller has it (an IMU: ``angular_rate_rad_s``,
3-vector in the camera frame or a scalar, with ``focal_px``; rotation about the optical
axis is left out), else from consecutive frames: the phase correlation
(``cv2.phaseCorrelate``) of the previous and the current seed gives the shift, divided by
the time between their stamps. Shorter blurs than ``min_px`` seed pixels are not rendered.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from .._options import check_bool, check_number

__all__ = ["MotionBlur", "line_kernel"]

#: Frame pairs kept for the next read of the rate (older ones are dropped).
_PENDING = 64


def line_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """A normalised line (box) kernel of ``length_px`` pixels along ``angle_rad``, float32
    of odd side; sub-pixel lengths are drawn anti-aliased."""
    side = int(2 * math.ceil(length_px / 2.0) + 1)
    scale = 8                                  # draw at 8x, then area-downsample
    big = np.zeros((side * scale, side * scale), np.float32)
    c = side * scale / 2.0
    dx = 0.5 * length_px * scale * math.cos(angle_rad)
    dy = 0.5 * length_px * scale * math.sin(angle_rad)
    cv2.line(big, (int(round(c - dx)), int(round(c - dy))),
             (int(round(c + dx)), int(round(c + dy))), 1.0, thickness=scale)
    k = cv2.resize(big, (side, side), interpolation=cv2.INTER_AREA)
    return k / max(float(k.sum()), 1e-12)


class MotionBlur:
    """Image-motion estimate and the blur it puts on a render (module docstring).

    Parameters
    ----------
    enabled : bool
        False: no blur (the paper's GT).
    min_px : float
        Blur lengths below this (seed pixels, > 0) are not rendered.

    Raises
    ------
    ValueError
        ``enabled`` not a bool, ``min_px`` not > 0.
    """

    def __init__(self, *, enabled: bool = True, min_px: float = 1.0):
        self.enabled = check_bool("motion_blur", enabled)
        self.min_px = check_number("min_px", min_px, lo=0, lo_open=True)
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame and the rate."""
        self._prev = None                 # (seed, stamp_ns) of the last frame
        self._pending = []                # (seed, seed, dt_s) pairs not correlated yet
        self._rate = 0.0                  # seed pixels per second
        self._angle = 0.0
        self._kernels: dict = {}

    # The correlation of a frame pair runs when the rate is read (a decision renders its
    # candidates): the frames GT holds on pay nothing for it (0.25 ms at 160x120,
    # bench/results/control.md). The pairs since the last read are kept (up to
    # _PENDING) and correlated newest first until one has a reliable peak: the estimate
    # of the most recent reliable pair, as when every pair was correlated at once.
    @property
    def rate_px_s(self) -> float:
        """Image-motion rate, seed pixels per second."""
        self._resolve()
        return self._rate

    @rate_px_s.setter
    def rate_px_s(self, value: float) -> None:
        self._pending = []
        self._rate = float(value)

    @property
    def angle_rad(self) -> float:
        """Direction of the image motion, radians (x right, y down)."""
        self._resolve()
        return self._angle

    @angle_rad.setter
    def angle_rad(self, value: float) -> None:
        self._pending = []
        self._angle = float(value)

    def update(self, frame, seed, *, full_width: int) -> None:
        """Take ``frame`` (prepared as ``seed``; the frame's own width is ``full_width``
        pixels) for the image-motion rate: from its meta at once, or correlated with the
        previous frame when the rate is next read."""
        if not self.enabled:
            return
        scale = seed.shape[1] / float(full_width)          # seed px per frame px
        rate = _meta_rate(frame.meta if isinstance(frame.meta, dict) else {})
        if rate is not None:
            self.rate_px_s, self.angle_rad = rate[0] * scale, rate[1]
            return
        prev, self._prev = self._prev, (seed, int(frame.stamp_ns))
        if prev is None or prev[0].shape != seed.shape or frame.stamp_ns <= prev[1]:
            return
        self._pending.append((prev[0], seed, (frame.stamp_ns - prev[1]) * 1e-9))
        if len(self._pending) > _PENDING:
            del self._pending[0]

    def _resolve(self) -> None:
        """Correlate the pending frame pairs, newest first, until one has a reliable peak
        (cv2.phaseCorrelate of the seed images); none: keep the last estimate."""
        pending, self._pending = self._pending, []
        for a, b, dt_s in reversed(pending):
            (dx, dy), response = cv2.phaseCorrelate(np.asarray(a.image, np.float32),
                                                    np.asarray(b.image, np.float32))
            if response > 0.05 and math.isfinite(dx) and math.isfinite(dy):
                self._rate = math.hypot(dx, dy) / dt_s
                self._angle = math.atan2(dy, dx)
                return

    def length_px(self, exposure_us: float) -> float:
        """Blur length of an exposure, seed pixels."""
        return self.rate_px_s * exposure_us * 1e-6 if self.enabled else 0.0

    def sharp(self, exposure_us: float) -> bool:
        """True when an exposure of ``exposure_us`` gets no blur (below ``min_px``)."""
        return self.length_px(exposure_us) < self.min_px

    def apply(self, image: np.ndarray, exposure_us: float) -> np.ndarray:
        """``image`` (a render, seed size) blurred as an exposure of ``exposure_us`` would
        be at the current rate (unchanged below ``min_px``)."""
        kernel = self._kernel(exposure_us, image.shape)
        if kernel is None:
            return image
        return cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REFLECT)

    def spread(self, mask: np.ndarray, exposure_us: float) -> np.ndarray:
        """The pixels a blur of ``exposure_us`` mixes ``mask`` (bool) into: ``mask``
        widened by the blur kernel's footprint (unchanged below ``min_px``)."""
        kernel = self._kernel(exposure_us, mask.shape)
        if kernel is None:
            return mask
        return cv2.filter2D(mask.astype(np.float32), -1, (kernel > 0).astype(np.float32),
                            borderType=cv2.BORDER_REFLECT) > 0

    def _kernel(self, exposure_us: float, shape):
        """The line kernel of an exposure (cached), or None below ``min_px``."""
        length = self.length_px(exposure_us)
        if length < self.min_px:
            return None
        length = min(length, float(max(shape)))   # a bogus rate: no giant kernel
        key = (round(length * 2) / 2, round(self.angle_rad / (math.pi / 16)))
        kernel = self._kernels.get(key)
        if kernel is None:
            kernel = line_kernel(key[0], key[1] * math.pi / 16)
            if len(self._kernels) < 256:
                self._kernels[key] = kernel
        return kernel


def _meta_rate(meta: dict):
    """(image rate px/s, direction rad) from an IMU angular rate in ``meta``, or None."""
    omega, focal = meta.get("angular_rate_rad_s"), meta.get("focal_px")
    if omega is None or focal is None:
        return None
    try:
        w = np.asarray(omega, float).ravel()
        f = float(focal)
    except (TypeError, ValueError):
        return None
    if not (np.all(np.isfinite(w)) and math.isfinite(f) and f > 0):
        return None
    if w.size == 1:
        return abs(float(w[0])) * f, 0.0
    if w.size != 3:
        return None
    # rotation about x (pitch) moves the image vertically, about y (yaw) horizontally
    vx, vy = f * w[1], f * w[0]
    return math.hypot(vx, vy), math.atan2(vy, vx)
