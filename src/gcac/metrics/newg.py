"""NEWG: noise-aware entropy-weighted gradient (Kim, Cho, Kim; the seed paper's eq. 1, 3).

    G = G_t - G_k / kappa,    G_k = (1 - SNR_dB / SNR_ref) e_bar

``G_t`` and ``e_bar`` are EWG's (:mod:`gcac.metrics.ewg`); ``SNR_dB`` is the capture's
signal-to-noise ratio -- predicted from a sensor model by the controller
(:func:`gcac.noise.predict_snr_db`), or estimated from the image itself when not given
(:func:`gcac.noise.estimate_snr_db`, at full resolution). ``G_k`` is not clipped: above
``SNR_ref`` it rewards a cleaner image. ``kappa = 5``, ``SNR_ref = 20`` dB. Higher is
better; scale-free in the pixel count.
"""
from __future__ import annotations

import math

import numpy as np

from .._image import check_image, prepare
from ..noise import estimate_snr_db
from .ewg import check_params, ewg_details, ewg_terms

__all__ = ["newg", "newg_prepared", "newg_details", "newg_from_terms"]


def newg_prepared(gray: np.ndarray, snr_db: float, *, kappa: float = 5.0,
                  snr_ref: float = 20.0, saturated: np.ndarray | None = None,
                  unknown: np.ndarray | None = None, **params) -> float:
    """NEWG of a prepared image (fast path: no validation, no downsampling).

    Parameters
    ----------
    gray : ndarray of shape (H, W), float32 in [0, 1], C-contiguous
    snr_db : float
        SNR of the (synthesized) capture, dB.
    kappa, snr_ref : float
        Penalty balance and reference SNR (dB).
    saturated : ndarray of shape (H, W), bool, optional
        Pixels to treat as saturated (their local entropy is forced to 0).
    unknown : ndarray of shape (H, W), bool, optional
        Pixels of unknown value, left out with their neighbourhood
        (:func:`gcac.metrics.ewg.ewg_terms`); NaN when nothing is left.
    **params :
        EWG parameters (``bins``, ``window``, ``h_sat``, ``alpha``, ``tau``).

    Returns
    -------
    float
    """
    g_t, e_bar = ewg_terms(gray, saturated=saturated, unknown=unknown, **params)
    return newg_from_terms(g_t, e_bar, snr_db, kappa=kappa, snr_ref=snr_ref)


def newg_from_terms(g_t: float, e_bar: float, snr_db: float, *, kappa: float = 5.0,
                    snr_ref: float = 20.0) -> float:
    """NEWG from EWG's terms: ``G_t - (1 - SNR_dB / SNR_ref) e_bar / kappa``."""
    return g_t - (1.0 - snr_db / snr_ref) * e_bar / kappa


def _check(snr_db, kappa, snr_ref) -> None:
    for name, value in (("snr_db", snr_db), ("kappa", kappa), ("snr_ref", snr_ref)):
        if not (isinstance(value, (int, float, np.integer, np.floating))
                and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not kappa > 0:
        raise ValueError(f"kappa must be > 0, got {kappa}")
    if not snr_ref > 0:
        raise ValueError(f"snr_ref must be > 0 dB, got {snr_ref}")


def _snr(image, snr_db, bits):
    if snr_db is None:
        return estimate_snr_db(image, bits=bits)
    return snr_db


def newg(image, snr_db: float | None = None, *, bits: int | None = None,
         max_side: int | None = 320, kappa: float = 5.0, snr_ref: float = 20.0,
         **params) -> float:
    """Noise-aware entropy-weighted gradient of an image (higher is better).

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        uint8, uint16 holding ``bits``-bit values, or float in [0, 1]; colour is BGR.
    snr_db : float, optional
        SNR of the capture in dB; ``None`` estimates it from the full-resolution image
        (Immerkaer noise explained by the EMVA model, :func:`gcac.noise.estimate_snr_db`).
    bits : int, optional
        Significant bits of uint16 data (default 16).
    max_side : int or None
        Working size of the gradient terms (SPEC 1).
    kappa, snr_ref : float
        Penalty balance (> 0) and reference SNR in dB (> 0).
    **params :
        EWG parameters (``bins``, ``window``, ``h_sat``, ``alpha``, ``tau``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        On an image or parameter outside what is accepted.

    Examples
    --------
    A textured image scores above a flat one, and the same image scores higher when its
    SNR is higher (less noise penalty):

    >>> import numpy as np
    >>> texture = (np.random.default_rng(0).random((120, 160)) * 255).astype(np.uint8)
    >>> round(newg(texture, 30.0), 4), newg(np.full((120, 160), 128, np.uint8), 30.0)
    (0.0339, 0.0)
    >>> newg(texture, 30.0) > newg(texture, 10.0)
    True
    """
    params = check_params(**params)
    image = check_image(image, bits=bits)
    if snr_db is None and min(image.shape[:2]) < 3:
        raise ValueError(f"estimating the SNR needs an image of at least 3x3, got "
                         f"{image.shape[:2]}; pass snr_db=")
    snr_db = _snr(image, snr_db, bits)
    _check(snr_db, kappa, snr_ref)
    gray = prepare(image, bits=bits, max_side=max_side)
    return newg_prepared(gray, float(snr_db), kappa=kappa, snr_ref=snr_ref, **params)


def newg_details(image, snr_db: float | None = None, *, bits: int | None = None,
                 max_side: int | None = 320, kappa: float = 5.0, snr_ref: float = 20.0,
                 saturated: np.ndarray | None = None, **params) -> dict:
    """NEWG and its pieces: :func:`gcac.metrics.ewg.ewg_details` plus ``snr_db``,
    ``g_t`` (EWG), ``g_k`` (the SNR term) and ``value`` (NEWG)."""
    image = check_image(image, bits=bits)
    snr_db = _snr(image, snr_db, bits)
    _check(snr_db, kappa, snr_ref)
    out = ewg_details(image, bits=bits, max_side=max_side, saturated=saturated, **params)
    g_t = out["value"]
    g_k = (1.0 - float(snr_db) / snr_ref) * out["e_bar"]
    out.update(snr_db=float(snr_db), g_t=g_t, g_k=g_k, value=g_t - g_k / kappa)
    return out
