"""``ChangeTrigger``: re-optimise when the scene changed, otherwise keep the decision.

The NEWG landscape has a long flat ridge; optimising every frame makes the decision
wander on noise, and every wander is a brightness change the tracker has to absorb. Like
NightHawk (2025) the controller re-optimises on *events* only:

- **light**: the scene's light moved by more than ``light_tol_stops`` since the frame the
  last decision was made from (:func:`~gcac.control.gt.light_change.light_change_stops`:
  matched quantiles, linearised, so the controller's own exposure steps do not count);
- **metric**: at the decided settings, the metric of the current frame fell by more than
  ``metric_tol`` of the last decision's value spread below the first frame there (the view
  changed: a window came in, the texture went);
- **unreadable**: the light change cannot be read (a frame mostly clipped);
- **interval**: ``max_interval`` decision frames passed (a safety net for slow changes both
  miss; a frame without an event is a decision frame, so while GT holds that is frames);
- **far move**: the last decision was a far move
  (:class:`~gcac.control.gt.far_move.FarMove`, :meth:`ChangeTrigger.optimise_next`): it
  was made from a frame far from where it landed, so the next one is made from there.

``reoptimize="always"`` is the paper's loop: every decision frame optimises.
"""
from __future__ import annotations

from ...types import exposure_amount_us
from .._options import check_choice, check_int, check_number
from .light_change import light_change_stops

__all__ = ["ChangeTrigger", "REOPTIMIZE"]

#: Accepted ``reoptimize`` values.
REOPTIMIZE = ("event", "always")


class ChangeTrigger:
    """Decides whether a decision frame re-optimises (module docstring).

    Parameters
    ----------
    reoptimize : {"event", "always"}
        ``"event"``: on the events above; ``"always"``: every decision frame.
    light_tol_stops : float
        Light change that re-optimises, stops (> 0).
    metric_tol : float
        Fall of the metric at the decided settings that re-optimises, as a fraction of
        the last decision's value spread (> 0).
    max_interval : int
        Decision frames after which the controller re-optimises anyway (>= 1).

    Why the defaults (0.25 stop, 0.5, 30): docs/decisions/010-event-trigger.md.

    Raises
    ------
    ValueError
        An option outside its range (the message names it).
    """

    def __init__(self, *, reoptimize: str = "event", light_tol_stops: float = 0.25,
                 metric_tol: float = 0.5, max_interval: int = 30):
        self.reoptimize = check_choice("reoptimize", reoptimize, REOPTIMIZE)
        self.light_tol_stops = check_number("light_tol_stops", light_tol_stops, lo=0,
                                            lo_open=True)
        self.metric_tol = check_number("metric_tol", metric_tol, lo=0, lo_open=True)
        self.max_interval = check_int("max_interval", max_interval, lo=1)
        self.reset()

    def reset(self) -> None:
        """Forget the last decision (the next frame optimises)."""
        self._ref = None          # (seed, exposure amount us) the last decision came from
        self._decided = None      # the decided Command
        self._spread = 0.0
        self._baseline = None     # metric of the first frame at the decided settings
        self._frames = 0
        self._next = None         # the reason the next decision frame optimises, if forced
        self.light_stops = None   # the last light change measured (stops) or None

    def optimise_next(self, reason: str) -> None:
        """The next decision frame optimises whatever it measures (``reason`` says why)."""
        self._next = reason

    def remember(self, seed, exposure_us: float, gain_db: float, decided, spread: float) -> None:
        """A decision was made from ``seed`` (captured at ``exposure_us``, ``gain_db``):
        ``decided`` (Command) with its values' spread (max - min, metric units)."""
        self._ref = (seed, exposure_amount_us(exposure_us, gain_db))
        self._decided = decided
        self._spread = float(spread) if spread == spread else 0.0
        self._baseline = None
        self._frames = 0

    def at_decision(self, frame) -> bool:
        """True when ``frame`` was captured at the decided settings (1 % / 0.05 dB)."""
        d = self._decided
        return (d is not None and abs(frame.exposure_us - d.exposure_us) <= 0.01 * d.exposure_us
                and abs(frame.gain_db - d.gain_db) <= 0.05)

    def due(self, frame, seed, current_metric) -> str | None:
        """Why ``frame`` (prepared as ``seed``) should re-optimise, or None to keep the
        decision. ``current_metric()`` gives the frame's metric at its own settings
        (called only when needed)."""
        self._frames += 1
        self.light_stops = None
        if self.reoptimize == "always" or self._ref is None:
            return "optimise"
        ref, ref_amount = self._ref
        light = light_change_stops(ref, ref_amount, seed,
                                   exposure_amount_us(frame.exposure_us, frame.gain_db))
        self.light_stops = light
        if self._next is not None:
            reason, self._next = self._next, None
            return f"event: {reason}"
        if light is None:
            return "event: light change unreadable (frame mostly clipped)"
        if abs(light) > self.light_tol_stops:
            return f"event: light changed {light:+.2f} stops"
        if self._frames >= self.max_interval:
            return f"event: {self._frames} frames since the last decision"
        if self.at_decision(frame):
            value = float(current_metric())
            if self._baseline is None:
                self._baseline = value
            elif value < self._baseline - self.metric_tol * self._spread:
                return (f"event: metric fell {self._baseline - value:.3g} "
                        f"(> {self.metric_tol:g} x spread {self._spread:.3g})")
        return None
