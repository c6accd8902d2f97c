"""GT's far-move rule (gcac.control.gt.far_move): which decisions skip the rate limit, its
options, and GT from a start 3 stops too dark."""
import math

import numpy as np
import pytest

from gcac import control
from gcac.control.gt.far_move import FarMove
from gcac.response import ResponseCurve
from gcac.synthesis import prepare_seed
from gcac.types import Command, Frame


def frame_at(exposure_us, image):
    return Frame(image=image, exposure_us=exposure_us, gain_db=0.0)


def mid_image(seed=1):
    return np.random.default_rng(seed).integers(40, 200, size=(48, 64)).astype(np.uint8)


@pytest.mark.parametrize("kw, name", [({"far_stops": 0}, "far_stops"),
                                      ({"far_stops": -1.0}, "far_stops"),
                                      ({"far_stops": "1"}, "far_stops"),
                                      ({"bad_fraction": 0}, "bad_fraction"),
                                      ({"bad_fraction": 1.5}, "bad_fraction"),
                                      ({"bad_fraction": True}, "bad_fraction")])
def test_options_are_checked_at_construction(kw, name):
    with pytest.raises(ValueError, match=name):
        FarMove(**kw)
    with pytest.raises(ValueError, match=name):
        control.get("GT", **kw)


def test_start_up_then_distance_then_bad_exposure():
    rule = FarMove()
    image = mid_image()
    seed = prepare_seed(image, ResponseCurve.linear(), max_side=None)
    here = frame_at(4000.0, image)
    assert rule.starting and "first decision" in rule.far(here, seed, Command(4100.0, 0.0), 0)
    assert not rule.refine                    # a small first decision: no re-optimisation
    assert "+1.32 stops" in FarMove().far(here, seed, Command(10000.0, 0.0), 0)
    rule.decided()
    assert not rule.starting
    assert rule.far(here, seed, Command(6000.0, 0.0), 100) is None         # 0.58 stop
    assert "+1.32 stops" in rule.far(here, seed, Command(10000.0, 0.0), 200)
    assert rule.refine
    assert "-1.32 stops" in rule.far(here, seed, Command(1600.0, 0.0), 300)
    # gain counts in the amount: 4000 us at +6.02 dB is one stop
    assert rule.far(here, seed, Command(4000.0, 6.0), 400) is None
    assert rule.far(here, seed, Command(4000.0, 9.0), 500) is not None
    dark = image.copy()
    dark[:, :40] = 0                                             # 62 % of the pixels black
    dark_seed = prepare_seed(dark, ResponseCurve.linear(), max_side=None)
    assert "badly exposed" in rule.far(frame_at(4000.0, dark), dark_seed,
                                       Command(4100.0, 0.0), 600)
    assert FarMove(bad_fraction=None, far_stops=None).far(
        frame_at(4000.0, dark), dark_seed, Command(4100.0, 0.0), 0) == "far move: first decision"
    rule.reset()
    assert rule.starting


def test_gt_exposes_the_options_and_reset_restarts():
    gt = control.get("GT", far_stops=2.0, bad_fraction=None)
    assert (gt.far_stops, gt.bad_fraction) == (2.0, None)
    assert (control.get("GT").far_stops, control.get("GT").bad_fraction) == (1.0, 0.5)
    gt.far_move.decided()
    gt.reset()
    assert gt.far_move.starting


def _amounts_from_dark(frames, monkeypatch=None):
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.bench import _controller_bounds
    from gcac.evaluate.loop import run_loop
    cam = SimulatedCamera("office", width=160, height=120, seed=0,
                          initial=Command(1000.0, 0.0))
    gt = control.get("GT", bounds=_controller_bounds(cam, "office"))
    trace = run_loop(cam, gt, frames)
    return np.log2(trace.column("exposure_us") * 10 ** (trace.column("gain_db") / 20))


def test_gt_from_a_dark_start_is_within_a_stop_of_where_it_settles_in_ten_frames(
        monkeypatch):
    """Office at 1 ms (about 3 stops under where GT settles): frames 10-59 stay within a
    stop of the median of frames 30-59. With the far move switched off (every decision at
    the rate limit) frame 10 is still more than a stop short."""
    stops = _amounts_from_dark(60)
    settled = float(np.median(stops[30:]))
    assert settled - stops[0] > 2.5
    assert np.all(np.abs(stops[10:] - settled) <= 1.0)
    monkeypatch.setattr(FarMove, "far", lambda self, frame, seed, command, index: None)
    monkeypatch.setattr(FarMove, "starting", property(lambda self: False))
    slow = _amounts_from_dark(12)
    assert settled - slow[10] > 1.0
    assert math.isfinite(slow[10])


