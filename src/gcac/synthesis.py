"""Render a seed image at other exposure / gain settings (SPEC section 2; paper section IV).

Three methods, all from one real seed ``I_0`` taken at ``(t_0, g_0)``, all returning a
gray float32 image in [0, 1]:

- ``"lut"`` (default; exact under the response model ``I = f(E t G)``):
  ``I_s = f(k f^-1(I_0))`` with ``k = (t_s / t_0) 10^((g_s - g_0) / 20)`` (gain in dB of
  amplitude). For integer seeds it is one lookup per pixel: the table
  ``T_k[z] = f(k f^-1(z / full))`` over all codes ``z`` is built per call (256 or
  ``2**bits`` entries) and applied with ``cv2.LUT`` (uint8) or ``take`` (uint16).
- ``"kim2020"`` (the paper's global factor): ``I_s = min(1, K_t K_g I_0)`` with
  ``K_g = (10 / F_n)^((g_s - g_0) / 20)`` (paper eq. 9, ``F_n = sqrt(2)``) and
  ``K_t = f(r f^-1(m)) / m``, ``r = t_s / t_0``, ``m`` the seed's mean intensity: the
  ratio of the predicted to the seed mean intensity read off the response curve
  (paper eqs. 7-8: "the intensity ratio can be used to predict the average intensity
  of the synthesized image"; see ``K_T_NOTE``).
- ``"linear"`` (naive baseline): ``I_s = min(1, k I_0)``.

Saturated seed pixels (``I_0 >= saturation``, default ``1 - 2/255`` of full scale, or
at/above the sensor's ``white_level``) carry no information about the scene beyond a
lower bound. When ``k >= 1`` every method renders them as 1.0 (still saturated). When
``k < 1`` (darker target) they are rendered at that lower bound -- the saturation level
taken through the same synthesis, a flat plateau -- and returned as *unknown* in the mask
(the metric treats them as saturated). Rendering them white instead would put a false
edge around every saturated region of a darker render, and the gradient metrics would
reward it (a saturated lamp seen 3 stops darker tripled ``e_bar`` in a corridor frame).
When ``k >= 1`` or the seed has none, the mask is ``None``.

Float seeds are quantised to 12-bit codes (``round(I * 4095)``) so that the same
lookup path serves them.
"""
from __future__ import annotations

import math
from functools import cached_property

import cv2
import numpy as np

from ._image import check_image, downsample, full_scale, to_gray
from ._registry import validate_method
from .response.curve import ResponseCurve
from .types import check_exposure_us, check_gain_db

__all__ = ["Seed", "prepare_seed", "render", "exposure_ratio", "exposure_ratio_from", "METHODS",
           "SYNTHESIS_METHODS", "SATURATION", "seed_codes"]

#: name -> the :class:`Seed` method that renders with it.
SYNTHESIS_METHODS = {"lut": "_render_lut", "kim2020": "_render_kim2020",
                     "linear": "_render_linear"}
#: The names of :data:`SYNTHESIS_METHODS` (kept for callers of v0.1).
METHODS = tuple(SYNTHESIS_METHODS)
#: Default saturation threshold, fraction of full scale (SPEC: ``I_0 >= 1 - 2/255``).
SATURATION = 1.0 - 2.0 / 255.0
_FLOAT_BITS = 12

K_T_NOTE = ("SPEC writes K_t = g(I_s)/g(I_o) with g = ln f^-1; with a normalised response "
            "(x <= 1) ln f^-1 is negative and that ratio shrinks the image when the target "
            "is brighter, so the paper's ratio is read as the ratio of mean intensities "
            "predicted by the response curve, f(r f^-1(m)) / m.")


def exposure_ratio(seed_exposure_us, seed_gain_db, exposure_us, gain_db) -> float:
    """``k = (t_s / t_0) 10^((g_s - g_0) / 20)``: the target's exposure over the seed's.

    Raises
    ------
    ValueError
        If an exposure is not a finite positive number, a gain is not finite, or the
        ratio is beyond 1e+-300.
    """
    return exposure_ratio_from(seed_exposure_us, seed_gain_db)(exposure_us, gain_db)


def exposure_ratio_from(seed_exposure_us, seed_gain_db):
    """``ratio(exposure_us, gain_db) -> k``: :func:`exposure_ratio` from one seed's
    settings, checked (and their logarithm taken) once for the many candidates of a
    decision.

    Raises
    ------
    ValueError
        The seed's settings are not valid; the returned ``ratio`` raises as
        :func:`exposure_ratio` for a bad target or a ratio beyond 1e+-300.
    """
    check_exposure_us("seed_exposure_us", seed_exposure_us)
    check_gain_db("seed_gain_db", seed_gain_db)
    log_t0 = math.log10(float(seed_exposure_us))
    g0 = float(seed_gain_db)

    def ratio(exposure_us, gain_db) -> float:
        check_exposure_us("exposure_us", exposure_us)
        check_gain_db("gain_db", gain_db)
        log10_k = math.log10(float(exposure_us)) - log_t0 + (float(gain_db) - g0) / 20.0
        if not -300.0 < log10_k < 300.0:
            raise ValueError(f"exposure ratio 10^{log10_k:.4g} between the seed "
                             f"({seed_exposure_us} us, {seed_gain_db} dB) and the target "
                             f"({exposure_us} us, {gain_db} dB) is out of range")
        return 10.0 ** log10_k
    return ratio


