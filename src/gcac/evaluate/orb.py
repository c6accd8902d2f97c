"""ORB features as ORB-SLAM extracts them: FAST 20 per grid cell, 7 where a cell finds none.

ORB-SLAM's ``ORBextractor`` (Mur-Artal et al.) splits every pyramid level into cells of
about 30 px and runs FAST with ``iniThFAST = 20`` in each; a cell where that finds no
corner is searched again with ``minThFAST = 7``. The corners are then spread over the
level (a quadtree keeps the strongest corner of each node), so a dim region keeps its weak
corners instead of losing them to the bright ones. :class:`GridFastORB` does the same with
OpenCV's ORB: one FAST pass at the low threshold (OpenCV's FAST score is the largest
threshold at which a pixel is still a corner, so the corners scoring >= 20 are exactly
those FAST 20 finds), per cell the >= 20 corners or, where there are none, all of them;
per level ORB-SLAM's share of ``n_features`` (geometric in the scale factor), taken round
by round over the cells, strongest first within a cell (the quadtree's spread); then
OpenCV's ORB descriptors (oriented BRIEF on the smoothed level). OpenCV's border of 31 px
is kept (ORB-SLAM's is 19).
"""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["GridFastORB", "INI_FAST_THRESHOLD", "MIN_FAST_THRESHOLD", "CELL_PX"]

#: ORB-SLAM's FAST threshold per cell, and its fallback where a cell finds no corner.
INI_FAST_THRESHOLD = 20
MIN_FAST_THRESHOLD = 7
#: Cell side on every pyramid level, pixels of that level (ORB-SLAM's ``W = 30``).
CELL_PX = 30
_ALL = 1 << 20   # "keep every FAST corner" for OpenCV's per-level cap


class GridFastORB:
    """ORB keypoints and descriptors with ORB-SLAM's per-cell FAST threshold fallback.

    Parameters
    ----------
    n_features : int
        Keypoints kept per image, spread over the levels as ORB-SLAM does (default 1000).
    ini_threshold, min_threshold : int
        FAST threshold per cell and its fallback, uint8 levels (20 and 7, ORB-SLAM's).
    cell_px : int
        Cell side on each level, pixels (30).
    n_levels : int
        Pyramid levels (8).
    scale_factor : float
        Scale between levels (1.2).

    Notes
    -----
    ``detectAndCompute(gray, mask)`` as a ``cv2.Feature2D``: the judge uses it in place of
    ``cv2.ORB``. Deterministic given the image.
    """

    def __init__(self, *, n_features: int = 1000, ini_threshold: int = INI_FAST_THRESHOLD,
                 min_threshold: int = MIN_FAST_THRESHOLD, cell_px: int = CELL_PX,
                 n_levels: int = 8, scale_factor: float = 1.2) -> None:
        if n_features < 1:
            raise ValueError(f"n_features must be >= 1, got {n_features}")
        if not 1 <= min_threshold <= ini_threshold:
            raise ValueError(f"need 1 <= min_threshold <= ini_threshold, got {min_threshold}, "
                             f"{ini_threshold}")
        if cell_px < 4 or n_levels < 1 or not scale_factor > 1.0:
            raise ValueError(f"cell_px must be >= 4, n_levels >= 1 and scale_factor > 1, got "
                             f"{cell_px}, {n_levels}, {scale_factor}")
        self.n_features, self.cell_px = int(n_features), int(cell_px)
        self.ini_threshold, self.min_threshold = int(ini_threshold), int(min_threshold)
        self.n_levels, self.scale_factor = int(n_levels), float(scale_factor)
        self._orb = cv2.ORB_create(nfeatures=_ALL, scaleFactor=self.scale_factor,
                                   nlevels=self.n_levels, fastThreshold=self.min_threshold,
                                   scoreType=cv2.ORB_FAST_SCORE)

    def level_quota(self) -> np.ndarray:
        """Keypoints wanted per level, shape (n_levels,), int (ORB-SLAM's geometric split)."""
        f = 1.0 / self.scale_factor
        first = self.n_features * (1.0 - f) / (1.0 - f ** self.n_levels)
        quota = np.rint(first * f ** np.arange(self.n_levels)).astype(int)
        quota[-1] = max(0, self.n_features - int(quota[:-1].sum()))
        return quota

    def detect(self, gray: np.ndarray, mask=None) -> list:
        """Keypoints of a uint8 gray image (level-0 pixel coordinates, ``octave`` = level)."""
        kps = self._orb.detect(gray, mask)
        if not kps:
            return []
        keep = np.flatnonzero(self.select(np.array([k.pt for k in kps], np.float64),
                                          np.array([k.response for k in kps], np.float64),
                                          np.array([k.octave for k in kps], np.intp)))
        return [kps[i] for i in keep]

    def select(self, xy: np.ndarray, response: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Which FAST corners ORB-SLAM keeps: a bool mask over the corners.

        Parameters
        ----------
        xy : ndarray of shape (n, 2)
            Level-0 pixel coordinates.
        response : ndarray of shape (n,)
            FAST score (the largest threshold at which the pixel is a corner).
        level : ndarray of shape (n,), int
            Pyramid level of each corner.
        """
        cell = np.floor(xy / (self.cell_px * self.scale_factor ** level[:, None])).astype(np.int64)
        key = (level.astype(np.int64) << 40) | (cell[:, 1] << 20) | cell[:, 0]
        _, cell_id = np.unique(key, return_inverse=True)
        strong = response >= self.ini_threshold
        cell_has_strong = np.bincount(cell_id, weights=strong, minlength=cell_id.max() + 1) > 0
        ok = strong | ~cell_has_strong[cell_id]
        return ok & self._spread(cell_id, response, level, ok)

    def _spread(self, cell_id, response, level, ok) -> np.ndarray:
        """Per level, the level's quota taken by rounds over its cells (rank 0 of every cell,
        then rank 1, ...), strongest first within a round."""
        keep = np.zeros(len(response), bool)
        idx = np.flatnonzero(ok)
        order = idx[np.lexsort((-response[idx], cell_id[idx]))]     # by cell, strongest first
        starts = np.r_[0, np.flatnonzero(np.diff(cell_id[order])) + 1]
        rank = np.arange(len(order)) - np.repeat(starts, np.diff(np.r_[starts, len(order)]))
        for lev, quota in enumerate(self.level_quota()):
            sel = order[level[order] == lev]
            r = rank[level[order] == lev]
            keep[sel[np.lexsort((-response[sel], r))][:quota]] = True
        return keep

    def detectAndCompute(self, gray: np.ndarray, mask=None, *args):  # noqa: N802 (cv2 API)
        """``(keypoints, descriptors)`` as ``cv2.ORB.detectAndCompute`` (descriptors None
        when no keypoint survives)."""
        kps = self.detect(gray, mask)
        if not kps:
            return [], None
        kps, desc = self._orb.compute(gray, kps)
        return kps, desc
