"""The numba path of the metrics (the default) gives the OpenCV path's values.

Local entropy exactly or to 1e-6 on odd sizes, 1xN, Nx1, tiny, constant and
every-bin images; the fused EWG terms to 1e-6 relative; ``GCAC_NO_NUMBA=1`` and a
failing compile both fall back to OpenCV; importing gcac does not import numba.
"""
from __future__ import annotations

import importlib
import math
import subprocess
import sys
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcac import _accel

import gcac.metrics as M
from gcac.metrics._filters import _local_entropy_cv, local_entropy, numba_kernels
from gcac.metrics.ewg import ewg_terms

try:
    import numba  # noqa: F401
    HAVE_NUMBA = True
except ImportError:
    HAVE_NUMBA = False

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba does not import here (a default "
                                 "dependency); the OpenCV path is tested elsewhere")

SHAPES = [(1, 1), (1, 2), (2, 1), (2, 2), (3, 3), (1, 17), (23, 1), (4, 9), (7, 11),
          (13, 5), (5, 13), (31, 29), (120, 160)]


@pytest.fixture
def kernels(monkeypatch):
    monkeypatch.delenv("GCAC_NO_NUMBA", raising=False)
    mod = numba_kernels()
    assert mod is not None, "numba is installed but the kernels did not compile"
    return mod


def brute_entropy(gray, bins, window):
    """Per-pixel histogram of the reflect-padded window (cv2.BORDER_REFLECT), float64."""
    r = window // 2
    q = np.minimum(np.floor(gray.astype(np.float32) * np.float32(bins)), bins - 1).astype(int)
    h, w = q.shape

    def refl(p, n):
        if n == 1:
            return 0
        while p < 0 or p >= n:
            p = -p - 1 if p < 0 else 2 * n - 1 - p
        return p

    out = np.zeros((h, w))
    n = window * window
    for y in range(h):
        for x in range(w):
            vals = [q[refl(y + dy, h), refl(x + dx, w)]
                    for dy in range(-r, r + 1) for dx in range(-r, r + 1)]
            p = np.bincount(vals, minlength=bins) / n
            p = p[p > 0]
            out[y, x] = -(p * np.log2(p)).sum() / math.log2(min(n, bins))
    return out


def images(shape, rng):
    h, w = shape
    yield rng.random(shape, dtype=np.float32)
    yield np.full(shape, 0.3, np.float32)
    yield np.zeros(shape, np.float32)
    yield np.ones(shape, np.float32)  # I = 1 -> the last bin
    yield (np.arange(h * w, dtype=np.float32).reshape(shape) / max(h * w - 1, 1))


@needs_numba
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("bins,window", [(32, 5), (2, 3), (256, 5), (32, 7), (16, 15)])
def test_local_entropy_paths_agree(kernels, shape, bins, window):
    rng = np.random.default_rng(hash((shape, bins, window)) % 2**32)
    for gray in images(shape, rng):
        fast = kernels.local_entropy(gray, bins, window)
        slow = _local_entropy_cv(gray, bins=bins, window=window)
        assert fast.dtype == np.float32 and fast.shape == shape
        np.testing.assert_allclose(fast, slow, atol=1e-6, rtol=0)
        if min(shape) <= 7:
            np.testing.assert_allclose(fast, brute_entropy(gray, bins, window), atol=1e-6)


@needs_numba
def test_constant_image_entropy_is_exactly_zero(kernels):
    for shape in [(1, 1), (1, 9), (9, 1), (6, 6), (120, 160)]:
        for level in (0.0, 0.5, 1.0):
            gray = np.full(shape, level, np.float32)
            assert np.all(kernels.local_entropy(gray, 32, 5) == 0.0)
            assert np.all(_local_entropy_cv(gray) == 0.0)


@needs_numba
@pytest.mark.parametrize("bins,window", [(32, 5), (256, 15), (8, 3)])
def test_every_bin_used(kernels, bins, window):
    # each window holds as many distinct bins as it can: H = 1 where window^2 <= bins
    side = 40
    idx = np.arange(side * side).reshape(side, side)
    gray = ((idx * 7919) % bins + 0.5).astype(np.float32) / np.float32(bins)
    q = np.minimum(np.floor(gray * np.float32(bins)), bins - 1).astype(int)
    assert len(np.unique(q)) == bins
    fast = kernels.local_entropy(gray, bins, window)
    np.testing.assert_allclose(fast, _local_entropy_cv(gray, bins=bins, window=window),
                               atol=1e-6, rtol=0)
    np.testing.assert_allclose(fast, brute_entropy(gray, bins, window), atol=1e-6)
    assert fast.max() <= 1.0 + 1e-6 and fast.min() >= 0.0


@needs_numba
@settings(max_examples=40, deadline=None)
@given(h=st.integers(1, 12), w=st.integers(1, 12), bins=st.integers(2, 256),
       window=st.sampled_from([3, 5, 7, 9]), seed=st.integers(0, 2**31 - 1),
       levels=st.integers(1, 40))
def test_local_entropy_property(h, w, bins, window, seed, levels):
    # the module directly: hypothesis does not mix with the function-scoped fixture
    mod = importlib.import_module("gcac.metrics._entropy_numba")
    rng = np.random.default_rng(seed)
    gray = (rng.integers(0, levels + 1, (h, w)) / levels).astype(np.float32)
    np.testing.assert_allclose(mod.local_entropy(gray, bins, window),
                               _local_entropy_cv(gray, bins=bins, window=window), atol=1e-6,
                               rtol=0)


