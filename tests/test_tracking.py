"""Tests for gcac.evaluate.tracking: ORB/RANSAC pairs, KLT tracks, stream statistics."""
from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from gcac.evaluate.tracking import (KLTTracker, PairResult, evaluate_stream, make_orb,
                                    relative_homographies, to_uint8, track_pair)
from gcac.types import Frame

SIZE = (320, 240)  # (width, height) as OpenCV wants it


def _scene(seed: int = 0, h: int = 400, w: int = 520) -> np.ndarray:
    """Smooth random blobs at two scales, float in [0, 1] (bigger than a view)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w), np.float32)
    for cell, amp in ((8, 0.5), (24, 0.35)):
        coarse = rng.random((h // cell + 2, w // cell + 2)).astype(np.float32)
        img += amp * cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)[:h, :w]
    return (img - img.min()) / (img.max() - img.min())


def _view(scene, h_map, *, seed, noise=0.01):
    """The camera's float view: scene warped by ``h_map`` (scene -> image), 0.1..0.9 + noise."""
    out = cv2.warpPerspective(scene, h_map, SIZE, flags=cv2.INTER_LINEAR)
    out = 0.1 + 0.8 * out + np.random.default_rng(seed).normal(0.0, noise, out.shape)
    return np.clip(out, 0.0, 1.0)


def _u8(x, gain=1.0):
    return np.clip(np.rint(x * 255.0 * gain), 0, 255).astype(np.uint8)


def _shift(dx, dy):
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def scene():
    return _scene()


@pytest.fixture(scope="module")
def pair(scene):
    """Two float views related by a known rotation + translation ``m`` (prev -> curr)."""
    h0 = _shift(-60.0, -60.0)
    a = np.deg2rad(2.0)
    m = np.array([[np.cos(a), -np.sin(a), 5.0], [np.sin(a), np.cos(a), -3.0], [0.0, 0.0, 1.0]])
    return _view(scene, h0, seed=1), _view(scene, m @ h0, seed=2), m


@pytest.fixture(scope="module")
def pan(scene):
    """A smooth pan of 20 frames (1.5 px, 0.5 px per frame) with its true homographies."""
    frames, hs, prev = [], [], None
    for i in range(20):
        h = _shift(-60.0 - 1.5 * i, -60.0 - 0.5 * i)
        frames.append(_u8(_view(scene, h, seed=10 + i)))
        if prev is not None:
            hs.append(h @ np.linalg.inv(prev))
        prev = h
    return frames, hs


# ----------------------------------------------------------------------------- pairs

def test_textured_pair_tracks_with_small_motion_error(pair):
    p, c, m = pair
    r = track_pair(_u8(p), _u8(c), true_h=m)
    assert r.n_keypoints >= 500
    assert r.n_matches >= r.n_inliers >= 200
    assert r.motion_error_px < 1.0
    assert r.homography.shape == (3, 3)
    np.testing.assert_allclose(r.homography[:2, :2], m[:2, :2], atol=0.01)
    assert not r.failed()


@pytest.mark.parametrize("spoil", [lambda x: _u8(x, 0.03),   # dark, quantized to ~7 levels
                                   lambda x: _u8(x, 30.0)],  # saturated, clipped
                         ids=["dark", "saturated"])
def test_dark_or_saturated_pair_is_a_failure(pair, spoil):
    p, c, m = pair
    good = track_pair(_u8(p), _u8(c), true_h=m)
    bad = track_pair(spoil(p), spoil(c), true_h=m)
    assert bad.n_inliers < good.n_inliers / 4
    assert bad.failed()
    stats = evaluate_stream([spoil(p), spoil(c)], true_h=[m])
    assert stats.failures == 1 and stats.failure_rate == 1.0


def test_darker_gives_fewer_inliers(pair):
    p, c, m = pair
    bright = track_pair(_u8(p), _u8(c), true_h=m).n_inliers
    dim = track_pair(_u8(p, 0.3), _u8(c, 0.3), true_h=m).n_inliers
    assert dim < bright


def test_pure_noise_pair_is_a_failure():
    rng = np.random.default_rng(5)
    a, b = (rng.integers(0, 256, (240, 320), dtype=np.uint8) for _ in range(2))
    r = track_pair(a, b)
    assert r.n_keypoints >= 500  # plenty of corners, none consistent
    assert r.n_inliers < 30 and r.failed()
    assert math.isnan(r.motion_error_px)


