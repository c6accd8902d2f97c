"""Tests for gcac.evaluate.orb: ORB-SLAM's FAST threshold with its per-cell fallback."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from gcac.evaluate.orb import GridFastORB
from gcac.evaluate.tracking import make_orb


def _texture(h, w, amp, seed=0):
    """Blobs of ~4 px, peak-to-peak ``amp`` uint8 levels around 128."""
    rng = np.random.default_rng(seed)
    coarse = rng.random((h // 4 + 2, w // 4 + 2)).astype(np.float32)
    t = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)[:h, :w]
    t = (t - t.min()) / (t.max() - t.min())
    return 128.0 + amp * (t - 0.5)


@pytest.fixture(scope="module")
def half_dim():
    """Left half strong texture (~200 levels), right half dim texture (25 levels peak to peak)."""
    img = np.zeros((240, 320))
    img[:, :160] = _texture(240, 160, 200.0, seed=1)
    img[:, 160:] = _texture(240, 160, 25.0, seed=2)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _right(kps, x0=175.0):     # away from the seam between the halves
    return [k for k in kps if k.pt[0] > x0]


def test_fallback_finds_corners_where_threshold_20_finds_none(half_dim):
    fast20 = cv2.FastFeatureDetector_create(threshold=20).detect(half_dim)
    assert len(_right(fast20)) == 0 and len(fast20) > 100
    kps, desc = GridFastORB().detectAndCompute(half_dim, None)
    dim = _right(kps)
    assert len(dim) >= 50
    assert all(k.response < 20 for k in dim)            # found with the fallback threshold
    assert desc.shape == (len(kps), 32)
    # without the fallback (both thresholds 20) the dim half stays empty
    only20 = GridFastORB(min_threshold=20).detect(half_dim)
    assert len(_right(only20)) == 0 and len(only20) > 50


def test_cells_with_strong_corners_keep_only_those(half_dim):
    kps = GridFastORB().detect(half_dim)
    strong = [k for k in kps if k.pt[0] < 140.0]
    assert strong and all(k.response >= 20 for k in strong)


def test_score_cut_is_fast_20(half_dim):
    """The premise of the one-pass detection: FAST corners scoring >= 20 at threshold 7
    are the corners FAST finds at threshold 20."""
    at7 = cv2.FastFeatureDetector_create(threshold=7).detect(half_dim)
    at20 = cv2.FastFeatureDetector_create(threshold=20).detect(half_dim)
    assert ({k.pt for k in at7 if k.response >= 20} == {k.pt for k in at20})


def test_quota_and_spread():
    det = GridFastORB(n_features=500)
    assert det.level_quota().sum() == 500 and det.level_quota()[0] > det.level_quota()[1]
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 256, (240, 320), dtype=np.uint8)
    kps = det.detect(noise)
    assert 0 < len(kps) <= 500
    lev0 = np.array([k.pt for k in kps if k.octave == 0])
    # spread over the cells: no 30 px cell holds more than its share plus one round
    cells = np.unique(np.floor(lev0 / 30).astype(int), axis=0, return_counts=True)[1]
    assert cells.max() - cells.min() <= 1


def test_make_orb_options():
    assert isinstance(make_orb(), GridFastORB)
    fixed = make_orb(fast_threshold=5)
    assert isinstance(fixed, cv2.ORB) and fixed.getFastThreshold() == 5
    with pytest.raises(ValueError, match="fast_threshold"):
        make_orb(fast_threshold=0)
    with pytest.raises(ValueError, match="min_threshold"):
        GridFastORB(min_threshold=30)


def test_blank_and_tiny_images_give_no_keypoints():
    det = GridFastORB()
    assert det.detectAndCompute(np.full((240, 320), 90, np.uint8), None) == ([], None)
    assert det.detectAndCompute(np.full((20, 20), 90, np.uint8), None) == ([], None)
