"""GT's stabilising pieces: the light-change measure, the rate limit, the event trigger,
the motion blur of a candidate, the rate-limited calibration probe, the paper preset, and
GT with them on a camera (the start-up calibration keeps the tracker's tracks)."""
import math

import cv2
import numpy as np
import pytest

from gcac import control
from gcac.control.gt.blur import MotionBlur, line_kernel
from gcac.control.gt.light_change import light_change_stops
from gcac.control.gt.rate_limit import RateLimit, amount_step_stops
from gcac.control.gt.trigger import ChangeTrigger
from gcac.response import ResponseCurve
from gcac.synthesis import prepare_seed
from gcac.types import Command, Frame

RNG = np.random.default_rng(3)
TEXTURE = cv2.GaussianBlur(RNG.uniform(0, 1, (120, 160)).astype(np.float32), (0, 0), 2)
TEXTURE = (TEXTURE - TEXTURE.min()) / np.ptp(TEXTURE)


def seed_at(light, amount=1.0, gamma=2.2, shift=(0, 0)):
    """A gamma camera's seed of TEXTURE under ``light`` x ``amount`` (linear), shifted."""
    lin = np.clip(np.roll(TEXTURE, shift, axis=(0, 1)) * 0.8 * light * amount, 0, 1)
    codes = np.rint(255 * lin ** (1 / gamma)).astype(np.uint8)
    return prepare_seed(codes, ResponseCurve.gamma(gamma), max_side=None)


def frame(exposure_us, gain_db=0.0, stamp_ns=0, meta=None, image=None):
    img = np.zeros((24, 32), np.uint8) if image is None else image
    return Frame(img, exposure_us, gain_db, stamp_ns=stamp_ns, meta=meta or {})


# -- light_change_stops -----------------------------------------------------------------

@pytest.mark.parametrize("light, amount", [(0.5, 1.0), (0.5, 2.0), (1.0, 0.5), (0.7, 1.3)])
def test_light_change_is_the_light_not_the_exposure(light, amount):
    ref = seed_at(1.0)
    seen = seed_at(light, amount)
    got = light_change_stops(ref, 1000.0, seen, 1000.0 * amount)
    assert got == pytest.approx(math.log2(light), abs=0.06)


@pytest.mark.parametrize("bits, n", [(8, 11), (8, 19200), (12, 5000), (16, 777)])
def test_light_change_quantiles_are_numpys_nearest(bits, n):
    """The histogram shortcut reads the same codes as np.quantile(method="nearest")."""
    from gcac.control.gt.light_change import LEVELS, _quantile_codes
    rng = np.random.default_rng(bits + n)
    codes = np.clip(rng.normal(0.3, 0.2, n) * 2 ** bits, 0, 2 ** bits - 1)
    codes = codes.astype(np.uint8 if bits == 8 else np.uint16).reshape(1, -1)
    want = np.quantile(codes, LEVELS, method="nearest").astype(np.int64)
    from gcac.synthesis import Seed
    got = _quantile_codes(Seed(codes, bits, ResponseCurve.linear(), 2 ** bits - 1))
    np.testing.assert_array_equal(got, want)


def test_light_change_is_numpys_median_of_the_levels_and_the_histogram_bincounts():
    """The shortcuts of the per-frame light check (OpenCV's 8-bit histogram, the median
    of a list) give the numbers of np.bincount and np.median, odd and even level counts."""
    import math as _math

    from gcac.control.gt.light_change import _quantile_codes, _usable, light_change_stops
    from gcac.synthesis import prepare_seed
    rng = np.random.default_rng(17)
    curve = ResponseCurve.gamma(2.2)
    counts = set()
    for i in range(40):
        a = np.clip(rng.normal(120, 50 + i, (60, 80)), 0, 255).astype(np.uint8)
        b = np.clip(a * rng.uniform(0.3, 1.5) + rng.normal(0, 3, a.shape), 0, 255)
        sa, sb = prepare_seed(a, curve), prepare_seed(b.astype(np.uint8), curve)
        for s in (sa, sb):
            np.testing.assert_array_equal(
                s.cumulative, np.cumsum(np.bincount(s.codes.ravel(), minlength=256)))
        q0, q1 = _quantile_codes(sa), _quantile_codes(sb)
        ok = _usable(sa, q0) & _usable(sb, q1)
        l0, l1 = sa.inverse_table[q0[ok]], sb.inverse_table[q1[ok]]
        good = (l0 > 0) & (l1 > 0)
        got = light_change_stops(sa, 4000.0, sb, 3000.0)
        if int(ok.sum()) < 5 or int(good.sum()) < 5:
            assert got is None
            continue
        counts.add(int(good.sum()) % 2)
        want = float(np.median(np.log2(l1[good] / l0[good]))) - _math.log2(3000.0 / 4000.0)
        assert got == want
    assert counts == {0, 1}


