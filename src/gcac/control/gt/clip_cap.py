"""``ClipCap``: a decision may not push the image into the clip guard's territory.

Without it GT limit-cycles on the white side and dives into black frames on the dark side
(why the caps and their defaults: docs/decisions/015-clip-cap.md):

- **white side**: the clip guard halves the exposure amount of a frame with more than
  ``white_guard`` of its pixels saturated; from the darker frame the optimizer, which sees
  the saturated area only through NEWG, chooses 1-2 stops brighter again and the next
  frame trips the guard. Every swing is a brightness jump the tracker must survive.
- **black side**: NEWG of an all-black image is 0 (no gradient, no penalty), while a dim
  frame with weak gradients, flat sky and saturated lamps scores below 0, so the optimum
  is black; from a black seed every render is black and nothing brings it back.

Both sides are predicted from the seed pixel by pixel with the synthesis' own model: a
pixel of linear exposure ``L`` saturates at ratio ``r`` when ``r L`` reaches the saturated
code's ``L``, and turns black when ``r L`` falls to the black level's (``BLACK_LEVEL`` of
the clip guard). A decision that brightens past the ratio at which ``saturation_cap`` of
the pixels are predicted saturated, or darkens past the ratio at which ``black_cap`` are
predicted black, is moved back to that ratio (the search space splits the amount). The caps
never move a decision further than the current frame: pushing a frame that is already too
clipped back into range is the guard's job, and the black lift's.

**Black lift** (``black_lift``; why: docs/decisions/016-black-lift.md): on a decision frame,
a frame that already has more than ``black_cap`` of its pixels black is lifted towards the
ratio at which no more than that is predicted black, even when the decision would keep or
darken it. The synthesis cannot see into crushed shadows any more than into clipped
highlights (a code-0 pixel renders 0 at every ratio), so from such a seed brighter
candidates look no better than they are and NEWG stays in the dark.
The lift is at most one stop a decision (the next decision sees the brighter frame; the
white guard's halving is its mirror) and never past the saturation cap's ratio; there is
no lift without a saturation cap, nor when the pixels that must leave black have linear
value 0 (a code on the curve's flat toe, an unlit corner: no amount lifts them, so none is
tried).

**Dark floor** (``dark_floor``; docs/decisions/050-dark-floor.md): a decision never
darkens a frame below a predicted mean intensity of ``dark_floor``
(:func:`min_darkening_for_mean`; a frame already below it is not darkened at all). In
such a frame most of the image lies in the metric's lowest entropy bin, where EWG's saturation mask counts it as flat;
the frame's metric is then near 0 and its sign is noise, and every darker render scales
it towards the 0 of a black image. A negative draw made the optimizer dive to the
shortest exposure and the next, black, frame brought it back (T in the dark corridor
at 0 dB: 20 ms <-> 1.5-4 ms; at dusk the same dive came from frames just above the floor,
20 ms <-> 1 ms, hence the prediction).
"""
from __future__ import annotations

import math

import numpy as np

from .._options import check_bool, check_number
from .guards import BLACK_LEVEL

__all__ = ["ClipCap", "max_brightening", "max_darkening", "min_brightening",
           "min_darkening_for_mean"]

#: Largest lift of one decision (:func:`min_brightening`): one stop.
LIFT_MAX_RATIO = 2.0


def _linear_table(seed) -> np.ndarray:
    """``seed.linear``'s value of every code (float32, non-decreasing in the code)."""
    return seed.inverse_table.astype(np.float32)


def _linear_at(seed, k: int) -> float:
    """The ``k``-th smallest (0-based) of ``seed.linear``: the linear value of the
    ``k``-th smallest code (the inverse response is non-decreasing), from the histogram."""
    return float(_linear_table(seed)[seed.code_at(k)])


def _between(seed, code: int) -> float:
    """Linear exposure half-way between ``code`` and ``code + 1``: where a render rounds
    from one code to the next."""
    table = seed.inverse_table
    return 0.5 * float(table[code] + table[min(code + 1, len(table) - 1)])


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
    n = int(seed.cumulative[-1])
    allowed = int(math.floor(cap * n))        # pixels that may be saturated
    if allowed <= n - seed.count_below(seed.sat_code):
        return 1.0
    if allowed >= n:
        return math.inf
    # The (allowed + 1)-th brightest pixel must stay below saturation.
    v = _linear_at(seed, n - allowed - 1)
    return math.inf if v <= 0 else max(1.0, _between(seed, seed.sat_code - 1) / v)


