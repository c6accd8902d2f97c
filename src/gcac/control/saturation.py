"""``SaturationCap``: a decision may not brighten the image into the clip guard's territory.

Diagnosed on the real-map scenes (bench/results/gt_diagnosis.md): on sunrise, lights and
dusk GT limit-cycles. The clip guard halves the exposure amount of a frame with more than
``white_guard`` of its pixels saturated; from the darker frame the optimizer, which scores
a candidate by the NEWG of its render and so sees its saturated area only through the
metric, chooses 1-2 stops brighter again; the next frame trips the guard. Every swing is a
brightness jump the tracker has to survive (22-27 moves of >= 1 stop in 200 frames vs AE's
none, 8 of sunrise's 10 and 12 of lights' 14 failures are such jumps).

The cap makes the optimizer and the guard agree: the seed predicts, pixel by pixel, where
a brighter render saturates (a pixel of linear exposure ``L`` saturates at ratio ``r`` when
``r L`` reaches the saturated code's ``L``). A decision that raises the exposure amount by
more than the ratio at which the predicted saturated fraction reaches ``saturation_cap`` is
lowered to that ratio (the search space splits it: GT's box gives up gain first, which
adds noise and no signal, then exposure). It never
darkens a decision (that stays the guard's job: what hides under a saturated pixel is
unknown), and it does not act on decisions that keep or lower the amount.
"""
from __future__ import annotations

import math

import numpy as np

from ._options import check_number

__all__ = ["SaturationCap", "max_brightening"]


def max_brightening(seed, cap: float) -> float:
    """Largest exposure-amount ratio ``r >= 1`` at which the render of ``seed`` is predicted
    to have at most ``cap`` of its pixels saturated (1 when the seed already has more;
    ``inf`` when no ratio saturates that many).

    Parameters
    ----------
    seed : Seed
        A prepared frame (:func:`gcac.synthesis.prepare_seed`): ``linear`` (h, w) exposure,
        ``saturated`` (h, w) bool, ``inverse_table`` and ``sat_code``.
    cap : float
        Fraction of pixels in (0, 1].
    """
    linear = np.asarray(seed.linear, dtype=np.float64).ravel()
    n = linear.size
    allowed = int(math.floor(cap * n))        # pixels that may be saturated
    already = int(np.count_nonzero(seed.saturated))
    if allowed <= already:
        return 1.0
    if allowed >= n:
        return math.inf
    l_sat = float(seed.inverse_table[seed.sat_code])
    # The (allowed + 1)-th brightest pixel must stay below saturation.
    v = float(np.partition(linear, n - allowed - 1)[n - allowed - 1])
    if v <= 0:
        return math.inf
    return max(1.0, l_sat / v)


class SaturationCap:
    """Caps how far a decision may raise the exposure amount (predicted saturated area).

    Parameters
    ----------
    saturation_cap : float or None
        Largest predicted fraction of saturated pixels, in (0, 1], a decision that
        brightens the image may reach; None: off (the paper's GT).

    Raises
    ------
    ValueError
        ``saturation_cap`` outside (0, 1] and not None.
    """

    def __init__(self, *, saturation_cap: float | None = None):
        self.saturation_cap = check_number("saturation_cap", saturation_cap, lo=0, hi=1,
                                           lo_open=True, none_ok=True)

    def reset(self) -> None:
        """Stateless: nothing to forget."""

    def limit(self, seed, here: float, amount: float) -> tuple[float | None, str]:
        """``(capped amount, note)`` when the decided exposure ``amount`` brightens the seed
        (captured at exposure amount ``here``) past the cap, else ``(None, "")``.

        Parameters
        ----------
        seed : Seed
            The frame the decision was made from.
        here, amount : float
            Exposure amounts (exposure_us x 10^(gain_db / 20)) of the seed and of the
            decision, us.
        """
        if self.saturation_cap is None or not here > 0:
            return None, ""
        ratio = max_brightening(seed, self.saturation_cap)
        if not amount > here * ratio * (1 + 1e-9):
            return None, ""
        note = (f"saturation cap: amount x{amount / here:.2f} -> x{ratio:.2f} "
                f"(predicted saturated <= {100 * self.saturation_cap:.0f} %)")
        return here * ratio, note
