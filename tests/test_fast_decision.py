"""The fast decision path (numba kernels) gives the plain path's values, so the decisions stay.

- the 4x / 8x uint8 downsampling equals ``cv2.resize(INTER_AREA)`` (other sizes use it);
- the LUT kernel's table equals :meth:`Seed.table` bit for bit (``np.interp`` replayed)
  on several response curves and ratios, incl. the saturated codes;
- one LUT evaluation equals ``Seed.render`` + ``newg_prepared`` / ``ewg_prepared`` bit
  for bit (unknown masks, constant and saturated seeds), on one and two threads;
- the GP's numba insertion and the acquisitions' numba arg-max equal the NumPy code;
- a GT decision on one and on two threads is the same decision; ``GCAC_NO_NUMBA=1``
  takes the plain paths and decides within float round-off.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from gcac import _accel
from gcac._image import downsample
from gcac.acquisition import GPMI, MaxVariance
from gcac.cameras.simulated import SimulatedCamera
from gcac.control.gt.objective import RenderedMetric
from gcac.gp import GaussianProcess
from gcac.metrics.ewg import ewg_prepared
from gcac.metrics.newg import newg_prepared
from gcac.noise import predict_snr_db
from gcac.optimize import grid_candidates
from gcac.response.curve import ResponseCurve
from gcac.synthesis import prepare_seed

try:
    import numba  # noqa: F401
    HAVE_NUMBA = True
except ImportError:
    HAVE_NUMBA = False

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba does not import here (a "
                                 "default dependency): only the plain paths exist")

CURVES = [ResponseCurve.linear(), ResponseCurve.gamma(2.2), ResponseCurve.gamma(0.6),
          ResponseCurve.gamma(1.7, n=300)]


@pytest.fixture(autouse=True)
def _numba_on(monkeypatch):
    monkeypatch.delenv("GCAC_NO_NUMBA", raising=False)


def _frame(scene="office", seed=1, size=(640, 480)):
    with SimulatedCamera(scene, seed=seed, width=size[0], height=size[1]) as cam:
        return cam.grab()


# -- downsampling ---------------------------------------------------------------------

@needs_numba
@pytest.mark.parametrize("shape", [(480, 640), (960, 1280), (1024, 1280), (482, 640),
                                   (240, 320), (481, 643), (1200, 1600)])
def test_downsample_equals_opencv_area(shape):
    img = np.random.default_rng(shape[0]).integers(0, 256, shape, dtype=np.uint8)
    h, w = shape
    scale = 160 / max(h, w)
    size = (max(1, int(round(w * scale))), max(1, int(round(h * scale))))
    ref = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(downsample(img, 160), ref)


@needs_numba
def test_downsample_rounds_half_to_even_as_opencv():
    # blocks whose sums sit exactly halfway (sum % 16 == 8): OpenCV rounds half to even
    img = np.zeros((8, 8), np.uint8)
    img[0, 0], img[0, 4], img[4, 0] = 8, 24, 40          # means 0.5, 1.5, 2.5
    out = _accel.kernels("gcac._downsample_numba").area_mean_u8(img, 4)
    np.testing.assert_array_equal(out, cv2.resize(img, (2, 2), interpolation=cv2.INTER_AREA))
    assert out.tolist() == [[0, 2], [2, 0]]


# -- the LUT table and evaluation -----------------------------------------------------

TABLE_CURVES = CURVES + [
    ResponseCurve.from_log_inverse(np.log(np.linspace(0.05, 1.0, 256)), name="g"),
    ResponseCurve([0.0, 0.3, 0.8], [0.1, 0.5, 1.0], name="short"),      # ends at 0.8
    ResponseCurve([0.0, 0.5, 0.7, 1.0], [0.0, 0.9, 1.0, 1.0], name="flat top")]


@needs_numba
@pytest.mark.parametrize("curve", TABLE_CURVES, ids=lambda c: c.name)
@pytest.mark.parametrize("saturation", [1.0 - 2.0 / 255.0, 1.0, 0.5, 1e-3])
def test_lut_table_is_seed_table_to_the_bit(curve, saturation):
    kern = _accel.kernels("gcac.metrics._entropy_numba")
    seed = prepare_seed(np.arange(256, dtype=np.uint8).reshape(16, 16), curve,
                        saturation=saturation)
    out = np.empty(256, np.float32)
    rng = np.random.default_rng(0)
    for k in np.concatenate([np.exp(rng.uniform(-6, 6, 400)),
                             [1.0, np.nextafter(1.0, 0), np.nextafter(1.0, 2), 0.5, 2.0,
                              1e-300, 1e299]]):
        kern.lut_table(seed.inverse_table, float(k), seed._forward_x, seed._forward_y,
                       seed.sat_code, out)
        np.testing.assert_array_equal(out, seed.table(float(k)))


def _pairs():
    """(seed, t0, g0) from scenes with and without saturation, two curves."""
    out = []
    for scene in ("office", "tunnel", "corridor"):
        f = _frame(scene)
        for curve in CURVES[:2]:
            out.append((prepare_seed(f.image, curve, max_side=160), f.exposure_us, f.gain_db))
    const = np.full((120, 160), 255, np.uint8)            # all saturated
    out.append((prepare_seed(const, CURVES[0]), 5000.0, 0.0))
    rng = np.random.default_rng(21)                       # bands that do not fill 8 rows
    for shape in ((121, 160), (37, 53)):
        img = np.clip(rng.normal(200, 60, shape), 0, 255).astype(np.uint8)
        out.append((prepare_seed(img, CURVES[1], max_side=None), 4000.0, 3.0))
    return out


@needs_numba
@pytest.mark.parametrize("threads", [1, 2])
def test_one_call_evaluation_is_render_plus_metric_to_the_bit(threads):
    rng = np.random.default_rng(3)
    checked = unknown = 0
    for seed, t0, g0 in _pairs():
        for metric in ("newg", "ewg"):
            timers = {"synthesis": 0.0, "metric": 0.0}
            score = RenderedMetric(metric, threads=threads).scorer(seed, t0, g0, timers)
            for _ in range(8):
                e, g = float(rng.uniform(1000, 20000)), float(rng.uniform(0, 12))
                img, mask = seed.render(e, g, seed_exposure_us=t0, seed_gain_db=g0)
                ref = (newg_prepared(img, predict_snr_db(g, level=0.18), saturated=mask)
                       if metric == "newg" else ewg_prepared(img, saturated=mask))
                assert score(e, g) == ref
                checked += 1
                unknown += mask is not None
            assert timers["synthesis"] == 0.0 and timers["metric"] > 0
    assert checked == 144 and unknown >= 8               # darker renders of saturated seeds


@needs_numba
def test_one_scorer_shared_by_threads_gives_each_call_its_value():
    """A scorer (its kernel arguments gathered on the building thread) called from two
    worker threads at once, while the building thread scores another seed of the same
    size: every value is the one a lone call gives."""
    from concurrent.futures import ThreadPoolExecutor
    (seed, t0, g0), (other, t1, g1) = list(_pairs())[:2]
    assert seed.shape == other.shape
    timers = {"synthesis": 0.0, "metric": 0.0}
    score = RenderedMetric("newg").scorer(seed, t0, g0, timers)
    own = RenderedMetric("newg").scorer(other, t1, g1, dict(timers))
    settings = [(1000.0 + 190.0 * i, (i % 13) * 1.0) for i in range(100)]
    want = [score(e, g) for e, g in settings]
    want_own = [own(e, g) for e, g in settings]
    with ThreadPoolExecutor(2) as pool:
        futures = [pool.submit(score, e, g) for e, g in settings * 3]
        mine = [own(e, g) for e, g in settings * 3]
        got = [f.result() for f in futures]
    assert got == want * 3 and mine == want_own * 3


@needs_numba
def test_blurred_candidates_take_the_render_path():
    from gcac.control.gt.blur import MotionBlur
    seed, t0, g0 = _pairs()[0]
    blur = MotionBlur()
    blur.rate_px_s, blur.angle_rad = 400.0, 0.0           # 2 px at 5 ms, 0.4 px at 1 ms
    timers = {"synthesis": 0.0, "metric": 0.0}
    score = RenderedMetric("newg").scorer(seed, t0, g0, timers, blur=blur)
    sharp = score(1000.0, 6.0)
    assert timers["synthesis"] == 0.0                     # below 1 px: the one-call path
    img, mask = seed.render(1000.0, 6.0, seed_exposure_us=t0, seed_gain_db=g0)
    assert sharp == newg_prepared(img, predict_snr_db(6.0, level=0.18), saturated=mask)
    blurred = score(5000.0, 0.0)
    assert timers["synthesis"] > 0.0
    img, mask = seed.render(5000.0, 0.0, seed_exposure_us=t0, seed_gain_db=g0)
    ref = newg_prepared(blur.apply(img, 5000.0), predict_snr_db(0.0, level=0.18),
                        saturated=mask)
    assert blurred == ref


def test_sixteen_bit_seeds_take_the_render_path():
    img = (np.random.default_rng(5).random((120, 160)) * 4095).astype(np.uint16)
    seed = prepare_seed(img, CURVES[1], bits=12)
    timers = {"synthesis": 0.0, "metric": 0.0}
    value = RenderedMetric("newg").scorer(seed, 5000.0, 0.0, timers)(8000.0, 3.0)
    r, mask = seed.render(8000.0, 3.0, seed_exposure_us=5000.0, seed_gain_db=0.0)
    assert value == newg_prepared(r, predict_snr_db(3.0, level=0.18), saturated=mask)
    assert timers["synthesis"] > 0


# -- the GP ---------------------------------------------------------------------------

def _filled(monkeypatch, numba_on: bool, points, values, index=False, noise=1e-3,
            no_matrix=False):
    if numba_on:
        monkeypatch.delenv("GCAC_NO_NUMBA", raising=False)
    else:
        monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    cand = grid_candidates()
    gp = GaussianProcess((0.1, 0.3), 1.0, noise, candidates=cand, capacity=4)   # grows
    if no_matrix:
        gp._K = None                  # every point computes its exponentials
    for i, (p, y) in enumerate(zip(points, values)):
        if index and i % 2:
            j = int(np.argmin(((cand - p) ** 2).sum(1)))
            gp.add(cand[j], y, index=j)
        else:
            gp.add(p, y)
    return gp


@needs_numba
@pytest.mark.parametrize("index", [False, True])
def test_gp_numba_insertion_equals_numpy(monkeypatch, index):
    rng = np.random.default_rng(7)
    points = rng.random((16, 2))
    points[6] = points[4]             # a duplicate without noise: the pivot is floored
    values = rng.normal(size=16)
    fast = _filled(monkeypatch, True, points, values, index, noise=0.0)
    plain = _filled(monkeypatch, False, points, values, index, noise=0.0)
    assert plain.n_jitter >= 1
    assert fast._fast is not None and plain._fast is None
    for name in ("var", "mean", "mean_std"):
        np.testing.assert_allclose(getattr(fast, name), getattr(plain, name), rtol=1e-7,
                                   atol=1e-9)          # round-off, amplified by the floor
    np.testing.assert_allclose(fast.X, plain.X, rtol=0, atol=0)
    assert fast.n_jitter == plain.n_jitter
    assert fast.max_var == pytest.approx(float(plain.var.max()), rel=1e-12)
    np.testing.assert_allclose(fast.predict(points[:3])[1], plain.predict(points[:3])[1],
                               rtol=1e-9, atol=1e-12)


def _fresh_candidate_sets():
    from gcac.gp import model
    model._LOCAL.sets = {}


@needs_numba
def test_gp_candidate_kernel_rows_are_the_exponentials_to_the_bit(monkeypatch):
    """A candidate added once leaves its kernel row to the next models on the grid (a
    decision a frame): reading it gives the same bits as computing its 507 exponentials,
    and so does a model without the rows; other length scales are another set."""
    rng = np.random.default_rng(5)
    points = rng.random((12, 2))
    values = rng.normal(size=12)
    _fresh_candidate_sets()
    first = _filled(monkeypatch, True, points, values, index=True)     # computes the rows
    rows, known = first._K
    assert rows.shape == (507, 507) and 1 <= known.sum() <= 6
    again = _filled(monkeypatch, True, points, values, index=True)     # reads them
    assert again._K[0] is rows
    without = _filled(monkeypatch, True, points, values, index=True, no_matrix=True)
    for other in (again, without):
        for name in ("var", "mean"):
            np.testing.assert_array_equal(getattr(first, name), getattr(other, name))
        assert first.max_var == other.max_var
    row = int(np.flatnonzero(known)[0])
    cs, kc0 = first._Cs, first._kc0
    x = cs[row]
    want = np.array([math.exp((c[0] * x[0] + c[1] * x[1]) + k0 - 0.5 * (x[0] * x[0]
                                                                      + x[1] * x[1]))
                     for c, k0 in zip(cs, kc0)])
    np.testing.assert_array_equal(rows[row], want)
    cand = grid_candidates()
    wide = GaussianProcess((0.2, 0.3), 1.0, 1e-3, candidates=cand)
    _fresh_candidate_sets()
    wide_fresh = GaussianProcess((0.2, 0.3), 1.0, 1e-3, candidates=cand)
    np.testing.assert_array_equal(wide._Cs, wide_fresh._Cs)
    assert not np.array_equal(wide._Cs, cs)


@needs_numba
def test_gp_point_as_float_tuple_is_the_array_path_to_the_bit():
    """The decision loop adds (u, v) tuples of floats by a shorter path: the same model."""
    rng = np.random.default_rng(9)
    points, values = rng.random((10, 2)), rng.normal(size=10)
    a = GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=grid_candidates(), capacity=4)
    b = GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=grid_candidates(), capacity=4)
    for p, y in zip(points, values):
        a.add(np.array(p), y)
        b.add((float(p[0]), float(p[1])), y)
    for name in ("var", "mean", "X", "y"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for bad in ((float("nan"), 0.5), (0.5, float("inf"))):
        with pytest.raises(ValueError, match="finite"):
            b.add(bad, 1.0)
    tiny = GaussianProcess((2e-309, 0.3), 1.0, 1e-3)
    with np.errstate(over="ignore"), pytest.raises(ValueError, match="finite"):
        tiny.add((0.5, 0.5), 1.0)                   # 0.5 / 2e-309 overflows


@needs_numba
@pytest.mark.parametrize("acq", [MaxVariance(), GPMI(), GPMI(alpha=2.0)],
                         ids=["max_variance", "gp_mi", "gp_mi_2"])
def test_acquisition_argmax_equals_scores_argmax(monkeypatch, acq):
    rng = np.random.default_rng(11)
    gp = _filled(monkeypatch, True, rng.random((6, 2)), rng.normal(size=6))
    taken = np.zeros(gp.var.shape[0], bool)
    acq.reset()
    for _ in range(30):
        score = acq.scores(gp)
        score[taken] = -np.inf
        want = int(np.argmax(score))
        got, best = acq.argmax(gp, taken)
        assert got == want and best == float(score[want])
        taken[got] = True
        acq.chosen(gp, got)
    taken[:] = True
    assert acq.argmax(gp, taken)[1] == -math.inf


# -- whole decisions ------------------------------------------------------------------

def _decisions(threads=1, n=6, scene="office"):
    import gcac.control
    from gcac.types import Frame
    f = _frame(scene)
    ctrl = gcac.control.get("GT", curve=ResponseCurve.gamma(2.2), var_tol=0.0,
                            settle_frames=0, reoptimize="always", threads=threads)
    out = []
    for i in range(n):
        frame = Frame(f.image, f.exposure_us * (1 + 0.1 * i), f.gain_db, i * 33_000_000)
        cmd = ctrl.step(frame)
        out.append((cmd.exposure_us, cmd.gain_db, ctrl.last_result.value))
    return out


@needs_numba
@pytest.mark.parametrize("scene", ["office", "tunnel"])
def test_two_threads_decide_the_same(scene):
    assert _decisions(1, scene=scene) == _decisions(2, scene=scene)


def test_plain_paths_decide_within_round_off(monkeypatch):
    fast = _decisions(1)
    monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    plain = _decisions(1)
    for (e1, g1, v1), (e2, g2, v2) in zip(fast, plain):
        assert e1 == pytest.approx(e2, rel=1e-6) and g1 == pytest.approx(g2, abs=1e-6)
        assert v1 == pytest.approx(v2, rel=1e-5)


# -- order statistics from the code histogram ------------------------------------------

def _seeds_for_counts():
    rng = np.random.default_rng(13)
    out = []
    for curve in CURVES:
        for img in (rng.integers(0, 256, (60, 80), dtype=np.uint8),
                    np.clip(rng.normal(240, 30, (60, 80)), 0, 255).astype(np.uint8),
                    np.clip(rng.normal(8, 6, (60, 80)), 0, 255).astype(np.uint8)):
            out.append(prepare_seed(img, curve))
        out.append(prepare_seed((rng.random((40, 50)) * 4095).astype(np.uint16), curve,
                                bits=12))
        out.append(prepare_seed(rng.random((40, 50)).astype(np.float32), curve))
    return out


def test_clip_fractions_and_caps_equal_the_pixelwise_definitions():
    from gcac.control.gt import clip_cap
    from gcac.control.gt.guards import BLACK_LEVEL, _fractions

    def brightening(seed, cap):                     # the pixelwise form (a sort)
        linear = np.asarray(seed.linear).ravel()
        n, allowed = linear.size, int(math.floor(cap * linear.size))
        if allowed <= int(np.count_nonzero(seed.saturated)):
            return 1.0
        if allowed >= n:
            return math.inf
        v = float(np.partition(linear, n - allowed - 1)[n - allowed - 1])
        return math.inf if v <= 0 else max(1.0, clip_cap._between(seed, seed.sat_code - 1) / v)

    def darkening(seed, cap):
        linear = np.asarray(seed.linear).ravel()
        n, allowed = linear.size, int(math.floor(cap * linear.size))
        l_black = clip_cap._between(seed, int(math.floor(BLACK_LEVEL * (2 ** seed.bits - 1))))
        if allowed <= int(np.count_nonzero(linear < np.float64(l_black))):
            return 1.0
        if allowed >= n:
            return 0.0
        return min(1.0, l_black / float(np.partition(linear, allowed)[allowed]))

    for seed in _seeds_for_counts():
        assert _fractions(seed) == (float(np.mean(seed.image <= BLACK_LEVEL)),
                                    float(np.mean(seed.saturated)))
        for cap in (0.01, 0.1, 0.3, 0.5, 0.9, 1.0):
            assert clip_cap.max_brightening(seed, cap) == brightening(seed, cap)
            assert clip_cap.max_darkening(seed, cap) == darkening(seed, cap)


# -- unknown pixels left out (GT's unknown_pixels="excluded") ---------------------------

def _window_seed():
    f = _frame("office")
    return prepare_seed(f.image, CURVES[1], max_side=160), f.exposure_us, f.gain_db


@pytest.mark.parametrize("numba_on", [True, False])
def test_unknown_pixels_are_left_out_with_their_neighbourhood(monkeypatch, numba_on):
    from gcac.metrics._filters import gradient_energy, local_entropy
    from gcac.metrics.ewg import _combine, ewg_terms, known_pixels
    if not numba_on:
        monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    seed, t0, g0 = _window_seed()
    assert 0.01 < seed.saturated.mean() < 0.5              # the office window
    img, mask = seed.render(t0 / 4, g0, seed_exposure_us=t0, seed_gain_db=g0)
    known = known_pixels(mask, 5)
    assert not known[mask].any() and known.sum() < (~mask).sum()   # the ring goes too
    want = _combine(gradient_energy(img)[known], local_entropy(img)[known])
    assert ewg_terms(img, unknown=mask) == want
    everything = np.ones_like(mask)
    assert all(math.isnan(v) for v in ewg_terms(img, unknown=everything))
    # the default rule scores them as saturated: another number
    assert ewg_terms(img, saturated=mask) != want


def test_excluded_rule_scores_darker_renders_without_the_unknown_pixels():
    seed, t0, g0 = _window_seed()
    timers = {"synthesis": 0.0, "metric": 0.0}
    rule = RenderedMetric("newg", unknown_pixels="excluded")
    score = rule.scorer(seed, t0, g0, timers)
    dark, bright = (t0 / 4, g0), (min(2 * t0, 20000.0), g0)
    img, mask = seed.render(*dark, seed_exposure_us=t0, seed_gain_db=g0)
    snr = predict_snr_db(g0, level=0.18)
    assert score(*dark) == newg_prepared(img, snr, unknown=mask)
    assert score(*dark) != RenderedMetric("newg").scorer(seed, t0, g0, timers)(*dark)
    img, mask = seed.render(*bright, seed_exposure_us=t0, seed_gain_db=g0)
    assert mask is None and score(*bright) == newg_prepared(img, snr)


# -- what the review found (each broke once) --------------------------------------------

@needs_numba
def test_read_only_frames_give_the_same_values_without_a_new_compilation():
    # a 160x120 camera buffer is the seed itself (nothing to downsample), read-only
    f = _frame("office", size=(160, 120))
    img = f.image.copy()
    img.setflags(write=False)
    ro = prepare_seed(img, CURVES[1], max_side=160)
    assert ro.codes.flags.writeable and not np.shares_memory(ro.codes, img)  # Seed copied
    rw = prepare_seed(f.image, CURVES[1], max_side=160)
    timers = {"synthesis": 0.0, "metric": 0.0}
    a = RenderedMetric("newg").scorer(ro, 5000.0, 0.0, timers)(3000.0, 2.0)
    b = RenderedMetric("newg").scorer(rw, 5000.0, 0.0, timers)(3000.0, 2.0)
    assert a == b
    kern = _accel.kernels("gcac.metrics._entropy_numba")
    assert len(kern.lut_entropy.signatures) == 1          # the warm-up's type only
    big = _frame("office").image.copy()
    big.setflags(write=False)
    np.testing.assert_array_equal(downsample(big, 160), downsample(big.copy(), 160))
    down = _accel.kernels("gcac._downsample_numba")
    assert len(down._area4.signatures) == 1


def test_numpy_scalar_settings_score_as_the_render_path():
    seed, t0, g0 = _window_seed()
    timers = {"synthesis": 0.0, "metric": 0.0}
    score = RenderedMetric("newg").scorer(seed, np.float32(t0), np.float32(g0 + 0.3), timers)
    img, mask = seed.render(4000.0, 2.0, seed_exposure_us=np.float32(t0),
                            seed_gain_db=np.float32(g0 + 0.3))
    assert score(4000.0, 2.0) == newg_prepared(img, predict_snr_db(2.0, level=0.18),
                                               saturated=mask)


def test_an_acquisition_subclass_keeps_its_own_scores(monkeypatch):
    class Capped(GPMI):
        def scores(self, posterior):
            out = super().scores(posterior)
            out[posterior.var > 0.5] = -1e9
            return out
    rng = np.random.default_rng(2)
    gp = _filled(monkeypatch, True, rng.random((3, 2)), rng.normal(size=3))
    acq = Capped()
    i, _ = acq.argmax(gp, np.zeros(gp.var.shape[0], bool))
    assert gp.var[i] <= 0.5


def test_scaled_candidates_follow_a_read_only_view_whose_base_changes():
    base = grid_candidates().copy()
    view = base[:]
    view.setflags(write=False)
    GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=view)
    base[:, 0] *= 0.5
    gp = GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=view)
    ref = GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=view.copy())
    for g in (gp, ref):
        g.add((0.2, 0.5), 1.0)
    np.testing.assert_array_equal(gp.var, ref.var)
    base[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        GaussianProcess((0.1, 0.3), 1.0, 1e-3, candidates=view)


def test_unknown_mask_checks_and_combines_with_saturated():
    from gcac.metrics.ewg import ewg_terms
    seed, t0, g0 = _window_seed()
    img, mask = seed.render(t0 / 4, g0, seed_exposure_us=t0, seed_gain_db=g0)
    with pytest.raises(ValueError, match="unknown"):
        ewg_terms(img, unknown=mask[:-1])
    with pytest.raises(ValueError, match="unknown"):
        ewg_terms(img, unknown=mask.astype(np.uint8))
    none = np.zeros_like(mask)
    assert ewg_terms(img, unknown=none) == ewg_terms(img)
    assert ewg_terms(img, unknown=none, saturated=mask) == ewg_terms(img, saturated=mask)
    ring = np.zeros_like(mask)
    ring[:3] = True                                       # unknown top rows
    assert ewg_terms(img, unknown=ring, saturated=mask) != ewg_terms(img, unknown=ring)


def test_motion_rate_comes_from_the_newest_reliable_pair_when_read_late():
    from gcac.control.gt.blur import MotionBlur
    from gcac.types import Frame
    rng = np.random.default_rng(0)
    base = (rng.random((120, 160)) * 255).astype(np.uint8)
    base = cv2.GaussianBlur(base, (0, 0), 2)
    shots = [base, np.roll(base, 2, axis=1), np.roll(base, 6, axis=1),
             (rng.random((120, 160)) * 255).astype(np.uint8)]       # noise: no peak
    lazy, eager = MotionBlur(), MotionBlur()
    for i, img in enumerate(shots):
        f = Frame(img, 1000.0, 0.0, i * 33_333_333)
        seed = prepare_seed(img, CURVES[0], max_side=None)
        lazy.update(f, seed, full_width=160)
        eager.update(f, seed, full_width=160)
        eager.rate_px_s                                   # read every frame
        if i == 1:
            lazy.rate_px_s                                # read once, early
    assert lazy.rate_px_s == pytest.approx(eager.rate_px_s) == pytest.approx(120.0, rel=0.1)