def test_light_change_ignores_small_motion_and_is_unknown_on_clipped_frames():
    ref = seed_at(1.0)
    moved = seed_at(1.0, shift=(3, 5))
    assert abs(light_change_stops(ref, 1000.0, moved, 1000.0)) < 0.03
    white = seed_at(40.0)                            # almost every pixel saturated
    assert light_change_stops(ref, 1000.0, white, 1000.0) is None
    with pytest.raises(ValueError, match="amounts"):
        light_change_stops(ref, 0.0, moved, 1000.0)


# -- RateLimit --------------------------------------------------------------------------

def test_rate_limit_reaches_the_goal_in_steps_of_at_most_the_limit():
    rate = RateLimit(max_stops_per_step=0.1)
    goal = Command(8000.0, 6.0)                       # 3 + 1 stops above the frame
    here = frame(1000.0)
    steps, command = [], rate.limit(here, goal)
    prev = (here.exposure_us, here.gain_db)
    while True:
        steps.append(amount_step_stops(*prev, command))
        prev = (command.exposure_us, command.gain_db)
        if not rate.pending:
            break
        command = rate.step(frame(*prev))
    assert command == goal and not rate.pending
    assert max(abs(s) for s in steps) <= 0.1 + 1e-9
    assert sum(steps) == pytest.approx(math.log2(8.0) + 6 / 20 * math.log2(10))
    # ... log-linearly: the gain moves in proportion with the exposure
    assert len(steps) == math.ceil(sum(steps) / 0.1 - 1e-9)


def test_rate_limit_steps_on_from_its_last_step_when_the_camera_lags():
    rate = RateLimit(max_stops_per_step=0.25)
    stale = frame(1000.0)                               # the camera applies a frame late
    first = rate.limit(stale, Command(4000.0, 0.0))
    second = rate.step(stale)
    assert second.exposure_us == pytest.approx(first.exposure_us * 2 ** 0.25)


def test_rate_limit_lets_a_large_light_compensation_through_and_not_a_small_one():
    rate = RateLimit(max_stops_per_step=0.1, jump_stops=0.5)
    goal = Command(8000.0, 0.0)
    assert rate.limit(frame(1000.0), goal, allowance_stops=3.0) == goal     # light fell 3
    limited = RateLimit(max_stops_per_step=0.1, jump_stops=0.5).limit(
        frame(1000.0), goal, allowance_stops=0.3)                            # a ramp
    assert amount_step_stops(1000.0, 0.0, limited) == pytest.approx(0.1)
    against = RateLimit(max_stops_per_step=0.1, jump_stops=0.5).limit(
        frame(1000.0), goal, allowance_stops=-3.0)                           # wrong way
    assert amount_step_stops(1000.0, 0.0, against) == pytest.approx(0.1)
    assert RateLimit(max_stops_per_step=None).limit(frame(1000.0), goal) == goal


def test_rate_limit_does_not_limit_a_trade_at_equal_brightness():
    rate = RateLimit(max_stops_per_step=0.1)
    trade = Command(2000.0, -20 * math.log10(2))        # same amount, less gain... in dB
    assert rate.limit(frame(1000.0, 0.0), trade) == trade


# -- ChangeTrigger ----------------------------------------------------------------------

def test_trigger_keeps_the_decision_until_the_light_moves():
    trig = ChangeTrigger(light_tol_stops=0.25, max_interval=100)
    ref = seed_at(1.0)
    assert trig.due(frame(1000.0), ref, lambda: 0.0) == "optimise"      # nothing known
    trig.remember(ref, 1000.0, 0.0, Command(2000.0, 0.0), spread=1.0)
    # the controller's own step (the frame at twice the amount) is not an event
    assert trig.due(frame(2000.0), seed_at(1.0, 2.0), lambda: 0.0) is None
    reason = trig.due(frame(2000.0), seed_at(0.6, 2.0), lambda: 0.0)
    assert reason is not None and "light changed" in reason
    assert trig.light_stops == pytest.approx(math.log2(0.6), abs=0.06)


