"""A small textured walk with known poses, for the ORB-SLAM3 judge's tests.

A textured wall (procedural: value noise and rectangles, so it has corners at all scales)
2 m in front of a pinhole camera that slides sideways and forward while yawing a little;
each frame is the wall's plane-induced homography of the texture. Frames carry the
moving-world meta (``pose_wc``, ``t_s``, ``K``; stereo: ``right_image``, ``baseline_m``).
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from gcac.types import Frame

_TEX_PX = 2048
_HALF_M = 2.5          # the wall spans [-2.5, 2.5] m in x and y
_WALL_M = 2.0


def texture(seed: int = 0) -> np.ndarray:
    from gcac.scenes._texture import fractal, rectangles
    rng = np.random.default_rng(seed)
    img = 0.3 + 0.5 * fractal((_TEX_PX, _TEX_PX), rng, octaves=8, base_cells=4)
    rectangles(img, rng, 900, (0, 0, _TEX_PX, _TEX_PX), size=(12, 120), texture=img.copy())
    return np.clip(img * 255, 0, 255).astype(np.uint8)


def _pose(i: int, fps: float) -> np.ndarray:
    t = i / fps
    yaw = math.radians(4.0) * math.sin(0.8 * t)
    c, s = math.cos(yaw), math.sin(yaw)
    pose = np.eye(4)
    pose[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    pose[:3, 3] = [0.6 * math.sin(1.2 * t), 0.05 * math.sin(1.3 * t), 0.3 * (1 - math.cos(t))]
    return pose


def _render(tex, K, pose_wc, width, height, gain: float) -> np.ndarray:
    r_cw = pose_wc[:3, :3].T
    c = pose_wc[:3, 3]
    scale = 2 * _HALF_M / tex.shape[1]
    plane = np.array([[scale, 0, -_HALF_M - c[0]], [0, scale, -_HALF_M - c[1]],
                      [0, 0, _WALL_M - c[2]]])
    h = K @ r_cw @ plane
    img = cv2.warpPerspective(tex, h / h[2, 2], (width, height), flags=cv2.INTER_LINEAR)
    return np.clip(img.astype(np.float32) * gain, 0, 255).astype(np.uint8)


def _frame(tex, K, i, fps, width, height, gain, stereo, baseline_m) -> Frame:
    pose = _pose(i, fps)
    meta = {"pose_wc": pose, "K": K, "t_s": i / fps}
    img = _render(tex, K, pose, width, height, gain)
    if stereo:
        right = pose.copy()
        right[:3, 3] += pose[:3, :3] @ np.array([baseline_m, 0, 0])
        meta.update(right_image=_render(tex, K, right, width, height, gain),
                    right_pose_wc=right, baseline_m=baseline_m)
    return Frame(img, 10_000.0, 0.0, int(i * 1e9 / fps), 8, meta=meta)


def _intrinsics(width, height) -> np.ndarray:
    f = 0.9 * width
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def walk(frames: int = 60, *, width: int = 640, height: int = 480, fps: float = 20.0,
         stereo: bool = False, baseline_m: float = 0.12, blank=(), dark: float = 0.0,
         seed: int = 0) -> list:
    """``frames`` Frames of the walk; frames in ``blank`` are black (a lost stretch), all
    frames scaled by ``2 ** -dark`` (stops)."""
    tex, K, blank = texture(seed), _intrinsics(width, height), set(blank)
    return [_frame(tex, K, i, fps, width, height, 0.0 if i in blank else 2.0 ** -dark,
                   stereo, baseline_m) for i in range(frames)]

class WalkCamera:
    """A camera on the walk for the bench's plumbing: the image scales with
    exposure x gain (``reference_us`` at 0 dB is the texture as drawn), clips at 255, and
    gets Gaussian noise of ``noise`` levels drawn from ``seed``; ``stereo_baseline_m``
    gives the right image."""

    def __init__(self, *, seed: int = 0, width: int = 320, height: int = 240,
                 stereo_baseline_m: float | None = None, reference_us: float = 5_000.0,
                 noise: float = 2.0, **_):
        from gcac.types import Bounds, Command
        self.bounds = Bounds(100.0, 50_000.0, 0.0, 24.0)
        self._command = Command(reference_us, 0.0)
        self._tex, self._K = texture(0), _intrinsics(width, height)
        self._size, self._baseline_m = (width, height), stereo_baseline_m
        self._i = 0
        self._rng = np.random.default_rng(seed)
        self._ref = reference_us
        self._noise = noise

    def set(self, command):
        self._command = self.bounds.clip(command)
        return self._command

    def _expose(self, img):
        c = self._command
        k = c.exposure_us / self._ref * 10 ** (c.gain_db / 20)
        x = img.astype(np.float32) * k + self._rng.normal(0, self._noise, img.shape)
        return np.clip(x, 0, 255).astype(np.uint8)

    def grab(self):
        f = _frame(self._tex, self._K, self._i, 20.0, *self._size, 1.0,
                   self._baseline_m is not None, self._baseline_m or 0.12)
        self._i += 1
        meta = dict(f.meta)
        if "right_image" in meta:
            meta["right_image"] = self._expose(meta["right_image"])
        return Frame(self._expose(f.image), self._command.exposure_us, self._command.gain_db,
                     f.stamp_ns, 8, meta=meta)

    def close(self) -> None:
        pass
