"""GT's clip cap (gcac.control.gt.clip_cap): the predicted saturated / black area of a
decision, the caps on it, how the space moves a command's amount, and GT with it on."""
import math

import numpy as np
import pytest

from gcac import control
from gcac.control.gt.clip_cap import (LIFT_MAX_RATIO, ClipCap, max_brightening, max_darkening,
                                      min_darkening_for_mean,
                                    min_brightening)
from gcac.control.gt.guards import BLACK_LEVEL
from gcac.control.gt.space import ExposureGainBox, GainLine
from gcac.response import ResponseCurve
from gcac.synthesis import prepare_seed
from gcac.types import Bounds, Command, Frame

BOUNDS = Bounds(1000.0, 20000.0, 0.0, 12.0)


def seed_of(image, gamma=2.2):
    return prepare_seed(image, ResponseCurve.gamma(gamma), max_side=None)


def rendered_black(seed, ratio):
    """Fraction of the render at ``ratio`` at or below the clip guard's black level."""
    img, _ = seed.render(4000.0 * ratio, 0.0, seed_exposure_us=4000.0, seed_gain_db=0.0)
    return float(np.mean(np.rint(img * 255.0) <= np.floor(BLACK_LEVEL * 255)))


def rendered_saturated(seed, ratio):
    """Fraction of the render at ``ratio`` x the seed's amount at or above the seed's
    saturated code (the synthesis itself, not the cap's arithmetic)."""
    img, _ = seed.render(4000.0 * ratio, 0.0, seed_exposure_us=4000.0, seed_gain_db=0.0)
    return float(np.mean(np.rint(img * 255.0) >= seed.sat_code))


