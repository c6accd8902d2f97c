"""Per-pixel building blocks of the gradient metrics (SPEC 1), on prepared gray images.

Every function here takes a *prepared* image: 2-D float32 in [0, 1], C-contiguous
(:func:`gcac._image.prepare` makes one). Nothing is validated: these run on the
controller's hot path, once per synthesized candidate.

- :func:`gradient_energy`: ``e_i = d_x^2 + d_y^2`` with ``d = 3x3 Sobel / 8`` (a ramp
  ``I = a x`` has ``d_x = a``), or ``Scharr / 32`` (same normalisation); borders reflect
  (``cv2.BORDER_REFLECT``, scipy's ``"reflect"``).
- :func:`local_entropy`: Shannon entropy (bits) of the ``bins``-bin histogram of the
  ``window x window`` neighbourhood (borders reflect), divided by
  ``log2(min(window^2, bins))`` so that it lies in [0, 1].
- :func:`entropy_weight`: ``W_i = phi(H_i; mu_H, sigma_H) / sum_j phi(H_j; mu_H, sigma_H)``,
  ``1/N`` when ``sigma_H < 1e-6``.
- :func:`activation`: ``pi(H) = 2 / (1 + exp(-(alpha H - tau))) - 1 = tanh((alpha H - tau) / 2)``.

Local entropy uses one indicator image per bin, box-filtered -- all bins at once: the
indicators as bytes of a multi-channel int32 image through a single ``cv2.boxFilter``
call, then a count -> ``-p log2 p`` lookup table and a sum over channels. (bench/metrics.py measures this
against a per-bin loop and a numba sliding-histogram kernel.)

Accelerator: when numba is importable (a default dependency of gcac) and
``GCAC_NO_NUMBA`` is unset (or "0"), local entropy and the EWG sums run in the numba
kernels of :mod:`gcac.metrics._entropy_numba` instead (~3x faster at 160x120; same
values to ~1e-7). They are compiled -- or loaded from numba's on-disk cache -- on first
use, never at import; if that fails the OpenCV path is used for the rest of the process.
"""
from __future__ import annotations

import threading
from functools import lru_cache

import cv2
import numpy as np

from .._accel import kernels

__all__ = ["gradient_energy", "quantize", "local_entropy", "entropy_weight", "activation",
           "numba_kernels", "SIGMA_H_MIN"]

#: Below this spread of local entropy the entropy weight is uniform (SPEC 1).
SIGMA_H_MIN = 1e-6

_BORDER = cv2.BORDER_REFLECT

def numba_kernels():
    """The numba kernels module (:mod:`gcac.metrics._entropy_numba`), or None for the
    OpenCV path (:func:`gcac._accel.kernels`: ``GCAC_NO_NUMBA`` set, numba missing, or
    a compile failure remembered for the process). The first successful call compiles
    the kernels (or loads them from the disk cache)."""
    return kernels("gcac.metrics._entropy_numba")


def gradient_energy(gray: np.ndarray, *, kernel: str = "sobel") -> np.ndarray:
    """Squared gradient magnitude ``e_i = d_x^2 + d_y^2``.

    Parameters
    ----------
    gray : ndarray of shape (H, W), float32 in [0, 1]
    kernel : {"sobel", "scharr"}
        ``"sobel"``: 3x3 Sobel / 8 (EWG, NEWG, shim2014); ``"scharr"``: 3x3 Scharr / 32
        (zhang2017). Both give ``d_x = a`` on a ramp ``I = a x``.

    Returns
    -------
    ndarray of shape (H, W), float32
        Gradient energy, (full scale per pixel)^2.
    """
    if kernel == "sobel":
        dx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=_BORDER)
        dy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=_BORDER)
    elif kernel == "scharr":
        dx = cv2.Scharr(gray, cv2.CV_32F, 1, 0, scale=1.0 / 32.0, borderType=_BORDER)
        dy = cv2.Scharr(gray, cv2.CV_32F, 0, 1, scale=1.0 / 32.0, borderType=_BORDER)
    else:
        raise ValueError(f'kernel must be "sobel" or "scharr", got {kernel!r}')
    cv2.multiply(dx, dx, dst=dx)
    cv2.multiply(dy, dy, dst=dy)
    return cv2.add(dx, dy, dst=dx)


def quantize(gray: np.ndarray, bins: int) -> np.ndarray:
    """Bin index ``min(floor(I * bins), bins - 1)`` of every pixel, uint8 of shape (H, W)."""
    scaled = gray * np.float32(bins)  # numpy: cv2 reads a Python scalar as a 4-vector
    np.minimum(scaled, np.float32(bins - 1), out=scaled)  # I = 1 -> last bin, before the cast
    return scaled.astype(np.uint8)  # truncation = floor for I >= 0


