"""``OnlineCalibration``: the camera response fitted online from two real frames.

Two frames at the same gain and different exposures, intensities paired by quantile
(:func:`gcac.response.fit_online`). The paper takes them at the exposure bounds
(``calibration="bounds"``, often mostly black or saturated at one end, which leaves few
usable levels); by default (``"adaptive"``) the current frame is paired with one ``probe_stops``
(default 1) toward mid-grey, which keeps most levels unclipped in both. Targets are snapped to
the camera's increments (what it will really be sent). A fit that fails, or a camera that
does not apply the calibration exposures within ``settle_frames + 4`` frames (not counting
the frames a rate-limited controller is still stepping towards them), falls back to a
linear response: the controller never locks up waiting. A controller may stop a brightening
probe short (``far_enough``: GT does when the approach reaches its saturation cap, the
brightening limit of its own decisions): the frame under way is then the probe, if it is
at least :data:`MIN_PROBE_STOPS` from the first.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..._image import downsample, to_float, to_gray
from ...response.online import MODELS
from ...types import Command, exposure_amount_us
from .._options import check_choice, check_number

__all__ = ["OnlineCalibration", "CalibrationStep", "CALIBRATIONS", "ONLINE_MODELS"]

#: The shortest probe a fit is taken from, stops (``probe_stops``'s lower bound).
MIN_PROBE_STOPS = 0.25
#: Accepted ``calibration`` values.
CALIBRATIONS = ("adaptive", "bounds")
#: The models of :func:`gcac.response.fit_online` that need no EMoR basis (the
#: controller has none to give).
ONLINE_MODELS = tuple(m for m in MODELS if not m.startswith("emor"))


@dataclass(frozen=True)
class CalibrationStep:
    """One frame of the calibration: a ``command`` to go on with, or the fitted ``curve``
    (then ``command`` is None); ``note`` says which, for the step record."""

    command: Command | None
    curve: object
    note: str


class OnlineCalibration:
    """Collects the two calibration frames and fits the response.

    Parameters
    ----------
    calibration : {"adaptive", "bounds"}
        Where the two frames are taken (module docstring).
    online_model : {"gamma", "gamma_black"}
        Curve model of :func:`gcac.response.fit_online`.
    probe_stops : float
        How far the adaptive probe frame is from the current one, stops in [0.25, 4]
        (at GT's 0.05 stop per frame a 1-stop approach takes ~20 frames;
        why 1: docs/decisions/006-calibration-probe.md).

    Raises
    ------
    ValueError
        An unknown ``calibration`` or ``online_model`` (the message lists the accepted).
    """

    def __init__(self, *, calibration: str = "adaptive", online_model: str = "gamma",
                 probe_stops: float = 1.0):
        self.calibration = check_choice("calibration", calibration, CALIBRATIONS)
        self.probe_stops = check_number("probe_stops", probe_stops, lo=MIN_PROBE_STOPS, hi=4)
        self.online_model = check_choice("online_model", online_model, ONLINE_MODELS)
        self.reset()

    def reset(self) -> None:
        """Start over: no frames collected, no targets."""
        self._frames: list = []
        self._targets: tuple = ()
        self._wait = 0

    def targets(self, frame, image, bits, bounds) -> tuple[float, float]:
        """The two exposures of the fit (us, at one gain), snapped to the camera's steps."""
        def snap(t: float) -> float:
            return float(bounds.clip(Command(t, bounds.gain_db_min)).exposure_us)

        if self.calibration == "bounds":
            return snap(bounds.exposure_us_min), snap(bounds.exposure_us_max)
        t0 = snap(frame.exposure_us)
        mean = float(to_float(downsample(to_gray(image), 64), bits).mean())
        factor = 2.0 ** self.probe_stops
        half = 2.0 ** (0.5 * self.probe_stops)
        up = snap(min(t0 * factor, bounds.exposure_us_max))
        down = snap(max(t0 / factor, bounds.exposure_us_min))
        # probe_stops toward mid-grey; the other way when the box does not allow half of
        # it; the larger ratio when neither direction has half.
        if up / t0 >= half and (mean < 0.5 or t0 / down < half):
            second = up
        elif t0 / down >= half:
            second = down
        else:
            second = up if up / t0 >= t0 / down else down
        return t0, second

    @property
    def collecting(self) -> bool:
        """True once a calibration has begun (its exposures chosen) and until it is reset."""
        return bool(self._targets)

    @property
    def probing_brighter(self) -> bool:
        """The first frame is in and the probe still to come is brighter than it."""
        return len(self._frames) == 1 and self._targets[1] > self._frames[0][1]

    def _probe_far_enough(self, frame) -> bool:
        """``frame`` may stand for the brightening probe: it is due, and the frame is at
        least MIN_PROBE_STOPS above the first in exposure amount."""
        if not self.probing_brighter:
            return False
        _, t_first, g_first, _ = self._frames[0]
        first = exposure_amount_us(t_first, g_first)
        here = exposure_amount_us(float(frame.exposure_us), float(frame.gain_db))
        return first > 0 and here >= first * 2.0 ** MIN_PROBE_STOPS

    def step(self, frame, image, bits, *, bounds, gain_db: float,
             settle_frames: int, approaching: bool = False,
             far_enough: bool = False) -> CalibrationStep:
        """Take ``frame`` if it is at the exposure wanted; fit once two are in.

        Parameters
        ----------
        frame : Frame
        image : ndarray
            The frame's checked image.
        bits : int or None
            Significant bits of a uint16 image.
        bounds : Bounds
        gain_db : float
            The gain the calibration frames are commanded at.
        settle_frames : int
            The controller's settling; ``settle_frames + 4`` frames off target give up.
        approaching : bool
            The controller is still stepping towards the probe (a rate limit): frames
            off target do not count then (on a camera with coarse increments its
            exposure moves only every few steps).
        far_enough : bool
            A brightening probe may go no further: ``frame``, on the way, is the probe when
            its exposure amount is at least :data:`MIN_PROBE_STOPS` above the first frame's.
        """
        from ...response import ResponseCurve, fit_online
        if not self._targets:
            self._targets = self.targets(frame, image, bits, bounds)
        want = self._targets[len(self._frames)]
        on_target = abs(frame.exposure_us - want) <= 0.02 * want + 1.0
        short = not on_target and far_enough and self._probe_far_enough(frame)
        if on_target or short:
            self._frames.append((image, float(frame.exposure_us), float(frame.gain_db), bits))
            self._wait = 0
        elif not approaching:
            self._wait += 1
        if len(self._frames) == 2:
            (ia, ta, ga, bits_a), (ib, tb, gb, _) = self._frames
            self.reset()
            try:
                curve = fit_online(ia, ta, ib, tb, gain_a_db=ga, gain_b_db=gb,
                                   bits=bits_a or 8, model=self.online_model)
                how = f"; probe stopped short at {tb:.0f} us" if short else ""
                return CalibrationStep(None, curve,
                                       f"response fitted online ({curve.name}){how}")
            except Exception as exc:  # noqa: BLE001 - any failed fit falls back, never locks up
                return CalibrationStep(None, ResponseCurve.linear(),
                                       f"fallback: online response fit failed ({exc}); using linear")
        if self._wait > settle_frames + 4:
            self.reset()
            return CalibrationStep(None, ResponseCurve.linear(),
                                   "fallback: the camera did not apply the calibration "
                                   "exposures; using a linear response")
        want = self._targets[len(self._frames)]
        return CalibrationStep(Command(want, gain_db),  None,
                               f"calibrating response: frame {len(self._frames) + 1}/2 at {want:.0f} us")
