"""GT and T on the simulated camera: calibration, decisions, fallbacks, bounds."""
import math

import numpy as np
import pytest

from gcac import control
from gcac.cameras.simulated import SimulatedCamera
from gcac.control.gt import GTController, quantile_residual
from gcac.control.t import TController
from gcac.evaluate.loop import run_loop
from gcac.response import ResponseCurve
from gcac.types import Bounds, Command, Frame


def camera(scene="static", **kw):
    kw.setdefault("seed", 0)
    kw.setdefault("width", 320)
    kw.setdefault("height", 240)
    return SimulatedCamera(scene, **kw)


def test_online_calibration_recovers_the_camera_response():
    for gamma in (1.0, 2.2):
        cam = camera(response=None if gamma == 1.0 else ResponseCurve.gamma(gamma),
                     initial=Command(4000, 0))
        gt = GTController(settle_frames=1)
        run_loop(cam, gt, 40)       # the probe is approached in rate-limited steps
        assert gt.curve is not None
        x = np.linspace(0.05, 0.9, 20)
        np.testing.assert_allclose(gt.curve.f(x), x ** (1 / gamma), atol=0.05)


def test_gt_uses_the_calibration_it_is_given_and_decides_in_budget():
    cam = camera(initial=Command(1000, 0))
    gt = GTController(curve=ResponseCurve.linear(), settle_frames=0, n_max=15)
    frame = cam.grab()
    cmd = gt.step(frame)
    rec = gt.last_record
    assert rec.decided and 1 <= rec.evaluations <= 15
    assert gt.bounds.contains(cmd)
    assert rec.synthesis_ms > 0 and rec.metric_ms > 0 and rec.total_ms >= rec.metric_ms


def test_t_holds_its_gain():
    cam = camera(initial=Command(2000, 6))
    t = TController(curve=ResponseCurve.linear(), gain_db=3.0, settle_frames=0)
    trace = run_loop(cam, t, 12)
    assert all(r.command_gain_db == 3.0 for r in trace.rows)


@pytest.mark.parametrize("name", ["GT", "T", "AE", "shim2014", "zhang2017", "fixed"])
def test_every_controller_survives_bad_frames_in_bounds(name):
    bounds = Bounds(1000, 20000, 0, 12)
    opts = {"bounds": bounds, "settle_frames": 0}
    if name in ("GT", "T", "zhang2017"):
        opts["curve"] = ResponseCurve.linear()
    ctrl = control.get(name, **opts)
    rng = np.random.default_rng(1)
    frames = [
        Frame(np.zeros((120, 160), np.uint8), 5000, 0),                     # all black
        Frame(np.full((120, 160), 255, np.uint8), 5000, 0),                 # all white
        Frame(np.full((120, 160), np.nan, np.float32), 5000, 0),            # driver fault
        Frame(np.full((120, 160), 0.5, np.float32), 5000, 0),               # constant
        Frame((rng.random((120, 160)) * 4095).astype(np.uint16), 5000, 0, bits=12),
        Frame(np.zeros((1, 1), np.uint8), 5000, 0),                         # 1x1
        Frame(np.zeros((120, 160), np.uint8), float("inf"), 0),
        Frame(np.zeros((120, 160), np.uint8), 5000, float("nan")),
        Frame((rng.random((120, 160, 3)) * 255).astype(np.uint8), 1e9, 99),  # outside the box
    ]
    held = 0
    for f in frames * 2:
        cmd = ctrl.step(f)
        rec = ctrl.last_record
        assert bounds.contains(cmd), (name, f.image.dtype, cmd)
        assert math.isfinite(cmd.exposure_us) and math.isfinite(cmd.gain_db)
        # the clip and the catch in ControllerBase make the two lines above hold whatever
        # the decision did; the record says what they hid
        assert not rec.failed, (name, rec.note)
        inside = (math.isfinite(f.exposure_us) and math.isfinite(f.gain_db)
                  and bounds.contains(Command(f.exposure_us, f.gain_db)))
        assert not (rec.clipped and inside), (name, f.image.shape, cmd, rec.note)
        held += rec.note.startswith("bad frame")
    assert held == 6, name      # NaN image, inf exposure, NaN gain (x2); the rest decided


def test_gt_steps_out_of_a_black_frame():
    gt = GTController(curve=ResponseCurve.linear(), settle_frames=0)
    cmd = gt.step(Frame(np.zeros((120, 160), np.uint8), 2000, 0))
    assert cmd.exposure_us == pytest.approx(8000)
    assert gt.last_record.note.startswith("fallback")
    cmd = gt.step(Frame(np.full((120, 160), 255, np.uint8), 8000, 0))
    assert cmd.exposure_us == pytest.approx(2000)


def test_quantile_residual_small_for_the_right_curve_large_for_a_wrong_one():
    rng = np.random.default_rng(0)
    x = rng.random((120, 160)).astype(np.float32) * 0.4
    right = ResponseCurve.gamma(2.2)
    seed_img = right.f(x)
    brighter = right.f(2.0 * x)                     # the real frame, one stop up
    from gcac.synthesis import prepare_seed
    s_right = prepare_seed(seed_img, right, max_side=None)
    s_wrong = prepare_seed(seed_img, ResponseCurve.linear(), max_side=None)
    pr, _ = s_right.render(2000, 0, seed_exposure_us=1000, seed_gain_db=0)
    pw, _ = s_wrong.render(2000, 0, seed_exposure_us=1000, seed_gain_db=0)
    k = math.log(2.0)
    assert quantile_residual(pr, brighter, log_k=k) < 0.01
    # the exponent error: linear (1) where the camera has 1 / 2.2
    assert quantile_residual(pw, brighter, log_k=k) == pytest.approx(1 - 1 / 2.2, abs=0.02)
    # a frame 80 % saturated still gives a check (the fit's minimum: 8 of 256 levels)
    x_bright = np.where(rng.random(x.shape) < 0.8, 1.0, x).astype(np.float32)
    pw_b, _ = prepare_seed(right.f(x_bright), ResponseCurve.linear(), max_side=None).render(
        2000, 0, seed_exposure_us=1000, seed_gain_db=0)
    assert quantile_residual(pw_b, right.f(np.minimum(2 * x_bright, 1)), log_k=k) > 0.4