class Seed:
    """A seed image prepared once for many renders (see :func:`prepare_seed`).

    Attributes
    ----------
    codes : ndarray of shape (h, w), uint8 or uint16
        The downsampled gray seed as integer codes (float seeds: 12-bit codes).
    bits : int
        Bits of ``codes`` (8 for uint8).
    image : ndarray of shape (h, w), float32
        ``codes / (2**bits - 1)``: the seed intensity ``I_0`` in [0, 1].
    linear : ndarray of shape (h, w), float32
        ``f^-1(I_0)``: normalised linear exposure of every pixel.
    saturated : ndarray of shape (h, w), bool
        Pixels saturated in the seed (code >= ``sat_code``).
    sat_code : int
        First saturated code.
    curve : ResponseCurve
        The response used.
    mean : float
        Mean seed intensity (used by ``method="kim2020"``).
    inverse_table : ndarray of shape (2**bits,), float64
        ``f^-1`` of every code.
    """

    def __init__(self, codes, bits, curve, sat_code):
        # C-contiguous, writeable arrays: the one type the numba kernels are compiled for,
        # so a read-only camera buffer does not make numba compile inside the control loop
        self.codes = _plain(codes, codes.dtype)
        self.bits = bits
        self.curve = curve
        self.sat_code = int(sat_code)
        full = float(2 ** bits - 1)
        self.inverse_table = curve.lut(bits)
        self._forward_x = _plain(curve.exposure, np.float64)
        self._forward_y = _plain(curve.intensity, np.float64)
        self._full = full
        self.saturated = codes >= self.sat_code
        self._any_saturated = bool(self.saturated.any())
        self._is8 = codes.dtype == np.uint8

    # image, linear and mean are computed on first use: a decision renders from the codes
    @cached_property
    def image(self) -> np.ndarray:
        return self.codes.astype(np.float32) * np.float32(1.0 / self._full)

    @cached_property
    def linear(self) -> np.ndarray:
        return self.inverse_table.astype(np.float32).take(self.codes)

    @cached_property
    def mean(self) -> float:
        return float(self.image.mean())

    # Order statistics and clipped fractions from one histogram of the integer codes
    # (the trigger, the clip guard and the clip cap read them every frame): every
    # per-pixel quantity here is a monotone function of the code, so counting codes gives
    # the same numbers as sorting or thresholding the pixels (tested), ~10x faster.
    @cached_property
    def cumulative(self) -> np.ndarray:
        """Pixels with code <= z, for every code z: int64 of shape (2**bits,)."""
        if self._is8 and self.codes.size < 2 ** 24:
            # OpenCV's histogram of 8-bit codes (float32 counts, exact below 2^24 pixels):
            # 16 us at 160x120 against np.bincount's 40 (which widens the codes to int64)
            counts = cv2.calcHist([self.codes], [0], None, [256], [0, 256]).ravel()
            return np.cumsum(counts.astype(np.int64))
        return np.cumsum(np.bincount(self.codes.ravel(), minlength=2 ** self.bits))

    def code_at(self, k):
        """The ``k``-th smallest code (0-based; an int, or an int64 array for an array)."""
        out = np.searchsorted(self.cumulative, k, side="right")
        return int(out) if np.ndim(out) == 0 else out.astype(np.int64)

    def count_below(self, code: int) -> int:
        """Pixels with a code below ``code``."""
        return int(self.cumulative[code - 1]) if code > 0 else 0

    @property
    def shape(self) -> tuple[int, int]:
        """``(h, w)`` of the prepared seed."""
        return self.codes.shape

    def __repr__(self) -> str:
        return (f"Seed({self.codes.shape[1]}x{self.codes.shape[0]}, {self.bits}-bit, "
                f"{self.curve.name!r}, {int(self.saturated.sum())} saturated)")

    def table(self, k: float) -> np.ndarray:
        """``T_k[z] = f(k f^-1(z))`` for every code; saturated codes -> 1 when ``k >= 1``
        (otherwise the darkened saturation level, a lower bound): float32 (2**bits,)."""
        x = self.inverse_table * k
        out = np.interp(np.minimum(x, 1.0), self._forward_x, self._forward_y).astype(np.float32)
        if k >= 1.0:
            out[self.sat_code:] = 1.0
        else:
            out[self.sat_code:] = out[self.sat_code]
        return out

    def render(self, exposure_us, gain_db, *, seed_exposure_us, seed_gain_db,
               method: str = "lut", f_n: float = math.sqrt(2.0)):
        """The seed as it would look at ``(exposure_us, gain_db)``.

        Parameters
        ----------
        exposure_us, gain_db : float
            Target exposure (us, > 0) and gain (dB of amplitude).
        seed_exposure_us, seed_gain_db : float
            Settings the seed was captured with.
        method : {"lut", "kim2020", "linear"}
        f_n : float
            ``F_n`` of the paper's gain factor (``method="kim2020"`` only), > 0.

        Returns
        -------
        image : ndarray of shape (h, w), float32 in [0, 1]
        unknown : ndarray of shape (h, w), bool, or None
            Seed-saturated pixels when the target is darker (``k < 1``), else None.

        Raises
        ------
        ValueError
            Bad settings, unknown method, ``f_n <= 0``.
        """
        attr = SYNTHESIS_METHODS.get(method) if isinstance(method, str) else None
        if attr is None:       # the hot path (GT renders 15 times a decision) skips this
            validate_method(method, SYNTHESIS_METHODS, "synthesis method")
        render = getattr(self, attr)
        k = exposure_ratio(seed_exposure_us, seed_gain_db, exposure_us, gain_db)
        out = render(k, exposure_us, gain_db, seed_exposure_us, seed_gain_db, f_n)
        return out, self.unknown(k)

    def unknown(self, k: float):
        """The pixels a render at exposure ratio ``k`` cannot predict: the seed-saturated
        ones when ``k < 1`` (bool (h, w)), else None."""
        return self.saturated if (k < 1.0 and self._any_saturated) else None

    def _render_lut(self, k, *_) -> np.ndarray:
        """SPEC 2: one lookup ``T_k[z]`` per pixel."""
        tab = self.table(k)
        return cv2.LUT(self.codes, tab) if self._is8 else tab.take(self.codes)

    def _render_linear(self, k, *_) -> np.ndarray:
        """The image scaled by ``k`` (no response curve)."""
        return self._scaled(k)

    def _render_kim2020(self, k, exposure_us, gain_db, seed_exposure_us, seed_gain_db,
                        f_n) -> np.ndarray:
        """The paper's ``K_t K_g`` scaling (:data:`K_T_NOTE`)."""
        if not (math.isfinite(f_n) and f_n > 0):
            raise ValueError(f"f_n must be a finite number > 0, got {f_n!r}")
        r = float(exposure_us) / float(seed_exposure_us)
        m = max(self.mean, 1e-6)
        k_t = float(self.curve.f(r * self.curve.inverse(m))) / m
        k_g = (10.0 / f_n) ** ((gain_db - seed_gain_db) / 20.0)
        return self._scaled(k_t * k_g)

    def _scaled(self, factor: float) -> np.ndarray:
        out = self.image * np.float32(factor)
        np.minimum(out, 1.0, out=out)
        if self._any_saturated:
            out[self.saturated] = 1.0 if factor >= 1.0 else min(
                1.0, float(self.sat_code) / (2 ** self.bits - 1) * factor)
        return out


