"""Metrics: hand-computed values on tiny images, formula pieces, properties, registry."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import gcac.metrics as M
from gcac.metrics._filters import (activation, entropy_weight, gradient_energy,
                                   local_entropy, quantize)
from gcac.metrics.ewg import ewg_terms
from gcac.metrics.newg import newg_prepared
from gcac.metrics.zhang2017 import soft_percentile_weights

LOG2_25 = math.log2(25)


def h2(*counts):
    """Normalised entropy of a 25-sample window with these bin counts (by hand)."""
    n = sum(counts)
    return -sum(c / n * math.log2(c / n) for c in counts if c) / LOG2_25


def texture(shape=(120, 160), seed=0, lo=0.2, hi=0.8, blur=2.0):
    """A smooth random texture in [lo, hi], float32."""
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), blur)
    t = (t - t.min()) / (t.max() - t.min())
    return (lo + (hi - lo) * t).astype(np.float32)


# ---------------------------------------------------------------- hand-computed values

def test_ramp_gradient_is_slope_exactly():
    a = 0.01
    ramp = np.tile(np.float32(a) * np.arange(12, dtype=np.float32), (9, 1))
    e = gradient_energy(ramp)
    np.testing.assert_allclose(e[:, 1:-1], a * a, rtol=1e-5)
    # reflecting border: the outer column sees (I1 - I0) / 2 = a / 2
    np.testing.assert_allclose(e[:, 0], (a / 2) ** 2, rtol=1e-5)
    # vertical ramp: d_y = a
    np.testing.assert_allclose(gradient_energy(ramp.T.copy())[1:-1, :], a * a, rtol=1e-5)


def test_ramp_scharr_gradient_is_slope_exactly():
    a = 0.02
    ramp = np.tile(np.float32(a) * np.arange(10, dtype=np.float32), (7, 1))
    np.testing.assert_allclose(gradient_energy(ramp, kernel="scharr")[:, 1:-1], a * a,
                               rtol=1e-5)


def test_ramp_one_bin_per_column_entropy():
    # column x sits in bin x: a 5x5 window sees 5 bins with 5 pixels each
    ramp = np.tile(((np.arange(12) + 0.5) / 32).astype(np.float32), (9, 1))
    assert np.array_equal(quantize(ramp, 32)[0], np.arange(12))
    h = local_entropy(ramp)
    np.testing.assert_allclose(h[:, 2:-2], math.log2(5) / LOG2_25, rtol=1e-6)
    # border, reflect: columns (1, 0, 0, 1, 2) -> counts 10, 10, 5
    np.testing.assert_allclose(h[:, 0], h2(10, 10, 5), rtol=1e-6)
    np.testing.assert_allclose(h[:, 1], h2(10, 5, 5, 5), rtol=1e-6)


def test_step_pieces_and_ewg_by_hand():
    lo, hi = 0.2, 0.8
    step = np.full((10, 10), lo, np.float32)
    step[:, 5:] = hi
    e = gradient_energy(step)
    edge = (hi - lo) * 4 / 8  # Sobel / 8 across a step, both sides of it
    expect_e = np.zeros(10)
    expect_e[[4, 5]] = edge ** 2
    np.testing.assert_allclose(e, np.tile(expect_e, (10, 1)), atol=1e-7)
    # local entropy depends only on how many of the 5 window columns are left of the edge
    left_cols = [5, 5, 5, 4, 3, 2, 1, 0, 0, 0]
    expect_h = np.array([h2(5 * k, 25 - 5 * k) for k in left_cols])
    h = local_entropy(step)
    np.testing.assert_allclose(h, np.tile(expect_h, (10, 1)), atol=1e-6)
    # EWG from the hand-made maps (SPEC 1 formula written out here)
    H = np.tile(expect_h, (10, 1))
    E = np.tile(expect_e, (10, 1))
    phi = np.exp(-0.5 * ((H - H.mean()) / H.std()) ** 2)
    W = phi / phi.sum()
    pi = 2 / (1 + np.exp(-(16 * H - 4))) - 1
    expect = (W * E).sum() + (pi * (H < 0.05) * W).sum() * E.mean()
    assert expect < (W * E).sum()  # the flat (saturated-like) sides are penalised
    assert M.ewg(step) == pytest.approx(expect, rel=1e-5)
    assert M.ewg_prepared(step) == pytest.approx(expect, rel=1e-5)
    snr = 26.0
    assert M.newg(step, snr) == pytest.approx(expect - (1 - snr / 20) * E.mean() / 5, rel=1e-5)


def test_checkerboard_pieces():
    y, x = np.mgrid[:9, :11]
    board = np.where((x + y) % 2 == 0, 0.25, 0.75).astype(np.float32)
    e = gradient_energy(board)
    # inside: columns x-1 and x+1 have the same colour; at a reflected border the
    # [1, 2, 1] smoothing of (a, b, a) and (b, a, b) gives the same 2a + 2b: no gradient,
    # except at the corners, reflected both ways: [[a, a, b], [a, a, b], [b, b, a]]
    # -> d_x = d_y = 2 (b - a) / 8
    corners = (slice(None, None, 8), slice(None, None, 10))
    expect = np.zeros_like(e)
    expect[corners] = 2 * (2 * 0.5 / 8) ** 2
    np.testing.assert_allclose(e, expect, atol=1e-9)
    h = local_entropy(board)
    np.testing.assert_allclose(h[2:-2, 2:-2], h2(13, 12), rtol=1e-6)


def test_constant_image_scores_zero_and_uniform_weight():
    flat = np.full((20, 30), 0.4, np.float32)
    d = M.ewg_details(flat)
    assert np.all(d["local_entropy"] == 0)
    np.testing.assert_allclose(d["weight"], 1 / flat.size)
    assert d["mask"].all()
    assert d["value"] == 0.0 and M.newg(flat, 10.0) == 0.0


def test_activation_formula():
    h = np.linspace(0, 1, 11, dtype=np.float32)
    expect = 2 / (1 + np.exp(-(16 * h.astype(np.float64) - 4))) - 1
    np.testing.assert_allclose(activation(h), expect, atol=1e-6)
    assert activation(np.float32([0.0]))[0] == pytest.approx(-0.964, abs=1e-3)


def test_entropy_weight_is_normalised_gaussian():
    h = np.array([[0.1, 0.5, 0.5, 0.9]], np.float32)
    w = entropy_weight(h)
    mu, sd = h.mean(), h.std()
    phi = np.exp(-0.5 * ((h - mu) / sd) ** 2)
    np.testing.assert_allclose(w, phi / phi.sum(), rtol=1e-5)
    assert w.sum() == pytest.approx(1.0, abs=1e-6)
    assert w[0, 1] > w[0, 0]  # the sign of the exponent: near the mean weighs more


def test_shim2014_by_hand():
    lo, hi = 0.2, 0.8
    step = np.full((10, 10), lo, np.float32)
    step[:, 5:] = hi
    m = 2 * (hi - lo) * 4 / 8  # gradient scaled so a full-scale step is 1
    expect = math.log(1e3 * (m - 0.06) + 1) / math.log(1e3 * 0.94 + 1)
    mp = M.shim2014_map(step)
    np.testing.assert_allclose(mp[:, [4, 5]], expect, rtol=1e-5)
    assert np.all(mp[:, [0, 1, 2, 3, 6, 7, 8, 9]] == 0)
    assert M.shim2014(step) == pytest.approx(20 * expect, rel=1e-5)
    full = np.zeros((6, 6), np.float32)
    full[:, 3:] = 1.0
    assert M.shim2014_map(full)[0, 2] == pytest.approx(1.0)


def test_zhang2017_weights_and_value():
    w = soft_percentile_weights(10, p=0.7, k=5)
    raw = np.array([math.sin(math.pi * i / (2 * 6)) ** 5 for i in range(7)]
                   + [math.sin(math.pi / 2 - math.pi * (i - 7 + 1) / (2 * 3)) ** 5
                      for i in range(7, 10)])
    np.testing.assert_allclose(w, raw / raw.sum(), atol=1e-12)
    assert np.argmax(w) in (6, 7) and w[0] == 0 and w[-1] == pytest.approx(0, abs=1e-12)
    img = texture((40, 50))
    d = M.zhang2017_details(img)
    assert np.all(np.diff(d["sorted_energy"]) >= 0)
    assert d["value"] == pytest.approx(float(d["weight"] @ d["sorted_energy"]))
    # a soft 70th percentile sits between the median and the maximum
    e = d["sorted_energy"]
    assert np.median(e) < d["value"] < e.max()


def test_mean_intensity_and_entropy_by_hand():
    img = np.zeros((4, 4), np.uint8)
    img[:, 2:] = 255
    assert M.mean_intensity(img) == pytest.approx(0.0, abs=1e-7)
    assert M.mean_intensity(img, target=0.2) == pytest.approx(0.3, abs=1e-6)
    assert M.entropy(img) == pytest.approx(1.0)
    four = np.array([[0, 64], [128, 255]], np.uint8)
    assert M.entropy(four) == pytest.approx(2.0)
    assert M.entropy(np.full((5, 5), 7, np.uint8)) == 0.0
    assert M.entropy(np.arange(256, dtype=np.uint8).reshape(16, 16), max_side=None) == \
        pytest.approx(8.0)


# ---------------------------------------------------------------- fast path == public path

def test_prepared_paths_agree_with_public_and_details():
    img = texture()
    assert M.ewg_prepared(img) == pytest.approx(M.ewg(img), rel=1e-6)
    assert M.ewg_details(img)["value"] == pytest.approx(M.ewg(img), rel=1e-5)
    assert newg_prepared(img, 25.0) == pytest.approx(M.newg(img, 25.0), rel=1e-6)
    d = M.newg_details(img, 25.0)
    assert d["value"] == pytest.approx(M.newg(img, 25.0), rel=1e-5)
    assert d["g_k"] == pytest.approx((1 - 25 / 20) * d["e_bar"])
    assert M.newg.newg_prepared is newg_prepared  # gcac.metrics.newg.newg_prepared resolves


def test_saturated_mask_forces_entropy_to_zero():
    img = texture()
    sat = np.zeros(img.shape, bool)
    sat[:, :40] = True
    g_t, e_bar = ewg_terms(img)
    g_t_sat, e_bar_sat = ewg_terms(img, saturated=sat)
    assert e_bar_sat == e_bar
    assert g_t_sat < g_t
    d = M.ewg_details(img, saturated=sat)
    assert np.all(d["local_entropy"][sat] == 0) and d["mask"][sat].all()
    assert d["value"] == pytest.approx(g_t_sat, rel=1e-5)
    assert newg_prepared(img, 20.0, saturated=sat) == pytest.approx(g_t_sat, rel=1e-6)
    with pytest.raises(ValueError, match="saturated"):
        M.ewg_details(img, saturated=sat[:10])


def test_newg_snr_term_signs():
    img = texture()
    e = M.ewg(img)
    assert M.newg(img, 20.0) == pytest.approx(e, rel=1e-6)  # SNR_ref: no penalty
    assert M.newg(img, 10.0) < e < M.newg(img, 30.0)  # not clipped above SNR_ref
    assert M.newg(img, 10.0, kappa=10.0) > M.newg(img, 10.0)


# ---------------------------------------------------------------- properties

def test_saturated_exposure_scores_lower():
    scene = texture((240, 320), seed=1, lo=0.05, hi=0.6)
    over = np.clip(scene * 4.0, 0, 1).astype(np.float32)
    assert (over >= 1).mean() > 0.5
    for name in ("ewg", "newg"):
        fn = M.get(name)
        assert fn(over) < fn(scene), name


def test_noise_lowers_the_snr_term_at_same_brightness():
    """Noise at the same brightness: the estimated SNR falls and NEWG loses against EWG.

    NEWG itself need not fall on a real noisy image: noise adds gradient energy, and
    the SNR term weighs only ``(1 - SNR/20) e_bar / kappa`` against it (on this smooth
    texture NEWG rises with noise; the controller avoids this by predicting the SNR from
    the gain for a synthesized image that carries the seed's noise, next test).
    """
    rng = np.random.default_rng(3)
    scene = texture((240, 320), seed=2, lo=0.2, hi=0.7, blur=3.0)
    snr, gap = [], []
    for sigma in (0.0, 0.01, 0.03, 0.06):
        noisy = np.clip(scene + rng.normal(0, sigma, scene.shape), 0, 1).astype(np.float32)
        assert abs(noisy.mean() - scene.mean()) < 0.01
        d = M.newg_details(noisy)
        snr.append(d["snr_db"])
        gap.append(d["value"] - d["g_t"])
        print(f"sigma {sigma}: SNR {d['snr_db']:.1f} dB, EWG {d['g_t']:.3g}, "
              f"NEWG {d['value']:.3g}")
    assert np.all(np.diff(snr) < 0)
    assert np.all(np.diff(gap) < 0)


def test_higher_gain_lowers_newg_of_the_same_image():
    from gcac.noise import predict_snr_db
    img = texture()
    values = [newg_prepared(img, predict_snr_db(g)) for g in (0.0, 6.0, 12.0)]
    assert values[0] > values[1] > values[2]
    # the gain enters only through the SNR penalty: without it (kappa -> inf) every gain
    # gives EWG's value (the line here compared ewg(img) with itself, which cannot fail)
    from gcac.metrics.ewg import ewg_prepared
    no_penalty = [newg_prepared(img, predict_snr_db(g), kappa=1e12) for g in (0.0, 6.0, 12.0)]
    assert no_penalty == pytest.approx([ewg_prepared(img)] * 3, rel=1e-9)


@pytest.mark.parametrize("name", ["ewg", "newg", "zhang2017", "mean_intensity", "entropy"])
def test_invariant_to_image_size_up_to_downsampling(name):
    base = (texture((240, 320), seed=4, blur=4.0) * 255).round().astype(np.uint8)
    big = cv2.resize(base, (640, 480), interpolation=cv2.INTER_LINEAR)
    kwargs = {"snr_db": 25.0} if name == "newg" else {}
    a = M.get(name)(base, **kwargs)
    b = M.get(name)(big, **kwargs)
    assert b == pytest.approx(a, rel=0.1, abs=1e-3 * abs(a) + 1e-9), (a, b)


def test_metrics_rank_exposures_of_a_scene():
    """Under-, well- and over-exposed versions: gradient metrics prefer the middle."""
    radiance = texture((120, 160), seed=5, lo=0.02, hi=1.0, blur=1.5) ** 2
    shots = [np.clip(radiance * k, 0, 1).astype(np.float32) for k in (0.05, 1.0, 20.0)]
    for name in ("ewg", "newg", "shim2014", "zhang2017"):
        fn = M.get(name)
        kw = {"snr_db": 30.0} if name == "newg" else {}
        under, mid, over = (fn(s, **kw) for s in shots)
        assert mid > under and mid > over, name
    dist = [M.mean_intensity(s) for s in shots]
    assert dist[1] < dist[0] and dist[1] < dist[2]


# ---------------------------------------------------------------- registry

def test_registry():
    assert set(M.names()) == {"newg", "ewg", "shim2014", "zhang2017", "mean_intensity",
                              "entropy"}
    assert M.get("newg") is M.newg and M.get("entropy") is M.entropy
    assert M.higher_is_better("newg") and not M.higher_is_better("mean_intensity")
    img = texture()
    for name in M.names():
        v = M.get(name)(img)
        assert isinstance(v, float) and math.isfinite(v)
        sign = 1 if M.higher_is_better(name) else -1
        assert M.objective(name)(img) == pytest.approx(sign * v)
    with pytest.raises(ValueError, match="unknown metric 'nope'.*newg"):
        M.get("nope")
    with pytest.raises(ValueError, match="unknown metric"):
        M.higher_is_better(None)


def brute_local_entropy(gray, bins, window):
    """Direct per-pixel histogram entropy with a reflecting ('symmetric') border."""
    r = window // 2
    q = np.minimum(np.floor(gray.astype(np.float64) * bins), bins - 1).astype(int)
    qp = np.pad(q, r, mode="symmetric")
    out = np.empty(gray.shape)
    for y in range(gray.shape[0]):
        for x in range(gray.shape[1]):
            c = np.bincount(qp[y:y + window, x:x + window].ravel(), minlength=bins)
            p = c[c > 0] / c.sum()
            out[y, x] = -(p * np.log2(p)).sum() / math.log2(min(window * window, bins))
    return out


@pytest.mark.parametrize("bins, window, shape", [(32, 5, (13, 17)), (8, 3, (6, 9)),
                                                 (256, 7, (12, 10)), (2, 5, (7, 11)),
                                                 (32, 5, (4, 40))])
def test_local_entropy_matches_brute_force(bins, window, shape):
    gray = np.random.default_rng(bins + window).random(shape).astype(np.float32)
    gray[0, 0], gray[-1, -1] = 0.0, 1.0
    np.testing.assert_allclose(local_entropy(gray, bins=bins, window=window),
                               brute_local_entropy(gray, bins, window), atol=2e-6)
