"""``T``: the ICRA 2018 controller (Kim et al., "Exposure Control using Bayesian Optimization
based on Entropy Weighted Image Gradient") -- exposure only, EWG, gain held fixed.

:class:`~gcac.control.gt.GTController` over a different search space: the line of the box
at the fixed gain (:class:`~gcac.control.gt.space.GainLine`), which owns the candidates, the
unit mapping and where the anchors land. Everything else (synthesis, GP-BO, online
response fit, safe fallbacks) is GT's.
"""
from __future__ import annotations

from .gt import GTController
from .gt.space import GainLine

__all__ = ["TController"]


class TController(GTController):
    """Exposure-only GP-BO over EWG with the gain held at ``gain_db``.

    Parameters
    ----------
    gain_db : float, optional
        The fixed gain, inside the bounds' gain range (default: the bounds' minimum).
    metric : str
        As GT's, default ``"ewg"``.
    saturation_cap : float or None
        As GT's, default 0.3 (GT's): without it T's decision and the white guard undo
        each other (more than a stop out and back within 10 frames on sunrise, sunset and
        lights; docs/decisions/050-dark-floor.md).
    black_cap, max_stops_per_step : float or None
        As GT's, default None (off): T stays the published controller.
    bad_fraction : float or None
        As GT's, default None: T applies every decision at once already (no rate limit),
        and its start-up is the published one (no scaling of a badly exposed first frame,
        which on sunrise, dusk and night made T's start a 2-stop move and back:
        bench/results/reversals.md).
    dark_floor : float or None
        As GT's, default 0.15: no decision darkens a frame below that predicted mean
        (without it T limit-cycles between 20 ms and 1.5-4 ms in the dark corridor at
        0 dB, and between 20 ms and 1 ms at dusk; docs/decisions/050-dark-floor.md).
    hysteresis : float
        As GT's, default 0.2: a decision that does not beat the current settings by a
        fifth of the decision's value spread keeps them (in the dark tunnel EWG is flat,
        about 1e-4 over every exposure, and without the margin T jumps between 20 ms and
        5 ms on noise; docs/decisions/053-steady-light-check.md).
    reoptimize : {"event", "always"}
        As GT's, default ``"always"`` (the published loop). T shares GT's other defaults,
        among them the 1-stop adaptive calibration probe (applied at once: T has no rate
        limit).
    motion_blur : bool
        As GT's, default False.
    **kwargs
        As :class:`~gcac.control.gt.GTController`.
    """

    name = "T"
    PRESETS: dict = {}      # T is the published controller already

    def __init__(self, *, gain_db: float | None = None, metric: str = "ewg",
                 saturation_cap: float | None = 0.3, black_cap: float | None = None,
                 reoptimize: str = "always", max_stops_per_step: float | None = None,
                 motion_blur: bool = False, dark_floor: float | None = 0.15,
                 bad_fraction: float | None = None, hysteresis: float = 0.2, **kwargs):
        self.gain_db = gain_db
        super().__init__(metric=metric, saturation_cap=saturation_cap, black_cap=black_cap,
                         reoptimize=reoptimize, max_stops_per_step=max_stops_per_step,
                         motion_blur=motion_blur, dark_floor=dark_floor,
                         bad_fraction=bad_fraction, hysteresis=hysteresis, **kwargs)

    def _make_space(self) -> GainLine:
        return GainLine(self.bounds, gain_db=self.gain_db, log_exposure=self.log_exposure)
