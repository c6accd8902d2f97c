"""``AE``: mean-intensity auto exposure with auto gain -- what camera firmware does.

Proportional step on the exposure amount ``A = t G`` (SPEC 4)::

    A <- A (1 + k (target / mean - 1)),  k = 0.2, target = 0.5

The new amount goes to exposure first; gain rises only once exposure is at ``t_max``
(and falls first when the amount drops). The per-step factor is limited to
``[1 / max_factor, max_factor]`` (default 4) so one black or white frame cannot throw
the settings across the whole range; the mean is floored at 1/1000 of full scale.
"""
from __future__ import annotations

import math

from .._image import to_float, to_gray
from ..types import Command, Frame, exposure_amount_us
from ._options import check_number
from .base import ControllerBase, StepRecord

__all__ = ["AEController", "split_exposure_amount"]


def split_exposure_amount(amount_us: float, bounds) -> Command:
    """Spend an exposure amount (us at 0 dB) on exposure first, then on gain.

    Parameters
    ----------
    amount_us : float
        ``exposure_us * 10 ** (gain_db / 20)`` wanted.
    bounds : Bounds

    Returns
    -------
    Command
        Exposure up to ``t_max`` at the minimum gain; beyond it, ``t_max`` and the gain
        that makes up the rest (clipped to the box).
    """
    gain_floor = 10.0 ** (bounds.gain_db_min / 20.0)
    exposure_us = amount_us / gain_floor
    if exposure_us <= bounds.exposure_us_max:
        return bounds.clip(Command(exposure_us, bounds.gain_db_min))
    gain_db = 20.0 * math.log10(amount_us / bounds.exposure_us_max)
    return bounds.clip(Command(bounds.exposure_us_max, gain_db))


class AEController(ControllerBase):
    """Mean-intensity AE with auto gain.

    Parameters
    ----------
    target : float
        Mean intensity to regulate to, fraction of full scale (0, 1).
    k : float
        Proportional gain of the step (0, 1].
    max_factor : float
        Largest change of the exposure amount per decision (> 1).
    **kwargs
        :class:`~gcac.control.base.ControllerBase` options (bounds, settle_frames, ...).
    """

    name = "AE"

    def __init__(self, *, target: float = 0.5, k: float = 0.2, max_factor: float = 4.0, **kwargs):
        self.target = check_number("target", target, lo=0, hi=1, lo_open=True, hi_open=True)
        self.k = check_number("k", k, lo=0, hi=1, lo_open=True)
        self.max_factor = check_number("max_factor", max_factor, lo=1, lo_open=True)
        super().__init__(**kwargs)

    def _decide(self, frame: Frame, image, record: StepRecord) -> Command:
        gray = to_float(to_gray(image), frame.bits if image.dtype.itemsize == 2 else None)
        mean = float(gray.mean())
        record.metric = abs(mean - self.target)
        factor = 1.0 + self.k * (self.target / max(mean, 1e-3) - 1.0)
        factor = min(max(factor, 1.0 / self.max_factor), self.max_factor)
        amount = exposure_amount_us(frame.exposure_us, frame.gain_db) * factor
        return split_exposure_amount(amount, self.bounds)