def _plain(a, dtype) -> np.ndarray:
    """``a`` if it is a C-contiguous writeable ``dtype`` array, else such a copy."""
    a = np.asarray(a)
    if a.dtype == dtype and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=dtype, order="C")


def prepare_seed(image, curve: ResponseCurve, *, bits: int | None = None,
                 max_side: int | None = 160, saturation: float = SATURATION,
                 white_level: float | None = None) -> Seed:
    """Downsample a seed once and precompute what every render needs.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        uint8, uint16 holding ``bits``-bit values (e.g. ``bits=12``), or float in [0, 1].
        Colour (BGR) is converted to luma first.
    curve : ResponseCurve
        The camera response.
    bits : int, optional
        Significant bits of uint16 data (default 16).
    max_side : int or None
        Longer side after area downsampling (SPEC ``synth_max_side = 160``); None keeps
        the full size.
    saturation : float
        Fraction of full scale at and above which a seed pixel counts as saturated.
    white_level : float, optional
        The sensor's white level in codes (DN); pixels at or above it are saturated too.

    Returns
    -------
    Seed

    Raises
    ------
    ValueError
        Bad image (dtype, shape, NaN, values above ``bits``), ``curve`` not a
        ResponseCurve, ``saturation`` outside (0, 1].

    Examples
    --------
    A 16 x 8 ramp with a linear response, rendered at twice its exposure: twice as bright,
    and nothing unknown (no pixel was saturated and the render is brighter):

    >>> import numpy as np
    >>> from gcac.response import ResponseCurve
    >>> frame = np.tile(np.arange(0, 256, 16, dtype=np.uint8), (8, 1))
    >>> seed = prepare_seed(frame, ResponseCurve.linear())
    >>> seed
    Seed(16x8, 8-bit, 'linear', 0 saturated)
    >>> image, unknown = seed.render(2000.0, 0.0, seed_exposure_us=1000.0, seed_gain_db=0.0)
    >>> image[0, :4].astype(float).round(3).tolist(), unknown is None
    ([0.0, 0.125, 0.251, 0.376], True)
    """
    if not isinstance(curve, ResponseCurve):
        raise ValueError(f"curve must be a ResponseCurve, got {type(curve).__name__}")
    if not (0.0 < saturation <= 1.0):
        raise ValueError(f"saturation must be in (0, 1], got {saturation!r}")
    img = check_image(image, bits=bits, name="seed")
    codes, nbits, sat_code = seed_codes(img, bits=bits, max_side=max_side,
                                        saturation=saturation)
    if white_level is not None:
        if not (math.isfinite(white_level) and white_level > 0):
            raise ValueError(f"white_level must be a positive number of codes, got {white_level!r}")
        sat_code = min(sat_code, math.ceil(white_level))
    return Seed(codes, nbits, curve, sat_code)


