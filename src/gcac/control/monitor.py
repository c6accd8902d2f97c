"""``PredictionMonitor``: does the response curve still predict the next real frame?

After a decision the next real frame is compared with its prediction from the previous
seed: the quantiles of the two, not the pixels, so small motion does not count. No free
brightness scale is fitted: for a power-law response a wrong gamma is exactly a
brightness scale, so a scale would hide it. A light change therefore also fails a check,
but a step fails one check, not several: a residual above ``refit_tol`` (fraction of full
scale) on ``refit_after`` consecutive checks asks for a new calibration. A held setting
predicts itself, so the check only runs when the settings changed by at least
``min_change_stops`` (exposure stops plus gain in stops of 6.02 dB).
"""
from __future__ import annotations

import math

import numpy as np

from ._options import check_int, check_number

__all__ = ["PredictionMonitor", "quantile_residual"]


class PredictionMonitor:
    """Counts consecutive failed prediction checks of the online response curve.

    Parameters
    ----------
    refit_tol : float
        Residual (fraction of full scale, in (0, 1]) that fails a check.
    refit_after : int
        Consecutive failed checks (>= 1) that ask for a recalibration.
    min_change_stops : float
        Smallest settings change (stops, >= 0) that is checked.

    Raises
    ------
    ValueError
        ``refit_tol``, ``refit_after`` or ``min_change_stops`` outside its range.
    """

    def __init__(self, *, refit_tol: float = 0.08, refit_after: int = 3,
                 min_change_stops: float = 0.25):
        self.refit_tol = check_number("refit_tol", refit_tol, lo=0, hi=1, lo_open=True)
        self.refit_after = check_int("refit_after", refit_after, lo=1)
        self.min_change_stops = check_number("min_change_stops", min_change_stops, lo=0)
        self.reset()

    def reset(self) -> None:
        """Forget the last seed and the failure count."""
        self._prev = None        # (seed, exposure_us, gain_db) of the last decision
        self.failures = 0

    def remember(self, seed, exposure_us: float, gain_db: float) -> None:
        """The seed of a decision and the settings it was captured at (what the next
        frame is predicted from)."""
        self._prev = (seed, exposure_us, gain_db)

    def forget(self) -> None:
        """No prediction for the next frame (e.g. after a clipped-frame fallback)."""
        self._prev = None

    def failed(self, frame, small: np.ndarray, record) -> bool:
        """Check ``frame`` (its prepared image ``small``, (h, w) in [0, 1]) against its
        prediction; True when ``refit_after`` checks in a row failed (the count then
        restarts). The residual goes to ``record.extra["prediction_residual"]``."""
        if self._prev is None:
            return False
        seed, t_prev, g_prev = self._prev
        change = abs(math.log2(frame.exposure_us / t_prev)) + abs(frame.gain_db - g_prev) / 6.02
        if change < self.min_change_stops:
            return False
        pred, unknown = seed.render(float(frame.exposure_us), float(frame.gain_db),
                                    seed_exposure_us=t_prev, seed_gain_db=g_prev)
        top = 0.95 if unknown is None else min(0.95, 1.0 - float(unknown.mean()) - 0.02)
        residual = quantile_residual(pred, small, top=top)
        record.extra["prediction_residual"] = residual
        if residual is None:
            return False
        self.failures = self.failures + 1 if residual > self.refit_tol else 0
        if self.failures < self.refit_after:
            return False
        self.failures = 0
        return True


def quantile_residual(pred: np.ndarray, real: np.ndarray, *, n: int = 32, top: float = 0.95):
    """Median |quantile difference| between a real frame and its prediction, over the
    quantiles 0.05..``top`` unclipped in both (comparing distributions, not pixels, makes
    it insensitive to small motion); None when fewer than 4 quantiles are usable.
    ``top`` leaves out the brightest quantiles when the prediction there is only a lower
    bound (pixels saturated in the seed, rendered darker).

    Parameters
    ----------
    pred, real : ndarray of shape (h, w)
        Predicted and real frame, [0, 1].
    n : int
        Quantiles compared.
    top : float
        Highest quantile compared.

    Returns
    -------
    float or None
    """
    lo, hi = 0.02, 0.98
    if top <= 0.1:
        return None
    qs = np.linspace(0.05, top, n)
    qp, qr = np.quantile(pred, qs), np.quantile(real, qs)
    ok = (qp > lo) & (qp < hi) & (qr > lo) & (qr < hi)
    if ok.sum() < 4:
        return None
    return float(np.median(np.abs(qp[ok] - qr[ok])))
