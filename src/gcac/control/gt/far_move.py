"""``FarMove``: tells a decision far from good settings from a fine adjustment.

The rate limit (:class:`~gcac.control.gt.rate_limit.RateLimit`) spreads a change of the
exposure amount over frames so that frame-to-frame trackers keep their tracks. That is
worth it only while the frame is close to good settings. Far from them -- at start-up,
or after a change the rate limit does not already pass -- every slow frame is a poor
image and the tracks it keeps are few: a step of 1 stop already costs 75-85 % of the KLT
tracks (bench/results/tracker_tolerance.md), so 3 stops at 0.05 stop a frame (60 frames)
buy nothing. A decision is *far* (it is applied at once, and the next decision frame
optimises again from the frame it produces, so a poor first guess is corrected by a
second large step, not by the rate) when

- no decision has been handed out yet (**start-up**; the calibration probe included);
- its exposure amount is more than ``far_stops`` from the current frame's
  (:func:`~gcac.control.gt.rate_limit.amount_step_stops`);
- the current frame is **badly exposed**: more than ``bad_fraction`` of its seed pixels
  are black (at or below the clip guard's ``BLACK_LEVEL``) or saturated together.

Everything else is a fine adjustment and keeps the slow rate. The defaults (1 stop, 0.5)
are chosen in docs/decisions/051-far-move.md.
"""
from __future__ import annotations

from .._options import check_number
from .guards import clipped_fractions
from .rate_limit import amount_step_stops

__all__ = ["FarMove"]


class FarMove:
    """Decides whether a decision skips the rate limit (module docstring).

    Parameters
    ----------
    far_stops : float or None
        Exposure-amount distance from the current frame beyond which a decision is far,
        stops (> 0); None: distance alone never makes it far.
    bad_fraction : float or None
        Fraction of black plus saturated seed pixels, in (0, 1], beyond which the frame is
        badly exposed and any decision from it is far; None: never.

    Raises
    ------
    ValueError
        An option outside its range and not None (the message names it).
    """

    def __init__(self, *, far_stops: float | None = 1.0, bad_fraction: float | None = 0.5):
        self.far_stops = check_number("far_stops", far_stops, lo=0, lo_open=True,
                                      none_ok=True)
        self.bad_fraction = check_number("bad_fraction", bad_fraction, lo=0, hi=1,
                                         lo_open=True, none_ok=True)
        self.reset()

    def reset(self) -> None:
        """Back to start-up: the next decision is far."""
        self.started = False

    @property
    def starting(self) -> bool:
        """True until a decision was handed out (:meth:`decided`)."""
        return not self.started

    def decided(self) -> None:
        """A decision was handed out: start-up is over."""
        self.started = True

    def far(self, frame, seed, command) -> str | None:
        """Why the decision ``command`` from ``frame`` (prepared as ``seed``) is far, or
        None when it is a fine adjustment.

        Parameters
        ----------
        frame : Frame
            The current frame (its settings are where the move starts).
        seed : Seed
            The prepared frame (:func:`gcac.synthesis.prepare_seed`).
        command : Command
            The decision.
        """
        if self.starting:
            return "far move: first decision"
        step = amount_step_stops(float(frame.exposure_us), float(frame.gain_db), command)
        if self.far_stops is not None and abs(step) > self.far_stops:
            return f"far move: {step:+.2f} stops from the frame"
        if self.bad_fraction is not None:
            dark, white = clipped_fractions(seed)
            if dark + white > self.bad_fraction:
                return (f"far move: frame badly exposed ({100 * dark:.0f} % black, "
                        f"{100 * white:.0f} % saturated)")
        return None
