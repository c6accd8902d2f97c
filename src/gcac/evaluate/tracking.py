"""Downstream tracking quality: how well a standard feature pipeline tracks through frames.

The question a camera controller answers to a vision user: do my frames let a tracker
keep its lock? This module scores a frame stream with a fixed, standard pipeline and
deliberately does not adapt it per image (it measures what the image gives the pipeline,
not what a cleverer pipeline could extract):

1. **ORB matching** between consecutive frames (:func:`track_pair`): 1000 ORB features
   detected as ORB-SLAM does (:class:`gcac.evaluate.orb.GridFastORB`: FAST 20 per ~30 px
   cell, 7 in cells where 20 finds none; ``fast_threshold=5`` gives the plain ``cv2.ORB``
   with a fixed threshold of 5 instead), brute-force Hamming ``knnMatch`` (k = 2) with
   Lowe's ratio test (``ratio = 0.8``), then RANSAC: a homography
   (``cv2.findHomography``, 3 px) where the views only turn, an essential matrix
   (``cv2.findEssentialMat`` with ``K``, MAGSAC++, 1 px) where the camera also moves (truth
   given as poses with a translation).
2. **The pair rule** (:mod:`gcac.evaluate.pair_rule`, SPEC section 7): a pair fails with
   fewer than 30 inliers, or when the estimate is wrong where it has support (homography:
   mean error over the inliers' own points > 3 px; essential matrix: the inliers' mean
   Sampson distance under the true essential matrix > 1 px). Reported beside it, not
   judged: the homography's mean error on a 5 x 5 grid spanning the image
   (``motion_error_px``, the grid rule's quantity: ``rule="grid"`` fails pairs on it
   above 5 px) and, with ``K``, the whole-image error of the rotation fitted to the inliers.
3. **KLT tracks** (:class:`KLTTracker`): ``cv2.goodFeaturesToTrack`` corners followed with
   pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``) and a forward-backward check;
   corners are re-detected when fewer than ``min_tracks`` tracks remain. Reports tracks per
   frame and the mean track length in frames.

:func:`evaluate_stream` runs all three over a sequence and summarises them in
:class:`TrackingStats`; :func:`truth_from_frames` reads the ground truth a simulated
camera puts in ``Frame.meta`` (``homography``; ``pose_wc`` and ``K``).

Every step is deterministic: ORB, the matcher and KLT are deterministic given the image,
and OpenCV's RANSAC draws from a generator with a fixed internal seed (checked by the
tests), so no global ``cv2.setRNGSeed`` is needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .._image import check_image, to_float, to_gray
from . import pair_rule as rule_
from .orb import GridFastORB

__all__ = ["PairResult", "PairTruth", "TrackingStats", "KLTTracker", "JUDGES", "make_orb",
           "to_uint8", "track_pair", "evaluate_stream", "relative_homographies",
           "truth_from_frames"]

ORB_FEATURES = 1000
RATIO = 0.8
RANSAC_PX = 3.0
ESSENTIAL_RANSAC_PX = 1.0
#: The pair rules: ``"support"`` (SPEC section 7) and ``"grid"`` (5 px on a 5 x 5 image grid, kept for comparisons).
RULES = ("support", "grid")
#: Named judges: FAST threshold (None: ORB-SLAM's 20 with fallback 7) and pair rule.
JUDGES = {"orbslam": {"fast_threshold": None, "rule": "support"},
          "fast5-grid": {"fast_threshold": 5, "rule": "grid"}}
_MIN_TRANSLATION_M = 1e-9


# ----------------------------------------------------------------------------- inputs

def to_uint8(image, *, bits: int | None = None, name: str = "image") -> np.ndarray:
    """Any accepted gcac image as a contiguous 2-D uint8 gray image (what OpenCV tracks).

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        uint8, uint16 holding ``bits``-bit values, or float in [0, 1] (BGR if colour).
    bits : int, optional
        Significant bits of uint16 data (default 16).
    name : str
        Name used in error messages.

    Returns
    -------
    ndarray of shape (H, W), uint8
    """
    img = to_gray(check_image(image, bits=bits if _is_u16(image) else None, name=name))
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img)
    f = to_float(img, bits if img.dtype == np.uint16 else None)
    return np.ascontiguousarray(np.rint(f * np.float32(255.0)).astype(np.uint8))


def _is_u16(image) -> bool:
    return getattr(image, "dtype", None) == np.uint16


def _frame_image(item, bits: int | None):
    """An image from a stream item: an array, or anything with ``.image`` (a Frame)."""
    if hasattr(item, "image"):
        return item.image, getattr(item, "bits", bits)
    return item, bits


def _check_h(h, name: str) -> np.ndarray:
    try:
        arr = np.asarray(h, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} is not a numeric 3x3 array; accepted: a 3x3 homography "
                         "mapping previous-frame pixel (x, y) to current-frame pixels") from exc
    if arr.shape != (3, 3):
        raise ValueError(f"{name} has shape {arr.shape}; accepted: a 3x3 homography mapping "
                         "previous-frame pixel (x, y) to current-frame pixels")
    if not np.all(np.isfinite(arr)) or abs(np.linalg.det(arr)) < 1e-12:
        raise ValueError(f"{name} must be finite and invertible (non-zero determinant), "
                         f"got {arr.tolist()}")
    return arr


def make_orb(*, n_features: int = ORB_FEATURES, fast_threshold: int | None = None):
    """The ORB detector of this module.

    Parameters
    ----------
    n_features : int
        Maximum number of keypoints kept per image (default 1000).
    fast_threshold : int, optional
        None (default): ORB-SLAM's FAST threshold, 20 per ~30 px cell and 7 in cells where
        20 finds none (:class:`~gcac.evaluate.orb.GridFastORB`). An int: a plain
        ``cv2.ORB`` with that FAST threshold for every pixel (5 is the `fast5-grid`
        judge's; it finds corners in noise and in dim regions, which flatters dark frames;
        why: docs/decisions/080-pair-rule.md).
    """
    if n_features < 1 or (fast_threshold is not None and fast_threshold < 1):
        raise ValueError(f"n_features and fast_threshold must be >= 1, got {n_features}, "
                         f"{fast_threshold}")
    if fast_threshold is None:
        return GridFastORB(n_features=int(n_features))
    return cv2.ORB_create(nfeatures=int(n_features), fastThreshold=int(fast_threshold))


# ----------------------------------------------------------------------------- ORB pairs

@dataclass(frozen=True)
class PairTruth:
    """What is known of a pair's true motion.

    Attributes
    ----------
    homography : ndarray of shape (3, 3) or None
        Previous-frame pixels -> current-frame pixels (views that only turn).
    essential : ndarray of shape (3, 3) or None
        ``x1^T E x0 = 0`` for calibrated points (the camera moved: judged by an essential
        matrix instead of a homography).
    K : ndarray of shape (3, 3) or None
        Pinhole intrinsics, pixels.
    """

    homography: np.ndarray | None = None
    essential: np.ndarray | None = None
    K: np.ndarray | None = None


_NO_TRUTH = PairTruth()


@dataclass(frozen=True)
class PairResult:
    """ORB + ratio test + RANSAC between two consecutive frames.

    Attributes
    ----------
    n_keypoints : int
        The fewer of the two frames' keypoint counts.
    keypoints : tuple of (int, int)
        Keypoints detected in the previous and the current frame.
    n_matches : int
        Matches passing the ratio test.
    n_inliers : int
        Matches consistent with the RANSAC model (0 when estimation failed).
    homography : ndarray of shape (3, 3) or None
        Estimated homography, previous-frame pixels -> current-frame pixels (H[2, 2] = 1);
        None when fewer than 4 matches, RANSAC found none, or the pair was judged by an
        essential matrix.
    motion_error_px : float
        Mean distance (pixels) between the estimated and true homography's images of a 5 x 5
        grid spanning the previous frame; ``inf`` when estimation failed, ``NaN`` without
        a true homography.
    support_error_px : float
        The same distance averaged over the inliers' own points (what the rule judges).
    rotation_error_px : float
        Whole-image error on the 5 x 5 grid of the 3-parameter rotation fitted to the
        inliers (needs ``K``; ``NaN`` otherwise). A number, not a failure.
    sampson_px : float
        Essential-matrix pairs: the inliers' mean Sampson distance under the true essential
        matrix, pixels (``NaN`` for homography pairs).
    model : {"homography", "essential"}
        The model RANSAC fitted.
    """

    n_keypoints: int
    keypoints: tuple
    n_matches: int
    n_inliers: int
    homography: np.ndarray | None
    motion_error_px: float
    support_error_px: float = float("nan")
    rotation_error_px: float = float("nan")
    sampson_px: float = float("nan")
    model: str = "homography"

    def failed(self, *, rule: str = "support", min_inliers: int = rule_.MIN_INLIERS,
               max_support_error_px: float = rule_.MAX_SUPPORT_ERROR_PX,
               max_sampson_px: float = rule_.MAX_SAMPSON_PX,
               max_motion_error_px: float = rule_.MAX_GRID_ERROR_PX) -> bool:
        """Whether the pair fails under ``rule`` (:mod:`gcac.evaluate.pair_rule`).

        ``"support"``: < ``min_inliers`` inliers, or wrong where supported (homography:
        ``support_error_px > max_support_error_px``; essential matrix:
        ``sampson_px > max_sampson_px``). ``"grid"``: < ``min_inliers`` inliers or
        ``motion_error_px > max_motion_error_px``. ``NaN`` (no truth) passes, ``inf`` fails.
        """
        _check_rule(rule)
        if rule == "grid":
            return rule_.grid_rule_failed(self.n_inliers, self.motion_error_px,
                                          min_inliers=min_inliers,
                                          max_grid_error_px=max_motion_error_px)
        if rule_.too_few_inliers(self.n_inliers, min_inliers):
            return True
        if self.model == "essential":
            return rule_.off_true_epipolar_geometry(self.sampson_px, max_sampson_px)
        return rule_.wrong_where_supported(self.support_error_px, max_support_error_px)


def _check_rule(rule: str) -> None:
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")


def _detect(gray: np.ndarray, detector):
    if min(gray.shape) < 2:  # cv2.ORB's pyramid asserts on 1-pixel sides; no keypoints anyway
        return np.empty((0, 2), np.float32), None
    kps, desc = detector.detectAndCompute(gray, None)
    if desc is None or len(kps) == 0:
        return np.empty((0, 2), np.float32), None
    pts = np.array([k.pt for k in kps], dtype=np.float32)
    return pts, desc


def _ratio_matches(desc0, desc1, ratio: float) -> np.ndarray:
    """Index pairs (i0, i1) of ratio-test-passing matches, shape (M, 2)."""
    if desc0 is None or desc1 is None or len(desc0) < 1 or len(desc1) < 2:
        return np.empty((0, 2), np.intp)
    norm = cv2.NORM_HAMMING if desc0.dtype == np.uint8 else cv2.NORM_L2
    knn = cv2.BFMatcher(norm).knnMatch(desc0, desc1, k=2)
    good = [(m[0].queryIdx, m[0].trainIdx) for m in knn
            if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    return np.array(good, dtype=np.intp).reshape(-1, 2)


def _homography_pair(a, b, truth: PairTruth, shape, ransac_px: float) -> dict:
    """RANSAC homography of matched points ``a -> b`` and its errors against the truth."""
    h_est, inl = None, np.zeros(len(a), bool)
    if len(a) >= 4:
        h_est, mask = cv2.findHomography(a, b, cv2.RANSAC, ransac_px)
        if h_est is not None and mask is not None and np.all(np.isfinite(h_est)):
            inl = mask.ravel().astype(bool)
        else:
            h_est = None
    h = truth.homography
    return {"n_inliers": int(inl.sum()), "homography": h_est, "model": "homography",
            "motion_error_px": rule_.grid_error_px(h_est, h, shape),
            "support_error_px": rule_.support_error_px(h_est, h, a[inl]),
            "rotation_error_px": rule_.rotation_grid_error_px(truth.K, a[inl], b[inl], h,
                                                              shape)}


def _essential_pair(a, b, truth: PairTruth) -> dict:
    """RANSAC essential matrix (calibrated by ``K``) of ``a -> b``; the inliers' Sampson
    distance under the true essential matrix.

    The estimate is OpenCV's MAGSAC++ (``cv2.USAC_MAGSAC``, a RANSAC with a fixed seed;
    its plain ``cv2.RANSAC`` for essential matrices raises on degenerate samples, OpenCV
    5.1: 19 of 39 pairs of a noise-free walk); the inliers are the matches within
    ``ESSENTIAL_RANSAC_PX`` Sampson distance of it (pixels), so the threshold means what it
    says whatever MAGSAC's own weighting. An estimate that raises counts as none.
    """
    inl = np.zeros(len(a), bool)
    if len(a) >= 5:
        try:
            e, _ = cv2.findEssentialMat(a, b, truth.K, cv2.USAC_MAGSAC, 0.999,
                                        ESSENTIAL_RANSAC_PX)
        except cv2.error:
            e = None
        if e is not None and e.shape[0] >= 3 and np.all(np.isfinite(e[:3])):
            inl = rule_.sampson_px(e[:3], truth.K, a, b) <= ESSENTIAL_RANSAC_PX
    return {"n_inliers": int(inl.sum()), "homography": None, "model": "essential",
            "motion_error_px": float("nan"),
            "sampson_px": rule_.mean_sampson_px(truth.essential, truth.K, a[inl], b[inl])}


def _match_features(f0, f1, shape, truth: PairTruth, *, ratio: float,
                    ransac_px: float) -> PairResult:
    (p0, d0), (p1, d1) = f0, f1
    idx = _ratio_matches(d0, d1, ratio)
    a = p0[idx[:, 0]].astype(np.float64)
    b = p1[idx[:, 1]].astype(np.float64)
    fit = (_essential_pair(a, b, truth) if truth.essential is not None
           else _homography_pair(a, b, truth, shape, ransac_px))
    return PairResult(n_keypoints=min(len(p0), len(p1)), keypoints=(len(p0), len(p1)),
                      n_matches=len(idx), **fit)


def _check_ratio_ransac(ratio: float, ransac_px: float) -> None:
    if not 0.0 < ratio <= 1.0:
        raise ValueError(f"ratio must be in (0, 1], got {ratio}")
    if not ransac_px > 0.0:
        raise ValueError(f"ransac_px must be > 0, got {ransac_px}")


def track_pair(prev, curr, *, true_h=None, truth: PairTruth | None = None, detector=None,
               bits: int | None = None, ratio: float = RATIO,
               ransac_px: float = RANSAC_PX) -> PairResult:
    """Match ORB features between two frames and fit a RANSAC model.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W) or (H, W, 3)
        Consecutive frames, same size; any accepted gcac image (converted to uint8 gray).
    true_h : array_like of shape (3, 3), optional
        True homography mapping ``prev`` pixel coordinates (x, y) to ``curr`` ones.
    truth : PairTruth, optional
        The full truth instead (an essential matrix and ``K`` make it an essential-matrix
        pair; ``K`` with a homography adds the fitted rotation's whole-image error).
    detector : cv2.Feature2D, optional
        Feature detector + descriptor (default :func:`make_orb`: 1000 ORB features, FAST
        20 with fallback 7 per cell).
    bits : int, optional
        Significant bits of uint16 input.
    ratio : float
        Lowe's ratio-test threshold (default 0.8).
    ransac_px : float
        RANSAC reprojection threshold of the homography in pixels (default 3).

    Returns
    -------
    PairResult
    """
    _check_ratio_ransac(ratio, ransac_px)
    g0 = to_uint8(prev, bits=bits, name="prev")
    g1 = to_uint8(curr, bits=bits, name="curr")
    if g0.shape != g1.shape:
        raise ValueError(f"prev and curr differ in size: {g0.shape} vs {g1.shape}; "
                         "accepted: frames of one size")
    if truth is None:
        truth = _NO_TRUTH if true_h is None else PairTruth(homography=_check_h(true_h,
                                                                               "true_h"))
    det = make_orb() if detector is None else detector
    return _match_features(_detect(g0, det), _detect(g1, det), g0.shape, truth,
                           ratio=ratio, ransac_px=ransac_px)


# ----------------------------------------------------------------------------- KLT

class KLTTracker:
    """KLT corner tracks with a forward-backward check and re-detection.

    Per frame: track the live corners with ``cv2.calcOpticalFlowPyrLK`` forward (previous
    -> current) and back; keep a track when both passes succeed, the round trip returns
    within ``fb_max_px`` pixels of where it started and the point stays inside the image.
    When fewer than ``min_tracks`` remain, ``cv2.goodFeaturesToTrack`` tops the set up to
    ``max_tracks``, away (``min_distance_px``) from the live ones. A track's length is the
    number of frames it was observed in (a corner detected and lost at once has length 1).

    Parameters
    ----------
    max_tracks : int
        Corners detected (and at most alive) per re-detection (default 300).
    min_tracks : int
        Re-detect when fewer tracks remain (default 100).
    quality_level : float
        ``goodFeaturesToTrack`` quality level (relative to the strongest corner; 0.01).
    min_distance_px : float
        Minimum distance between corners, pixels (default 7).
    win_size_px : int
        Lucas-Kanade window side, pixels (default 21).
    max_level : int
        Pyramid levels above the base (default 3).
    fb_max_px : float
        Forward-backward round-trip tolerance, pixels (default 1).
    """

    def __init__(self, *, max_tracks: int = 300, min_tracks: int = 100,
                 quality_level: float = 0.01, min_distance_px: float = 7.0,
                 win_size_px: int = 21, max_level: int = 3, fb_max_px: float = 1.0) -> None:
        if not 1 <= min_tracks <= max_tracks:
            raise ValueError(f"need 1 <= min_tracks <= max_tracks, got {min_tracks}, {max_tracks}")
        if not 0.0 < quality_level < 1.0 or min_distance_px < 0 or fb_max_px <= 0:
            raise ValueError("quality_level must be in (0, 1), min_distance_px >= 0, fb_max_px > 0")
        if win_size_px < 3 or max_level < 0:
            raise ValueError(f"win_size_px must be >= 3 and max_level >= 0, got {win_size_px}, "
                             f"{max_level}")
        self.max_tracks, self.min_tracks = int(max_tracks), int(min_tracks)
        self.quality_level, self.min_distance_px = float(quality_level), float(min_distance_px)
        self.fb_max_px = float(fb_max_px)
        self._lk = dict(winSize=(int(win_size_px), int(win_size_px)), maxLevel=int(max_level),
                        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
        self.reset()

    def reset(self) -> None:
        """Forget every track and frame (start a new stream)."""
        self._prev = None
        self._pts = np.empty((0, 1, 2), np.float32)
        self._len = np.empty(0, np.int64)
        self._finished: list[int] = []
        self._per_frame: list[int] = []

    @property
    def n_tracks(self) -> int:
        """Tracks alive after the last frame."""
        return len(self._len)

    @property
    def tracks_per_frame(self) -> np.ndarray:
        """Tracks alive after each frame so far, shape (n_frames,), int."""
        return np.array(self._per_frame, dtype=np.int64)

    @property
    def track_lengths(self) -> np.ndarray:
        """Length in frames of every track so far (finished and alive), shape (n,), int."""
        return np.concatenate([np.array(self._finished, np.int64), self._len])

    @property
    def mean_track_length(self) -> float:
        """Mean track length in frames over all tracks so far; NaN when there were none."""
        lengths = self.track_lengths
        return float(lengths.mean()) if len(lengths) else float("nan")

    def update(self, image, *, bits: int | None = None) -> int:
        """Feed the next frame; return the number of tracks alive after it.

        Parameters
        ----------
        image : ndarray of shape (H, W) or (H, W, 3)
            Any accepted gcac image, the same size as the previous frames.
        bits : int, optional
            Significant bits of uint16 input.
        """
        gray = to_uint8(image, bits=bits)
        if self._prev is not None and gray.shape != self._prev.shape:
            raise ValueError(f"frame of size {gray.shape} after frames of size "
                             f"{self._prev.shape}; accepted: frames of one size")
        if self._prev is not None and len(self._pts):
            self._follow(gray)
        if len(self._pts) < self.min_tracks:
            self._redetect(gray)
        self._prev = gray
        self._per_frame.append(self.n_tracks)
        return self.n_tracks

    def _follow(self, gray: np.ndarray) -> None:
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(self._prev, gray, self._pts, None, **self._lk)
        p0b, st0, _ = cv2.calcOpticalFlowPyrLK(gray, self._prev, p1, None, **self._lk)
        h, w = gray.shape
        fb = np.linalg.norm((p0b - self._pts).reshape(-1, 2), axis=1)
        xy = p1.reshape(-1, 2)
        keep = ((st1.ravel() == 1) & (st0.ravel() == 1) & (fb < self.fb_max_px)
                & (xy[:, 0] >= 0) & (xy[:, 0] <= w - 1) & (xy[:, 1] >= 0) & (xy[:, 1] <= h - 1))
        self._finished.extend(self._len[~keep].tolist())
        self._pts = np.ascontiguousarray(p1[keep], dtype=np.float32)
        self._len = self._len[keep] + 1

    def _redetect(self, gray: np.ndarray) -> None:
        room = self.max_tracks - len(self._pts)
        mask = np.full(gray.shape, 255, np.uint8)
        radius = max(1, int(round(self.min_distance_px)))
        for x, y in self._pts.reshape(-1, 2):
            cv2.circle(mask, (int(round(x)), int(round(y))), radius, 0, -1)
        new = cv2.goodFeaturesToTrack(gray, maxCorners=room, qualityLevel=self.quality_level,
                                      minDistance=self.min_distance_px, mask=mask)
        if new is None or room <= 0:
            return
        new = new.astype(np.float32).reshape(-1, 1, 2)
        self._pts = np.concatenate([self._pts, new])
        self._len = np.concatenate([self._len, np.ones(len(new), np.int64)])


# ----------------------------------------------------------------------------- streams

def _nan_mean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if len(finite) else float("nan")


def _json(x: float):
    return float(x) if math.isfinite(x) else None


#: Per-pair float arrays of :class:`TrackingStats` (PairResult attribute of the same name).
_PAIR_ERRORS = ("motion_error_px", "support_error_px", "rotation_error_px", "sampson_px")


@dataclass(frozen=True)
class TrackingStats:
    """Summary of :func:`evaluate_stream` over ``n_frames`` frames (``n_frames - 1`` pairs).

    Attributes
    ----------
    n_frames : int
    inliers, matches, keypoints : ndarray of shape (n_frames - 1,), int
        Per pair ``(i, i + 1)``: RANSAC inliers, ratio-test matches, fewer keypoints.
    motion_error_px, support_error_px, rotation_error_px, sampson_px : ndarray of shape (n - 1,)
        Per pair, as in :class:`PairResult`; ``inf`` where estimation failed, ``NaN``
        where not measured (no truth, no ``K``, the other model).
    failed : ndarray of shape (n_frames - 1,), bool
        Pairs failing under ``rule`` (:meth:`PairResult.failed`).
    klt_tracks : ndarray of shape (n_frames,), int
        KLT tracks alive after each frame (empty when KLT was not run).
    failures : int
    failure_rate : float
        ``failures / (n_frames - 1)``.
    mean_inliers, median_inliers : float
    mean_track_length : float
        Mean KLT track length, frames (NaN if no corner was ever found or KLT not run).
    mean_motion_error_px, mean_support_error_px, mean_rotation_error_px, mean_sampson_px : float
        Means of the finite per-pair values (NaN when none).
    min_inliers : int
    max_motion_error_px, max_support_error_px, max_sampson_px : float
        The failure thresholds used.
    rule : str
        The pair rule, ``"support"`` or ``"grid"``.
    """

    n_frames: int
    inliers: np.ndarray
    matches: np.ndarray
    keypoints: np.ndarray
    motion_error_px: np.ndarray
    failed: np.ndarray
    klt_tracks: np.ndarray
    failures: int
    failure_rate: float
    mean_inliers: float
    median_inliers: float
    mean_track_length: float
    mean_motion_error_px: float
    min_inliers: int
    max_motion_error_px: float
    support_error_px: np.ndarray = field(default_factory=lambda: np.empty(0))
    rotation_error_px: np.ndarray = field(default_factory=lambda: np.empty(0))
    sampson_px: np.ndarray = field(default_factory=lambda: np.empty(0))
    mean_support_error_px: float = float("nan")
    mean_rotation_error_px: float = float("nan")
    mean_sampson_px: float = float("nan")
    max_support_error_px: float = rule_.MAX_SUPPORT_ERROR_PX
    max_sampson_px: float = rule_.MAX_SAMPSON_PX
    rule: str = "support"
    pairs: tuple = field(default=(), repr=False)

    def to_dict(self, *, per_frame: bool = True) -> dict:
        """JSON-ready dict (plain ints / floats / lists; NaN and inf become None).

        ``per_frame=False`` leaves out the per-pair and per-frame arrays.
        """
        out = {"n_frames": self.n_frames, "failures": self.failures,
               "failure_rate": _json(self.failure_rate), "mean_inliers": _json(self.mean_inliers),
               "median_inliers": _json(self.median_inliers),
               "mean_track_length": _json(self.mean_track_length),
               **{f"mean_{k}": _json(getattr(self, f"mean_{k}")) for k in _PAIR_ERRORS},
               "rule": self.rule, "min_inliers": self.min_inliers,
               "max_motion_error_px": _json(self.max_motion_error_px),
               "max_support_error_px": _json(self.max_support_error_px),
               "max_sampson_px": _json(self.max_sampson_px)}
        if per_frame:
            out.update(inliers=self.inliers.tolist(), matches=self.matches.tolist(),
                       keypoints=self.keypoints.tolist(), failed=self.failed.tolist(),
                       klt_tracks=self.klt_tracks.tolist(),
                       **{k: [_json(e) for e in getattr(self, k).tolist()]
                          for k in _PAIR_ERRORS})
        return out


def relative_homographies(map_to_image) -> list:
    """Frame-to-frame homographies from per-frame map -> image transforms.

    Parameters
    ----------
    map_to_image : sequence of array_like of shape (3, 3)
        ``A_i`` maps scene (map) coordinates to frame ``i``'s pixels, e.g. the simulated
        camera's similarity ``u = s (X - x) + W / 2``.

    Returns
    -------
    list of ndarray of shape (3, 3)
        ``A_{i+1} A_i^-1`` (frame ``i`` pixels -> frame ``i + 1`` pixels), the ``true_h`` of
        :func:`evaluate_stream`; one fewer than the inputs.
    """
    mats = [_check_h(a, f"map_to_image[{i}]") for i, a in enumerate(map_to_image)]
    return [b @ np.linalg.inv(a) for a, b in zip(mats, mats[1:])]


def truth_from_frames(frames) -> dict:
    """The ground truth a simulated camera leaves in ``Frame.meta``, as
    :func:`evaluate_stream` keywords.

    ``meta["homography"]`` on every frame gives ``true_h``; ``meta["pose_wc"]`` on every
    frame with ``meta["K"]`` gives ``poses_wc`` and ``K`` (the moving worlds). Frames
    without them give no truth (pairs are then judged on inliers only).

    Returns
    -------
    dict
        A subset of ``{"true_h", "poses_wc", "K"}``.
    """
    metas = [getattr(f, "meta", None) or {} for f in frames]
    out = {}
    hs = [m.get("homography") for m in metas]
    if hs and all(h is not None for h in hs):
        out["true_h"] = relative_homographies(hs)
    poses = [m.get("pose_wc") for m in metas]
    if poses and all(p is not None for p in poses) and metas[0].get("K") is not None:
        out["poses_wc"], out["K"] = poses, metas[0]["K"]
    return out


def _check_true_h(true_h, n_pairs: int) -> list:
    if true_h is None:
        return [None] * n_pairs
    if isinstance(true_h, np.ndarray) and true_h.ndim != 3:
        raise ValueError(f"true_h has shape {true_h.shape}; accepted: a sequence of "
                         f"{n_pairs} 3x3 homographies (frame i -> frame i + 1)")
    hs = list(true_h)
    if len(hs) != n_pairs:
        raise ValueError(f"true_h holds {len(hs)} homographies for {n_pairs + 1} frames; "
                         f"accepted: len(frames) - 1 = {n_pairs} (frame i -> frame i + 1)")
    return [_check_h(h, f"true_h[{i}]") for i, h in enumerate(hs)]


def _check_poses(poses_wc, k, n_frames: int):
    if poses_wc is None:
        return None, None if k is None else _check_k(k)
    if k is None:
        raise ValueError("poses_wc needs K (3x3 pinhole intrinsics, pixels) to judge pairs "
                         "in calibrated coordinates")
    poses = [np.asarray(p, np.float64) for p in poses_wc]
    if len(poses) != n_frames:
        raise ValueError(f"poses_wc holds {len(poses)} poses for {n_frames} frames; accepted: "
                         "one 4x4 camera-to-world pose per frame")
    for i, p in enumerate(poses):
        if p.shape != (4, 4) or not np.all(np.isfinite(p)) or abs(np.linalg.det(p[:3, :3])) < 0.5:
            raise ValueError(f"poses_wc[{i}] must be a finite 4x4 rigid camera-to-world "
                             f"transform, got shape {p.shape}")
    return poses, _check_k(k)


def _check_k(k) -> np.ndarray:
    arr = np.asarray(k, np.float64)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)) or abs(np.linalg.det(arr)) < 1e-12:
        raise ValueError(f"K must be finite, invertible 3x3 pinhole intrinsics (pixels), got "
                         f"shape {arr.shape}")
    return arr


def _pair_truths(hs: list, poses, k) -> list:
    """Per pair: the essential matrix where the camera moved between the two poses, else
    the homography (given, or ``K R K^-1`` of the poses' rotation)."""
    out = []
    for i, h in enumerate(hs):
        if poses is None:
            out.append(PairTruth(homography=h, K=k))
            continue
        r, t = rule_.relative_pose(poses[i], poses[i + 1])
        if np.linalg.norm(t) > _MIN_TRANSLATION_M:
            out.append(PairTruth(essential=rule_.true_essential(poses[i], poses[i + 1]), K=k))
        else:
            out.append(PairTruth(homography=rule_.rotation_homography(k, r) if h is None
                                 else h, K=k))
    return out


def evaluate_stream(frames, *, true_h=None, poses_wc=None, K=None, rule: str = "support",
                    min_inliers: int = rule_.MIN_INLIERS,
                    max_support_error_px: float = rule_.MAX_SUPPORT_ERROR_PX,
                    max_sampson_px: float = rule_.MAX_SAMPSON_PX,
                    max_motion_error_px: float = rule_.MAX_GRID_ERROR_PX,
                    bits: int | None = None, detector=None, klt=None, ratio: float = RATIO,
                    ransac_px: float = RANSAC_PX, keep_pairs: bool = False) -> TrackingStats:
    """Score a frame stream by ORB/RANSAC inliers, the pair rule and KLT track length.

    Each frame is detected once; pair ``(i, i + 1)`` is matched as in :func:`track_pair`.

    Parameters
    ----------
    frames : sequence of ndarray of shape (H, W) or (H, W, 3), or of Frame
        At least 2 frames of one size; any accepted gcac image (uint8, uint16 with
        ``bits``, float in [0, 1]), or objects with ``.image`` (and ``.bits``) such as
        :class:`gcac.types.Frame`.
    true_h : sequence of array_like of shape (3, 3), optional
        ``len(frames) - 1`` true homographies; ``true_h[i]`` maps frame ``i`` pixel
        coordinates (x, y) to frame ``i + 1``'s.
    poses_wc : sequence of array_like of shape (4, 4), optional
        One camera-to-world pose per frame (metres, OpenCV camera axes). A pair whose
        camera moved is judged by an essential matrix; one that only turned by a
        homography (``true_h[i]``, else ``K R K^-1``).
    K : array_like of shape (3, 3), optional
        Pinhole intrinsics, pixels; needed with ``poses_wc``; with homographies it adds
        the fitted rotation's whole-image error (``rotation_error_px``).
    rule : {"support", "grid"}
        The pair rule (:meth:`PairResult.failed`): SPEC section 7's (default), or the
        5 x 5 grid rule kept for comparisons.
    min_inliers : int
        A pair with fewer RANSAC inliers is a failure (default 30).
    max_support_error_px, max_sampson_px, max_motion_error_px : float
        The rules' error thresholds, pixels (3, 1 and 5).
    bits : int, optional
        Significant bits of uint16 input (a Frame's own ``bits`` wins).
    detector : cv2.Feature2D, optional
        Default :func:`make_orb` (ORB-SLAM's FAST 20 with fallback 7).
    klt : KLTTracker or False, optional
        Tracker to use (it is reset first); default ``KLTTracker()``; ``False`` skips KLT.
    ratio, ransac_px : float
        As in :func:`track_pair`.
    keep_pairs : bool
        Keep every :class:`PairResult` (with its homography) in ``stats.pairs``.

    Returns
    -------
    TrackingStats
    """
    _check_ratio_ransac(ratio, ransac_px)
    _check_rule(rule)
    if min_inliers < 0 or not (max_motion_error_px > 0 and max_support_error_px > 0
                               and max_sampson_px > 0):
        raise ValueError(f"min_inliers must be >= 0 and max_motion_error_px, "
                         f"max_support_error_px, max_sampson_px > 0, got {min_inliers}, "
                         f"{max_motion_error_px}, {max_support_error_px}, {max_sampson_px}")
    items = list(frames)
    if len(items) < 2:
        raise ValueError(f"frames holds {len(items)} frame(s); accepted: a sequence of at "
                         "least 2 images of one size")
    poses, k = _check_poses(poses_wc, K, len(items))
    truths = _pair_truths(_check_true_h(true_h, len(items) - 1), poses, k)
    det = make_orb() if detector is None else detector
    tracker = KLTTracker() if klt is None else (klt or None)
    if tracker is not None:
        tracker.reset()
    pairs, feats, shape = [], None, None
    for i, item in enumerate(items):
        image, b = _frame_image(item, bits)
        gray = to_uint8(image, bits=b, name=f"frames[{i}]")
        if shape is not None and gray.shape != shape:
            raise ValueError(f"frames[{i}] has size {gray.shape}, frames[0] has {shape}; "
                             "accepted: frames of one size")
        shape = gray.shape
        f = _detect(gray, det)
        if feats is not None:
            pairs.append(_match_features(feats, f, shape, truths[i - 1], ratio=ratio,
                                         ransac_px=ransac_px))
        feats = f
        if tracker is not None:
            tracker.update(gray)
    limits = dict(rule=rule, min_inliers=int(min_inliers),
                  max_support_error_px=float(max_support_error_px),
                  max_sampson_px=float(max_sampson_px),
                  max_motion_error_px=float(max_motion_error_px))
    return _summarise(pairs, tracker, limits, keep_pairs)


def _summarise(pairs, tracker, limits: dict, keep_pairs: bool) -> TrackingStats:
    inl = np.array([p.n_inliers for p in pairs], np.int64)
    errs = {k: np.array([getattr(p, k) for p in pairs], np.float64) for k in _PAIR_ERRORS}
    failed = np.array([p.failed(**limits) for p in pairs], bool)
    return TrackingStats(
        n_frames=len(pairs) + 1, inliers=inl,
        matches=np.array([p.n_matches for p in pairs], np.int64),
        keypoints=np.array([p.n_keypoints for p in pairs], np.int64),
        failed=failed,
        klt_tracks=(tracker.tracks_per_frame if tracker is not None
                    else np.empty(0, np.int64)),
        failures=int(failed.sum()), failure_rate=float(failed.mean()),
        mean_inliers=float(inl.mean()), median_inliers=float(np.median(inl)),
        mean_track_length=(tracker.mean_track_length if tracker is not None
                           else float("nan")),
        **errs, **{f"mean_{k}": _nan_mean(v) for k, v in errs.items()}, **limits,
        pairs=tuple(pairs) if keep_pairs else ())
