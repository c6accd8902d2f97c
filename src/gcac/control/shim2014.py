"""``shim2014``: Shim, Lee & Kweon (IROS 2014), "Auto-adjusting camera exposure for
outdoor robotics using gradient information".

Per decision: gamma-correct the current frame with the paper's seven gammas
``{1/1.9, 1/1.5, 1/1.2, 1, 1.2, 1.5, 1.9}`` (``I ** gamma``, so gamma < 1 brightens),
score each with the Shim 2014 gradient metric (:func:`gcac.metrics.shim2014`), fit a
5th-order polynomial of score vs gamma, take its maximiser ``gamma_hat`` on
``[1/1.9, 1.9]``, and update the exposure multiplicatively::

    t <- t (1 + alpha K_p (1 - gamma_hat)),  alpha = 1 if gamma_hat < 1 else 1/2

with ``K_p = 0.8`` (our reading of the paper: a proportional gain, slower when
darkening). Exposure only: gain is held at ``gain_db`` (default the minimum).
"""
from __future__ import annotations

import time

import numpy as np

from .._image import downsample, to_float, to_gray
from ..types import Command, Frame
from ._options import check_instance, check_int, check_number
from .base import ControllerBase, StepRecord

__all__ = ["Shim2014Controller", "GAMMAS"]

GAMMAS = np.array([1 / 1.9, 1 / 1.5, 1 / 1.2, 1.0, 1.2, 1.5, 1.9])


class Shim2014Controller(ControllerBase):
    """Gamma-synthesis + polynomial-fit exposure control (Shim et al. 2014).

    Parameters
    ----------
    kp : float
        Proportional gain ``K_p`` (> 0).
    gain_db : float, optional
        Gain held fixed (default: the bounds' minimum).
    max_side : int
        Working size of the metric (longer side, pixels, >= 8).
    curve : ResponseCurve, optional
        Accepted for a uniform CLI and unused: the method works on the frame's intensities.
    **kwargs
        ControllerBase options.
    """

    name = "shim2014"

    def __init__(self, *, kp: float = 0.8, gain_db: float | None = None, max_side: int = 320,
                 curve=None, **kwargs):
        from ..response import ResponseCurve
        check_instance("curve", curve, ResponseCurve, "a gcac.response.ResponseCurve")
        self.kp = check_number("kp", kp, lo=0, lo_open=True)
        self.max_side = check_int("max_side", max_side, lo=8)
        super().__init__(**kwargs)
        b = self.bounds
        self.gain_db = check_number("gain_db", gain_db, lo=b.gain_db_min, hi=b.gain_db_max,
                                    none_ok=True)
        self._dense = np.linspace(GAMMAS[0], GAMMAS[-1], 200)

    def _decide(self, frame: Frame, image, record: StepRecord) -> Command:
        from ..metrics import shim2014
        gray = to_float(downsample(to_gray(image), self.max_side),
                        frame.bits if image.dtype.itemsize == 2 else None)
        t0 = time.perf_counter()
        scores = np.array([shim2014(np.power(gray, g, dtype=np.float32), max_side=None)
                           for g in GAMMAS])
        record.metric_ms = (time.perf_counter() - t0) * 1e3
        record.evaluations = len(GAMMAS)
        record.metric = float(scores[3])
        if np.ptp(scores) <= 0:
            gamma_hat = 1.0 / 1.9 if gray.mean() < 0.5 else 1.9  # featureless: move toward mid-grey
        else:
            coeffs = np.polyfit(GAMMAS, scores / np.abs(scores).max(), 5)
            gamma_hat = float(self._dense[np.argmax(np.polyval(coeffs, self._dense))])
        alpha = 1.0 if gamma_hat < 1.0 else 0.5
        exposure = frame.exposure_us * (1.0 + alpha * self.kp * (1.0 - gamma_hat))
        gain = self.bounds.gain_db_min if self.gain_db is None else self.gain_db
        record.extra["gamma_hat"] = gamma_hat
        return Command(exposure, gain)
