"""Search spaces of the synthesis controllers: what GT optimises over, in unit coordinates.

A space owns the candidate set, the mapping between the unit square and camera settings,
where the current frame sits, how fixed seed points (anchors) land in it, the gain a
calibration frame is taken at and how a clipped frame's exposure amount is changed:

- :class:`ExposureGainBox`: the controller's whole exposure x gain box (GT);
- :class:`GainLine`: exposure only, the gain held on one line of the box (T).
"""
from __future__ import annotations

import math

import numpy as np

from ...optimize import grid_candidates
from ...types import Bounds, Command, Frame, exposure_amount_us
from .._options import check_number
from ..ae import split_exposure_amount

__all__ = ["ExposureGainBox", "GainLine"]


class ExposureGainBox:
    """``(u, v)`` = (exposure, gain) over the whole box, the authors' 39 x 13 candidates.

    Parameters
    ----------
    bounds : Bounds
        The controller's box.
    log_exposure : bool
        Exposure in log scale on ``u``.
    """

    def __init__(self, bounds: Bounds, *, log_exposure: bool = False):
        self.bounds, self.log_exposure = bounds, log_exposure
        self.candidates = self._candidates()

    def _candidates(self) -> np.ndarray:
        return grid_candidates(39, 13)

    def settings(self, u: float, v: float) -> tuple[float, float]:
        """``(exposure_us, gain_db)`` of a unit point."""
        exposure_us, gain_db = self.bounds.from_unit(u, v, log_exposure=self.log_exposure)
        return float(exposure_us), float(gain_db)

    def current(self, frame: Frame) -> tuple[float, float]:
        """The unit point of the frame's own settings (clipped to the box)."""
        here = self.bounds.clip(Command(float(frame.exposure_us), float(frame.gain_db)))
        u, v = self.bounds.to_unit(here.exposure_us, here.gain_db, log_exposure=self.log_exposure)
        return float(u), float(v)

    def project(self, point) -> tuple[float, float]:
        """Where a unit-square seed point lands in the space."""
        return point[0], point[1]

    def calibration_gain_db(self, frame: Frame) -> float:
        """The gain the online calibration's frames are taken at."""
        return self.bounds.clip(Command(frame.exposure_us, frame.gain_db)).gain_db

    def scale_amount(self, frame: Frame, factor: float) -> Command:
        """The frame's exposure amount times ``factor``, exposure first, then gain."""
        amount = exposure_amount_us(frame.exposure_us, frame.gain_db) * factor
        return split_exposure_amount(amount, self.bounds)

    def with_amount(self, command: Command, amount: float) -> Command:
        """``command`` moved to exposure ``amount`` (us x 10^(dB / 20)), inside the box.

        Lowering gives up gain first (it adds noise, no signal), then exposure; raising
        adds exposure first (signal), then gain.
        """
        b = self.bounds
        own = exposure_amount_us(command.exposure_us, command.gain_db)
        if amount <= own:
            gain_db = 20.0 * math.log10(amount / command.exposure_us)
            if gain_db >= b.gain_db_min:
                return b.clip(Command(command.exposure_us, gain_db))
            return b.clip(Command(amount / 10.0 ** (b.gain_db_min / 20.0), b.gain_db_min))
        exposure_us = amount / 10.0 ** (command.gain_db / 20.0)
        if exposure_us <= b.exposure_us_max:
            return b.clip(Command(exposure_us, command.gain_db))
        return b.clip(Command(b.exposure_us_max,
                              20.0 * math.log10(amount / b.exposure_us_max)))


class GainLine(ExposureGainBox):
    """Exposure only: 39 candidates on the line of the box at a fixed gain.

    Parameters
    ----------
    bounds : Bounds
    gain_db : float, optional
        The held gain, within the box's gain range (default its minimum).
    log_exposure : bool

    Raises
    ------
    ValueError
        ``gain_db`` not a finite number inside the box's gain range.
    """

    def __init__(self, bounds: Bounds, *, gain_db: float | None = None,
                 log_exposure: bool = False):
        gain_db = check_number("gain_db", gain_db, lo=bounds.gain_db_min, hi=bounds.gain_db_max,
                               none_ok=True)
        self.gain_db = bounds.gain_db_min if gain_db is None else gain_db
        span = bounds.gain_db_max - bounds.gain_db_min
        self.v = float(np.clip((self.gain_db - bounds.gain_db_min) / span, 0.0, 1.0))
        super().__init__(bounds, log_exposure=log_exposure)

    def _candidates(self) -> np.ndarray:
        u = np.linspace(0.0, 1.0, 39)
        return np.column_stack([u, np.full_like(u, self.v)])

    def current(self, frame: Frame) -> tuple[float, float]:
        return super().current(frame)[0], self.v

    def project(self, point) -> tuple[float, float]:
        return point[0], self.v

    def calibration_gain_db(self, frame: Frame) -> float:
        return self.gain_db

    def scale_amount(self, frame: Frame, factor: float) -> Command:
        # clipped here, as the box's split_exposure_amount clips: a fallback step at the
        # box's edge is not a decision outside the box (StepRecord.clipped)
        return self.bounds.clip(Command(frame.exposure_us * factor, self.gain_db))

    def with_amount(self, command: Command, amount: float) -> Command:
        return self.bounds.clip(Command(amount / 10.0 ** (self.gain_db / 20.0), self.gain_db))
