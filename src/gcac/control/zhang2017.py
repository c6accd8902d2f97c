"""``zhang2017``: Zhang, Forster & Scaramuzza (ICRA 2017), "Active exposure control for
robust visual odometry in HDR environments".

The metric is the soft-percentile weighted gradient energy (:func:`gcac.metrics.zhang2017`).
The paper ascends its derivative with respect to exposure time, obtained through the
camera response: ``dI/d ln t = 1 / g'(I)``. We take the same derivative through the same
response model by rendering the frame at ``t e^{+-h}`` with :mod:`gcac.synthesis` (LUT
mode) and differencing -- identical to first order, and it reuses the synthesis code.
Update (normalised gradient ascent in log exposure)::

    ln t <- ln t + step * (dM / d ln t) / M,   |change| <= max_log_step

Gain follows the authors' released heuristic: when exposure reaches ``t_max`` the gain
rises by ``gain_step_db``; when exposure falls below ``gain_release`` x ``t_max``
the gain falls by the same step.
"""
from __future__ import annotations

import math
import time

from ..types import Command, Frame
from ._options import check_instance, check_int, check_number
from .base import ControllerBase, StepRecord

__all__ = ["Zhang2017Controller"]


class Zhang2017Controller(ControllerBase):
    """Gradient ascent on the soft-percentile gradient metric (Zhang et al. 2017).

    Parameters
    ----------
    curve : ResponseCurve, optional
        The camera response (default: linear).
    step : float
        Ascent step in log exposure per unit relative derivative (> 0).
    max_log_step : float
        Largest change of ln t per decision.
    h : float
        Half-width of the log-exposure difference.
    gain_step_db, gain_release : float
        The gain heuristic (see module docstring).
    synth_max_side : int
        Working size of the rendered images.
    """

    name = "zhang2017"

    def __init__(self, *, curve=None, step: float = 1.0, max_log_step: float = 0.5,
                 h: float = 0.15, gain_step_db: float = 1.0, gain_release: float = 0.5,
                 synth_max_side: int = 160, **kwargs):
        from ..response import ResponseCurve
        curve = check_instance("curve", curve, ResponseCurve, "a gcac.response.ResponseCurve")
        self.curve = ResponseCurve.linear() if curve is None else curve
        self.step_size = check_number("step", step, lo=0, lo_open=True)
        self.max_log_step = check_number("max_log_step", max_log_step, lo=0, lo_open=True)
        self.h = check_number("h", h, lo=0, lo_open=True)
        self.gain_step_db = check_number("gain_step_db", gain_step_db, lo=0)
        self.gain_release = check_number("gain_release", gain_release, lo=0, hi=1)
        self.synth_max_side = check_int("synth_max_side", synth_max_side, lo=8)
        super().__init__(**kwargs)

    def _decide(self, frame: Frame, image, record: StepRecord) -> Command:
        from ..metrics import zhang2017
        from ..synthesis import prepare_seed
        t_s = time.perf_counter()
        seed = prepare_seed(image, self.curve, bits=frame.bits if image.dtype.itemsize == 2 else None,
                            max_side=self.synth_max_side)
        t0, g0 = frame.exposure_us, frame.gain_db
        renders = [seed.render(t0 * math.exp(s * self.h), g0, seed_exposure_us=t0,
                               seed_gain_db=g0)[0] for s in (-1, 0, 1)]
        t_m = time.perf_counter()
        lo, mid, hi = (zhang2017(img, max_side=None) for img in renders)
        t_e = time.perf_counter()
        record.synthesis_ms, record.metric_ms = (t_m - t_s) * 1e3, (t_e - t_m) * 1e3
        record.evaluations, record.metric = 3, float(mid)
        deriv = (hi - lo) / (2 * self.h)
        rel = deriv / mid if mid > 0 else (1.0 if float(renders[1].mean()) < 0.5 else -1.0)
        change = max(-self.max_log_step, min(self.max_log_step, self.step_size * rel))
        exposure = t0 * math.exp(change)
        gain = g0
        b = self.bounds
        if exposure >= b.exposure_us_max and change > 0:
            gain = g0 + self.gain_step_db
        elif exposure < self.gain_release * b.exposure_us_max and g0 > b.gain_db_min:
            gain = g0 - self.gain_step_db
        return Command(exposure, gain)

