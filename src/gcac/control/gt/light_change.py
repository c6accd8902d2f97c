"""``light_change_stops``: how far the scene's light moved between two frames, in stops.

Two seeds (prepared frames, :func:`gcac.synthesis.prepare_seed`) captured at exposure
amounts ``a0`` and ``a1`` are linearised by the response curve. Their linear exposures
``L`` are proportional to (scene radiance x amount), so the ratio of the two frames'
``L / a`` is the change of the light. It is read off matched *quantiles* (not pixels, so
small camera motion does not count) where both frames are neither black nor saturated:
the median of ``log2(q1 / q0) - log2(a1 / a0)`` over those levels. A tracker saw this step
whatever the controller does; a controller that answers it with the opposite step restores
the brightness the tracker last saw (:class:`~gcac.control.gt.rate_limit.RateLimit` lets that
step through at once), while a change of its own making is spread over frames.

Used by the event trigger, whose measure GT also hands the rate limit as the allowance of a
compensating step.
"""
from __future__ import annotations

import math
import statistics

import numpy as np

from .guards import BLACK_LEVEL

__all__ = ["light_change_stops", "LEVELS"]

#: Quantile levels compared (the extremes carry the clipped pixels).
LEVELS = np.linspace(0.02, 0.98, 49)


def _usable(seed, q_codes: np.ndarray) -> np.ndarray:
    """Quantile codes neither black (<= BLACK_LEVEL) nor saturated in ``seed``."""
    full = 2 ** seed.bits - 1
    return (q_codes > BLACK_LEVEL * full) & (q_codes < seed.sat_code)


def _quantile_codes(seed) -> np.ndarray:
    """The codes at :data:`LEVELS`, as ``np.quantile(codes, LEVELS, method="nearest")``
    (tested equal): the sorted codes' element at that index, read off the seed's code
    histogram instead of a sort (~0.05 ms against ~0.4 ms at 160x120)."""
    return seed.code_at(np.around(LEVELS * (seed.cumulative[-1] - 1)))


def light_change_stops(ref, ref_amount_us: float, seed, amount_us: float):
    """The light change from ``ref`` to ``seed`` in stops (> 0: the scene got brighter).

    Parameters
    ----------
    ref, seed : Seed
        Earlier and later prepared frames (one response curve; any sizes).
    ref_amount_us, amount_us : float
        Their exposure amounts, exposure_us x 10^(gain_db / 20), us (> 0).

    Returns
    -------
    float or None
        Median over the quantile levels usable in both of ``log2`` of the linear-exposure
        ratio minus the amount ratio's; None when fewer than 5 levels are usable (a frame
        mostly clipped: the light change cannot be read off it).

    Examples
    --------
    >>> import numpy as np
    >>> from gcac.response import ResponseCurve
    >>> from gcac.synthesis import prepare_seed
    >>> img = np.linspace(10, 240, 64 * 48).reshape(48, 64).astype(np.uint8)
    >>> a = prepare_seed(img, ResponseCurve.linear())
    >>> b = prepare_seed((img // 2).astype(np.uint8), ResponseCurve.linear())
    >>> round(light_change_stops(a, 1000.0, b, 1000.0), 1)     # half the light
    -1.0
    >>> round(light_change_stops(a, 1000.0, b, 500.0), 1)      # half the exposure
    -0.0
    """
    if not (ref_amount_us > 0 and amount_us > 0):
        raise ValueError(f"exposure amounts must be > 0, got {ref_amount_us}, {amount_us}")
    q0, q1 = _quantile_codes(ref), _quantile_codes(seed)
    ok = _usable(ref, q0) & _usable(seed, q1)
    if int(ok.sum()) < 5:
        return None
    l0 = ref.inverse_table[q0[ok]]
    l1 = seed.inverse_table[q1[ok]]
    good = (l0 > 0) & (l1 > 0)
    if int(good.sum()) < 5:
        return None
    # the median of <= 49 numbers: statistics.median on a list, the same value as np.median
    # (the middle one, or the mean of the middle two) at 2 us against 25
    ratio = float(statistics.median(np.log2(l1[good] / l0[good]).tolist()))
    return ratio - math.log2(amount_us / ref_amount_us)
