"""When a frame pair fails: the judge's rule, one small function per test (SPEC section 7).

A pair of consecutive frames is matched (ORB, ratio test) and a model is fitted by RANSAC:
a homography where the views only turn, an essential matrix (calibrated coordinates, ``K``
known) where the camera also moves. The pair **fails** when

1. RANSAC leaves fewer than 30 inliers (:func:`too_few_inliers`), or
2. the estimate is wrong where it has support:

   - homography: the mean ``|H_est(p) - H_true(p)|`` over the inliers' own points ``p``
     exceeds 3 px (:func:`support_error_px`, :func:`wrong_where_supported`);
   - essential matrix: the mean Sampson distance of the inliers under the TRUE essential
     matrix (from the two poses) exceeds 1 px (:func:`sampson_px`, :func:`true_essential`,
     :func:`off_true_epipolar_geometry`).

The homography is not judged far outside its inliers: an 8-parameter fit to features
covering a few per cent of the image extrapolates by 10+ px to the corners while being
right where it was fitted. Whole-image accuracy is a number, not a failure: the
3-parameter rotation fitted to the inliers (:func:`fit_rotation`, ``K`` known) against the
true motion on a 5 x 5 grid spanning the image (:func:`rotation_grid_error_px`).

The `fast5-grid` judge's rule (any inlier count >= 30 passes unless the 8-parameter
homography's mean error on that 5 x 5 grid exceeds 5 px) is :func:`grid_rule_failed`, kept
for comparisons. Why these thresholds: docs/decisions/080-pair-rule.md.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["MIN_INLIERS", "MAX_SUPPORT_ERROR_PX", "MAX_SAMPSON_PX", "MAX_GRID_ERROR_PX",
           "too_few_inliers", "support_error_px", "wrong_where_supported", "true_essential",
           "sampson_px", "mean_sampson_px", "off_true_epipolar_geometry", "fit_rotation",
           "rotation_homography",
           "grid_error_px", "rotation_grid_error_px", "grid_rule_failed", "relative_pose"]

MIN_INLIERS = 30
MAX_SUPPORT_ERROR_PX = 3.0
MAX_SAMPSON_PX = 1.0
MAX_GRID_ERROR_PX = 5.0
GRID = 5


def too_few_inliers(n_inliers: int, min_inliers: int = MIN_INLIERS) -> bool:
    """True when RANSAC left fewer than ``min_inliers`` inliers."""
    return n_inliers < min_inliers


def _project(h: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``h`` applied to pixel points ``xy`` of shape (n, 2) -> (n, 2)."""
    q = np.c_[xy, np.ones(len(xy))] @ h.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:]


def _finite_mean(d: np.ndarray) -> float:
    m = float(np.mean(d)) if d.size else float("inf")
    return m if math.isfinite(m) else float("inf")


def support_error_px(h_est, h_true, xy) -> float:
    """Mean ``|H_est(p) - H_true(p)|`` in pixels over the inliers' own points.

    Parameters
    ----------
    h_est, h_true : ndarray of shape (3, 3) or None
        Estimated and true homography, previous-frame pixels -> current-frame pixels.
    xy : ndarray of shape (n, 2)
        The inliers' previous-frame pixel coordinates.

    Returns
    -------
    float
        ``NaN`` without ``h_true``; ``inf`` without an estimate or without inliers.
    """
    if h_true is None:
        return float("nan")
    if h_est is None or len(xy) == 0:
        return float("inf")
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    return _finite_mean(np.hypot(*(_project(h_est, xy) - _project(h_true, xy)).T))


def wrong_where_supported(error_px: float, max_error_px: float = MAX_SUPPORT_ERROR_PX) -> bool:
    """True when the support error (:func:`support_error_px`) exceeds ``max_error_px``;
    ``NaN`` (no truth) passes, ``inf`` fails."""
    return not math.isnan(error_px) and error_px > max_error_px