def max_darkening(seed, cap: float) -> float:
    """Smallest exposure-amount ratio ``r <= 1`` at which the render of ``seed`` is
    predicted to have at most ``cap`` of its pixels black (at or below the clip guard's
    ``BLACK_LEVEL``; 1 when the seed already has more, 0 when no ratio blackens that many).

    Parameters
    ----------
    seed : Seed
        As :func:`max_brightening` (``bits`` too).
    cap : float
        Fraction of pixels in (0, 1].
    """
    n = int(seed.cumulative[-1])
    allowed = int(math.floor(cap * n))        # pixels that may be black
    # pixels darker than l_black: the codes whose float32 linear value is below it
    l_black, below = _black_threshold(seed)
    if allowed <= seed.count_below(below):
        return 1.0
    if allowed >= n:
        return 0.0
    # The (allowed + 1)-th darkest pixel must stay above the black level (linear 0: more
    # than the cap is black at every ratio already).
    v = _linear_at(seed, allowed)
    return min(1.0, l_black / v) if v > 0 else 1.0


def _black_threshold(seed) -> tuple[float, int]:
    """``(l_black, below)``: the linear exposure a render must reach to leave the black
    level, and how many of the seed's codes lie below it. On a curve whose toe is flat
    (the black codes and the next one all linear 0) the least positive linear value is the
    threshold, so the codes at 0 count as black."""
    table = _linear_table(seed)
    l_black = _between(seed, int(math.floor(BLACK_LEVEL * (2 ** seed.bits - 1))))
    if not l_black > 0:
        positive = table[table > 0]
        l_black = float(positive[0]) if positive.size else 0.0
    below = int(np.count_nonzero(table < np.float64(l_black)))
    return l_black, below


def min_brightening(seed, cap: float) -> float:
    """Smallest exposure-amount ratio ``r >= 1`` at which the render of ``seed`` is
    predicted to have at most ``cap`` of its pixels black (1 when the seed has no more
    than that; ``inf`` when the pixel that must leave the black level has linear value 0:
    no ratio lifts it).

    Parameters
    ----------
    seed : Seed
        As :func:`max_darkening`.
    cap : float
        Fraction of pixels in (0, 1].
    """
    n = int(seed.cumulative[-1])
    allowed = int(math.floor(cap * n))        # pixels that may stay black
    l_black, below = _black_threshold(seed)
    if seed.count_below(below) <= allowed or allowed >= n:
        return 1.0
    # The (allowed + 1)-th darkest pixel must reach the black level.
    v = _linear_at(seed, allowed)
    return math.inf if v <= 0 else max(1.0, l_black / v)


def min_darkening_for_mean(seed, floor: float) -> float:
    """Smallest exposure-amount ratio ``r <= 1`` at which the render of ``seed`` is
    predicted to keep a mean intensity of at least ``floor``: 1 when the predicted mean at
    ratio 1 is at or below it already, 0 when even ratio 0 keeps it (a curve whose toe
    lies above ``floor``). The prediction maps every code's linear value through the curve
    (saturated codes at their own value: for a frame with much saturated the predicted
    mean is a little high, the ratio a little dark).

    Parameters
    ----------
    seed : Seed
        As :func:`max_darkening` (``curve`` too).
    floor : float
        Mean intensity in (0, 1).
    """
    counts = np.diff(seed.cumulative, prepend=0).astype(np.float64)
    used = counts > 0
    weights, linear = counts[used] / counts.sum(), _linear_table(seed)[used].astype(np.float64)
    curve = seed.curve

    def mean_at(ratio: float) -> float:
        return float(weights @ np.interp(np.minimum(ratio * linear, 1.0), curve.exposure,
                                         curve.intensity))

    if mean_at(1.0) <= floor:
        return 1.0
    lo, hi = 0.0, 1.0                       # mean_at(lo) < floor <= mean_at(hi)
    if mean_at(lo) >= floor:
        return 0.0
    for _ in range(30):                     # the mean is non-decreasing in the ratio
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if mean_at(mid) >= floor else (mid, hi)
    return hi


