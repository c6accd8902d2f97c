"""EWG: entropy-weighted image gradient (Kim et al., ICRA 2018; the seed paper's eq. 2).

    G_t = sum_i W_i e_i + sum_i pi(H_i) M_i W_i e_bar

with ``e_i`` the gradient energy (Sobel / 8, squared), ``e_bar`` its mean, ``H_i`` the
normalised local entropy (32 bins, 5x5 window), ``W_i`` the Gaussian entropy weight
(summing to 1), ``M_i = 1[H_i < h_sat]`` the saturation mask and
``pi(H) = tanh((alpha H - tau) / 2)`` the activation (about -0.96 on a flat, saturated
patch). See ``_filters`` for each piece. Higher is better.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from .._image import prepare
from ._filters import (SIGMA_H_MIN, _unnormalised_weight, activation, check_entropy_params,
                       entropy_weight, gradient_energy, local_entropy, numba_kernels)

__all__ = ["ewg", "ewg_prepared", "ewg_details", "ewg_terms", "DEFAULTS"]

#: SPEC 1 defaults of the EWG parameters.
DEFAULTS = {"bins": 32, "window": 5, "h_sat": 0.05, "alpha": 16.0, "tau": 4.0}


def ewg_terms(gray: np.ndarray, *, saturated: np.ndarray | None = None,
              unknown: np.ndarray | None = None, bins: int = 32,
              window: int = 5, h_sat: float = 0.05, alpha: float = 16.0,
              tau: float = 4.0) -> tuple[float, float]:
    """``(G_t, e_bar)`` of a prepared image: the fast path shared by EWG and NEWG.

    Parameters
    ----------
    gray : ndarray of shape (H, W), float32 in [0, 1], C-contiguous
        Not validated, not downsampled (the caller guarantees it).
    saturated : ndarray of shape (H, W), bool, optional
        Pixels known to be saturated or unpredictable: their ``H_i`` is forced to 0
        (so they fall into the mask ``M`` and get ``pi(0)``).
    unknown : ndarray of shape (H, W), bool, optional
        Pixels whose value is not known (a darker render of a seed's saturated pixels):
        they, and every pixel whose ``window x window`` neighbourhood (which holds the
        Sobel one) touches one, are left out of every sum, so the terms are those of the
        rest of the image (an all-False mask is no mask). ``(nan, nan)`` when nothing is
        left. ValueError unless a bool mask of the image's shape.
    bins, window, h_sat, alpha, tau :
        SPEC 1 parameters (:data:`DEFAULTS`).

    Returns
    -------
    (float, float)
        ``G_t`` and the mean gradient energy ``e_bar``.
    """
    if unknown is not None:
        unknown = np.asarray(unknown)
        if unknown.shape != gray.shape or unknown.dtype != np.bool_:
            raise ValueError(f"unknown must be a bool mask of the image's shape {gray.shape}, "
                             f"got {unknown.dtype} {unknown.shape}")
        if unknown.any():
            return _terms_of_known(gray, unknown, saturated, bins=bins, window=window,
                                   h_sat=h_sat, alpha=alpha, tau=tau)
    kernels = numba_kernels()
    if kernels is not None:  # fused numba kernels; same values to ~1e-7
        return kernels.ewg_terms(gray, saturated, bins, window, h_sat, alpha, tau,
                                 SIGMA_H_MIN)
    energy = gradient_energy(gray)
    entropy = local_entropy(gray, bins=bins, window=window)
    return _combine(energy, entropy, saturated=saturated, h_sat=h_sat, alpha=alpha, tau=tau)


def known_pixels(unknown: np.ndarray, window: int) -> np.ndarray:
    """Pixels whose ``window x window`` neighbourhood holds no ``unknown`` one (bool)."""
    if not unknown.any():
        return np.ones(unknown.shape, bool)
    near = cv2.dilate(unknown.astype(np.uint8), np.ones((window, window), np.uint8),
                      borderType=cv2.BORDER_REFLECT)
    return near == 0


def _terms_of_known(gray, unknown, saturated, *, bins, window, h_sat, alpha, tau):
    """``(G_t, e_bar)`` over the pixels :func:`known_pixels` keeps (either path's maps;
    ``saturated`` pixels among them get ``H = 0`` as usual)."""
    known = known_pixels(unknown, window)
    if not known.any():
        return float("nan"), float("nan")
    entropy = local_entropy(gray, bins=bins, window=window)
    if saturated is not None:
        entropy[saturated] = 0.0
    return _combine(gradient_energy(gray)[known], entropy[known], h_sat=h_sat, alpha=alpha,
                    tau=tau)


def _combine(energy, entropy, *, saturated=None, h_sat=0.05, alpha=16.0, tau=4.0):
    """``(G_t, e_bar)`` from the gradient-energy and local-entropy maps (float32)."""
    if saturated is not None:
        entropy[saturated] = 0.0
    n = energy.size
    e_bar = float(cv2.sumElems(energy)[0]) / n
    phi, total = _unnormalised_weight(entropy)
    # Products summed with cv2 rather than np.dot: no (threaded) BLAS on the hot path.
    gradient_term = float(cv2.sumElems(cv2.multiply(phi, energy))[0]) / total
    mask = entropy < np.float32(h_sat)
    if mask.any():
        pi = activation(entropy[mask], alpha=alpha, tau=tau)
        penalty = float(np.sum(pi * phi[mask], dtype=np.float64)) / total * e_bar
    else:
        penalty = 0.0
    return gradient_term + penalty, e_bar


def ewg_prepared(gray: np.ndarray, *, saturated: np.ndarray | None = None,
                 unknown: np.ndarray | None = None, **params) -> float:
    """EWG of a prepared image (fast path; see :func:`ewg_terms` for the arguments)."""
    return ewg_terms(gray, saturated=saturated, unknown=unknown, **params)[0]


def check_params(*, bins=32, window=5, h_sat=0.05, alpha=16.0, tau=4.0) -> dict:
    """Validate EWG parameters; return them as a dict (ValueError naming the bad one)."""
    check_entropy_params(bins, window)
    for name, value in (("h_sat", h_sat), ("alpha", alpha), ("tau", tau)):
        if not (isinstance(value, (int, float, np.integer, np.floating))
                and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not 0 <= h_sat <= 1:
        raise ValueError(f"h_sat must be in [0, 1], got {h_sat}")
    return {"bins": int(bins), "window": int(window), "h_sat": float(h_sat),
            "alpha": float(alpha), "tau": float(tau)}


def ewg(image, *, bits: int | None = None, max_side: int | None = 320, **params) -> float:
    """Entropy-weighted image gradient of an image (higher is better).

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        uint8, uint16 holding ``bits``-bit values, or float in [0, 1]; colour is BGR.
    bits : int, optional
        Significant bits of uint16 data (default 16).
    max_side : int or None
        Working size: area-downsampled so the longer side is at most this (SPEC 1).
    **params :
        ``bins``, ``window``, ``h_sat``, ``alpha``, ``tau`` (:data:`DEFAULTS`).

    Returns
    -------
    float
        ``G_t``, in (full scale per pixel)^2.

    Raises
    ------
    ValueError
        On an image or parameter outside what is accepted.
    """
    params = check_params(**params)
    return ewg_prepared(prepare(image, bits=bits, max_side=max_side), **params)


def ewg_details(image, *, bits: int | None = None, max_side: int | None = 320,
                saturated: np.ndarray | None = None, **params) -> dict:
    """EWG and its per-pixel pieces, for plots and tests.

    ``saturated`` (bool, shape of the *working-size* image) marks pixels to treat as
    saturated. Returns a dict with ``value`` (G_t), ``gray``, ``gradient_energy``,
    ``local_entropy``, ``weight`` (sums to 1), ``mask`` (bool), ``activation``,
    ``e_bar``, ``gradient_term`` (``sum W e``) and ``saturation_term``; maps have the
    working-size shape (H', W').
    """
    params = check_params(**params)
    gray = prepare(image, bits=bits, max_side=max_side)
    if saturated is not None:
        saturated = np.asarray(saturated, dtype=bool)
        if saturated.shape != gray.shape:
            raise ValueError(f"saturated has shape {saturated.shape}, expected the working "
                             f"size {gray.shape}")
    energy = gradient_energy(gray)
    entropy = local_entropy(gray, bins=params["bins"], window=params["window"])
    if saturated is not None:
        entropy[saturated] = 0.0
    weight = entropy_weight(entropy)
    mask = entropy < np.float32(params["h_sat"])
    act = activation(entropy, alpha=params["alpha"], tau=params["tau"])
    e_bar = float(energy.mean(dtype=np.float64))
    gradient_term = float(np.sum(weight * energy, dtype=np.float64))
    saturation_term = float(np.sum(act * mask * weight, dtype=np.float64)) * e_bar
    return {"value": gradient_term + saturation_term, "gray": gray,
            "gradient_energy": energy, "local_entropy": entropy, "weight": weight,
            "mask": mask, "activation": act, "e_bar": e_bar,
            "gradient_term": gradient_term, "saturation_term": saturation_term}
