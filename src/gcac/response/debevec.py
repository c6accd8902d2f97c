"""Debevec & Malik (SIGGRAPH 97) response recovery from a bracketed stack.

For each sampled pixel ``i`` seen at code ``Z_ij`` in image ``j`` (exposure ``t_j``),
the log-inverse response ``g`` and the log irradiances ``ln E_i`` minimise

    sum_ij [w(Z_ij) (g(Z_ij) - ln E_i - ln t_j)]^2 + lambda sum_z [w(z) g''(z)]^2

with the hat weight ``w`` (zero at both ends, so black and saturated codes carry no
information) and ``g(mid) = 0``. 8-bit stacks use OpenCV's ``CalibrateDebevec``; deeper
stacks (12/16-bit, which OpenCV does not accept) use our own sparse least-squares
solve of the same objective on ``levels`` nodes with linear interpolation between
nodes, so no code is rounded.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._image import check_image, full_scale, to_gray
from .._registry import validate_method
from .curve import ResponseCurve

__all__ = ["fit_debevec", "check_stack", "DEBEVEC_METHODS"]

def check_stack(images, exposures_us, *, bits=None, mask=None):
    """Validate a bracketed stack; return (gray images (P, H, W), exposures_us (P,), mask).

    Raises
    ------
    ValueError
        Fewer than 2 images, a count mismatch between images and exposure times,
        unknown (None, NaN, <= 0) or repeated exposure times, images of different
        shape or dtype, or a mask of the wrong shape.
    """
    images = list(images)
    if len(images) < 2:
        raise ValueError(f"a bracketed stack needs >= 2 images, got {len(images)}")
    if exposures_us is None:
        raise ValueError("exposure times are unknown (None): pass one exposure_us per image")
    try:
        t = np.array([np.nan if e is None else float(e) for e in exposures_us], dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"exposure times must be numbers in microseconds ({exc})") from None
    if t.size != len(images):
        raise ValueError(f"{len(images)} images but {t.size} exposure times")
    if not np.all(np.isfinite(t) & (t > 0)):
        raise ValueError(f"exposure times must be known, finite and > 0 us; got "
                         f"{[e for e in t.tolist() if not (math.isfinite(e) and e > 0)]}")
    if np.unique(t).size != t.size:
        dup = sorted({v for v in t.tolist() if np.sum(t == v) > 1})
        raise ValueError(f"repeated exposure time(s) {dup} us: each image of a stack needs "
                         "its own exposure")
    grays = []
    first = None
    for j, img in enumerate(images):
        img = check_image(img, bits=bits, name=f"image {j}")
        if first is None:
            first = (img.shape, img.dtype)
        elif (img.shape, img.dtype) != first:
            raise ValueError(f"image {j} has shape {img.shape} and dtype {img.dtype}, image 0 "
                             f"has {first[0]} and {first[1]}: a stack needs one size and dtype")
        grays.append(to_gray(img))
    stack = np.stack(grays)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape == stack.shape[1:]:
            mask = np.broadcast_to(mask, stack.shape)
        if mask.shape != stack.shape:
            raise ValueError(f"mask has shape {mask.shape}; accepted: {stack.shape[1:]} (one "
                             f"for all images) or {stack.shape} (one per image)")
    return stack, t, mask


def _sample_pixels(stack, mask, samples, rng):
    """Flat pixel indices valid in every image, stratified by the middle image's level."""
    n_img = stack.shape[0]
    valid = np.ones(stack.shape[1:], bool) if mask is None else mask.all(axis=0)
    idx = np.flatnonzero(valid)
    if idx.size == 0:
        raise ValueError("no pixel is valid (mask) in every image of the stack")
    mid = stack[n_img // 2].reshape(-1)[idx].astype(float)
    # stratify: equal shares per intensity bin of the middle exposure (Debevec's advice)
    bins = np.minimum((mid / (mid.max() + 1e-12) * 32).astype(int), 31)
    chosen = []
    per_bin = max(1, samples // 32)
    for b in range(32):
        members = idx[bins == b]
        if members.size:
            chosen.append(rng.choice(members, size=min(per_bin, members.size), replace=False))
    chosen = np.concatenate(chosen)
    if chosen.size < samples:
        rest = np.setdiff1d(idx, chosen)
        extra = min(samples - chosen.size, rest.size)
        chosen = np.concatenate([chosen, rng.choice(rest, size=extra, replace=False)])
    return np.sort(chosen)


def _fit_opencv(z, t_us, smoothness):
    """cv2 CalibrateDebevec on chosen samples: z uint8 (P, S) -> g (256,)."""
    side = int(math.isqrt(z.shape[1]))
    z = z[:, :side * side]
    # A side x side mosaic of the samples: with random=False and samples=side^2 OpenCV's
    # grid lands on every mosaic pixel, so only our (masked, stratified) pixels are used.
    mosaics = [np.ascontiguousarray(zj.reshape(side, side)) for zj in z]
    cal = cv2.createCalibrateDebevec(samples=side * side, lambda_=float(smoothness), random=False)
    resp = cal.process(mosaics, np.asarray(t_us * 1e-6, dtype=np.float32)).reshape(256)
    return np.log(np.maximum(resp.astype(float), 1e-30))


def _fit_lstsq(u, t_us, levels, smoothness):
    """Own Debevec solve: u (P, S) codes normalised to [0, 1] -> g at `levels` nodes."""
    n_img, n_pix = u.shape
    pos = u * (levels - 1)
    lo = np.minimum(np.floor(pos).astype(int), levels - 2)
    a = pos - lo
    w = np.minimum(u, 1.0 - u).ravel() * 2.0
    rows_n = n_img * n_pix
    r = np.arange(rows_n)
    col_e = levels + np.tile(np.arange(n_pix), n_img)
    data_rows = np.concatenate([r, r, r])
    data_cols = np.concatenate([lo.ravel(), lo.ravel() + 1, col_e])
    data_vals = np.concatenate([w * (1 - a.ravel()), w * a.ravel(), -w])
    rhs = w * np.repeat(np.log(t_us * 1e-6), n_pix)
    # smoothness on interior nodes, weighted as the data; lambda scaled so that the
    # same value means the same curvature penalty whatever the number of nodes.
    k = np.arange(1, levels - 1)
    wk = np.minimum(k, levels - 1 - k) / ((levels - 1) / 2.0)
    lam = smoothness * ((levels - 1) / 255.0) ** 2
    srow = rows_n + np.arange(k.size)
    s_rows = np.concatenate([srow, srow, srow])
    s_cols = np.concatenate([k - 1, k, k + 1])
    s_vals = np.concatenate([lam * wk, -2 * lam * wk, lam * wk])
    fix_row = rows_n + k.size
    rows = np.concatenate([data_rows, s_rows, [fix_row]])
    cols = np.concatenate([data_cols, s_cols, [levels // 2]])
    vals = np.concatenate([data_vals, s_vals, [1.0]])
    a_mat = sp.csr_matrix((vals, (rows, cols)), shape=(fix_row + 1, levels + n_pix))
    b = np.concatenate([rhs, np.zeros(k.size + 1)])
    ata = (a_mat.T @ a_mat).tocsc()
    sol = spla.spsolve(ata + 1e-9 * sp.identity(ata.shape[0], format="csc"), a_mat.T @ b)
    return sol[:levels]


def _to_curve(g, observed, name):
    """Monotonic ResponseCurve from a fitted ``g`` on nodes.

    Only the observed node range [first, last] is kept: nodes outside it carry no data
    (the smoothness term alone extrapolates them, often wildly), and a camera that
    never outputs a code below ``first`` (a black level, a film base) has
    ``f(x) = first`` for every smaller exposure; the curve's ends clamp that way. An
    isotonic (least-squares monotone) fit removes noise wiggles and a tiny strict ramp
    makes ``g`` strictly increasing.
    """
    g = np.asarray(g, dtype=float)
    seen = np.flatnonzero(observed)
    if seen.size < 2 or seen[-1] - seen[0] < 2:
        raise ValueError("the stack covers fewer than 3 distinct codes with usable weight")
    lo, hi = seen[0], seen[-1]
    part = _isotonic(g[lo:hi + 1])
    part = part + np.arange(part.size) * 1e-7
    levels = np.arange(lo, hi + 1) / (g.size - 1)
    return ResponseCurve(np.exp(part - part[-1]), levels, name=name)


def _isotonic(y):
    try:
        from scipy.optimize import isotonic_regression
    except ImportError:  # scipy < 1.12: running maximum, cruder but monotone
        return np.maximum.accumulate(y)
    return np.asarray(isotonic_regression(y).x, dtype=float)


def _observed(u, nodes):
    """Which nodes carry data of non-zero weight (codes strictly inside (0, 1))."""
    inside = u[(u > 0) & (u < 1)]
    hit = np.zeros(nodes, bool)
    pos = inside * (nodes - 1)
    hit[np.floor(pos).astype(int)] = True
    hit[np.minimum(np.ceil(pos).astype(int), nodes - 1)] = True
    return hit


def fit_debevec(images, exposures_us, *, bits: int = 8, mask=None, samples: int = 400,
                smoothness: float = 10.0, method: str = "auto", levels: int | None = None,
                seed: int = 0) -> ResponseCurve:
    """Recover a camera response from a bracketed stack (Debevec & Malik 1997).

    Parameters
    ----------
    images : sequence of ndarray, each of shape (H, W) or (H, W, 3)
        The stack (uint8, or uint16 holding ``bits``-bit values); colour is converted
        to luma. One size and dtype for all. A static scene and camera.
    exposures_us : sequence of float, length P
        Exposure time of each image, microseconds; known, > 0 and all different.
    bits : int
        Significant bits of uint16 images (ignored for uint8).
    mask : ndarray of bool, shape (H, W) or (P, H, W), optional
        True where a pixel may be used (e.g. not the memorial set's blue borders).
    samples : int
        Number of pixel locations sampled (stratified by the middle image's level).
        OpenCV solves a dense system (its cost grows as samples^2 x images): 400 over
        16 images takes ~0.3 s; our sparse solve takes thousands in well under a second.
    smoothness : float
        ``lambda`` of the objective (OpenCV's default is 10).
    method : {"auto", "opencv", "lstsq"}
        ``"auto"``: OpenCV for uint8 stacks, our least squares otherwise.
    levels : int, optional
        Nodes of ``g`` for the least-squares fit (default ``min(2**bits, 1024)``; 256
        for uint8).
    seed : int
        Seed of the pixel sampling.

    Returns
    -------
    ResponseCurve
        Made monotonic (running maximum of ``g``), exposure 1 at the top code.

    Raises
    ------
    ValueError
        Bad stack (see :func:`check_stack`), ``method="opencv"`` on a non-uint8 stack,
        unknown ``method``, too few samples.
    """
    method = validate_method(method, DEBEVEC_METHODS, "method")
    if samples < 16:
        raise ValueError(f"samples must be >= 16, got {samples}")
    stack, t_us, mask = check_stack(images, exposures_us, bits=bits, mask=mask)
    is8 = stack.dtype == np.uint8
    if method == "opencv" and not is8:
        raise ValueError(f"OpenCV's CalibrateDebevec accepts only uint8 stacks, got "
                         f"{stack.dtype}; use method='lstsq' (or 'auto')")
    if not (is8 or stack.dtype == np.uint16):
        raise ValueError(f"fit_debevec needs integer images (uint8 or uint16), got {stack.dtype}")
    rng = np.random.default_rng(seed)
    flat = stack.reshape(stack.shape[0], -1)
    z = flat[:, _sample_pixels(stack, mask, samples, rng)]
    if method == "auto":
        method = "opencv" if is8 else "lstsq"
    return DEBEVEC_METHODS[method](z, t_us, smoothness=smoothness,
                                   scale=full_scale(stack.dtype, bits),
                                   levels=levels or (256 if is8 else min(2 ** bits, 1024)))


def _solve_opencv(z, t_us, *, smoothness, **_) -> ResponseCurve:
    """OpenCV's ``CalibrateDebevec`` (uint8 samples ``z``)."""
    g = _fit_opencv(z, t_us, smoothness)
    return _to_curve(g, _observed(z / 255.0, 256), name="debevec-opencv")


def _solve_lstsq(z, t_us, *, smoothness, scale, levels) -> ResponseCurve:
    """Our sparse least squares over ``levels`` nodes of ``g``."""
    if levels < 3:
        raise ValueError(f"levels must be >= 3, got {levels}")
    u = z.astype(float) / scale
    g = _fit_lstsq(u, t_us, levels, smoothness)
    return _to_curve(g, _observed(u, levels), name="debevec-lstsq")


#: name -> solver of sampled pixel values; ``"auto"``: OpenCV for uint8 stacks, our least
#: squares otherwise.
DEBEVEC_METHODS = {"auto": None, "opencv": _solve_opencv, "lstsq": _solve_lstsq}
#: The names of :data:`DEBEVEC_METHODS` (kept for callers of v0.1).
METHODS = tuple(DEBEVEC_METHODS)