@pytest.mark.parametrize("cap", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("gamma", [1.0, 2.2])
@pytest.mark.parametrize("side", ["white", "black"])
def test_the_predicted_ratio_is_where_the_render_reaches_the_cap(side, cap, gamma):
    """Just inside the predicted ratio the render (the synthesis, not the cap's
    arithmetic) has at most ``cap`` clipped pixels, just beyond it more."""
    white = side == "white"
    rng = np.random.default_rng(3 if white else 7)
    image = rng.integers(0 if white else 3, 200 if white else 256,
                         size=(60, 80)).astype(np.uint8)
    seed = seed_of(image, gamma)
    r = (max_brightening if white else max_darkening)(seed, cap)
    clipped = rendered_saturated if white else rendered_black
    inside, beyond = (r * 0.98, r * 1.05) if white else (r * 1.02, r * 0.95)
    assert (r > 1) if white else (0 < r < 1)
    assert clipped(seed, inside) <= cap
    assert clipped(seed, beyond) > cap


def test_max_darkening_edges():
    rng = np.random.default_rng(8)
    image = rng.integers(3, 256, size=(40, 40)).astype(np.uint8)
    image[:, :20] = 0                        # half the frame black already
    assert max_darkening(seed_of(image), 0.3) == 1.0
    assert max_darkening(seed_of(image), 1.0) == 0.0


def test_max_brightening_edges():
    rng = np.random.default_rng(4)
    image = rng.integers(0, 200, size=(40, 40)).astype(np.uint8)
    image[:, :20] = 255                      # half the frame saturated already
    assert max_brightening(seed_of(image), 0.3) == 1.0
    assert max_brightening(seed_of(np.zeros((20, 20), np.uint8)), 0.3) == math.inf
    assert max_brightening(seed_of(image), 1.0) == math.inf


def test_cap_lowers_only_decisions_that_brighten_past_it():
    rng = np.random.default_rng(5)
    seed = seed_of(rng.integers(0, 200, size=(60, 80)).astype(np.uint8))
    r = max_brightening(seed, 0.3)
    cap = ClipCap(saturation_cap=0.3)
    amount, note = cap.limit(seed, 4000.0, 4000.0 * r * 2)
    assert amount == pytest.approx(4000.0 * r) and note.startswith("clip cap")
    assert cap.limit(seed, 4000.0, 4000.0 * r * 0.9) == (None, "")
    assert cap.limit(seed, 4000.0, 200.0) == (None, "")       # no black cap: darkening free
    assert ClipCap().limit(seed, 4000.0, 4000.0 * r * 2) == (None, "")   # off
    d = max_darkening(seed, 0.2)
    both = ClipCap(saturation_cap=0.3, black_cap=0.2)
    amount, note = both.limit(seed, 4000.0, 4000.0 * d / 2)
    assert amount == pytest.approx(4000.0 * d) and "black" in note
    assert both.limit(seed, 4000.0, 4000.0 * d * 1.1) == (None, "")
    assert both.limit(seed, 4000.0, 4000.0 * r * 2)[0] == pytest.approx(4000.0 * r)


def test_box_lowers_gain_first_raises_exposure_first_line_keeps_its_gain():
    box = ExposureGainBox(BOUNDS)
    out = box.with_amount(Command(10000.0, 6.0), 10000.0 * 10 ** (3 / 20))
    assert out.exposure_us == pytest.approx(10000.0) and out.gain_db == pytest.approx(3.0)
    out = box.with_amount(Command(10000.0, 6.0), 5000.0)       # below the gain floor
    assert out.gain_db == 0.0 and out.exposure_us == pytest.approx(5000.0)
    out = box.with_amount(Command(2000.0, 3.0), 8000.0 * 10 ** (3 / 20))
    assert out.exposure_us == pytest.approx(8000.0) and out.gain_db == pytest.approx(3.0)
    out = box.with_amount(Command(10000.0, 0.0), 40000.0)      # past the exposure ceiling
    assert out.exposure_us == 20000.0 and out.gain_db == pytest.approx(20 * math.log10(2))
    line = GainLine(BOUNDS, gain_db=6.0)
    out = line.with_amount(Command(10000.0, 6.0), 10000.0)
    assert out.gain_db == 6.0 and out.exposure_us == pytest.approx(10000.0 / 10 ** (6 / 20))
    assert BOUNDS.contains(box.with_amount(Command(1000.0, 0.0), 10.0))
    assert BOUNDS.contains(box.with_amount(Command(20000.0, 12.0), 1e7))


def _window_frame():
    """A dim frame whose bright half sits just below saturation: brightening by more than
    ~1.2x saturates half of it."""
    rng = np.random.default_rng(6)
    img = np.clip(40 + 25 * rng.standard_normal((120, 160)), 0, 255)
    img[:, 80:] = np.clip(230 + 5 * rng.standard_normal((120, 80)), 0, 254)
    return Frame(img.astype(np.uint8), 2000.0, 0.0)


def test_gt_with_the_cap_never_commands_past_the_predicted_saturation():
    curve = ResponseCurve.gamma(2.2)
    frame = _window_frame()
    # the decision itself, applied at once (no rate limit): the cap is what is tested
    free = control.get("GT", curve=curve, bounds=BOUNDS, settle_frames=0, hysteresis=0.0,
                       saturation_cap=None, black_cap=None, max_stops_per_step=None)
    capped = control.get("GT", curve=curve, bounds=BOUNDS, settle_frames=0, hysteresis=0.0,
                         saturation_cap=0.3, black_cap=None, max_stops_per_step=None)
    assert capped.saturation_cap == 0.3 and free.saturation_cap is None
    c_free = free.step(frame)
    c_cap = capped.step(frame)
    seed = prepare_seed(frame.image, curve, max_side=capped.synth_max_side)
    limit = max_brightening(seed, 0.3)

    def ratio(c):
        return c.exposure_us * 10 ** (c.gain_db / 20) / frame.exposure_us
    assert ratio(c_free) > limit * 1.05            # the paper's GT brightens past it ...
    assert ratio(c_cap) <= limit * 1.01            # ... the cap stops there
    assert "clip cap" in capped.last_record.note
    capped.reset()
    assert capped.step(frame) == c_cap             # reset: the same decision again


def test_gt_with_the_black_cap_does_not_dive_into_a_black_frame():
    """The real night map (dark field, flat sky, saturated lamps: NEWG < 0 where a black
    frame scores 0): GT as published darkens to the 1 ms floor, the black cap keeps it."""
    from conftest import data_path
    from gcac.evaluate.bench import run_controller
    data_path("hdri", "moonless_golf_1k.hdr")
    runs = {cap: run_controller("night", "GT", frames=12, width=160, height=120, seed=0,
                                score=False, options={"black_cap": cap,
                                                      "saturation_cap": None,
                                                      "dark_floor": None,
                                                      # GT without trigger / rate limit, but the cap
                                                      "reoptimize": "always",
                                                      "max_stops_per_step": None,
                                                      "probe_stops": 2.0})
            for cap in (None, 0.3)}
    free, capped = runs[None], runs[0.3]
    assert np.median(free.mean_intensity[6:]) < 0.05          # the dive (black frames) ...
    assert np.median(capped.mean_intensity[6:]) > 0.08        # ... and not with the cap
    assert np.median(capped.exposure_us[6:]) > 2 * np.median(free.exposure_us[6:])


def test_black_cap_holds_the_largest_amount_in_a_scene_too_dark_for_the_box():
    """test_faults' strict xfail (GT's ~3-stop limit cycle at light x0.001): with the black
    cap a decision never darkens a frame that is already more black than the cap, so GT
    stays near the top of the box instead of cycling."""
    from gcac.cameras.faults import Fault, FaultyCamera
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop

    def last_amounts(**options):
        ctl = control.get("GT", curve=ResponseCurve.linear(), reoptimize="always",
                          max_stops_per_step=None, **options)   # the cap alone
        cam = FaultyCamera(SimulatedCamera("static", width=128, height=96, seed=1),
                           [Fault("light", 10, 40, 0.001)])
        trace = run_loop(cam, ctl, 40)
        b = ctl.bounds
        top = b.exposure_us_max * 10 ** (b.gain_db_max / 20)
        return (trace.column("exposure_us") * 10 ** (trace.column("gain_db") / 20))[-10:] / top
    off = dict(saturation_cap=None, black_cap=None, dark_floor=None)
    assert np.min(last_amounts(**off)) < 0.1              # the limit cycle, caps off
    assert np.all(last_amounts(**{**off, "black_cap": 0.3}) >= 0.5)


def test_gt_has_both_caps_by_default_t_the_saturation_cap_the_paper_switch_none():
    gt = control.get("GT")
    assert (gt.saturation_cap, gt.black_cap) == (0.3, 0.1)
    t = control.get("T")
    assert (t.saturation_cap, t.black_cap) == (0.3, None)   # the cap stops its white cycle
    paper = control.get("GT", saturation_cap=None, black_cap=None)
    assert (paper.saturation_cap, paper.black_cap) == (None, None)


def _dark_seed(black_fraction=0.4, seed=11):
    """A dim frame with ``black_fraction`` of its pixels at codes 1-2 (black, but with a
    linear value: a brighter render lifts them) and the rest dim but above black."""
    rng = np.random.default_rng(seed)
    image = rng.integers(8, 60, size=(60, 80)).astype(np.uint8)
    mask = rng.random(image.shape) < black_fraction
    image[mask] = rng.integers(1, 3, size=int(mask.sum()))
    return seed_of(image)


@pytest.mark.parametrize("cap", [0.1, 0.2])
def test_min_brightening_is_where_the_render_leaves_the_cap(cap):
    """Just above the predicted ratio the render has at most ``cap`` black, just below it
    more (the synthesis itself)."""
    seed = _dark_seed()
    r = min_brightening(seed, cap)
    assert 1 < r < math.inf
    assert rendered_black(seed, r * 1.02) <= cap
    assert rendered_black(seed, r * 0.95) > cap


def test_min_brightening_edges():
    assert min_brightening(_dark_seed(0.05), 0.1) == 1.0          # within the cap
    zeros = np.full((40, 40), 30, np.uint8)
    zeros[:, :20] = 0                                              # code 0: linear 0
    assert min_brightening(seed_of(zeros), 0.1) == math.inf
    assert min_brightening(_dark_seed(), 1.0) == 1.0


def test_black_lift_raises_a_keep_or_darker_decision_at_most_a_stop():
    seed = _dark_seed()
    need = min_brightening(seed, 0.1)
    assert need > LIFT_MAX_RATIO                     # this seed needs more than a stop
    lift = ClipCap(saturation_cap=1.0, black_cap=0.1, black_lift=True)   # a dim seed
    for decided in (4000.0, 1000.0, 5000.0):          # keep, darker, a little brighter
        amount, note = lift.limit(seed, 4000.0, decided)
        assert amount == pytest.approx(4000.0 * LIFT_MAX_RATIO) and "black lift" in note
    assert lift.limit(seed, 4000.0, 4000.0 * 3)[0] is None      # brighter than the lift
    assert ClipCap(black_cap=0.1).limit(seed, 4000.0, 4000.0)[0] is None        # off
    assert ClipCap(black_lift=True).limit(seed, 4000.0, 4000.0)[0] is None      # no cap
    small = ClipCap(saturation_cap=1.0, black_cap=0.35, black_lift=True)  # < a stop
    r = min_brightening(seed, 0.35)
    assert 1 < r < LIFT_MAX_RATIO
    assert small.limit(seed, 4000.0, 4000.0)[0] == pytest.approx(4000.0 * r)


def test_black_lift_never_passes_the_saturation_cap():
    rng = np.random.default_rng(12)
    image = rng.integers(1, 3, size=(60, 80)).astype(np.uint8)   # black half
    image[:, 40:] = rng.integers(200, 240, size=(60, 40))        # bright half
    seed = seed_of(image)
    sat = max_brightening(seed, 0.3)
    assert 1 < sat < min(min_brightening(seed, 0.1), LIFT_MAX_RATIO)
    amount, _ = ClipCap(saturation_cap=0.3, black_cap=0.1, black_lift=True).limit(
        seed, 4000.0, 4000.0)
    assert amount == pytest.approx(4000.0 * sat)


def test_gt_black_lift_option():
    gt = control.get("GT", bounds=BOUNDS)
    assert gt.black_lift is True and gt.cap.black_lift is True          # the default
    assert control.get("GT", bounds=BOUNDS, black_lift=False).cap.black_lift is False
    paper = control.get("GT", preset="paper", bounds=BOUNDS)
    assert paper.black_cap is None and paper.black_lift is False
    with pytest.raises(ValueError, match="black_lift"):
        control.get("GT", bounds=BOUNDS, black_lift="yes")


@pytest.mark.xfail(strict=True, reason=(
    "premise false: GT does not dive on the night map (10.7 % black in frames 50-70 "
    "without the lift, about the cap, calibrated from a probe taken at once), so the lift "
    "has nothing to lift here; the lift's rule is tested on synthetic seeds above"))
def test_gt_black_lift_brightens_the_night_that_newg_would_keep_dark():
    """The real night map: NEWG asks for ~3 stops darker than the calibration's frame and
    the black cap only stops the dive (the frame keeps ~18 % of its pixels black); the lift
    brings the black fraction down to about the cap (bench/results/oracle.md: the
    trackers' best frames here are 3 stops brighter still)."""
    from conftest import data_path
    from gcac.evaluate.bench import run_controller
    from gcac.evaluate.tracking import to_uint8
    data_path("hdri", "moonless_golf_1k.hdr")

    def run(lift):
        r, frames = run_controller("night", "GT", frames=70, width=160, height=120, seed=0,
                                   score=False, keep_frames=True,
                                   options={"black_lift": lift, "dark_floor": None})
        black = [np.mean(to_uint8(f.image, bits=f.bits) <= 2) for f in frames[50:]]
        amount = r.exposure_us * 10 ** (r.gain_db / 20)
        return float(np.median(amount[50:])), float(np.median(black))
    (a_off, b_off), (a_on, b_on) = run(False), run(True)
    assert b_off > 0.18 and b_on < 0.15
    assert a_on > 1.2 * a_off


@pytest.mark.parametrize("bits", [8, 12, 16])
@pytest.mark.parametrize("trial", range(6))
def test_min_brightening_is_exact_at_the_boundary(bits, trial):
    """A linear camera: at r (1 + 1e-6) the render has at most ``cap`` black pixels (the
    synthesis' own rounding), at r (1 - 1e-6) more: the ratio is the boundary, not near
    it. (With a gamma curve the threshold is the linear midpoint between two codes while
    the render rounds at the code midpoint: the ratio is then a few per cent high, the
    caps' approximation, which the 2-5 % margins of the tests above allow.)"""
    rng = np.random.default_rng(100 + trial)
    full = 2 ** bits - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    black_code = math.floor(BLACK_LEVEL * full)
    image = rng.integers(4 * black_code, 40 * black_code, size=(20, 25))
    mask = rng.random(image.shape) < 0.3
    k = int(mask.sum())
    # 16 bits: every black pixel its own code, so the pixel at the boundary is one pixel
    image[mask] = (rng.choice(np.arange(1, black_code + 1), size=k, replace=False)
                   if bits == 16 else rng.integers(1, black_code + 1, size=k))
    seed = prepare_seed(image.astype(dtype), ResponseCurve.linear(),
                        bits=bits if bits != 8 else None, max_side=None)
    cap = 0.1 + 0.02 * trial
    r = min_brightening(seed, cap)
    assert 1 < r < math.inf

    def black(ratio):
        img, _ = seed.render(4000.0 * ratio, 0.0, seed_exposure_us=4000.0, seed_gain_db=0.0)
        return float(np.mean(np.rint(img * full) <= math.floor(BLACK_LEVEL * full)))
    assert black(r * (1 + 1e-6)) <= cap < black(r * (1 - 1e-6))


def test_no_lift_where_no_amount_lifts_the_black_pixels_or_nothing_bounds_it():
    """Code-0 pixels (linear 0: an unlit corner) stay black at every ratio: the lift does
    not brighten for them; nor does it without a saturation cap to bound it."""
    rng = np.random.default_rng(13)
    image = rng.integers(20, 120, size=(60, 80)).astype(np.uint8)
    image[:, :20] = 0                                       # 25 % unlit
    seed = seed_of(image, gamma=1.0)
    assert min_brightening(seed, 0.1) == math.inf
    assert ClipCap(saturation_cap=0.3, black_cap=0.1, black_lift=True).limit(
        seed, 4000.0, 4000.0) == (None, "")
    dark = _dark_seed()                                     # liftable, but no bound
    assert ClipCap(black_cap=0.1, black_lift=True).limit(dark, 4000.0, 4000.0) == (None, "")
    assert ClipCap(saturation_cap=1.0, black_cap=0.1, black_lift=True).limit(
        dark, 4000.0, 4000.0)[0] == pytest.approx(4000.0 * LIFT_MAX_RATIO)


def test_a_flat_toe_counts_its_zero_codes_black_and_does_not_divide_by_zero():
    """A curve whose inverse is 0 for the lowest codes (a fitted black level): those
    codes are black at every ratio, so the darkening cap holds the frame (it used to
    divide by zero) and the lift does not try."""
    x = np.linspace(0.0, 1.0, 1024)
    toe = ResponseCurve(x, 0.02 + 0.98 * x ** (1 / 2.2), name="black 0.02")   # f(0) = 0.02
    rng = np.random.default_rng(14)
    image = rng.integers(20, 200, size=(40, 40)).astype(np.uint8)
    image[:, :20] = rng.integers(0, 3, size=(40, 20))
    seed = prepare_seed(image, toe, max_side=None)
    assert seed.inverse_table[3] == 0.0
    assert max_darkening(seed, 0.1) == 1.0
    assert min_brightening(seed, 0.1) == math.inf
    cap = ClipCap(saturation_cap=0.3, black_cap=0.1, black_lift=True)
    amount, note = cap.limit(seed, 4000.0, 1000.0)
    assert amount == 4000.0 and "black" in note            # no darker, and no error
    assert cap.limit(seed, 4000.0, 4000.0) == (None, "")     # no lift either


def test_dark_floor_keeps_a_dark_frame_from_darkening_only():
    """Below ``dark_floor`` (the frame's mean) a darker decision is moved back to the
    frame's amount; a brighter one passes, and a frame above the floor darkens freely."""
    rng = np.random.default_rng(5)
    dim = seed_of(rng.integers(5, 40, size=(60, 80)).astype(np.uint8))
    bright = seed_of(rng.integers(60, 200, size=(60, 80)).astype(np.uint8))
    assert dim.mean < 0.15 < bright.mean
    cap = ClipCap(dark_floor=0.15)
    amount, note = cap.limit(dim, 4000.0, 1000.0)
    assert amount == 4000.0 and "dark floor" in note
    assert cap.limit(dim, 4000.0, 8000.0) == (None, "")
    assert cap.limit(bright, 4000.0, 1000.0) == (None, "")
    assert ClipCap().limit(dim, 4000.0, 1000.0) == (None, "")


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, "0.1", True])
def test_dark_floor_is_checked(bad):
    with pytest.raises(ValueError, match="dark_floor"):
        ClipCap(dark_floor=bad)
    with pytest.raises(ValueError, match="dark_floor"):
        control.get("T", dark_floor=bad)


