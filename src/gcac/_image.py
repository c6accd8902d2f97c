"""Image input checks and conversions shared by every module that takes an image.

The accepted inputs (the edge of the library):

- shape ``(H, W)``, ``(H, W, 1)`` or ``(H, W, 3)`` (3 channels are taken in OpenCV's
  BGR order and converted to luma, Rec. 601 weights), ``H, W >= 1``;
- dtype ``uint8`` (8-bit), ``uint16`` holding ``bits``-bit values (``bits`` in 1..16,
  default 16; 10- and 12-bit sensors are common), or float (``float16/32/64``) in [0, 1].

Anything else (NaN, inf, empty, 1-D, 4-D, bool, signed ints, floats outside [0, 1],
uint16 values above ``2**bits - 1``) raises ``ValueError`` saying what was wrong and
what is accepted.
"""
from __future__ import annotations

import cv2
import numpy as np

from ._accel import kernels

__all__ = ["check_image", "to_gray", "to_float", "downsample", "prepare", "full_scale", "ACCEPTED"]

ACCEPTED = ("accepted: 2-D (H, W) or 3-channel (H, W, 3) arrays of uint8, uint16 "
            "(with bits=1..16) or float in [0, 1]")


def full_scale(dtype, bits: int | None = None) -> float:
    """The value that means full scale (white) for a dtype: 255, 2**bits - 1, or 1.0."""
    dtype = np.dtype(dtype)
    if dtype == np.uint8:
        return 255.0
    if dtype == np.uint16:
        return float(2 ** (16 if bits is None else bits) - 1)
    return 1.0


def check_image(image, *, bits: int | None = None, name: str = "image") -> np.ndarray:
    """Validate an image and return it as an ndarray (no copy when possible).

    Parameters
    ----------
    image : array_like of shape (H, W), (H, W, 1) or (H, W, 3)
    bits : int, optional
        Significant bits of uint16 data (default 16). Ignored for uint8 and float,
        except that ``bits`` outside 1..16 is an error.
    name : str
        Name used in error messages.

    Returns
    -------
    ndarray
        The same data, shape (H, W) or (H, W, 3).

    Raises
    ------
    ValueError
        On anything not listed in :data:`ACCEPTED`.
    """
    if not isinstance(image, np.ndarray):
        try:
            image = np.asarray(image)
        except Exception as exc:  # noqa: BLE001 - anything unconvertible is bad input
            raise ValueError(f"{name} is not an array ({type(image).__name__}); {ACCEPTED}") from exc
    if bits is not None and (not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 16):
        raise ValueError(f"bits must be an integer in 1..16, got {bits!r}")
    if image.dtype == np.bool_:
        raise ValueError(f"{name} has dtype bool; {ACCEPTED}")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ValueError(f"{name} has shape {image.shape}; {ACCEPTED}")
    if image.size == 0:
        raise ValueError(f"{name} is empty (shape {image.shape}); {ACCEPTED}")
    kind = image.dtype
    if kind == np.uint8:
        return image
    if kind == np.uint16:
        top = 2 ** (16 if bits is None else bits) - 1
        if bits is not None and bits < 16 and int(image.max()) > top:
            raise ValueError(f"{name} holds uint16 values up to {int(image.max())}, above the "
                             f"{bits}-bit full scale {top}; pass the right bits=")
        return image
    if np.issubdtype(kind, np.floating):
        if not np.all(np.isfinite(image)):
            raise ValueError(f"{name} contains NaN or inf; {ACCEPTED}")
        lo, hi = float(image.min()), float(image.max())
        if lo < 0.0 or hi > 1.0 + 1e-6:
            raise ValueError(f"{name} is float with values in [{lo:g}, {hi:g}], outside [0, 1]; "
                             f"{ACCEPTED}")
        return image
    raise ValueError(f"{name} has dtype {kind}; {ACCEPTED}")


def to_gray(image: np.ndarray) -> np.ndarray:
    """Luma of a checked image, same dtype; 2-D input is returned as is."""
    if image.ndim == 2:
        return image
    if image.dtype == np.float16 or image.dtype == np.float64:
        image = image.astype(np.float32)
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_BGR2GRAY)


def to_float(image: np.ndarray, bits: int | None = None) -> np.ndarray:
    """A checked gray image as float32 in [0, 1] (a new array)."""
    scale = full_scale(image.dtype, bits)
    out = image.astype(np.float32)
    if scale != 1.0:
        out *= np.float32(1.0 / scale)
    return np.clip(out, 0.0, 1.0, out=out)


def downsample(image: np.ndarray, max_side: int | None) -> np.ndarray:
    """Area-downsample so the longer side is at most ``max_side`` (no upsampling).

    ``max_side=None`` or an image already small enough returns the input unchanged.
    """
    if max_side is None:
        return image
    if max_side < 1:
        raise ValueError(f"max_side must be >= 1, got {max_side}")
    h, w = image.shape[:2]
    side = max(h, w)
    if side <= max_side:
        return image
    scale = max_side / side
    size = (max(1, int(round(w * scale))), max(1, int(round(h * scale))))
    factor = w // size[0]
    if (image.dtype == np.uint8 and image.ndim == 2 and factor in (4, 8)
            and size[0] * factor == w and size[1] * factor == h):
        fast = kernels("gcac._downsample_numba")   # OpenCV's f = 4 / 8 path is scalar
        if fast is not None:
            return fast.area_mean_u8(image, factor)
    if image.dtype == np.float64 or image.dtype == np.float16:
        image = image.astype(np.float32)
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA)


def prepare(image, *, bits: int | None = None, max_side: int | None = None,
            name: str = "image") -> np.ndarray:
    """check -> gray -> downsample -> float32 in [0, 1]: what every metric starts with."""
    img = check_image(image, bits=bits, name=name)
    return to_float(downsample(to_gray(img), max_side), bits)
