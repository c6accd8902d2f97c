"""GT's named pieces, one at a time: the clip guard, the hold rule, the prediction monitor,
the online calibration, the search spaces and the rendered metric."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from gcac.control.gt.calibration import ONLINE_MODELS, OnlineCalibration
from gcac.control.gt.guards import ClipGuard
from gcac.control.gt.hold import HoldRule
from gcac.control.gt.monitor import PredictionMonitor
from gcac.control.gt.objective import RenderedMetric
from gcac.control.gt.space import ExposureGainBox, GainLine
from gcac.control.base import StepRecord
from gcac.metrics import ewg_prepared, newg_prepared
from gcac.noise import predict_snr_db
from gcac.response import ResponseCurve
from gcac.synthesis import prepare_seed
from gcac.types import Bounds, Command, Frame


def fake_seed(black=0.0, white=0.0, n=1000):
    """A seed (25 x 40 codes, linear response) with the given fractions of black (code 0)
    and saturated (code 255) pixels, the rest mid-grey."""
    img = np.full(n, 128, np.uint8)
    nb, nw = int(round(black * n)), int(round(white * n))
    img[:nb] = 0
    img[n - nw:] = 255
    return prepare_seed(img.reshape(25, 40), ResponseCurve.linear(), max_side=None)


def frame(exposure_us=4000.0, gain_db=0.0, level=100, shape=(48, 64)):
    rng = np.random.default_rng(0)
    img = np.clip(level + 40 * rng.standard_normal(shape), 0, 255).astype(np.uint8)
    return Frame(img, exposure_us, gain_db)


# -- ClipGuard -------------------------------------------------------------------------

@pytest.mark.parametrize("black, white, factor", [
    (0.95, 0.0, 4.0),        # black: up by the factor
    (0.0, 0.95, 0.25),       # white beyond clipped_fraction: down by the factor
    (0.0, 0.5, 0.5),         # white beyond white_guard only: halve
    (0.3, 0.3, None),        # neither: optimise
    (0.0, 0.4, None),        # exactly at the guard: optimise
])
def test_clip_guard_steps_the_amount_of_clipped_frames_only(black, white, factor):
    out = ClipGuard().step(fake_seed(black, white))
    if factor is None:
        assert out is None
    else:
        assert out[0] == pytest.approx(factor)
        assert out[1].startswith("fallback:") and ("black" if factor > 1 else "white") in out[1]


def test_clip_guard_options_move_its_thresholds():
    assert ClipGuard(white_guard=0.6).step(fake_seed(0.0, 0.5)) is None
    assert ClipGuard(clipped_factor=2.0).step(fake_seed(0.95, 0.0))[0] == 2.0


# -- HoldRule --------------------------------------------------------------------------

def result(value, values):
    return SimpleNamespace(value=value, values=np.asarray(values, float))


def test_hold_rule_keeps_unless_the_decision_beats_the_margin():
    rule = HoldRule(hysteresis=0.2)
    values = [0.0, 1.0, 0.5]              # spread 1
    assert rule.holds(result(0.65, values), current_value=0.5)        # +0.15 <= 0.2
    assert not rule.holds(result(0.75, values), current_value=0.5)    # +0.25 > 0.2
    assert not HoldRule(hysteresis=0.0).holds(result(0.5, values), 0.5)
    assert not rule.holds(result(0.5, values), float("nan"))         # no baseline
    assert not rule.holds(result(0.5, [0.5]), 0.5)                    # one value: no spread


# -- PredictionMonitor ------------------------------------------------------------------

class FixedRender:
    """A seed whose every render is the same image (a prediction we control)."""

    def __init__(self, image):
        self.image = image

    def render(self, *args, **kwargs):
        return self.image, None


def ramp(offset=0.0):
    return np.clip(np.linspace(0.1, 0.9, 400) + offset, 0, 1).reshape(20, 20)


def moved_to(exposure_us):
    return SimpleNamespace(exposure_us=exposure_us, gain_db=0.0)


def test_monitor_fires_after_refit_after_failures_in_a_row_then_starts_over():
    mon = PredictionMonitor(refit_tol=0.05, refit_after=3)
    mon.remember(FixedRender(ramp()), 1000.0, 0.0)
    rec = StepRecord(0, Command(0, 0))
    assert (not mon.failed(moved_to(2000.0), ramp(0.1), rec)
            and rec.extra["prediction_residual"] > 0.05)
    assert not mon.failed(moved_to(2100.0), ramp(0.1), rec)
    assert mon.failed(moved_to(2200.0), ramp(0.1), rec)
    assert mon.failures == 0                            # counting restarts after firing
    assert not mon.failed(moved_to(2300.0), ramp(0.1), rec)


def test_monitor_checks_a_setting_once():
    """Frames held at one setting add no evidence against the curve: one check each
    (GT holds between events, so it sees many frames at one setting)."""
    mon = PredictionMonitor(refit_tol=0.05, refit_after=2)
    mon.remember(FixedRender(ramp()), 1000.0, 0.0)
    rec = StepRecord(0, Command(0, 0))
    for _ in range(5):
        assert not mon.failed(moved_to(2000.0), ramp(0.1), rec)
    assert mon.failures == 1
    assert mon.failed(moved_to(2100.0), ramp(0.1), rec)


def test_monitor_a_good_prediction_resets_the_count_and_small_changes_are_not_checked():
    mon = PredictionMonitor(refit_tol=0.05, refit_after=2)
    mon.remember(FixedRender(ramp()), 1000.0, 0.0)
    moved = SimpleNamespace(exposure_us=2000.0, gain_db=0.0)
    rec = StepRecord(0, Command(0, 0))
    assert not mon.failed(moved, ramp(0.1), rec)
    assert not mon.failed(moved_to(2100.0), ramp(0.0), rec)   # a good check: count to 0
    assert not mon.failed(moved_to(2200.0), ramp(0.1), rec)
    held = SimpleNamespace(exposure_us=1100.0, gain_db=0.0)    # 0.14 stop: not checked
    rec2 = StepRecord(0, Command(0, 0))
    assert not mon.failed(held, ramp(0.5), rec2) and "prediction_residual" not in rec2.extra
    mon.forget()
    assert not mon.failed(moved, ramp(0.1), rec) and mon.failures == 1
    mon.reset()
    assert mon.failures == 0


def test_monitor_does_not_count_a_failure_the_drifting_light_explains():
    """A ramp of light fails every check in a row: each real frame 1.4x its (right)
    prediction, two frames after its seed. Read off two frames at one setting, a drift of
    ln(1.4) / 2 a frame explains it all and the count stays; a drift the other way, a
    steady light (drift 0) or no such pair (None) leaves the failures counted."""
    mon = PredictionMonitor(refit_tol=0.05, refit_after=2)
    rec = StepRecord(0, Command(0, 0))
    drifting = np.log(1.4) / 2
    pred = np.linspace(0.1, 0.6, 400).reshape(20, 20)
    for i, e in enumerate((2000.0, 4000.0, 8000.0)):
        mon.remember(FixedRender(pred), e / 2, 0.0, index=2 * i)
        assert not mon.failed(moved_to(e), 1.4 * pred, rec, index=2 * i + 2,
                              light_drift=lambda: drifting)
        assert rec.extra["prediction_residual"] > 0.4 and rec.extra["light_residual"] < 1e-6
        assert mon.failures == 0
    for drift, fails in ((-drifting, 1), (0.0, 2)):
        mon.remember(FixedRender(pred), 1000.0, 0.0, index=10 + fails)
        assert mon.failed(moved_to(2000.0), 1.4 * pred, rec, index=12 + fails,
                          light_drift=lambda: drift) == (fails == 2)
    mon.remember(FixedRender(pred), 1000.0, 0.0, index=20)
    assert not mon.failed(moved_to(2000.0), 1.4 * pred, rec, index=22, light_drift=lambda: None)
    assert mon.failures == 1


def test_monitor_counts_a_wrong_curve_in_drifting_light():
    """The drift explains only its share: a linear camera checked with a gamma-2.2 curve
    (residual ~0.55 a check) while the light brightens 8 % a frame (a share of 0.24 over
    a 1-stop step two frames on, itself above refit_tol) still fails every check (0.30
    left) and asks for a recalibration."""
    mon = PredictionMonitor(refit_tol=0.2, refit_after=2)
    rec = StepRecord(0, Command(0, 0))
    seed = np.linspace(0.05, 0.4, 1000).reshape(20, 50)
    pred = seed * 2.0 ** (1 / 2.2)
    drift = -np.log(0.92)
    mon.remember(FixedRender(pred), 1000.0, 0.0, index=0)
    assert not mon.failed(moved_to(2000.0), 2.0 * seed, rec, index=2, light_drift=lambda: drift)
    assert rec.extra["prediction_residual"] > 0.5 and 0.25 < rec.extra["light_residual"] < 0.35
    mon.remember(FixedRender(pred), 1000.0, 0.0, index=2)
    assert mon.failed(moved_to(2000.0), 2.0 * seed, rec, index=4, light_drift=lambda: drift)


def test_held_drift_reads_the_latest_pair_at_one_setting():
    """held_drift: the checked frame with the one before when both are at one setting,
    else the two before it; None across a gap in the frame indices, at different
    settings, or with nothing kept (after reset)."""
    from gcac.control.gt.monitor import held_drift
    from gcac.types import Frame

    def frame(level, exposure_us=1000.0):
        return Frame(np.full((16, 16), level, np.uint8), exposure_us, 0.0)

    a, b, c = frame(100), frame(90), frame(90, 2000.0)
    drift = held_drift(((4, a), (5, b), (6, c)))                # the pair before
    assert drift == pytest.approx(np.log(90 / 100), rel=0.02)
    assert held_drift((None, (5, a), (6, frame(100)))) == pytest.approx(0.0, abs=1e-6)
    assert held_drift(((3, a), (5, b), (6, c))) is None         # a gap: no pair
    assert held_drift(((4, a), (5, c), (6, frame(80)))) is None  # settings differ
    assert held_drift((None, None, (0, a))) is None


def test_monitor_asks_for_the_drift_only_when_a_check_fails():
    mon = PredictionMonitor(refit_tol=0.05, refit_after=2)
    mon.remember(FixedRender(ramp()), 1000.0, 0.0, index=0)

    def never():
        raise AssertionError("drift read for a passing check")

    assert not mon.failed(moved_to(2000.0), ramp(), SimpleNamespace(extra={}), index=2,
                          light_drift=never)


# -- OnlineCalibration ------------------------------------------------------------------

def test_calibration_targets_probe_stops_toward_mid_grey():
    cal, b = OnlineCalibration(), Bounds()
    dark, bright = frame(4000.0, level=30), frame(4000.0, level=220)
    assert cal.probe_stops == 1.0
    assert cal.targets(dark, dark.image, None, b) == (4000.0, 8000.0)
    assert cal.targets(bright, bright.image, None, b) == (4000.0, 2000.0)
    near_top = frame(18000.0, level=30)     # not half a probe up: the other way
    assert cal.targets(near_top, near_top.image, None, b) == (18000.0, 9000.0)
    two = OnlineCalibration(probe_stops=2.0)
    assert two.targets(dark, dark.image, None, b) == (4000.0, 16000.0)
    assert two.targets(near_top, near_top.image, None, b) == (18000.0, 4500.0)
    paper = OnlineCalibration(calibration="bounds")
    assert paper.targets(dark, dark.image, None, b) == (b.exposure_us_min, b.exposure_us_max)


def test_calibration_collects_two_frames_then_fits_and_starts_over():
    cal, b = OnlineCalibration(probe_stops=2.0), Bounds()
    first = frame(4000.0, level=30)
    step = cal.step(first, first.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    assert step.curve is None and step.command == Command(16000.0, 0.0)
    assert "frame 2/2" in step.note
    rng = np.random.default_rng(1)
    second_img = np.clip(first.image.astype(float) * 4 + rng.normal(0, 1, first.image.shape),
                         0, 255).astype(np.uint8)
    second = Frame(second_img, 16000.0, 0.0)
    step = cal.step(second, second.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    assert step.command is None and step.note.startswith("response fitted online")
    assert isinstance(step.curve, ResponseCurve)
    again = cal.step(first, first.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    assert again.curve is None and "frame 2/2" in again.note     # a fresh calibration


def test_a_probe_stopped_short_is_taken_when_it_is_a_quarter_stop_up():
    """``far_enough``: the frame on the way to a brightening probe stands for it once it is
    >= 0.25 stop above the first frame; not before, and never for a darkening probe."""
    rng = np.random.default_rng(2)

    def brighter(f, t):
        img = np.clip(f.image.astype(float) * t / f.exposure_us
                      + rng.normal(0, 1, f.image.shape), 0, 255).astype(np.uint8)
        return Frame(img, t, 0.0)
    b = Bounds()
    cal = OnlineCalibration()
    first = frame(4000.0, level=30)
    assert cal.step(first, first.image, None, bounds=b, gain_db=0.0,
                    settle_frames=1).command == Command(8000.0, 0.0)
    early = brighter(first, 4000.0 * 2 ** 0.2)              # < 0.25 stop: not yet
    step = cal.step(early, early.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                    approaching=True, far_enough=True)
    assert step.curve is None and step.command == Command(8000.0, 0.0)
    there = brighter(first, 4000.0 * 2 ** 0.3)
    step = cal.step(there, there.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                    approaching=True, far_enough=True)
    assert step.command is None and isinstance(step.curve, ResponseCurve)
    assert "probe stopped short at 4925 us" in step.note
    x = np.linspace(0.1, 0.9, 9)        # the frames are linear: the fit says so
    np.testing.assert_allclose(step.curve.f(x), x, atol=0.08)
    down = OnlineCalibration()
    bright = frame(4000.0, level=220)                        # probes down to 2000 us
    assert down.step(bright, bright.image, None, bounds=b, gain_db=0.0,
                     settle_frames=1).command == Command(2000.0, 0.0)
    on_way = brighter(bright, 4000.0 * 2 ** -0.5)
    step = down.step(on_way, on_way.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                     approaching=True, far_enough=True)
    assert step.curve is None                                 # darkening: not stopped
    wrong_way = brighter(bright, 4000.0 * 2 ** 0.5)
    step = down.step(wrong_way, wrong_way.image, None, bounds=b, gain_db=0.0,
                     settle_frames=1, approaching=True, far_enough=True)
    assert step.curve is None                                 # nor by a brighter frame
    off = OnlineCalibration()
    off.step(first, first.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    assert off.step(there, there.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                    approaching=True).curve is None            # not far_enough: on


def test_calibration_gives_up_when_the_camera_ignores_it():
    cal, b = OnlineCalibration(), Bounds()
    f = frame(4000.0, level=30)
    cal.step(f, f.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    steps = [cal.step(f, f.image, None, bounds=b, gain_db=0.0, settle_frames=1)
             for _ in range(6)]
    assert all(s.curve is None for s in steps[:5])
    assert steps[5].curve is not None and "did not apply" in steps[5].note


def test_calibration_accepts_only_models_it_can_fit_without_a_basis():
    assert ONLINE_MODELS == ("gamma", "gamma_black")
    for bad in ("emor", "emor2", "nope"):
        with pytest.raises(ValueError, match="online_model"):
            OnlineCalibration(online_model=bad)


# -- search spaces ----------------------------------------------------------------------

def test_box_and_line_candidates_mapping_and_projection():
    b = Bounds(1000, 20000, 0, 12)
    box, line = ExposureGainBox(b), GainLine(b, gain_db=6.0)
    assert box.candidates.shape == (39 * 13, 2)
    assert line.candidates.shape == (39, 2) and np.all(line.candidates[:, 1] == 0.5)
    assert line.project((0.3, 1.0)) == (0.3, 0.5) and box.project((0.3, 1.0)) == (0.3, 1.0)
    f = Frame(np.zeros((4, 4), np.uint8), 20000.0, 12.0)
    assert box.current(f) == (1.0, 1.0) and line.current(f) == (1.0, 0.5)
    assert line.settings(1.0, 0.5) == (20000.0, 6.0)
    assert line.calibration_gain_db(f) == 6.0 and box.calibration_gain_db(f) == 12.0


def test_box_spends_a_larger_amount_on_gain_the_line_only_on_exposure():
    b = Bounds(1000, 20000, 0, 12)
    f = Frame(np.zeros((4, 4), np.uint8), 10000.0, 0.0)
    up = ExposureGainBox(b).scale_amount(f, 4.0)
    assert up.exposure_us == 20000.0 and up.gain_db == pytest.approx(20 * math.log10(2), abs=0.01)
    assert GainLine(b).scale_amount(f, 4.0) == Command(20000.0, 0.0)   # clipped to the box


# -- RenderedMetric ---------------------------------------------------------------------

def test_rendered_metric_is_the_registered_prepared_metric_of_the_render():
    f = frame(4000.0, level=100, shape=(120, 160))
    seed = prepare_seed(f.image, ResponseCurve.linear(), max_side=160)
    img, mask = seed.render(8000.0, 6.0, seed_exposure_us=4000.0, seed_gain_db=0.0)
    timers = {"synthesis": 0.0, "metric": 0.0}
    newg = RenderedMetric("newg").scorer(seed, 4000.0, 0.0, timers)(8000.0, 6.0)
    assert newg == newg_prepared(img, predict_snr_db(6.0, level=0.18), saturated=mask)
    # the one-call LUT path (numba) renders inside the metric's kernel: its time is metric
    from gcac._accel import kernels
    fused = kernels("gcac.metrics._lut_numba") is not None
    assert timers["metric"] > 0 and (timers["synthesis"] == 0) == fused
    ewg = RenderedMetric("ewg").scorer(seed, 4000.0, 0.0, timers)(8000.0, 6.0)
    assert ewg == ewg_prepared(img, saturated=mask)
    with pytest.raises(ValueError, match="metric"):
        RenderedMetric("mean_intensity")      # registered, but no prepared fast path


def test_t_clipped_frame_step_at_the_box_edge_is_not_a_decision_outside_it():
    """T's black-frame fallback at the longest exposure stays in the box, as GT's does."""
    from gcac import Bounds, control
    from gcac.types import Frame
    import numpy as np
    b = Bounds(1_000, 20_000, 0, 12)
    for name in ("T", "GT"):
        ctl = control.get(name, bounds=b, curve=__import__("gcac").response.ResponseCurve.linear())
        black = np.zeros((48, 64), np.uint8)
        ctl.step(Frame(black, 20_000.0, 0.0, 0))
        rec = ctl.last_record
        assert "fallback" in rec.note and not rec.clipped, (name, rec.note)


@pytest.mark.parametrize("dtype, bits, codes", [
    (np.uint8, None, (252, 253, 254)),
    (np.uint16, 12, (4061, 4062, 4063)),
    (np.uint16, None, (65020, 65021, 65022)),
    (np.float32, None, (0.99194, 0.99207, 0.9922)),     # around 12-bit code 4062.5
])
def test_white_fraction_counts_what_the_guard_counts(dtype, bits, codes):
    """The probe's stop (white_fraction, no response curve yet) and the guard (the seed's
    saturated code) count the same pixels, at the saturation boundary of every format."""
    from gcac.control.gt.guards import _fractions, white_fraction
    from gcac.response import ResponseCurve
    from gcac.synthesis import prepare_seed
    rng = np.random.default_rng(3)
    image = np.asarray(rng.choice(np.asarray(codes, dtype=dtype), size=(30, 40)))
    for max_side in (None, 16):
        seed = prepare_seed(image, ResponseCurve.linear(), bits=bits, max_side=max_side)
        assert white_fraction(image, bits, max_side) == pytest.approx(_fractions(seed)[1])
    assert 0 < white_fraction(image, bits, None) < 1


def test_a_short_probe_is_measured_in_exposure_amount_not_exposure_time():
    """The first frame at 6 dB, the probe commanded at the calibration gain (0 dB): a
    frame at 1.3x the exposure but 0 dB is 0.62 stop *darker* in amount, not a probe."""
    rng = np.random.default_rng(4)
    b = Bounds()
    cal = OnlineCalibration()
    first = Frame(np.clip(30 + 40 * rng.standard_normal((48, 64)), 0, 255).astype(np.uint8),
                  4000.0, 6.0)
    assert cal.step(first, first.image, None, bounds=b, gain_db=0.0,
                    settle_frames=1).command == Command(8000.0, 0.0)
    darker = Frame(first.image, 5200.0, 0.0)
    step = cal.step(darker, darker.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                    approaching=True, far_enough=True)
    assert step.curve is None                          # exposure up, amount down: wait


def test_a_probe_on_target_is_not_reported_short():
    rng = np.random.default_rng(5)
    b = Bounds()
    cal = OnlineCalibration()
    first = frame(4000.0, level=30)
    cal.step(first, first.image, None, bounds=b, gain_db=0.0, settle_frames=1)
    img = np.clip(first.image.astype(float) * 2 + rng.normal(0, 1, first.image.shape),
                  0, 255).astype(np.uint8)
    there = Frame(img, 8000.0, 0.0)
    step = cal.step(there, there.image, None, bounds=b, gain_db=0.0, settle_frames=1,
                    approaching=True, far_enough=True)
    assert step.curve is not None and "short" not in step.note
