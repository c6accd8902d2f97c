"""Tests for gcac.evaluate.pair_rule: the pair rule on inputs with a known answer."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from gcac.evaluate import pair_rule as pr
from gcac.evaluate.tracking import PairResult, evaluate_stream

W, H = 640, 480
K = np.array([[500.0, 0.0, (W - 1) / 2], [0.0, 500.0, (H - 1) / 2], [0.0, 0.0, 1.0]])


def _rot(axis, deg):
    r, _ = cv2.Rodrigues(np.asarray(axis, float) / np.linalg.norm(axis) * np.deg2rad(deg))
    return r


def _pose(r=np.eye(3), c=(0.0, 0.0, 0.0)):
    """Camera-to-world pose with rotation ``r`` (camera axes in world) at centre ``c``."""
    p = np.eye(4)
    p[:3, :3], p[:3, 3] = r, c
    return p


def _patch_points(n=200, seed=0, centre=(400.0, 150.0), half=30.0):
    """Points in a 60 x 60 px patch (~1 % of the image): the support an estimate has."""
    rng = np.random.default_rng(seed)
    return np.asarray(centre) + rng.uniform(-half, half, (n, 2))


def _apply(h, xy):
    q = np.c_[xy, np.ones(len(xy))] @ h.T
    return q[:, :2] / q[:, 2:]


@pytest.fixture(scope="module")
def h_true():
    return pr.rotation_homography(K, _rot([0.2, 1.0, 0.1], 1.5))


# ----------------------------------------------------------------------------- homography

def test_right_estimate_passes(h_true):
    xy0 = _patch_points()
    xy1 = _apply(h_true, xy0) + np.random.default_rng(1).normal(0, 0.3, xy0.shape)
    h_est, mask = cv2.findHomography(xy0, xy1, cv2.RANSAC, 3.0)
    inl = mask.ravel().astype(bool)
    err = pr.support_error_px(h_est, h_true, xy0[inl])
    assert err < 0.5
    assert not pr.wrong_where_supported(err)
    assert not pr.too_few_inliers(int(inl.sum()))


def test_wrong_where_supported_fails(h_true):
    xy0 = _patch_points()
    shifted = np.array([[1.0, 0, 4.0], [0, 1.0, 0], [0, 0, 1.0]]) @ h_true   # 4 px off
    err = pr.support_error_px(shifted, h_true, xy0)
    assert err == pytest.approx(4.0, abs=1e-6)
    assert pr.wrong_where_supported(err)
    r = PairResult(n_keypoints=500, keypoints=(500, 500), n_matches=200, n_inliers=200,
                   homography=shifted, motion_error_px=4.0, support_error_px=err)
    assert r.failed() and not r.failed(rule="grid")


def test_error_only_far_from_the_inliers_passes(h_true):
    """An estimate right on its patch but bent away from it (what an 8-parameter fit to a
    few per cent of the image does): the old grid rule fails it, the support rule not."""
    xy0 = _patch_points()
    c = np.array([[1.0, 0, -400.0], [0, 1.0, -150.0], [0, 0, 1.0]])      # patch centre -> 0
    bend = np.linalg.inv(c) @ np.array([[1.0, 0, 0], [0, 1.0, 0], [1e-4, 5e-5, 1.0]]) @ c
    h_est = h_true @ bend
    support = pr.support_error_px(h_est, h_true, xy0)
    grid = pr.grid_error_px(h_est, h_true, (H, W))
    assert support < 0.5 and grid > 5.0
    assert not pr.wrong_where_supported(support)
    assert pr.grid_rule_failed(200, grid)
    # the fitted rotation sees the whole image right: the corners are where it is judged
    xy1 = _apply(h_est, xy0)
    assert pr.rotation_grid_error_px(K, xy0, xy1, h_true, (H, W)) < 1.0


def test_few_inliers_fail_and_missing_pieces():
    assert pr.too_few_inliers(29) and not pr.too_few_inliers(30)
    assert math.isnan(pr.support_error_px(np.eye(3), None, np.zeros((3, 2))))
    assert math.isinf(pr.support_error_px(None, np.eye(3), np.zeros((3, 2))))
    assert math.isinf(pr.support_error_px(np.eye(3), np.eye(3), np.zeros((0, 2))))
    assert not pr.wrong_where_supported(float("nan"))
    assert pr.wrong_where_supported(float("inf"))
    assert math.isnan(pr.rotation_grid_error_px(None, np.zeros((5, 2)), np.zeros((5, 2)),
                                                np.eye(3), (H, W)))


def test_fit_rotation_recovers_a_rotation():
    r = _rot([0.3, -1.0, 0.2], 3.0)
    xy0 = _patch_points(n=50, half=200.0, centre=(320.0, 240.0))
    np.testing.assert_allclose(pr.fit_rotation(K, xy0, _apply(pr.rotation_homography(K, r),
                                                               xy0)), r, atol=1e-9)


# ----------------------------------------------------------------------------- essential

@pytest.fixture(scope="module")
def world():
    """3-D points in front of camera 0 and two poses: 0.25 m to the right, turned 2 deg."""
    rng = np.random.default_rng(3)
    n = 300
    xy = np.c_[rng.uniform(0, W - 1, n), rng.uniform(0, H - 1, n)]
    z = rng.uniform(2.0, 8.0, n)
    x_cam0 = (np.c_[xy, np.ones(n)] @ np.linalg.inv(K).T) * z[:, None]
    p0 = _pose()
    p1 = _pose(_rot([0.0, 1.0, 0.1], 2.0), (0.25, 0.02, 0.05))
    return x_cam0, p0, p1


def _project(pose_wc, x_world):
    t_cw = np.linalg.inv(pose_wc)
    xc = x_world @ t_cw[:3, :3].T + t_cw[:3, 3]
    q = xc @ K.T
    return q[:, :2] / q[:, 2:]


def test_true_pose_passes_a_wrong_one_fails(world):
    x, p0, p1 = world
    rng = np.random.default_rng(4)
    xy0 = _project(p0, x) + rng.normal(0, 0.3, (len(x), 2))
    xy1 = _project(p1, x) + rng.normal(0, 0.3, (len(x), 2))
    right = pr.mean_sampson_px(pr.true_essential(p0, p1), K, xy0, xy1)
    assert right < 0.5 and not pr.off_true_epipolar_geometry(right)
    wrong_pose = _pose(p1[:3, :3], (0.02, 0.25, 0.05))            # moved down, not right
    wrong = pr.mean_sampson_px(pr.true_essential(p0, wrong_pose), K, xy0, xy1)
    assert wrong > 3.0 and pr.off_true_epipolar_geometry(wrong)


def test_sampson_is_the_distance_to_the_epipolar_line_in_pixels(world):
    x, p0, p1 = world
    xy0, xy1 = _project(p0, x[:5]), _project(p1, x[:5])
    e = pr.true_essential(p0, p1)
    off = xy1.copy()
    f = np.linalg.inv(K).T @ e @ np.linalg.inv(K)
    line = np.c_[xy0, np.ones(5)] @ f.T                                 # epipolar lines in 1
    normal = line[:, :2] / np.linalg.norm(line[:, :2], axis=1, keepdims=True)
    off += 2.0 * normal                                                 # 2 px off the line
    d = pr.sampson_px(e, K, xy0, off)
    np.testing.assert_allclose(d, 2.0 / np.sqrt(2.0), rtol=0.05)        # shared by both images
    assert np.all(pr.sampson_px(e, K, xy0, xy1) < 1e-6)


def _plane_views(scene_img, p0, p1, depth_m=3.0):
    """Frame 0 = the texture; frame 1 = the same fronto-parallel plane at ``depth_m`` seen
    from pose ``p1`` (the plane-induced homography K (R + t n^T / d) K^-1)."""
    r, t = pr.relative_pose(p0, p1)
    h = K @ (r + np.outer(t, [0.0, 0.0, 1.0]) / depth_m) @ np.linalg.inv(K)
    f0 = scene_img
    f1 = cv2.warpPerspective(scene_img, h, (W, H), flags=cv2.INTER_LINEAR)
    return f0, f1


@pytest.fixture(scope="module")
def texture():
    rng = np.random.default_rng(0)
    img = np.zeros((H, W), np.float32)
    for cell, amp in ((8, 0.5), (24, 0.35)):
        coarse = rng.random((H // cell + 2, W // cell + 2)).astype(np.float32)
        img += amp * cv2.resize(coarse, (W, H), interpolation=cv2.INTER_CUBIC)[:H, :W]
    img = (img - img.min()) / (img.max() - img.min())
    return np.rint(255 * (0.1 + 0.8 * img)).astype(np.uint8)


def test_stream_with_translation_is_judged_by_the_essential_matrix(texture):
    p0 = _pose()
    p1 = _pose(_rot([0.0, 1.0, 0.0], 1.0), (0.10, 0.0, 0.05))
    f0, f1 = _plane_views(texture, p0, p1)
    right = evaluate_stream([f0, f1], poses_wc=[p0, p1], K=K, keep_pairs=True, klt=False)
    pair = right.pairs[0]
    assert pair.model == "essential" and pair.homography is None
    # measured 0.57 px on this pair (the matches, not the estimate: no averaging)
    assert pair.n_inliers >= 100 and pair.sampson_px < pr.MAX_SAMPSON_PX
    assert right.failures == 0
    again = evaluate_stream([f0, f1], poses_wc=[p0, p1], K=K, klt=False)    # fixed seed
    assert again.inliers[0] == pair.n_inliers and again.sampson_px[0] == pair.sampson_px
    wrong = evaluate_stream([f0, f1], poses_wc=[p0, _pose(p1[:3, :3], (0.0, 0.10, 0.05))],
                            K=K, klt=False)
    assert wrong.failures == 1 and wrong.sampson_px[0] > 1.0


def test_stream_that_only_turns_uses_the_homography_of_the_poses(texture):
    p0, p1 = _pose(), _pose(_rot([0.0, 1.0, 0.0], 1.0))
    h = pr.rotation_homography(K, pr.relative_pose(p0, p1)[0])
    f1 = cv2.warpPerspective(texture, h, (W, H), flags=cv2.INTER_LINEAR)
    st = evaluate_stream([texture, f1], poses_wc=[p0, p1], K=K, keep_pairs=True, klt=False)
    assert st.pairs[0].model == "homography" and st.failures == 0
    assert st.support_error_px[0] < 0.5 and st.rotation_error_px[0] < 1.0


def test_pose_input_errors(texture):
    p = _pose()
    with pytest.raises(ValueError, match="needs K"):
        evaluate_stream([texture, texture], poses_wc=[p, p])
    with pytest.raises(ValueError, match="poses_wc holds 1"):
        evaluate_stream([texture, texture], poses_wc=[p], K=K)
    with pytest.raises(ValueError, match="K must be"):
        evaluate_stream([texture, texture], poses_wc=[p, p], K=np.eye(2))
    with pytest.raises(ValueError, match="rule"):
        evaluate_stream([texture, texture], rule="corners")