def test_trigger_fires_on_a_metric_fall_at_the_decided_settings_and_on_the_interval():
    trig = ChangeTrigger(metric_tol=0.5, max_interval=5)
    ref = seed_at(1.0)
    trig.remember(ref, 1000.0, 0.0, Command(1000.0, 0.0), spread=2.0)
    values = iter([10.0, 9.5, 8.5])
    assert trig.due(frame(1000.0), ref, lambda: next(values)) is None    # the baseline
    assert trig.due(frame(1000.0), ref, lambda: next(values)) is None    # -0.5 < 1
    assert "metric fell" in trig.due(frame(1000.0), ref, lambda: next(values))
    trig.remember(ref, 1000.0, 0.0, Command(3000.0, 0.0), spread=2.0)   # not there yet
    out = [trig.due(frame(1000.0), ref, lambda: 0.0) for _ in range(5)]
    assert out[:4] == [None] * 4 and "frames since" in out[4]
    always = ChangeTrigger(reoptimize="always")
    always.remember(ref, 1000.0, 0.0, Command(1000.0, 0.0), spread=1.0)
    assert always.due(frame(1000.0), ref, lambda: 0.0) == "optimise"


# -- MotionBlur -------------------------------------------------------------------------

def test_line_kernel_is_normalised_and_along_its_angle():
    k = line_kernel(6.0, 0.0)
    assert k.sum() == pytest.approx(1.0, abs=1e-5)
    assert k.shape[0] % 2 == 1
    rows = k.sum(axis=1)
    assert rows.max() > 0.8                       # horizontal: one row carries it
    v = line_kernel(6.0, math.pi / 2)
    assert v.sum(axis=0).max() > 0.8


def test_motion_rate_from_consecutive_frames_and_from_an_imu():
    blur = MotionBlur()
    a = seed_at(1.0)
    b = seed_at(1.0, shift=(0, 4))                 # 4 px to the right in 1/30 s
    blur.update(frame(1000.0, stamp_ns=0), a, full_width=160)
    assert blur.rate_px_s == 0.0
    blur.update(frame(1000.0, stamp_ns=int(1e9 / 30)), b, full_width=160)
    assert blur.rate_px_s == pytest.approx(120.0, rel=0.1)
    assert abs(math.cos(blur.angle_rad)) > 0.95
    assert blur.length_px(10000.0) == pytest.approx(1.2, rel=0.1)
    imu = MotionBlur()
    imu.update(frame(1000.0, meta={"angular_rate_rad_s": (0.0, 1.0, 0.0), "focal_px": 300.0}),
               a, full_width=320)                 # yaw 1 rad/s: 300 px/s, half in the seed
    assert imu.rate_px_s == pytest.approx(150.0 * a.shape[1] / 160, rel=1e-6)
    off = MotionBlur(enabled=False)
    off.update(frame(1000.0, stamp_ns=0), a, full_width=160)
    assert off.apply(a.image, 20000.0) is a.image


def test_a_longer_exposure_blurs_the_render_more():
    blur = MotionBlur()
    blur.rate_px_s, blur.angle_rad = 400.0, 0.0
    img = seed_at(1.0).image
    short, long_ = blur.apply(img, 1000.0), blur.apply(img, 20000.0)
    assert short is img                                   # 0.4 px: below min_px
    grad = lambda x: float(np.mean(np.abs(np.diff(x, axis=1))))  # noqa: E731
    assert grad(long_) < 0.7 * grad(img)