@lru_cache(maxsize=16)
def _tables(bins: int, window: int) -> tuple[np.ndarray, np.ndarray]:
    """(one-hot rows, count -> -p log2 p / log2(min(n, bins)) table) for one geometry."""
    n = window * window
    counts = np.arange(256, dtype=np.float64)
    p = np.minimum(counts, n) / n
    with np.errstate(divide="ignore", invalid="ignore"):
        plogp = np.where(p > 0, -p * np.log2(np.where(p > 0, p, 1.0)), 0.0)
    plogp[n + 1:] = 0.0
    plogp /= np.log2(min(n, bins))
    # one row per bin, padded with zero channels to a multiple of 4 (int32 packing below)
    onehot = np.eye(bins, -(-bins // 4) * 4, dtype=np.uint8)
    onehot.setflags(write=False)
    return onehot, plogp.astype(np.float32)


def check_entropy_params(bins: int, window: int) -> None:
    """ValueError unless ``bins`` in 2..256 and ``window`` odd in 3..15."""
    if not (isinstance(bins, (int, np.integer)) and 2 <= bins <= 256):
        raise ValueError(f"bins must be an integer in 2..256, got {bins!r}")
    if not (isinstance(window, (int, np.integer)) and 3 <= window <= 15 and window % 2 == 1):
        raise ValueError(f"window must be an odd integer in 3..15, got {window!r}")


def local_entropy(gray: np.ndarray, *, bins: int = 32, window: int = 5) -> np.ndarray:
    """Normalised local histogram entropy ``H_i`` in [0, 1].

    Parameters
    ----------
    gray : ndarray of shape (H, W), float32 in [0, 1]
    bins : int
        Histogram bins over [0, 1] (2..256).
    window : int
        Odd side of the square neighbourhood (3..15); borders reflect.

    Returns
    -------
    ndarray of shape (H, W), float32
        ``H_i = -sum_b p_b log2 p_b / log2(min(window^2, bins))``.
    """
    kernels = numba_kernels()
    if kernels is not None:
        return kernels.local_entropy(gray, int(bins), int(window))
    return _local_entropy_cv(gray, bins=bins, window=window)


def _local_entropy_cv(gray: np.ndarray, *, bins: int = 32, window: int = 5) -> np.ndarray:
    """:func:`local_entropy` by OpenCV (the path without numba)."""
    onehot, plogp = _tables(int(bins), int(window))
    h, w = gray.shape
    channels = onehot.shape[1]
    indicators, counts, terms = _workspace(h, w, channels)
    q = quantize(gray, bins)
    np.take(onehot, q, axis=0, out=indicators)  # (H, W, C): one indicator image per bin
    # Box-filter four bins per int32 (one per byte): a count <= window^2 <= 225 never
    # carries into the next byte, so the sum is exact; ~1.5x faster than uint8 channels.
    cv2.boxFilter(indicators.view(np.int32), -1, (window, window), dst=counts,
                  normalize=False, borderType=_BORDER)
    cv2.LUT(counts.view(np.uint8).reshape(h, w * channels), plogp, dst=terms)
    # cv2.reduce, not a BLAS matmul: a threaded BLAS stalls for ms on a busy machine.
    return cv2.reduce(terms.reshape(h * w, channels), 1, cv2.REDUCE_SUM).reshape(h, w)


_LOCAL = threading.local()


def _workspace(h: int, w: int, channels: int):
    """Per-thread scratch buffers for :func:`local_entropy`, reused between calls.

    The three (H, W, C) intermediates are ~3 MB at 160x120; allocating them afresh
    each call costs page faults that doubled the whole NEWG time (bench/metrics.py).
    """
    key = (h, w, channels)
    cached = getattr(_LOCAL, "buffers", None)
    if cached is None or cached[0] != key:
        words = channels // 4
        counts = np.empty((h, w, words) if words > 1 else (h, w), np.int32)
        cached = (key, (np.empty((h, w, channels), np.uint8), counts,
                        np.empty((h, w * channels), np.float32)))
        _LOCAL.buffers = cached
    return cached[1]


def entropy_weight(entropy: np.ndarray) -> np.ndarray:
    """Gaussian weight of each pixel's local entropy, summing to 1.

    Parameters
    ----------
    entropy : ndarray of shape (H, W), float32
        Local entropy ``H``.

    Returns
    -------
    ndarray of shape (H, W), float32
        ``W_i = phi(H_i; mu_H, sigma_H) / sum_j phi(H_j; mu_H, sigma_H)``; ``1/N`` when
        ``sigma_H < 1e-6``.
    """
    phi, total = _unnormalised_weight(entropy)
    return phi / np.float32(total)


def _unnormalised_weight(entropy: np.ndarray) -> tuple[np.ndarray, float]:
    """``exp(-(H - mu)^2 / (2 sigma^2))`` and its sum (the pdf's constant cancels)."""
    mean, std = cv2.meanStdDev(entropy)
    mu, sigma = float(mean[0, 0]), float(std[0, 0])
    if sigma < SIGMA_H_MIN:
        return np.ones_like(entropy), float(entropy.size)
    z = entropy - np.float32(mu)
    cv2.multiply(z, z, dst=z, scale=-0.5 / (sigma * sigma))
    phi = cv2.exp(z, dst=z)
    return phi, float(cv2.sumElems(phi)[0])


def activation(entropy: np.ndarray, *, alpha: float = 16.0, tau: float = 4.0) -> np.ndarray:
    """Saturation activation ``pi(H) = tanh((alpha H - tau) / 2)``, in (-1, 1)."""
    return np.tanh((np.float32(alpha) * entropy - np.float32(tau)) * np.float32(0.5))
