"""``PredictionMonitor``: does the response curve still predict the next real frame?

After a decision the next real frame is compared with its prediction from the previous
seed: the quantiles of the two, not the pixels, so small motion does not count. The check
measures what the online fit estimates: the fit reads ``1/gamma = ln rho / ln k`` off the
intensity ratio ``rho`` of two frames ``k`` apart in exposure amount, so a curve with the
wrong exponent mispredicts every level by the same *ratio* ``k^(1/gamma_true -
1/gamma_fit)``. The residual is the median ``|ln(real / predicted)| / |ln k|`` over the
quantile pairs the fit itself would use (:func:`quantile_residual`): the error of the
curve's exponent, whatever the step size and the brightness. No free brightness scale is
fitted: for a power-law response a wrong gamma is exactly a brightness scale, so a scale
would hide it. A light change therefore also fails a check, but a step fails one check,
not several: a residual above ``refit_tol`` on ``refit_after`` consecutive checks asks for
a new calibration. A held setting
predicts itself, so the check only runs when the settings changed by at least
``min_change_stops`` (exposure stops plus gain in stops of 6.02 dB).

A light that keeps changing (a tunnel's entry ramp) fails every check in a row, and a
curve fitted again during the ramp is wrong (its two calibration frames see different
light). So a failed check does not count when the light explains it: two consecutive
frames at one setting (the latest such pair among the checked frame and the two before
it) show the light's drift per frame without any curve (the same settings give the same
image in steady light, whatever the response); that drift (signed: a light change moves
every level one way, motion some up and some down) over the frames since the seed is taken
out of the check's own shift (:func:`light_corrected_residual`), and only what is left
above ``refit_tol`` fails the check. Why: docs/decisions/053-steady-light-check.md.
"""
from __future__ import annotations

import math

import numpy as np

from .._options import check_int, check_number

__all__ = ["PredictionMonitor", "quantile_residual", "log_shift", "held_drift",
           "light_corrected_residual"]


