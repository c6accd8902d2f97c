"""Radiance maps from files: ``from_file(path)`` -> :class:`Scene`, ``load_hdr(path)``.

Reads Radiance RGBE (``.hdr``, ``.pic``) with ``cv2.imread(path, IMREAD_ANYDEPTH |
IMREAD_COLOR)`` (and any other float format the OpenCV build decodes, e.g. OpenEXR when
enabled). The map is converted to luma (Rec. 601, as :func:`gcac._image.to_gray`) and
scaled so that its median is 0.18 white-diffuser units (an 18 % grey under the scene's
``lux``); relative radiance is all an .hdr file promises.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ._scene import Scene
from .paths import Lissajous

__all__ = ["load_hdr", "from_file"]

_ACCEPTED = "accepted: a floating-point radiance map such as Radiance RGBE (.hdr)"


_MAX_HEADER = 64 * 1024  # bytes; a Radiance header is a few lines of text


def _decode(data: bytes):
    if not data:
        return None
    try:
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)
    except cv2.error:  # OpenCV asserts on some malformed inputs instead of returning None
        return None


def _magic_first(data: bytes) -> bytes | None:
    """The file with its ``#?`` line moved to the front, or None if it has none.

    The Radiance format lets the header's lines (``#?RADIANCE``, ``FORMAT=``, ``VIEW=``,
    ``EXPOSURE=``, comments, ...) come in any order before the blank line that ends them;
    OpenCV's decoder wants ``#?`` at byte 0 (Debevec's original ``memorial.hdr`` starts with
    ``VIEW=``). Only the header text is reordered; the scanlines are untouched.
    """
    end = data.find(b"\n\n", 0, _MAX_HEADER)
    if end < 0:
        return None
    lines = data[:end].split(b"\n")
    magic = [i for i, line in enumerate(lines) if line.startswith(b"#?")]
    if not magic or magic[0] == 0:
        return None
    first = lines.pop(magic[0])
    return b"\n".join([first, *lines]) + data[end:]


def load_hdr(path) -> np.ndarray:
    """Read a radiance map as float32 of shape (H, W, 3) (BGR, linear, relative units).

    Header lines may come in any order (the Radiance format allows it); see
    :func:`_magic_first`.

    Parameters
    ----------
    path : str or Path

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file is not a radiance map OpenCV can decode, has no float data, or holds
        NaN, inf or negative values; the message says which.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"radiance map {path} does not exist")
    data = path.read_bytes()
    if not data:
        raise ValueError(f"{path} is empty; {_ACCEPTED}")
    img = _decode(data)
    if img is None:
        reordered = _magic_first(data)
        if reordered is None and b"#?" not in data[:_MAX_HEADER]:
            raise ValueError(f"{path} is not a radiance map OpenCV can read (no '#?RADIANCE' "
                             f"header); {_ACCEPTED}")
        img = _decode(reordered) if reordered is not None else None
        if img is None:
            raise ValueError(f"{path}: OpenCV cannot decode this Radiance file (bad header or "
                             f"scanline data). {_ACCEPTED}")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if not np.issubdtype(img.dtype, np.floating):
        raise ValueError(f"{path} holds {img.dtype} pixels, not a floating-point radiance map; "
                         f"{_ACCEPTED}")
    img = img.astype(np.float32, copy=True)
    if not np.all(np.isfinite(img)) or float(img.min()) < 0:
        raise ValueError(f"{path} holds NaN, inf or negative radiance")
    if float(img.max()) <= 0:
        raise ValueError(f"{path} is all black (no radiance)")
    return img


def from_file(path, *, lux: float = 100.0, light=None, path_fn=None,
              name: str | None = None) -> Scene:
    """A :class:`Scene` from a radiance map file (module docstring).

    Parameters
    ----------
    path : str or Path
        The file (see :func:`load_hdr`).
    lux : float
        Illuminance the map's median is taken to be an 18 % grey under, lux.
    light : callable, optional
        Illumination script (default constant).
    path_fn : callable, optional
        Camera path; default a slow pan whose view spans 80 % of the map's width.
    """
    bgr = load_hdr(path)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    med = float(np.median(gray[gray > 0])) if np.any(gray > 0) else 1.0
    gray *= np.float32(0.18 / med)
    h, w = gray.shape
    if path_fn is None:
        zoom = 640.0 / (0.8 * w)
        span_y = 480.0 / zoom
        path_fn = Lissajous(w / 2.0, h / 2.0, ax=0.08 * w, ay=max(0.0, (h - span_y) / 2 * 0.9),
                            period_x_s=17.0, period_y_s=30.0, zoom=zoom)
    kwargs = {} if light is None else {"light": light}
    try:
        return Scene(name or Path(path).stem, gray, lux=lux, path=path_fn, **kwargs)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
