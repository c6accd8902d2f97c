"""``ClipGuard``: frames too clipped to optimise over step the exposure amount instead.

A frame with more than ``clipped_fraction`` of its (seed) pixels black or white carries no
information to optimise over: the exposure amount is stepped by ``clipped_factor`` (up
when black, down when white) until the image is back in range. A frame with more than
``white_guard`` of its pixels saturated steps down by half: a saturated pixel cannot be
rendered darker (SPEC 2 marks it unknown), so from such a seed every darker candidate
looks no better and the optimizer would stay overexposed.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .._options import check_number

__all__ = ["ClipGuard", "frame_fractions", "white_fraction"]

#: A seed pixel at or below this level counts as black.
BLACK_LEVEL = 2.0 / 255.0


class ClipGuard:
    """The clipped-frame fallback of the synthesis controllers.

    Parameters
    ----------
    clipped_fraction : float
        Fraction of black or white pixels in (0, 1] beyond which the frame is clipped.
    clipped_factor : float
        Exposure-amount step of a clipped frame (> 1): x factor when black, / when white.
    white_guard : float
        Fraction of saturated pixels in (0, 1] beyond which the amount is halved.

    Raises
    ------
    ValueError
        ``clipped_fraction``, ``clipped_factor`` or ``white_guard`` outside its range.
    """

    def __init__(self, *, clipped_fraction: float = 0.9, clipped_factor: float = 4.0,
                 white_guard: float = 0.4):
        self.clipped_fraction = check_number("clipped_fraction", clipped_fraction, lo=0,
                                             hi=1, lo_open=True)
        self.clipped_factor = check_number("clipped_factor", clipped_factor, lo=1, lo_open=True)
        self.white_guard = check_number("white_guard", white_guard, lo=0, hi=1, lo_open=True)

    def reset(self) -> None:
        """Stateless: nothing to forget."""

    def is_clipped(self, seed) -> bool:
        """True when more than ``clipped_fraction`` of ``seed`` is black or white (nothing
        left to track), not merely more than ``white_guard`` saturated."""
        return max(_fractions(seed)) > self.clipped_fraction

    def step(self, seed) -> tuple[float, str] | None:
        """``(factor, note)`` for the exposure amount when ``seed`` is too clipped, else None.

        Parameters
        ----------
        seed : Seed
            The prepared frame (:func:`gcac.synthesis.prepare_seed`): ``image`` (h, w) in
            [0, 1] and its ``saturated`` mask.
        """
        dark, white = _fractions(seed)
        if not (dark > self.clipped_fraction
                or white > min(self.white_guard, self.clipped_fraction)):
            return None
        if dark > self.clipped_fraction and dark > white:
            factor = self.clipped_factor
        elif white > self.clipped_fraction:
            factor = 1.0 / self.clipped_factor
        else:
            factor = 0.5
        note = (f"fallback: {100 * max(dark, white):.0f} % of pixels "
                f"{'black' if factor > 1 else 'white'}; exposure amount x{factor:g}")
        return factor, note


def _fractions(seed) -> tuple[float, float]:
    """Fractions of ``seed``'s pixels that are black (``image <= BLACK_LEVEL``) and
    saturated (code >= ``sat_code``), counted from the seed's code histogram."""
    n = int(seed.cumulative[-1])
    dark = seed.count_below(black_codes(seed.bits))
    return dark / n, (n - seed.count_below(seed.sat_code)) / n


@lru_cache(maxsize=8)
def black_codes(bits: int) -> int:
    """How many codes ``z`` of a ``bits``-bit seed are black: ``float32(z / full) <=
    BLACK_LEVEL``, evaluated as :class:`~gcac.synthesis.Seed` scales its codes."""
    full = float(2 ** bits - 1)
    image = np.arange(2 ** bits).astype(np.float32) * np.float32(1.0 / full)
    return int(np.count_nonzero(image <= BLACK_LEVEL))


def white_fraction(image, bits, max_side: int | None) -> float:
    """Fraction of a frame's pixels that its seed would hold saturated, for a frame that has
    no seed yet (no response curve): the guard's and the cap's count.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        A checked frame image (uint8, uint16 of ``bits`` bits, or float in [0, 1]).
    bits : int or None
        Significant bits of a uint16 image.
    max_side : int or None
        The seed's longer side (:func:`gcac.synthesis.prepare_seed`'s ``max_side``).

    Returns
    -------
    float
        In [0, 1].
    """
    return frame_fractions(image, bits, max_side)[1]


def frame_fractions(image, bits, max_side: int | None) -> tuple[float, float]:
    """``(black, saturated)`` fractions of the seed a frame would give (the guard's
    counts), for a frame that has no seed yet; arguments as :func:`white_fraction`."""
    from ...synthesis import seed_codes
    codes, nbits, sat_code = seed_codes(image, bits=bits, max_side=max_side)
    return (float(np.count_nonzero(codes < black_codes(nbits))) / codes.size,
            float(np.count_nonzero(codes >= sat_code)) / codes.size)
