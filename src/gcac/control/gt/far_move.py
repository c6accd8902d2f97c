"""``FarMove``: tells a decision far from good settings from a fine adjustment.

The rate limit (:class:`~gcac.control.gt.rate_limit.RateLimit`) spreads a change of the
exposure amount over frames so that frame-to-frame trackers keep their tracks. That is
worth it only while the frame is close to good settings. Far from them -- at start-up,
or after a change the rate limit does not already pass -- every slow frame is a poor
image and the tracks it keeps are few: a step of 1 stop already costs 75-85 % of the KLT
tracks (bench/results/tracker_tolerance.md), so 3 stops at 0.05 stop a frame (60 frames)
buy nothing. A decision is *far* (it is applied at once, and -- unless it is only the first one --
the next decision frame optimises again from the frame it produces, so a poor first guess
is corrected by a second large step, not by the rate; :attr:`FarMove.refine`) when

- no decision has been handed out yet (**start-up**; the calibration probe included);
- its exposure amount is more than ``far_stops`` from the current frame's
  (:func:`~gcac.control.gt.rate_limit.amount_step_stops`);
- the current frame is **badly exposed**: more than ``bad_fraction`` of its seed pixels
  are black (at or below the clip guard's ``BLACK_LEVEL``) or saturated together.

Before the first decision there is no response curve yet. A badly exposed start-up frame
is first scaled towards mid-grey by the clip guard's factor (:meth:`FarMove.startup_factor`):
a response fitted from two mostly saturated frames predicts the next ones poorly (office
from 3 stops too bright: the prediction monitor recalibrated 45 frames later and GT moved
again). The calibration probe of start-up is applied at once too (a start is no steady
state whose tracks are worth a slow approach: a 1-stop probe at the rate took 20 frames),
unless it brightens a frame that would then saturate beyond the saturation cap
(:meth:`FarMove.probe_at_once`); a recalibration's probe later on goes at the rate limit.

A decision in the opposite direction to a far move of the last :data:`UNDO_FRAMES`
frames is not far, and no measured light change passes it at once either
(:attr:`FarMove.undoing`): the optimizer disagreeing with itself between two frames far
apart is a landscape it cannot read from either, not a frame far from good, and answering
it at once is a limit cycle (the memorial stack: 32 s -> 1.2 s -> 24 s in four frames).
It goes at the rate limit. Everything else is a fine adjustment and keeps the slow rate. The defaults (1 stop, 0.5)
are chosen in docs/decisions/051-far-move.md.
"""
from __future__ import annotations

import math

import numpy as np

from .._options import check_number
from .guards import _fractions as clipped_fractions
from .guards import frame_fractions
from .rate_limit import amount_step_stops

__all__ = ["FarMove", "UNDO_FRAMES"]

#: Frames after a far move in which a move back is not far: the reversal check's window
#: (docs/decisions/052-convergence-measure.md).
UNDO_FRAMES = 10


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
        self.undoing = False       # the last decision would have undone a recent far move
        self.refine = False        # the last far move was far by distance or exposure
        self._last = None          # (frame index, direction) of the last far move

    @property
    def starting(self) -> bool:
        """True until a decision was handed out (:meth:`decided`)."""
        return not self.started

    def decided(self) -> None:
        """A decision was handed out: start-up is over."""
        self.started = True

    def startup_factor(self, image, bits, max_side: int | None, factor: float,
                       full_fraction: float = 1.0) -> tuple[float, str] | None:
        """At start-up, ``(exposure-amount factor, note)`` for a badly exposed frame:
        ``factor`` when it is more black than saturated, ``1 / factor`` otherwise, and
        only ``sqrt(factor)`` of it while black plus saturated is no more than
        ``full_fraction`` (a frame half clipped is a stop or two off: two stops overshot
        the corridor to a mean of 0.26, and the probe came back a stop;
        docs/decisions/051-far-move.md); None after start-up, without ``bad_fraction``,
        or for a frame exposed well enough.

        Parameters
        ----------
        image, bits, max_side
            As :func:`~gcac.control.gt.guards.frame_fractions`.
        factor : float
            The step (> 1; GT passes its clip guard's ``clipped_factor``).
        full_fraction : float
            Black plus saturated fraction in (0, 1] beyond which the whole step is taken
            (GT passes its clip guard's ``clipped_fraction``; 1: never).
        """
        if not self.starting or self.bad_fraction is None:
            return None
        dark, white = frame_fractions(image, bits, max_side)
        if dark + white <= self.bad_fraction:
            return None
        if dark + white <= full_fraction:
            factor = math.sqrt(factor)
        step = factor if dark > white else 1.0 / factor
        return step, (f"far move: start-up frame badly exposed ({100 * dark:.0f} % black, "
                      f"{100 * white:.0f} % saturated); exposure amount x{step:g}")

    def probe_at_once(self, image, bits, max_side: int | None, ratio: float,
                      cap: float | None) -> bool:
        """True at start-up when the calibration probe, ``ratio`` times the frame's
        exposure amount, applies at once: a darkening one always; a brightening one unless
        more than ``cap`` of the frame would saturate on a linear response (codes at or
        above the saturated code / ``ratio``: an upper bound for the concave response of
        most cameras).
        Such a probe is approached at the rate and stopped short at the cap instead
        (GT's ``cap_probe``): at once, the white guard would jump back from it.

        Parameters
        ----------
        image, bits, max_side
            As :func:`~gcac.control.gt.guards.frame_fractions`.
        ratio : float
            Probe exposure amount over the frame's (> 0).
        cap : float or None
            Saturated fraction in [0, 1] the probe may reach at once; None: no limit.
        """
        if not self.starting:
            return False
        if ratio <= 1.0 or cap is None:
            return True
        from ...synthesis import seed_codes
        codes, _, sat_code = seed_codes(image, bits=bits, max_side=max_side)
        return float(np.count_nonzero(codes >= sat_code / ratio)) / codes.size <= cap

    def far(self, frame, seed, command, index: int) -> str | None:
        """Why the decision ``command`` from ``frame`` (prepared as ``seed``) is far, or
        None when it is a fine adjustment; sets :attr:`undoing`.

        Parameters
        ----------
        frame : Frame
            The current frame (its settings are where the move starts).
        seed : Seed
            The prepared frame (:func:`gcac.synthesis.prepare_seed`).
        command : Command
            The decision.
        index : int
            The frame's index in the stream (frames since the controller's reset).
        """
        step = amount_step_stops(float(frame.exposure_us), float(frame.gain_db), command)
        recent = self._last is not None and index - self._last[0] <= UNDO_FRAMES
        self.undoing = recent and step * self._last[1] < 0
        reason = self._reason(seed, step)
        if reason is None or self.undoing:
            return None
        self._last = (index, math.copysign(1.0, step))
        return reason

    def _reason(self, seed, step: float) -> str | None:
        """Why a decision ``step`` stops from the frame is far (sets :attr:`refine`)."""
        self.refine = True
        if self.far_stops is not None and abs(step) > self.far_stops:
            return f"far move: {step:+.2f} stops from the frame"
        if self.bad_fraction is not None:
            dark, white = clipped_fractions(seed)
            if dark + white > self.bad_fraction:
                return (f"far move: frame badly exposed ({100 * dark:.0f} % black, "
                        f"{100 * white:.0f} % saturated)")
        self.refine = False
        return "far move: first decision" if self.starting else None
