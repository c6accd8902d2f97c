"""``RateLimit``: move the image brightness no faster than the trackers follow.

KLT (Lucas-Kanade) and direct trackers assume brightness constancy between frames; ORB's
FAST test has an absolute threshold. Measured on the bench's scenes
(bench/results/tracker_tolerance.md), a step of the exposure amount between two frames of
0.1 stop keeps ~all KLT tracks (median; 10th percentile 94 %), 0.15 stop >= 97 % (88 %),
0.3 stop loses 10-15 % and 1 stop 75-85 %: the loss is convex in the step, so a change
spread thinly costs the tracker least (default 0.05, chosen on the bench's choice seeds:
bench/results/stable_gt.md). So a decision that
changes the exposure amount by more than ``max_stops_per_step`` is reached in steps of at
most that size, one per frame (the *goal* is kept; later frames step on towards it),
log-linearly in exposure and gain. Two cases jump at once:

- the frame is **clipped** (the clip guard acts: nothing to track anyway), and the first
  decision after clipped frames (``jump=True``);
- the **scene's light** jumped by at least ``jump_stops``
  (:func:`~gcac.control.gt.light_change.light_change_stops`): a step the trackers do not
  survive (at 0.5 stop the median KLT track survival is 0.6-0.7) has already happened, and
  the opposite step of the exposure amount gives back the brightness they saw before --
  so up to the measured light change, in the compensating direction, passes at once
  (``allowance_stops``). A smaller light change (a ramp) is followed at the rate limit:
  answering it with jumps would add steps the frame-to-frame trackers see.

A change that keeps the exposure amount (exposure traded for gain at equal brightness) is
not limited.
"""
from __future__ import annotations

import math

from ...types import Command, exposure_amount_us
from .._options import check_number

__all__ = ["RateLimit", "amount_step_stops"]


def amount_step_stops(exposure_us: float, gain_db: float, command: Command) -> float:
    """``log2`` of the exposure-amount ratio from ``(exposure_us, gain_db)`` to
    ``command`` (> 0: brighter)."""
    return math.log2(exposure_amount_us(command.exposure_us, command.gain_db)
                     / exposure_amount_us(exposure_us, gain_db))


class RateLimit:
    """Spreads large exposure-amount changes over frames (module docstring).

    Parameters
    ----------
    max_stops_per_step : float or None
        Largest exposure-amount change between one frame and the next command, stops
        (> 0); None: no limit (every decision is applied at once, the paper's GT).
    jump_stops : float
        Smallest measured light change (stops, > 0) whose compensation passes at once.

    Raises
    ------
    ValueError
        ``max_stops_per_step`` not > 0 and not None.
    """

    def __init__(self, *, max_stops_per_step: float | None = 0.05, jump_stops: float = 0.5):
        self.max_stops_per_step = check_number("max_stops_per_step", max_stops_per_step,
                                               lo=0, lo_open=True, none_ok=True)
        self.jump_stops = check_number("jump_stops", jump_stops, lo=0, lo_open=True)
        self.reset()

    def reset(self) -> None:
        """Forget the goal."""
        self.goal: Command | None = None
        self._last: Command | None = None   # the last intermediate step commanded
        self._reached: Command | None = None  # the goal last handed out as reached

    @property
    def pending(self) -> bool:
        """True while a goal has not been reached."""
        return self.goal is not None

    def clear(self) -> None:
        """Drop the goal (a fallback took over)."""
        self.goal = None
        self._last = None
        self._reached = None

    def held_back(self, wanted: Command, sent: Command) -> None:
        """The last step returned (``wanted``) was damped to ``sent`` by the caller: step on
        from ``sent``, and keep the goal if ``wanted`` was the goal itself."""
        if self.goal is None and self._reached == wanted:
            self.goal = wanted
        if self.goal is not None:
            self._last = sent

    def limit(self, frame, command: Command, *, allowance_stops: float = 0.0,
              jump: bool = False) -> Command:
        """The next command towards ``command`` from ``frame``'s settings; ``command``
        becomes the goal (``jump``: it is returned at once, as after clipped frames).

        Parameters
        ----------
        frame : Frame
            The current frame (its settings are where the step starts).
        command : Command
            The decision.
        allowance_stops : float
            A step of up to this many stops in the direction of its sign passes at once
            (the compensation of a measured light change: + brighter, - darker).
        jump : bool
            No limit for this decision.
        """
        if jump:
            self.goal = self._last = None
            self._reached = command
            return command
        self.goal = command
        return self.step(frame, allowance_stops=allowance_stops)

    def step(self, frame, *, allowance_stops: float = 0.0) -> Command | None:
        """The next command towards the goal (the goal itself when it is within reach,
        which then clears it); None without a goal.

        A step starts from the last step commanded while one is on its way, else from
        ``frame``'s settings: a camera that applies settings a frame or two late then
        still sees one step per frame (and never more than the goal)."""
        goal = self.goal
        if goal is None:
            return None
        start = self._last
        t0, g0 = ((float(frame.exposure_us), float(frame.gain_db)) if start is None
                  else (start.exposure_us, start.gain_db))
        delta = amount_step_stops(t0, g0, goal)
        reach = self.max_stops_per_step
        if (reach is not None and delta * allowance_stops > 0
                and abs(allowance_stops) >= self.jump_stops):
            reach = max(reach, abs(allowance_stops))
        if reach is None or abs(delta) <= reach * (1 + 1e-9):
            self.goal = self._last = None
            self._reached = goal
            return goal
        f = reach / abs(delta)
        exposure_us = t0 * (goal.exposure_us / t0) ** f
        gain_db = g0 + f * (goal.gain_db - g0)
        self._last = Command(exposure_us, gain_db)
        return self._last