def relative_pose(pose_wc0, pose_wc1) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` taking camera-0 coordinates to camera-1's: ``X1 = R X0 + t`` (metres).

    Parameters
    ----------
    pose_wc0, pose_wc1 : array_like of shape (4, 4)
        Camera-to-world transforms (OpenCV camera axes).
    """
    t01 = np.linalg.inv(np.asarray(pose_wc1, np.float64)) @ np.asarray(pose_wc0, np.float64)
    return t01[:3, :3], t01[:3, 3]


def _skew(t: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def true_essential(pose_wc0, pose_wc1) -> np.ndarray:
    """The essential matrix ``E = [t]x R`` of two poses: ``x1^T E x0 = 0`` for calibrated
    points ``x = K^-1 (u, v, 1)`` of one world point; scaled to unit Frobenius norm."""
    r, t = relative_pose(pose_wc0, pose_wc1)
    e = _skew(t) @ r
    n = np.linalg.norm(e)
    return e / n if n > 0 else e


def sampson_px(e, k, xy0, xy1) -> np.ndarray:
    """Sampson distance of pixel matches under an essential matrix, pixels.

    The first-order geometric distance to the epipolar geometry of ``F = K^-T E K^-1``:
    ``|x1^T F x0| / sqrt((F x0)_1^2 + (F x0)_2^2 + (F^T x1)_1^2 + (F^T x1)_2^2)`` (the
    square root of Hartley and Zisserman's Sampson error, so in pixels).

    Parameters
    ----------
    e : ndarray of shape (3, 3)
    k : ndarray of shape (3, 3)
        Pinhole intrinsics, pixels (both frames).
    xy0, xy1 : ndarray of shape (n, 2)
        Matched pixel coordinates in the previous and the current frame.

    Returns
    -------
    ndarray of shape (n,)
    """
    kinv = np.linalg.inv(np.asarray(k, np.float64))
    f = kinv.T @ np.asarray(e, np.float64) @ kinv
    x0 = np.c_[np.asarray(xy0, np.float64).reshape(-1, 2), np.ones(len(xy0))]
    x1 = np.c_[np.asarray(xy1, np.float64).reshape(-1, 2), np.ones(len(xy1))]
    fx0, ftx1 = x0 @ f.T, x1 @ f
    num = np.abs(np.sum(x1 * fx0, axis=1))
    den = np.sqrt(fx0[:, 0] ** 2 + fx0[:, 1] ** 2 + ftx1[:, 0] ** 2 + ftx1[:, 1] ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, np.inf)


def mean_sampson_px(e, k, xy0, xy1) -> float:
    """Mean of :func:`sampson_px` over the matches, pixels (``inf`` when there are none)."""
    return _finite_mean(sampson_px(e, k, xy0, xy1))


def off_true_epipolar_geometry(mean_sampson_px: float,
                               max_sampson_px: float = MAX_SAMPSON_PX) -> bool:
    """True when the inliers' mean Sampson distance under the true essential matrix exceeds
    ``max_sampson_px``; ``NaN`` (no truth) passes, ``inf`` fails."""
    return not math.isnan(mean_sampson_px) and mean_sampson_px > max_sampson_px


def fit_rotation(k, xy0, xy1) -> np.ndarray:
    """The rotation best taking the inliers' bearings in frame 0 to those in frame 1.

    Least squares over unit bearings ``b = normalize(K^-1 (u, v, 1))`` (Kabsch: SVD of
    ``sum b1 b0^T``, determinant forced to +1): 3 parameters, so it cannot bend to fit a few
    per cent of the image the way an 8-parameter homography does.

    Returns
    -------
    ndarray of shape (3, 3)
        ``R`` with ``b1 ~ R b0``.
    """
    kinv = np.linalg.inv(np.asarray(k, np.float64))

    def bearings(xy):
        b = np.c_[np.asarray(xy, np.float64).reshape(-1, 2), np.ones(len(xy))] @ kinv.T
        return b / np.linalg.norm(b, axis=1, keepdims=True)

    u, _, vt = np.linalg.svd(bearings(xy1).T @ bearings(xy0))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    return u @ d @ vt


def rotation_homography(k, r) -> np.ndarray:
    """``K R K^-1``: the pixel homography of a pure rotation ``R``."""
    k = np.asarray(k, np.float64)
    return k @ np.asarray(r, np.float64) @ np.linalg.inv(k)


def _grid(shape) -> np.ndarray:
    h, w = shape
    xs, ys = np.meshgrid(np.linspace(0.0, w - 1.0, GRID), np.linspace(0.0, h - 1.0, GRID))
    return np.c_[xs.ravel(), ys.ravel()]


def grid_error_px(h_est, h_true, shape) -> float:
    """Mean ``|H_est(p) - H_true(p)|`` over a 5 x 5 grid spanning an image of ``shape``
    (H, W), corners included, pixels; ``NaN`` without truth, ``inf`` without an estimate."""
    if h_true is None:
        return float("nan")
    if h_est is None:
        return float("inf")
    p = _grid(shape)
    return _finite_mean(np.hypot(*(_project(h_est, p) - _project(h_true, p)).T))


def rotation_grid_error_px(k, xy0, xy1, h_true, shape) -> float:
    """Whole-image accuracy of a pair: the rotation fitted to its inliers
    (:func:`fit_rotation`) as ``K R K^-1`` against ``h_true`` on the 5 x 5 grid, pixels
    (``NaN`` without ``K`` or truth; ``inf`` with fewer than 2 inliers)."""
    if k is None or h_true is None:
        return float("nan")
    if len(xy0) < 2:
        return float("inf")
    return grid_error_px(rotation_homography(k, fit_rotation(k, xy0, xy1)), h_true, shape)


def grid_rule_failed(n_inliers: int, grid_error: float, *, min_inliers: int = MIN_INLIERS,
                     max_grid_error_px: float = MAX_GRID_ERROR_PX) -> bool:
    """The grid rule (judge ``fast5-grid``), kept for comparisons: < ``min_inliers`` inliers, or the homography's
    mean error on the 5 x 5 image grid (:func:`grid_error_px`) above ``max_grid_error_px``
    (``NaN``: no truth, passes)."""
    return too_few_inliers(n_inliers, min_inliers) or (
        not math.isnan(grid_error) and grid_error > max_grid_error_px)