def test_gt_trades_exposure_for_gain_when_the_camera_moves_fast():
    """The same frame, the same curve: told by the IMU that the image moves at 600 px/s
    (a 20 ms exposure smears 12 px), GT picks a shorter exposure and more gain than when
    still (the blur of a long exposure costs NEWG its gradients)."""
    rng = np.random.default_rng(3)
    tex = sum(cv2.resize(rng.uniform(0, 1, (120 // s, 160 // s)).astype(np.float32),
                         (160, 120), interpolation=cv2.INTER_NEAREST) for s in (1, 2, 4, 8))
    tex = (tex - tex.min()) / np.ptp(tex)
    img = np.rint(255 * (0.35 * tex) ** (1 / 2.2)).astype(np.uint8)
    picks = {}
    for rate in (0.0, 600.0):
        gt = control.get("GT", curve=ResponseCurve.gamma(2.2), settle_frames=0,
                         max_stops_per_step=None, hysteresis=0.0)
        meta = {"angular_rate_rad_s": rate / 160.0, "focal_px": 160.0}
        picks[rate] = gt.step(Frame(img, 4000.0, 0.0, meta=meta))
    still, moving = picks[0.0], picks[600.0]
    assert moving.exposure_us < 0.5 * still.exposure_us, picks
    assert moving.gain_db > still.gain_db + 3, picks
    off = control.get("GT", curve=ResponseCurve.gamma(2.2), settle_frames=0,
                      max_stops_per_step=None, hysteresis=0.0, motion_blur=False)
    assert off.step(Frame(img, 4000.0, 0.0, meta={"angular_rate_rad_s": 600.0 / 160.0,
                                                   "focal_px": 160.0})) == still


# -- the calibration probe, the preset, GT on a camera ----------------------------------

def test_paper_preset_is_the_published_controller():
    paper = control.get("GT", preset="paper")
    assert paper.reoptimize == "always" and paper.max_stops_per_step is None
    assert (paper.saturation_cap, paper.black_cap, paper.hysteresis) == (None, None, 0.0)
    assert paper.calibration == "bounds" and paper.anchors == ()
    assert type(paper.acquisition).__name__ == "MaxVariance" and not paper.motion_blur
    assert control.get("GT", preset="paper", hysteresis=0.1).hysteresis == 0.1
    gt = control.get("GT")
    assert gt.reoptimize == "event" and gt.max_stops_per_step == 0.05 and gt.motion_blur
    with pytest.raises(ValueError, match="preset"):
        control.get("GT", preset="fast")
    with pytest.raises(ValueError, match="preset"):
        control.get("AE", preset="paper")


def test_light_preset_decides_on_an_80px_seed_in_10_evaluations(monkeypatch):
    """The slow-CPU preset: GT's rules, a smaller seed and budget (what a decision renders
    and how often)."""
    from gcac import synthesis
    from gcac.cameras.simulated import SimulatedCamera
    light = control.get("GT", preset="light", curve=ResponseCurve.linear(), var_tol=0.0,
                        settle_frames=0)
    default = control.get("GT", curve=ResponseCurve.linear(), var_tol=0.0, settle_frames=0)
    assert (light.synth_max_side, light.n_max) == (80, 10)
    assert (default.synth_max_side, default.n_max) == (160, 15)
    for rule in ("reoptimize", "max_stops_per_step", "anchors", "motion_blur", "hysteresis",
                 "saturation_cap", "black_cap", "black_lift", "cap_probe", "calibration",
                 "unknown_pixels", "white_guard"):
        assert getattr(light, rule) == getattr(default, rule), rule
    assert type(light.acquisition) is type(default.acquisition)
    assert control.get("GT", preset="light", n_max=15).n_max == 15     # options override
    with SimulatedCamera("office", seed=0) as cam:
        frame = cam.grab()
    control.get("GT", curve=ResponseCurve.linear()).step(frame)   # kernels warmed (their
    #                                                              own tiny seeds) first
    shapes = []
    real = synthesis.prepare_seed

    def recorded(*args, **kwargs):
        seed = real(*args, **kwargs)
        shapes.append(seed.shape)
        return seed
    monkeypatch.setattr(synthesis, "prepare_seed", recorded)
    for ctrl, side, n in ((light, (60, 80), 10), (default, (120, 160), 15)):
        shapes.clear()
        ctrl.step(frame)
        assert ctrl.last_record.decided and ctrl.last_record.evaluations == n
        assert shapes and set(shapes) == {side}


def _klt_deaths(controller, frames=30):
    from gcac.evaluate.bench import run_controller
    from gcac.evaluate.tracking import KLTTracker
    _, shot = run_controller("tunnel", controller["name"], frames=frames, width=320,
                             height=240, seed=0, score=False, keep_frames=True,
                             options=controller["options"])
    klt, deaths = KLTTracker(), 0
    for f in shot:
        before = len(klt._finished)
        klt.update(f.image, bits=f.bits)
        deaths += len(klt._finished) - before
    return deaths, shot


def test_gt_start_up_costs_the_tracker_two_steps_at_most():
    """Start-up is over in the first frames: the 1-stop calibration probe and the first
    decision apply at once (nothing to keep at a start), then every step is at the rate.
    The paper's probe (2 stops each way, no rate limit) kills every KLT track about three
    times over (~470 deaths); the start-up here about once."""
    deaths, shot = _klt_deaths({"name": "GT", "options": {}})
    old, _ = _klt_deaths({"name": "GT", "options": {"max_stops_per_step": None,
                                                    "probe_stops": 2.0}})
    assert old > 300                       # the old probe: every track dies at least once
    assert deaths < 0.5 * old, (deaths, old)
    stops = np.log2([f.exposure_us * 10 ** (f.gain_db / 20) for f in shot])
    steps = np.abs(np.diff(stops))
    big = np.flatnonzero(steps > 0.05 + 0.02)
    assert 1 <= len(big) <= 2 and big.max() <= 5, steps     # the probe and the first decision
    assert abs(steps[big[0]] - 1.0) < 0.05                   # the probe: probe_stops at once


def test_calibration_waits_for_a_rate_limited_approach():
    """The probe is 1 stop away and the steps 0.05: the calibration must not give up
    while the exposure is closing in (it falls back to linear only without progress)."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    cam = SimulatedCamera("static", width=160, height=120, seed=0,
                          response=ResponseCurve.gamma(2.2), initial=Command(4000, 0))
    gt = control.get("GT", settle_frames=1)
    trace = run_loop(cam, gt, 40)
    notes = [r.note for r in trace.rows]
    assert any(n.startswith("response fitted online") for n in notes), notes
    assert not any("did not apply" in n for n in notes)
    x = np.linspace(0.05, 0.9, 20)
    np.testing.assert_allclose(gt.curve.f(x), x ** (1 / 2.2), atol=0.06)


def test_bench_accepts_controllers_with_options(tmp_path):
    from gcac.evaluate.bench import parse_variant
    assert parse_variant("GT:preset=paper") == ("GT", {"preset": "paper"})
    assert parse_variant("AE") == ("AE", {})
    with pytest.raises(ValueError, match="key=value"):
        parse_variant("GT:paper")
    with pytest.raises(ValueError, match="reoptimize"):
        parse_variant("GT:reoptimize=never")


@pytest.mark.parametrize("jumps", [True, False])
def test_white_guard_halves_at_once_or_at_the_rate_limit(jumps):
    """A frame 60 % saturated (past white_guard, short of clipped_fraction): the guard's
    halving is applied at once by default, or reached at 0.05 stop per frame."""
    img = np.full((120, 160), 255, np.uint8)
    img[:48] = np.rint(255 * (0.3 * TEXTURE[:48]) ** (1 / 2.2)).astype(np.uint8)
    gt = control.get("GT", curve=ResponseCurve.gamma(2.2), settle_frames=0,
                     white_guard_jumps=jumps)
    cmd = gt.step(Frame(img, 8000.0, 0.0))
    assert gt.last_record.note.startswith("fallback: 60 % of pixels white")
    step = amount_step_stops(8000.0, 0.0, cmd)
    if jumps:
        assert step == pytest.approx(-1.0)
    else:
        assert step == pytest.approx(-0.05) and gt.rate.pending


def test_rate_limit_splits_exposure_and_gain_log_linearly():
    rate = RateLimit(max_stops_per_step=0.1)
    goal = Command(8000.0, 6.0)
    command = rate.limit(frame(1000.0), goal)
    while True:
        # every step is the same fraction of the way in log exposure and in gain
        assert math.log2(command.exposure_us / 1000.0) / 3 == pytest.approx(command.gain_db / 6)
        if not rate.pending:
            break
        command = rate.step(frame(command.exposure_us, command.gain_db))


def test_imu_yaw_moves_the_image_sideways_and_pitch_up_and_down():
    a = seed_at(1.0)
    yaw, pitch = MotionBlur(), MotionBlur()
    yaw.update(frame(1000.0, meta={"angular_rate_rad_s": (0.0, 1.0, 0.0), "focal_px": 100.0}),
               a, full_width=160)
    pitch.update(frame(1000.0, meta={"angular_rate_rad_s": (1.0, 0.0, 0.0), "focal_px": 100.0}),
                 a, full_width=160)
    assert abs(math.cos(yaw.angle_rad)) == pytest.approx(1.0)
    assert abs(math.sin(pitch.angle_rad)) == pytest.approx(1.0)


def test_gt_answers_a_light_step_with_the_opposite_jump():
    """The light halves at frame 60 (a 1-stop step the tracker has seen): GT's decision on
    that event is let through at once in the compensating direction (brighter), not at
    0.05 stop per frame."""
    from gcac.cameras.faults import Fault, FaultyCamera
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    cam = FaultyCamera(SimulatedCamera("static", width=160, height=120, seed=1),
                       [Fault("light", 60, 120, 0.5)])
    gt = control.get("GT", curve=ResponseCurve.linear())
    events = []

    def on_frame(row):
        ev = gt.last_record.extra.get("event", "")
        if row.frame >= 60 and "light changed" in ev:
            events.append((row, gt.trigger.light_stops))
    run_loop(cam, gt, 90, on_frame=on_frame)
    assert events, "no light event after the step"
    row, light = events[0]
    assert light == pytest.approx(-1.0, abs=0.25)
    step = amount_step_stops(row.exposure_us, row.gain_db,
                             Command(row.command_exposure_us, row.command_gain_db))
    assert step > 0.5


def test_settling_frames_step_on_and_respect_the_damping():
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    cam = SimulatedCamera("static", width=160, height=120, seed=0, initial=Command(2000, 0))
    gt = control.get("GT", curve=ResponseCurve.linear(), settle_frames=1, max_step_db=0.01)
    trace = run_loop(cam, gt, 60)
    notes = [r.note for r in trace.rows]
    assert any(n.startswith("settling: stepping") for n in notes)     # steps on settle frames
    gain = trace.column("command_gain_db")
    assert np.max(np.abs(np.diff(gain))) <= 0.01 + 1e-9                # damped there too
    gt.reset()
    assert not gt.rate.pending and gt._jump is False and gt.trigger._ref is None


def test_calibration_on_a_camera_with_coarse_increments_does_not_give_up():
    """100-us exposure steps from 100 us: a 0.05-stop step often does not move the camera,
    which must not count as the camera ignoring the probe."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    from gcac.types import Bounds
    box = Bounds(100, 20000, 0, 12, exposure_us_step=100)
    cam = SimulatedCamera("static", width=160, height=120, seed=0, initial=Command(100, 0),
                          bounds=Bounds(100, 20000, 0, 24, exposure_us_step=100),
                          response=ResponseCurve.gamma(2.2))
    gt = control.get("GT", bounds=box, settle_frames=1)
    trace = run_loop(cam, gt, 60)
    notes = [r.note for r in trace.rows]
    assert not any("did not apply" in n for n in notes), notes
    assert any(n.startswith("response fitted online") for n in notes), notes


def test_capped_probe_does_not_saturate_the_frame_into_the_guard():
    """The real 'lights' map: the frame starts 26 % saturated and darker than mid-grey, so
    the probe brightens; at 1 stop it is 41 % saturated and the white guard jumps a stop
    back (a tracking failure at frame 25 on seeds 2 and 3). Stopped where a decision
    would stop (the saturation cap), the fit takes the frame it reached and no step is one
    the tracker loses."""
    from conftest import data_path
    from gcac.evaluate.bench import run_controller
    data_path("hdri", "peppermint_powerplant_1k.hdr")

    def run(cap_probe):
        rows = []
        r = run_controller("lights", "GT", frames=40, width=320, height=240, seed=0,
                           score=False, on_frame=rows.append,
                           options={"cap_probe": cap_probe})
        stops = np.log2(r.exposure_us * 10 ** (r.gain_db / 20))
        return [row.note for row in rows], np.max(np.abs(np.diff(stops)))
    notes_off, step_off = run(False)
    notes_on, step_on = run(True)
    assert any("fallback" in n and "white" in n for n in notes_off)
    assert step_off >= 0.9                                  # the guard's halving
    assert any("probe stopped short" in n for n in notes_on)
    assert not any("fallback" in n for n in notes_on)
    assert step_on <= 0.05 + 0.02