def seed_codes(image: np.ndarray, *, bits: int | None = None, max_side: int | None = 160,
               saturation: float = SATURATION) -> tuple:
    """The codes a seed of ``image`` holds, their bit depth and its saturated code.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        A checked image (:func:`gcac._image.check_image`): uint8, uint16 holding ``bits``
        bits, or float in [0, 1] (quantised to 12-bit codes).
    bits : int, optional
        Significant bits of uint16 data (default 16).
    max_side : int or None
        Area-downsampled so the longer side is at most this (None: full size).
    saturation : float
        Fraction of full scale in (0, 1] at and above which a code is saturated.

    Returns
    -------
    codes : ndarray of shape (h, w), uint8 or uint16
    nbits : int
    sat_code : int
        Codes ``>= sat_code`` are saturated.
    """
    gray = downsample(to_gray(image), max_side)
    if gray.dtype == np.uint8:
        nbits = 8
        codes = gray
    elif gray.dtype == np.uint16:
        nbits = 16 if bits is None else int(bits)
        codes = gray
    else:
        nbits = _FLOAT_BITS
        top = 2 ** nbits - 1
        codes = np.rint(np.clip(gray, 0.0, 1.0) * top).astype(np.uint16)
    full = full_scale(codes.dtype, nbits)
    return codes, nbits, math.ceil(saturation * full - 1e-9)


def render(seed, seed_exposure_us, seed_gain_db, exposure_us, gain_db, curve: ResponseCurve, *,
           method: str = "lut", bits: int | None = None, return_mask: bool = False,
           f_n: float = math.sqrt(2.0), max_side: int | None = None,
           saturation: float = SATURATION, white_level: float | None = None):
    """Synthesize the image the camera would capture at ``(exposure_us, gain_db)``.

    One-shot form of :func:`prepare_seed` + :meth:`Seed.render` (no downsampling by
    default). For many renders of one seed, prepare it once.

    Parameters
    ----------
    seed : ndarray of shape (H, W) or (H, W, 3), or Seed
        The real image (uint8, uint16 with ``bits``, float in [0, 1]) or a prepared Seed.
    seed_exposure_us, seed_gain_db : float
        Settings of the seed (us, dB).
    exposure_us, gain_db : float
        Target settings (us, dB).
    curve : ResponseCurve
        For a prepared Seed: its own curve or None.
    method : {"lut", "kim2020", "linear"}
    bits : int, optional
        Significant bits of uint16 seeds.
    return_mask : bool
        Also return the unknown-pixel mask.
    f_n : float
        ``F_n`` of the paper's gain factor (kim2020 only).
    max_side, saturation, white_level
        As :func:`prepare_seed`.

    Returns
    -------
    image : ndarray of shape (h, w), float32 in [0, 1]
    unknown : ndarray of shape (h, w), bool, or None
        Only when ``return_mask``.
    """
    validate_method(method, SYNTHESIS_METHODS, "synthesis method")
    if isinstance(seed, Seed):
        if curve is not None and curve is not seed.curve:
            raise ValueError("seed was prepared with another response curve; pass the same "
                             "curve (or None) or prepare the seed again")
    else:
        seed = prepare_seed(seed, curve, bits=bits, max_side=max_side, saturation=saturation,
                            white_level=white_level)
    out, unknown = seed.render(exposure_us, gain_db, seed_exposure_us=seed_exposure_us,
                               seed_gain_db=seed_gain_db, method=method, f_n=f_n)
    return (out, unknown) if return_mask else out