class PredictionMonitor:
    """Counts consecutive failed prediction checks of the online response curve.

    Parameters
    ----------
    refit_tol : float
        Residual (the curve's exponent error, dimensionless, in (0, 1]) that fails a check;
        0.2 is a render one stop away off by 15 %.
    refit_after : int
        Consecutive failed checks (>= 1) that ask for a recalibration.
    min_change_stops : float
        Smallest settings change (stops, >= 0) that is checked.

    Raises
    ------
    ValueError
        ``refit_tol``, ``refit_after`` or ``min_change_stops`` outside its range.
    """

    def __init__(self, *, refit_tol: float = 0.2, refit_after: int = 3,
                 min_change_stops: float = 0.25):
        self.refit_tol = check_number("refit_tol", refit_tol, lo=0, hi=1, lo_open=True)
        self.refit_after = check_int("refit_after", refit_after, lo=1)
        self.min_change_stops = check_number("min_change_stops", min_change_stops, lo=0)
        self.reset()

    def reset(self) -> None:
        """Forget the last seed and the failure count."""
        self._prev = None        # (seed, exposure_us, gain_db, index) of the last decision
        self._checked = None     # settings of the last check
        self._recent = (None, None, None)   # (index, frame) of the last three frames seen
        self.failures = 0

    def observe(self, index: int, frame) -> None:
        """Every frame the controller sees (decision or settling), with its index: the
        light's drift is read off the latest two consecutive ones at one setting."""
        self._recent = (*self._recent[1:], (index, frame))

    def remember(self, seed, exposure_us: float, gain_db: float,
                 index: int | None = None) -> None:
        """The seed of a decision, the settings it was captured at (what the next frame is
        predicted from) and its frame index (None: unknown, no light drift is read)."""
        self._prev = (seed, exposure_us, gain_db, index)
        self._checked = None

    def forget(self) -> None:
        """No prediction for the next frame (e.g. after a clipped-frame fallback)."""
        self._prev = None

    def failed(self, frame, small: np.ndarray, record, *, index: int | None = None,
               light_drift=None) -> bool:
        """Check ``frame`` (its prepared image ``small``, (h, w) in [0, 1]) against its
        prediction; True when ``refit_after`` checks in a row failed (the count then
        restarts). The residual goes to ``record.extra["prediction_residual"]``.

        ``index`` is the frame's index and ``light_drift`` a callable returning the
        light's drift per frame or None (default: :func:`held_drift` of the frames
        :meth:`observe` kept); asked only when the check fails. A failure is not counted
        when the residual with the drift taken out (:func:`light_corrected_residual`, in
        ``record.extra["light_residual"]``) is within ``refit_tol``."""
        if self._prev is None:
            return False
        seed, t_prev, g_prev, seed_index = self._prev
        change = abs(math.log2(frame.exposure_us / t_prev)) + abs(frame.gain_db - g_prev) / 6.02
        if change < self.min_change_stops:
            return False
        settings = (float(frame.exposure_us), float(frame.gain_db))
        if settings == self._checked:
            return False       # one check per setting: a held frame adds no evidence
        self._checked = settings
        pred, unknown = seed.render(float(frame.exposure_us), float(frame.gain_db),
                                    seed_exposure_us=t_prev, seed_gain_db=g_prev)
        top = 1.0 if unknown is None else 1.0 - float(unknown.mean()) - 0.02
        log_k = (math.log(frame.exposure_us / t_prev)
                 + (frame.gain_db - g_prev) / 20.0 * math.log(10.0))
        residual = quantile_residual(pred, small, log_k=log_k, top=top)
        record.extra["prediction_residual"] = residual
        if residual is None:
            return False
        if residual > self.refit_tol and self._light_explains(
                pred, small, top, log_k, light_drift, index, seed_index, record):
            return False
        self.failures = self.failures + 1 if residual > self.refit_tol else 0
        if self.failures < self.refit_after:
            return False
        self.failures = 0
        return True

    def _light_explains(self, pred, real, top: float, log_k: float, light_drift, index,
                        seed_index, record) -> bool:
        """With the light's own drift since the seed taken out, the check passes (a wrong
        curve in drifting light still fails: the drift explains only its share, and only
        a drift the same way as the error)."""
        if index is None or seed_index is None:
            return False
        drift = held_drift(self._recent) if light_drift is None else light_drift()
        shift = log_shift(pred, real, top=top)
        if drift is None or shift is None:
            return False
        left = light_corrected_residual(shift, drift, index - seed_index, log_k)
        record.extra["light_residual"] = left
        return left <= self.refit_tol


def held_drift(recent) -> float | None:
    """The light's drift per frame, the median ``ln(later / earlier)`` over quantile levels
    (:func:`log_shift`), read off the latest two consecutive frames at one setting among
    ``recent`` (the last three ``(index, frame)``, oldest first, None where there is none;
    whatever the response, the same settings give the same image in steady light); None
    without such a pair. Both at 64 px (the check reads distributions, not pixels)."""
    from ..._image import downsample, to_float, to_gray
    for older, newer in ((recent[1], recent[2]), (recent[0], recent[1])):
        if older is None or newer is None or older[0] != newer[0] - 1:
            continue
        a, b = older[1], newer[1]
        if (float(a.exposure_us), float(a.gain_db)) != (float(b.exposure_us), float(b.gain_db)):
            continue
        small = [to_float(downsample(to_gray(np.asarray(f.image)), 64),
                          f.bits if f.image.dtype == np.uint16 else None) for f in (a, b)]
        return log_shift(small[0], small[1])
    return None


