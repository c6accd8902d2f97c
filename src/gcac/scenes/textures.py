"""Surface albedo from photographs: sRGB JPEG -> linear reflectance -> tiling modulation.

The ten albedo photographs of ``../shared/data/textures`` (Poly Haven, CC0) are decoded,
linearised (the sRGB transfer function inverted), reduced to luma (Rec. 601, as
:func:`gcac._image.to_gray`) and divided by their mean: a *modulation* of mean 1 that a world
multiplies onto the light its map gives a surface (reflectance x irradiance, with the
irradiance the map texel behind the surface: :mod:`gcac.scenes.world`). The mean is kept in
the map, the detail comes from the photograph.

A texture is resampled (``cv2.INTER_AREA``) to the world's texel size and stored with a
one-texel wrap-around border, so bilinear lookups tile seamlessly.
"""
from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from .._files import data_dir

__all__ = ["TEXTURES", "texture_path", "load_albedo", "modulation"]

#: Short name -> file in ``../shared/data/textures``.
TEXTURES = {
    "concrete": "concrete_floor_diff_2k.jpg",
    "brick": "red_brick_diff_2k.jpg",
    "asphalt": "asphalt_02_diff_2k.jpg",
    "paving": "floor_pattern_02_diff_2k.jpg",
    "planks": "brown_planks_09_diff_2k.jpg",
    "wood": "wood_floor_diff_1k.jpg",
    "plaster": "painted_plaster_wall_diff_1k.jpg",
    "grass": "forrest_ground_01_diff_2k.jpg",
    "rock": "rocks_ground_06_diff_2k.jpg",
    "gravel": "sandy_gravel_02_diff_2k.jpg",
}


def texture_path(name: str):
    """The photograph of texture ``name`` (:data:`TEXTURES`)."""
    if name not in TEXTURES:
        raise ValueError(f"texture must be one of {', '.join(sorted(TEXTURES))}, got {name!r}")
    return data_dir() / "textures" / TEXTURES[name]


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


@lru_cache(maxsize=16)
def load_albedo(name: str) -> np.ndarray:
    """Linear luma reflectance of texture ``name`` in [0, 1], float32 (H, W), read-only.

    Raises
    ------
    FileNotFoundError
        If the shared data folder does not hold the photograph.
    """
    path = texture_path(name)
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(f"texture {name!r}: cannot read {path} (the shared data "
                                "folder ../shared/data/textures is missing or incomplete)")
    lin = _srgb_to_linear(bgr.astype(np.float32) / 255.0)
    luma = (0.114 * lin[..., 0] + 0.587 * lin[..., 1] + 0.299 * lin[..., 2]).astype(np.float32)
    luma.setflags(write=False)
    return luma


@lru_cache(maxsize=32)
def modulation(name: str, tile_px: int) -> np.ndarray:
    """Texture ``name`` as a mean-1 modulation of ``tile_px`` x ``tile_px`` texels with a
    one-texel wrap border: float32 (tile_px + 2, tile_px + 2), read-only."""
    if not (isinstance(tile_px, (int, np.integer)) and tile_px >= 4):
        raise ValueError(f"tile_px must be an integer >= 4, got {tile_px!r}")
    albedo = load_albedo(name)
    tile = cv2.resize(albedo, (tile_px, tile_px), interpolation=cv2.INTER_AREA)
    tile = tile / max(float(tile.mean()), 1e-6)
    out = np.pad(tile, 1, mode="wrap").astype(np.float32)
    out.setflags(write=False)
    return out