@needs_numba
@pytest.mark.parametrize("shape", [(1, 1), (1, 12), (12, 1), (3, 3), (7, 11), (120, 160)])
@pytest.mark.parametrize("params", [{}, {"bins": 16, "window": 3, "h_sat": 0.3},
                                    {"alpha": 8.0, "tau": 2.0, "window": 7}])
def test_ewg_terms_paths_agree(kernels, monkeypatch, shape, params):
    rng = np.random.default_rng(1)
    base = rng.random(shape, dtype=np.float32)
    flat = np.full(shape, 0.5, np.float32)
    clipped = np.clip(base * 2.0, 0.0, 1.0).astype(np.float32)  # saturated half
    for gray in (base, flat, clipped):
        for sat in (None, gray >= 1.0, rng.random(shape) < 0.3):
            fast = ewg_terms(gray, saturated=sat, **params)
            monkeypatch.setenv("GCAC_NO_NUMBA", "1")
            slow = ewg_terms(gray, saturated=sat, **params)
            monkeypatch.delenv("GCAC_NO_NUMBA")
            # G_t = sum W e + penalty can cancel: compare on the scale of its terms
            # (e_bar). 1e-5, not 1e-6: on 3x3 sigma_H is ~0.005 and W ~ exp(-(H-mu)^2 /
            # 2 sigma^2) amplifies the OpenCV path's ~1e-7 float32 entropy rounding ~40x
            # (the numba entropy is exact to ~1e-9); frames of real size agree to 1e-6
            # (test_public_metrics_agree_on_a_real_looking_frame).
            assert fast[1] == pytest.approx(slow[1], rel=1e-6, abs=1e-12)
            assert fast[0] == pytest.approx(slow[0], rel=1e-5, abs=1e-6 * slow[1] + 1e-12)


@needs_numba
def test_odd_layouts_use_the_compiled_kernels(kernels):
    # read-only, strided, float64 and non-bool inputs are converted, not recompiled for
    rng = np.random.default_rng(5)
    gray = rng.random((30, 41), dtype=np.float32)
    sat = rng.random((30, 41)) < 0.2
    before = {k: len(v.signatures) for k, v in
              (("entropy", kernels.entropy_map), ("combine", kernels.combine))}
    ro = gray.copy()
    ro.setflags(write=False)
    sat_ro = sat.copy()
    sat_ro.setflags(write=False)
    expect = ewg_terms(gray, saturated=sat)
    for g, m in ((ro, sat_ro), (gray.astype(np.float64), sat.astype(np.uint8)),
                 (np.asfortranarray(gray), np.asfortranarray(sat))):
        assert ewg_terms(g, saturated=m) == pytest.approx(expect, rel=1e-9)
        np.testing.assert_array_equal(kernels.local_entropy(g, 32, 5),
                                      kernels.local_entropy(gray, 32, 5))
    after = {k: len(v.signatures) for k, v in
             (("entropy", kernels.entropy_map), ("combine", kernels.combine))}
    assert after == before


@needs_numba
def test_public_metrics_agree_on_a_real_looking_frame(kernels, monkeypatch):
    rng = np.random.default_rng(2)
    img = (np.linspace(0, 300, 640)[None, :] + 40 * rng.standard_normal((480, 640)))
    img = np.clip(img, 0, 255).astype(np.uint8)  # a ramp saturating on the right
    fast = (M.ewg(img), M.newg(img, 25.0), M.newg(img), local_entropy(img[:50, :70] / 255.0))
    monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    slow = (M.ewg(img), M.newg(img, 25.0), M.newg(img), local_entropy(img[:50, :70] / 255.0))
    for a, b in zip(fast[:3], slow[:3]):
        assert a == pytest.approx(b, rel=1e-6)
    np.testing.assert_allclose(fast[3], slow[3], atol=1e-6)


def test_no_numba_env_forces_opencv(monkeypatch):
    monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    assert numba_kernels() is None
    gray = np.random.default_rng(3).random((9, 8), dtype=np.float32)
    np.testing.assert_array_equal(local_entropy(gray), _local_entropy_cv(gray))


def _broken_kernels():
    mod = types.ModuleType("gcac.metrics._entropy_numba")

    def warmup():
        raise RuntimeError("numba.core.errors.TypingError: simulated compile failure")
    mod.warmup = warmup
    return mod


@pytest.mark.parametrize("failure", ["import", "compile"])
def test_failed_numba_falls_back_and_is_remembered(monkeypatch, failure):
    import gcac.metrics as package
    monkeypatch.delenv("GCAC_NO_NUMBA", raising=False)
    monkeypatch.delitem(_accel._LOADED, "gcac.metrics._entropy_numba", raising=False)
    monkeypatch.delattr(package, "_entropy_numba", raising=False)
    # None in sys.modules: the import fails as with numba missing; or a compile error
    monkeypatch.setitem(sys.modules, "gcac.metrics._entropy_numba",
                        None if failure == "import" else _broken_kernels())
    assert numba_kernels() is None
    assert _accel._LOADED["gcac.metrics._entropy_numba"] is None   # the failure remembered
    monkeypatch.delitem(sys.modules, "gcac.metrics._entropy_numba")
    assert numba_kernels() is None  # remembered: no retry in this process
    gray = np.random.default_rng(4).random((10, 10), dtype=np.float32)
    np.testing.assert_array_equal(local_entropy(gray), _local_entropy_cv(gray))
    g_t, e_bar = ewg_terms(gray)
    assert math.isfinite(g_t) and e_bar > 0


def test_importing_gcac_does_not_import_numba():
    code = ("import sys, gcac, gcac.metrics, gcac.control, gcac.metrics.newg; "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
