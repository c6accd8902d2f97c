"""``HoldRule``: keep the current settings unless a decision clearly beats them.

The NEWG landscape has a long, nearly flat ridge of equal exposure amount (exposure
traded for gain); without a margin the decision wanders along the ridge from frame to
frame on noise alone. The rule keeps the current settings unless the decision's
predicted metric beats the current frame's by ``hysteresis`` of the spread of the values
seen in the decision.
"""
from __future__ import annotations

import math

import numpy as np

from .._options import check_number

__all__ = ["HoldRule"]


class HoldRule:
    """Hysteresis on the decision's predicted gain over the current settings.

    Parameters
    ----------
    hysteresis : float
        Margin in [0, 1), a fraction of the spread (max - min) of the decision's values;
        0 never holds.

    Raises
    ------
    ValueError
        ``hysteresis`` outside [0, 1).
    """

    def __init__(self, *, hysteresis: float = 0.2):
        self.hysteresis = check_number("hysteresis", hysteresis, lo=0, hi=1, hi_open=True)

    def reset(self) -> None:
        """Stateless: nothing to forget."""

    def holds(self, result, current_value: float) -> bool:
        """True when the decision ``result`` (an :class:`~gcac.optimize.OptimizeResult`)
        does not beat ``current_value`` (the current settings' metric) by the margin."""
        values = np.asarray(result.values, dtype=float)
        if values.size < 2 or not math.isfinite(current_value) or self.hysteresis <= 0:
            return False
        spread = float(np.nanmax(values) - np.nanmin(values))
        return result.value - current_value <= self.hysteresis * spread