def test_a_badly_exposed_start_up_frame_is_scaled_before_calibrating():
    rule = FarMove()
    white = np.full((48, 64), 255, np.uint8)
    white[:, :20] = 120                                 # 69 % saturated
    black = np.zeros((48, 64), np.uint8)
    black[:, :20] = 90                                  # 69 % black
    assert rule.startup_factor(white, None, None, 4.0, 0.6)[0] == 0.25
    assert rule.startup_factor(black, None, None, 4.0, 0.6)[0] == 4.0
    # no more than full_fraction clipped: the square root of the step (one stop of two)
    assert rule.startup_factor(white, None, None, 4.0, 0.9)[0] == 0.5
    assert rule.startup_factor(black, None, None, 4.0, 0.9)[0] == 2.0
    assert rule.startup_factor(mid_image(), None, None, 4.0) is None
    assert FarMove(bad_fraction=None).startup_factor(white, None, None, 4.0) is None
    rule.decided()
    assert rule.startup_factor(white, None, None, 4.0) is None
    # GT's first command from a frame 69 % saturated (under its clip guard's 0.9): half
    # its amount, no probe yet
    gt = control.get("GT")
    command = gt.step(Frame(image=white, exposure_us=8000.0, gain_db=0.0))
    assert command.exposure_us * 10 ** (command.gain_db / 20) == pytest.approx(4000.0)
    assert "start-up frame badly exposed" in gt.last_record.note
    assert not gt.calibrator.collecting


def test_a_move_back_within_ten_frames_of_a_far_move_is_not_far():
    rule = FarMove()
    rule.decided()
    seed = prepare_seed(mid_image(), ResponseCurve.linear(), max_side=None)
    here = frame_at(4000.0, mid_image())
    assert rule.far(here, seed, Command(16000.0, 0.0), 10) is not None     # +2 stops
    assert not rule.undoing
    assert rule.far(here, seed, Command(1000.0, 0.0), 14) is None          # back: at the rate
    assert rule.undoing
    assert rule.far(here, seed, Command(16000.0, 0.0), 16) is not None     # on the same way
    assert rule.far(here, seed, Command(1000.0, 0.0), 27) is not None      # 11 frames later
    assert not rule.undoing
    rule.reset()
    assert not rule.undoing and rule.starting


def test_the_start_up_probe_applies_at_once_unless_it_would_saturate():
    """Start-up: a darkening probe always at once; a brightening one at once when under
    ``cap`` of the frame would saturate at the probe on a linear response (codes at or
    above the saturated code / ratio), else at the rate; after start-up never at once."""
    rule = FarMove()
    image = np.full((48, 64), 100, np.uint8)
    image[:, :16] = 200                                   # a quarter above 255 / 2
    assert rule.probe_at_once(image, None, None, 0.5, 0.3)
    assert rule.probe_at_once(image, None, None, 2.0, 0.3)        # 25 % <= 30 %
    assert not rule.probe_at_once(image, None, None, 2.0, 0.2)    # 25 % > 20 %
    assert not rule.probe_at_once(image, None, None, 2.6, 0.3)    # 100 >= 255 / 2.6: all
    assert rule.probe_at_once(image, None, None, 2.6, None)
    rule.decided()
    assert not rule.probe_at_once(image, None, None, 0.5, 0.3)


def test_gt_takes_its_start_up_probe_in_one_frame():
    """From a frame near mid-grey GT's 1-stop probe is one step, not twenty at 0.05."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    cam = SimulatedCamera("static", width=160, height=120, seed=0,
                          response=ResponseCurve.gamma(2.2), initial=Command(4000, 0))
    trace = run_loop(cam, control.get("GT"), 12)
    notes = [r.note for r in trace.rows]
    fitted = [i for i, n in enumerate(notes) if n.startswith("response fitted online")]
    assert fitted and fitted[0] <= 4, notes
