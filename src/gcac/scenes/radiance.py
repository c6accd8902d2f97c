"""Radiance maps from files: ``from_file(path)`` -> :class:`Scene`, ``load_hdr(path)``.

Reads Radiance RGBE (``.hdr``, ``.pic``) with ``cv2.imread(path, IMREAD_ANYDEPTH |
IMREAD_COLOR)`` (and any other float format the OpenCV build decodes), and OpenEXR
(``.exr``) with the ``OpenEXR`` package (extra ``[exr]``, imported only for ``.exr``: the
pip OpenCV wheels are built without OpenEXR, and the built-in scenes are all ``.hdr``).
The map is converted to luma (Rec. 601, as :func:`gcac._image.to_gray`) and scaled so that
its median is 0.18 white-diffuser units (an 18 % grey under the scene's ``lux``); relative
radiance is all such a file promises.

A 2:1 map is an equirectangular panorama (:mod:`gcac.scenes.panorama`): the camera
rotates inside it; any other map is a flat picture the camera pans over.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ._scene import Scene
from .panorama import is_panorama
from .paths import Lissajous, Sweep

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


def _load_exr(path: Path) -> np.ndarray:
    """An OpenEXR file's RGB (or Y) as float32 BGR (H, W, 3); negative values (resampling
    ringing in half floats, e.g. -0.012 beside 234 in ILM's Desk.exr) become 0."""
    try:
        import OpenEXR
    except ImportError as exc:
        raise ValueError(f"{path}: reading .exr needs the OpenEXR package: "
                         "pip install 'gcac[exr]'") from exc
    try:
        with OpenEXR.File(str(path)) as f:
            chans = {k: np.asarray(v.pixels, np.float32) for k, v in f.channels().items()}
    except Exception as exc:  # the binding raises plain Exceptions on broken files
        raise ValueError(f"{path}: OpenEXR cannot read this file ({exc}); {_ACCEPTED}") from None
    if "RGB" in chans or "RGBA" in chans:
        rgb = chans.get("RGB", chans.get("RGBA"))[..., :3]
    elif {"R", "G", "B"} <= set(chans):
        rgb = np.stack([chans["R"], chans["G"], chans["B"]], axis=-1)
    elif "Y" in chans:
        rgb = np.repeat(chans["Y"][..., None], 3, axis=-1)
    else:
        raise ValueError(f"{path}: no R, G, B or Y channels (has {sorted(chans)}); {_ACCEPTED}")
    if not np.all(np.isfinite(rgb)):
        raise ValueError(f"{path} holds NaN or inf radiance")
    return np.ascontiguousarray(np.maximum(rgb[..., ::-1], 0.0), dtype=np.float32)


def load_hdr(path) -> np.ndarray:
    """Read a radiance map as float32 of shape (H, W, 3) (BGR, linear, relative units).

    Header lines may come in any order (the Radiance format allows it); see
    :func:`_magic_first`. ``.exr`` files are read with the ``OpenEXR`` package.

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
    if path.suffix.lower() == ".exr":
        img = _load_exr(path)
        if float(img.max()) <= 0:
            raise ValueError(f"{path} is all black (no radiance)")
        return img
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
              name: str | None = None, projection: str | None = None) -> Scene:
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
        Camera path; default on a panorama a :class:`~gcac.scenes.paths.Sweep` (60 deg
        field of view, +-60 deg of yaw every 8 s: 47 deg/s at its fastest), on a picture
        a slow pan whose view spans 80 % of the map's width.
    projection : {None, "equirect", "flat"}
        ``None``: ``"equirect"`` for a 2:1 map, else ``"flat"``.

    Raises
    ------
    ValueError
        As :func:`load_hdr`; ``projection="equirect"`` on a map that is not 2:1.
    """
    if projection not in (None, "equirect", "flat"):
        raise ValueError(f'projection must be None, "equirect" or "flat", got {projection!r}')
    bgr = load_hdr(path)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    med = float(np.median(gray[gray > 0])) if np.any(gray > 0) else 1.0
    gray *= np.float32(0.18 / med)
    h, w = gray.shape
    if projection is None:
        projection = "equirect" if is_panorama(gray.shape) else "flat"
    if projection == "equirect":
        path_fn = path_fn or Sweep()
    elif path_fn is None:
        zoom = 640.0 / (0.8 * w)
        span_y = 480.0 / zoom
        path_fn = Lissajous(w / 2.0, h / 2.0, ax=0.08 * w, ay=max(0.0, (h - span_y) / 2 * 0.9),
                            period_x_s=17.0, period_y_s=30.0, zoom=zoom)
    kwargs = {} if light is None else {"light": light}
    try:
        return Scene(name or Path(path).stem, gray, lux=lux, path=path_fn, projection=projection,
                     **kwargs)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