def test_wrong_true_h_gives_large_motion_error(pair):
    p, c, m = pair
    wrong = m.copy()
    wrong[0, 2] += 12.0
    r = track_pair(_u8(p), _u8(c), true_h=wrong)
    assert r.n_inliers >= 200
    assert 10.0 < r.motion_error_px < 14.0
    assert r.failed()
    assert evaluate_stream([_u8(p), _u8(c)], true_h=[wrong]).failures == 1


def test_failed_thresholds():
    r = PairResult(n_keypoints=100, keypoints=(100, 120), n_matches=50, n_inliers=40,
                   homography=np.eye(3), motion_error_px=float("nan"))
    assert not r.failed() and not r.failed(rule="grid")
    assert r.failed(min_inliers=41) and r.failed(rule="grid", min_inliers=41)
    inf = PairResult(n_keypoints=100, keypoints=(100, 120), n_matches=50, n_inliers=40,
                     homography=None, motion_error_px=float("inf"),
                     support_error_px=float("inf"))
    assert inf.failed() and inf.failed(rule="grid")
    # the rules judge different numbers: far off on the grid, right on the inliers
    far = PairResult(n_keypoints=100, keypoints=(100, 120), n_matches=50, n_inliers=40,
                     homography=np.eye(3), motion_error_px=13.0, support_error_px=0.4)
    assert not far.failed() and far.failed(rule="grid")
    assert far.failed(max_support_error_px=0.3)
    with pytest.raises(ValueError, match="rule"):
        far.failed(rule="corners")


@pytest.mark.parametrize("kind", ["uint8", "uint16", "float32", "float64", "bgr"])
def test_dtypes_give_the_same_result(pair, kind):
    p, c, m = pair
    ref = track_pair(_u8(p), _u8(c), true_h=m)

    def conv(x):
        u = _u8(x)
        if kind == "uint8":
            return u
        if kind == "uint16":
            return np.rint(u.astype(np.float64) * 4095.0 / 255.0).astype(np.uint16)
        if kind == "bgr":
            return np.dstack([u, u, u])
        return (u / 255.0).astype(kind)

    r = track_pair(conv(p), conv(c), true_h=m, bits=12 if kind == "uint16" else None)
    assert (r.n_inliers, r.n_matches) == (ref.n_inliers, ref.n_matches)
    assert r.motion_error_px == pytest.approx(ref.motion_error_px)


def test_to_uint8_conversions():
    f = np.array([[0.0, 0.5, 1.0]])
    np.testing.assert_array_equal(to_uint8(f), [[0, 128, 255]])
    np.testing.assert_array_equal(to_uint8(np.array([[0, 4095]], np.uint16), bits=12), [[0, 255]])
    assert to_uint8(np.zeros((4, 5, 3), np.uint8)).shape == (4, 5)


def test_custom_detector(pair):
    p, c, m = pair
    few = track_pair(_u8(p), _u8(c), true_h=m, detector=make_orb(n_features=100))
    assert few.n_keypoints <= 100
    assert few.n_inliers < track_pair(_u8(p), _u8(c), true_h=m).n_inliers


# ----------------------------------------------------------------------------- KLT

def test_klt_track_length_on_smooth_pan_is_close_to_n(pan):
    frames, _ = pan
    klt = KLTTracker()
    counts = [klt.update(f) for f in frames]
    assert klt.mean_track_length >= 0.8 * len(frames)
    assert counts[0] == klt.max_tracks and min(counts) >= klt.min_tracks
    np.testing.assert_array_equal(klt.tracks_per_frame, counts)


def test_klt_on_noise_has_short_tracks():
    rng = np.random.default_rng(3)
    klt = KLTTracker()
    for _ in range(10):
        klt.update(rng.integers(0, 256, (240, 320), dtype=np.uint8))
    assert klt.mean_track_length < 3.0
    klt.reset()
    assert klt.n_tracks == 0 and math.isnan(klt.mean_track_length)


def test_klt_rejects_size_change_and_bad_options():
    klt = KLTTracker()
    klt.update(np.zeros((240, 320), np.uint8))
    with pytest.raises(ValueError, match="size"):
        klt.update(np.zeros((120, 160), np.uint8))
    with pytest.raises(ValueError, match="min_tracks"):
        KLTTracker(min_tracks=500, max_tracks=100)


# ----------------------------------------------------------------------------- streams

def test_stream_on_pan(pan):
    frames, hs = pan
    stats = evaluate_stream(frames, true_h=hs)
    assert stats.n_frames == len(frames)
    assert stats.inliers.shape == stats.failed.shape == (len(frames) - 1,)
    assert stats.klt_tracks.shape == (len(frames),)
    assert stats.failures == 0 and stats.failure_rate == 0.0
    assert stats.median_inliers >= 200 and stats.mean_inliers >= 200
    assert stats.mean_motion_error_px < 1.0
    assert stats.mean_track_length >= 0.8 * len(frames)
    d = stats.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["failures"] == 0 and len(d["inliers"]) == len(frames) - 1
    assert "inliers" not in stats.to_dict(per_frame=False)