class ClipCap:
    """Caps how far a decision may move the exposure amount into clipping.

    Parameters
    ----------
    saturation_cap : float or None
        Largest predicted fraction of saturated pixels, in (0, 1], a decision that
        brightens the image may reach; None: no cap (the paper's GT).
    black_cap : float or None
        Largest predicted fraction of black pixels, in (0, 1], a decision that darkens the
        image may reach; None: no cap.
    black_lift : bool
        Lift a frame with more than ``black_cap`` of its pixels black towards the ratio
        where no more than that is predicted black (at most :data:`LIFT_MAX_RATIO` a
        decision, never past ``saturation_cap``'s ratio), whatever the decision; not
        without a saturation cap, nor when no ratio lifts them (module docstring).
    dark_floor : float or None
        Predicted mean intensity, in (0, 1), below which a decision may not darken the
        frame (:func:`min_darkening_for_mean`); None: no floor. With ``black_cap`` too,
        the stricter of the two limits a darkening decision.

    Raises
    ------
    ValueError
        An option outside (0, 1] and not None.
    """

    def __init__(self, *, saturation_cap: float | None = None,
                 black_cap: float | None = None, black_lift: bool = False,
                 dark_floor: float | None = None):
        self.saturation_cap = check_number("saturation_cap", saturation_cap, lo=0, hi=1,
                                           lo_open=True, none_ok=True)
        self.black_cap = check_number("black_cap", black_cap, lo=0, hi=1, lo_open=True,
                                      none_ok=True)
        self.black_lift = check_bool("black_lift", black_lift)
        self.dark_floor = check_number("dark_floor", dark_floor, lo=0, hi=1, lo_open=True,
                                       hi_open=True, none_ok=True)

    def reset(self) -> None:
        """Stateless: nothing to forget."""

    def limit(self, seed, here: float, amount: float) -> tuple[float | None, str]:
        """``(capped amount, note)`` when the decided exposure ``amount`` moves the seed
        (captured at exposure amount ``here``) past a cap, or leaves a frame that is more
        black than ``black_cap`` there (the black lift, which may raise the amount above
        ``here``), else ``(None, "")``.

        Parameters
        ----------
        seed : Seed
            The frame the decision was made from.
        here, amount : float
            Exposure amounts (exposure_us x 10^(gain_db / 20)) of the seed and of the
            decision, us.
        """
        if not here > 0:
            return None, ""
        lifted = self._lift(seed, here, amount)
        if lifted is not None:
            return lifted
        if amount < here:
            return self._darkening(seed, here, amount)
        if self.saturation_cap is None or amount <= here:
            return None, ""
        ratio = max_brightening(seed, self.saturation_cap)
        if not amount > here * ratio * (1 + 1e-9):
            return None, ""
        return here * ratio, (f"clip cap: amount x{amount / here:.2f} -> x{ratio:.2f} "
                              f"(predicted saturated <= {100 * self.saturation_cap:.0f} %)")

    def _darkening(self, seed, here: float, amount: float) -> tuple[float | None, str]:
        """:meth:`limit` for a darkening decision: the stricter of the dark floor and the
        black cap (the floor's note when it is the stricter or the only one)."""
        floor = (min_darkening_for_mean(seed, self.dark_floor)
                 if self.dark_floor is not None else 0.0)
        black = max_darkening(seed, self.black_cap) if self.black_cap is not None else 0.0
        if floor >= black and amount < here * floor * (1 - 1e-9):
            return here * floor, (f"dark floor: amount x{amount / here:.2f} -> "
                                  f"x{floor:.2f} (predicted mean >= {self.dark_floor:g})")
        if self.black_cap is None or not amount < here * black * (1 - 1e-9):
            return None, ""
        return here * black, (f"clip cap: amount x{amount / here:.2f} -> x{black:.2f} "
                              f"(predicted black <= {100 * self.black_cap:.0f} %)")

    def _lift(self, seed, here: float, amount: float) -> tuple[float, str] | None:
        """The black lift's ``(amount, note)``, or None when it does not apply."""
        if not self.black_lift or self.black_cap is None:
            return None
        if self.saturation_cap is None:
            return None                     # nothing would bound the lift
        need = min_brightening(seed, self.black_cap)
        if not math.isfinite(need):
            return None                     # no amount lifts those pixels
        ratio = min(need, LIFT_MAX_RATIO, max_brightening(seed, self.saturation_cap))
        if not (ratio > 1.0 and amount < here * ratio * (1 - 1e-9)):
            return None
        return here * ratio, (f"clip cap: amount x{amount / here:.2f} -> x{ratio:.2f} "
                              f"(black lift: predicted black <= {100 * self.black_cap:.0f} %)")