def test_gt_and_t_have_the_dark_floor_by_default_the_paper_preset_does_not():
    assert control.get("T").dark_floor == 0.15
    assert control.get("GT").dark_floor == 0.15
    assert control.get("GT", preset="paper").dark_floor is None
    assert control.get("T", dark_floor=None).dark_floor is None


def rendered_mean(seed, ratio):
    img, _ = seed.render(4000.0 * ratio, 0.0, seed_exposure_us=4000.0, seed_gain_db=0.0)
    return float(np.mean(img))


@pytest.mark.parametrize("floor", [0.1, 0.15, 0.3])
@pytest.mark.parametrize("gamma", [1.0, 2.2])
def test_the_dark_floor_ratio_is_where_the_render_mean_reaches_the_floor(floor, gamma):
    """Just above the predicted ratio the render (the synthesis) keeps a mean of at least
    ``floor``, just below it falls under; a decision darker than it is raised to it."""
    rng = np.random.default_rng(5)
    seed = seed_of(rng.integers(40, 256, size=(60, 80)).astype(np.uint8), gamma)
    r = min_darkening_for_mean(seed, floor)
    assert 0 < r < 1
    assert rendered_mean(seed, r * 1.02) >= floor - 2e-3
    assert rendered_mean(seed, r * 0.95) < floor
    cap = ClipCap(dark_floor=floor)
    amount, note = cap.limit(seed, 4000.0, 4000.0 * r * 0.5)
    assert amount == pytest.approx(4000.0 * r) and note.startswith("dark floor")
    assert cap.limit(seed, 4000.0, 4000.0 * r * 1.1) == (None, "")     # above: untouched
    assert cap.limit(seed, 4000.0, 8000.0) == (None, "")               # brightening: untouched