def test_relative_homographies(pan):
    _, hs = pan
    maps = [_shift(-60.0 - 1.5 * i, -60.0 - 0.5 * i) for i in range(len(hs) + 1)]
    rel = relative_homographies(maps)
    assert len(rel) == len(hs)
    np.testing.assert_allclose(rel, hs, atol=1e-12)
    np.testing.assert_allclose(rel[0], _shift(-1.5, -0.5), atol=1e-12)
    with pytest.raises(ValueError, match=r"map_to_image\[1\]"):
        relative_homographies([np.eye(3), np.eye(2)])


def test_stream_without_truth_and_with_frames(pan):
    frames, _ = pan
    stack = np.stack(frames[:4])
    stats = evaluate_stream(stack, keep_pairs=True)
    assert np.all(np.isnan(stats.motion_error_px)) and math.isnan(stats.mean_motion_error_px)
    assert stats.failures == 0 and len(stats.pairs) == 3
    assert stats.to_dict()["mean_motion_error_px"] is None
    wrapped = [Frame(f, exposure_us=5000.0, gain_db=0.0) for f in frames[:4]]
    np.testing.assert_array_equal(evaluate_stream(wrapped).inliers, stats.inliers)


def test_stream_mixes_good_and_bad_pairs(pair):
    p, c, m = pair
    frames = [_u8(p), _u8(c), _u8(c, 0.03)]
    stats = evaluate_stream(frames)
    np.testing.assert_array_equal(stats.failed, [False, True])
    assert stats.failures == 1 and stats.failure_rate == 0.5


def test_deterministic(pan):
    frames, hs = pan
    a = evaluate_stream(frames[:6], true_h=hs[:5])
    cv2.randu(np.empty((64, 64), np.uint8), 0, 255)  # move OpenCV's global RNG on
    b = evaluate_stream(frames[:6], true_h=hs[:5])
    np.testing.assert_array_equal(a.inliers, b.inliers)
    np.testing.assert_array_equal(a.motion_error_px, b.motion_error_px)
    assert a.mean_track_length == b.mean_track_length


@pytest.mark.parametrize("shape", [(1, 1), (1, 300), (8, 8), (240, 320)])
def test_featureless_or_tiny_frames_fail_without_crashing(shape):
    frames = [np.full(shape, 128, np.uint8)] * 3
    stats = evaluate_stream(frames, true_h=[np.eye(3)] * 2)
    assert stats.failures == 2 and np.all(stats.inliers == 0)
    assert np.all(np.isinf(stats.motion_error_px)) and math.isnan(stats.mean_motion_error_px)
    assert math.isnan(stats.mean_track_length)
    json.dumps(stats.to_dict(), allow_nan=False)


# ----------------------------------------------------------------------------- bad input

def test_bad_input_errors(pair):
    p, c, m = pair
    a, b = _u8(p), _u8(c)
    with pytest.raises(ValueError, match="at least 2"):
        evaluate_stream([])
    with pytest.raises(ValueError, match="at least 2"):
        evaluate_stream([a])
    with pytest.raises(ValueError, match="size"):
        evaluate_stream([a, b[:100]])
    with pytest.raises(ValueError, match="size"):
        track_pair(a, b[:, :100])
    with pytest.raises(ValueError, match="shape"):
        track_pair(a, b, true_h=np.eye(3)[:2])
    with pytest.raises(ValueError, match="shape"):
        evaluate_stream([a, b], true_h=np.eye(3))
    with pytest.raises(ValueError, match="len"):
        evaluate_stream([a, b, a], true_h=[m])
    with pytest.raises(ValueError, match="finite"):
        evaluate_stream([a, b], true_h=[np.full((3, 3), np.nan)])
    with pytest.raises(ValueError, match="invertible"):
        track_pair(a, b, true_h=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        track_pair(np.full((240, 320), np.nan), b)
    with pytest.raises(ValueError, match=r"frames\[1\]"):
        evaluate_stream([a, np.zeros((240, 320), np.int32)])
    with pytest.raises(ValueError, match="ratio"):
        track_pair(a, b, ratio=1.5)
    with pytest.raises(ValueError, match="min_inliers"):
        evaluate_stream([a, b], min_inliers=-1)