def test_gt_option_errors():
    with pytest.raises(ValueError):
        GTController(metric="nope")
    with pytest.raises(ValueError):
        GTController(n_max=0)
    with pytest.raises(ValueError):
        GTController(snr="loud")
    with pytest.raises(ValueError):
        GTController(calibration="sometimes")


class _ToneChange:
    """A camera whose response changes (a driver switching its gamma LUT) at frame ``at``,
    and which dithers the exposure it applies (x1.6 on every other command) so that
    consecutive decisions see different settings (a held setting predicts itself and
    says nothing about the curve). Frames carry the settings actually applied."""

    def __init__(self, cam, at, gamma):
        self.cam, self.at, self.n, self.sets = cam, at, 0, 0
        self.lut = (255 * (np.arange(256) / 255.0) ** (1 / gamma) + 0.5).astype(np.uint8)

    @property
    def bounds(self):
        return self.cam.bounds

    def set(self, cmd):
        self.sets += 1
        if self.sets % 4 >= 2 and not getattr(self, "calibrating", False):
            cmd = Command(cmd.exposure_us * 1.6, cmd.gain_db)
        return self.cam.set(cmd)

    def grab(self):
        f = self.cam.grab()
        self.n += 1
        if self.n > self.at:
            f = Frame(self.lut[f.image], f.exposure_us, f.gain_db, f.stamp_ns, f.bits, f.meta)
        return f

    def close(self):
        self.cam.close()


def test_gt_refits_the_response_when_it_stops_predicting_frames():
    cam = _ToneChange(camera("static", initial=Command(3000, 0)), at=40, gamma=2.2)
    # the shipped defaults (this test ran white_guard=0.9, hysteresis=0.05 before: with the
    # defaults GT never refitted, curve error 0.28, because the checks it could run were on
    # mostly saturated frames, where an absolute residual over 32 quantiles saw nothing)
    gt = GTController(settle_frames=1)
    residuals = []

    def on_frame(row):
        cam.calibrating = gt.curve is None      # its steps towards the probe included
        if "prediction_residual" in gt.last_record.extra:
            residuals.append((row.frame, gt.last_record.extra["prediction_residual"]))
    trace = run_loop(cam, gt, 110, on_frame=on_frame)
    notes = [r.note for r in trace.rows]
    assert any(n.startswith("response fitted online") for n in notes[:40])
    before = [r for f, r in residuals if f < 40 and r is not None]
    assert before and max(before) < gt.refit_tol, residuals     # no false alarm
    refit = [i for i, n in enumerate(notes) if n.startswith("response stopped predicting")]
    assert refit and 40 < refit[0] < 90, (notes, residuals)
    x = np.linspace(0.05, 0.9, 20)
    np.testing.assert_allclose(gt.curve.f(x), x ** (1 / 2.2), atol=0.08)


def test_calibration_targets_are_what_a_stepped_camera_applies():
    """On a camera with 100-us steps the calibration frames must match the targets."""
    b = Bounds(100, 20000, 0, 12, exposure_us_step=100)
    cam = camera(bounds=Bounds(100, 20000, 0, 24, exposure_us_step=100), initial=Command(1000, 0))
    gt = GTController(bounds=b, settle_frames=1)
    trace = run_loop(cam, gt, 40)
    notes = [r.note for r in trace.rows]
    assert any(n.startswith("response fitted online") for n in notes), notes


def test_a_failed_online_fit_never_locks_the_controller(monkeypatch):
    import gcac.response
    monkeypatch.setattr(gcac.response, "fit_online",
                        lambda *a, **k: (_ for _ in ()).throw(RuntimeError("solver")))
    cam = camera(initial=Command(3000, 0))
    gt = GTController(settle_frames=1)
    # the probe is reached in rate-limited steps; after the fallback decision a re-decision
    # comes on an event or after max_interval (30) decision frames at the latest
    trace = run_loop(cam, gt, 100)
    notes = [r.note for r in trace.rows]
    failed_at = next(i for i, n in enumerate(notes) if "online response fit failed" in n)
    after = trace.rows[failed_at + 1:]
    # it goes on: deciding, or keeping a decision for want of an event, never waiting
    assert len(after) >= 8 and not any(r.note.startswith("calibrating") for r in after)
    assert any(r.decided for r in after)
    assert not any("IndexError" in n for n in notes)


def test_run_loop_survives_frames_the_controller_holds():
    class Broken:
        bounds = Bounds()

        def __init__(self):
            self.n = 0

        def set(self, cmd):
            return cmd

        def grab(self):
            self.n += 1
            if self.n % 2:
                return Frame(None, None, None, None)
            return Frame(np.full((48, 64), 100, np.uint8), 5000.0, 0.0, self.n)

        def close(self):
            pass

    trace = run_loop(Broken(), GTController(curve=ResponseCurve.linear(), settle_frames=0), 6)
    assert len(trace.rows) == 6 and trace.out_of_bounds == 0
    assert trace.rows[0].note.startswith("bad frame")