def test_the_dark_floor_keeps_a_frame_already_below_it():
    seed = seed_of(np.full((60, 80), 20, np.uint8))          # mean 0.08
    assert min_darkening_for_mean(seed, 0.15) == 1.0
    assert ClipCap(dark_floor=0.15).limit(seed, 4000.0, 1000.0)[0] == pytest.approx(4000.0)


def test_the_stricter_of_the_dark_floor_and_the_black_cap_limits_a_darkening():
    """A frame of dark shadows and bright areas: its mean stays above the floor far darker
    than the black cap allows, so the black cap's ratio holds; without the cap the floor's."""
    image = np.full((60, 80), 230, np.uint8)
    image[:, :20] = 12                                       # a quarter in deep shadow
    seed = seed_of(image)
    floor, black = min_darkening_for_mean(seed, 0.15), max_darkening(seed, 0.1)
    assert black > floor                                     # the cap is the stricter here
    both = ClipCap(dark_floor=0.15, black_cap=0.1).limit(seed, 4000.0, 4000.0 * floor * 0.5)
    assert both[0] == pytest.approx(4000.0 * black) and both[1].startswith("clip cap")
    alone = ClipCap(dark_floor=0.15).limit(seed, 4000.0, 4000.0 * floor * 0.5)
    assert alone[0] == pytest.approx(4000.0 * floor)
