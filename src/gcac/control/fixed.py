"""``fixed``: manual settings -- always the same command (clipped to the bounds)."""
from __future__ import annotations

from ..types import Command, Frame
from ._options import check_number
from .base import ControllerBase, StepRecord

__all__ = ["FixedController"]


class FixedController(ControllerBase):
    """Command ``(exposure_us, gain_db)`` every frame.

    Parameters
    ----------
    exposure_us : float, optional
        Defaults to the geometric middle of the exposure bounds.
    gain_db : float, optional
        Defaults to the minimum gain.
    """

    name = "fixed"

    def __init__(self, *, exposure_us: float | None = None, gain_db: float | None = None, **kwargs):
        kwargs.setdefault("settle_frames", 0)
        super().__init__(**kwargs)
        b = self.bounds
        exposure_us = check_number("exposure_us", exposure_us, lo=0, lo_open=True, none_ok=True)
        gain_db = check_number("gain_db", gain_db, none_ok=True)
        exposure_us = (b.exposure_us_min * b.exposure_us_max) ** 0.5 if exposure_us is None else exposure_us
        gain_db = b.gain_db_min if gain_db is None else gain_db
        self.command = b.clip(Command(float(exposure_us), float(gain_db)))

    def _decide(self, frame: Frame, image, record: StepRecord) -> Command:
        return self.command