def light_corrected_residual(shift: float, drift_per_frame: float, frames: int,
                             log_k: float) -> float:
    """A check's residual with a drifting light's part taken out.

    Parameters
    ----------
    shift : float
        Median ``ln(real / predicted)`` over the check's quantile levels (:func:`log_shift`).
    drift_per_frame : float
        Median ``ln(later / earlier)`` of two consecutive frames at one setting: the light's
        change a frame, whatever the response.
    frames : int
        Frames between the seed and the checked frame (the drift adds up over them).
    log_k : float
        ``ln`` of the checked step's exposure-amount ratio.

    Returns
    -------
    float
        ``|shift - drift x frames| / |ln k|``, on the scale of :func:`quantile_residual`.

    Examples
    --------
    Brightness falling 16 % a frame, checked two frames on after a half-stop step that the
    curve predicted right: the whole error is the light's.

    >>> import numpy as np
    >>> drift = np.log(0.84)
    >>> round(light_corrected_residual(2 * drift, drift, 2, np.log(2 ** 0.5)), 3)
    0.0
    """
    return abs(shift - drift_per_frame * max(int(frames), 1)) / max(abs(log_k), 1e-3)


def _log_ratios(pred: np.ndarray, real: np.ndarray, *, top: float = 1.0, n: int = 256,
                low: float = 0.02, high: float = 1.0 - 2.0 / 255.0):
    """``ln(real / pred)`` at the quantile levels up to ``top`` unclipped in both, or None
    when fewer than 8 are usable."""
    levels = np.linspace(0.0, 1.0, n + 2)[1:-1]
    levels = levels[levels <= top]
    if levels.size < 8:
        return None
    qp, qr = np.quantile(pred, levels), np.quantile(real, levels)
    ok = (qp > low) & (qp < high) & (qr > low) & (qr < high)
    if ok.sum() < 8:
        return None
    return np.log(qr[ok]) - np.log(qp[ok])


def log_shift(earlier: np.ndarray, later: np.ndarray, *, top: float = 1.0):
    """Median ``ln(later / earlier)`` over the quantile levels unclipped in both (a change
    of the light moves every level one way; motion moves some up and some down); None when
    fewer than 8 levels are usable."""
    ratios = _log_ratios(earlier, later, top=top)
    return None if ratios is None else float(np.median(ratios))


def quantile_residual(pred: np.ndarray, real: np.ndarray, *, log_k: float, top: float = 1.0,
                      n: int = 256, low: float = 0.02, high: float = 1.0 - 2.0 / 255.0):
    """The response curve's exponent error implied by a real frame and its prediction.

    Parameters
    ----------
    pred, real : ndarray of shape (h, w), float in [0, 1]
        The prediction (the previous seed rendered at the real frame's settings) and the
        real frame, one size.
    log_k : float
        ``ln`` of the exposure-amount ratio between the real frame and the seed.
    top : float
        Leave out the quantiles above ``top``: where the prediction is only a lower bound
        (pixels saturated in the seed, rendered darker).
    n, low, high :
        Quantile levels and the black / saturation thresholds, as the online fit pairs
        intensities (:func:`gcac.response.online.pixel_pairs`).

    Returns
    -------
    float or None
        Median ``|ln(real / pred)| / |ln k|`` over the quantile levels unclipped in both
        (for power-law curves exactly ``|1/gamma_true - 1/gamma_curve|``; comparing
        distributions, not pixels, makes it insensitive to small motion); None when fewer
        than 8 levels are usable (the online fit's own minimum) or ``|ln k| < 1e-3``.

    Examples
    --------
    A linear camera predicted with a gamma-2.2 curve, one stop apart:

    >>> import numpy as np
    >>> seed = np.linspace(0.05, 0.4, 1000).reshape(20, 50)
    >>> real = 2.0 * seed                      # the camera is linear
    >>> pred = seed * 2.0 ** (1 / 2.2)         # what a gamma-2.2 curve predicts
    >>> round(quantile_residual(pred, real, log_k=np.log(2.0)), 3)   # 1 - 1/2.2
    0.545
    """
    if abs(log_k) < 1e-3:
        return None
    ratios = _log_ratios(pred, real, top=top, n=n, low=low, high=high)
    return None if ratios is None else float(np.median(np.abs(ratios))) / abs(log_k)
