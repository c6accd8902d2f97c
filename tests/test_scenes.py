"""Scenes: registry, radiance content, lux calibration, scripts, paths, file loading."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

import gcac.scenes as scenes
from conftest import data_path
from gcac.cameras.simulated import SimulatedCamera
from gcac.scenes.light import Constant, Flicker, Product, Ramp, Steps
from gcac.scenes.paths import Dolly, Lissajous, Still
from gcac.types import Command

PROCEDURAL = ("office", "corridor", "sunset", "tunnel", "static")


def test_registry():
    assert (set(PROCEDURAL) | {"flat", "memorial"} | set(scenes.REAL_SCENES)
            | set(scenes.SCENARIOS)) == set(scenes.names())
    with pytest.raises(ValueError, match="unknown scene"):
        scenes.get("moon")
    with pytest.raises(ValueError, match="office"):
        scenes.get("office", colour="red")


@pytest.mark.parametrize("name", PROCEDURAL)
def test_procedural_scene_is_textured_hdr(name):
    scene = scenes.get(name)
    rad = scene.radiance(0.0)
    assert rad.dtype == np.float32 and np.all(np.isfinite(rad)) and rad.min() >= 0
    h, w = scene.shape
    assert h >= 960 and w >= 1200  # a few times a 640x480 view
    # dynamic range that defeats one exposure: the 99.9th percentile is far above the median
    assert np.percentile(rad, 99.9) / np.median(rad) > 10
    # things to track in a rendered view
    cam = SimulatedCamera(scene, width=320, height=240)
    view = cam.radiance(0.5, 0.005)[0]
    logv = np.log(view + 1e-3)
    img = np.clip((logv - logv.min()) / np.ptp(logv) * 255, 0, 255).astype(np.uint8)
    corners = cv2.goodFeaturesToTrack(img, 500, 0.01, 5)
    assert corners is not None and len(corners) > 50


def test_same_seed_same_scene():
    a, b, c = scenes.office(seed=3), scenes.office(seed=3), scenes.office(seed=4)
    assert np.array_equal(a.reflectance, b.reflectance)
    assert not np.array_equal(a.reflectance, c.reflectance)


def test_office_at_320_lux_is_well_exposed_at_7_ms():
    cam = SimulatedCamera("static", width=160, height=120, latency_frames=0)
    cam.set(Command(7_000.0, 0.0))
    img = cam.grab().image
    wall = np.median(img) / 255
    assert 0.3 < wall < 0.8
    cam10 = SimulatedCamera("static", lux=10, width=160, height=120, latency_frames=0)
    cam10.set(Command(7_000.0, 0.0))
    assert np.median(cam10.grab().image) < 0.1 * np.median(img)


def test_light_scripts():
    steps = Steps((1.0, 2.0), (1.0, 0.1, 1.0), period_s=3.0)
    assert [steps(t) for t in (0.5, 1.5, 2.5, 3.5, 4.5)] == [1.0, 0.1, 1.0, 1.0, 0.1]
    ramp = Ramp(0.0, 10.0, 1.0, 0.01)
    assert ramp(-1) == 1.0 and ramp(5.0) == pytest.approx(0.1) and ramp(20) == pytest.approx(0.01)
    assert Ramp(0, 1, 1, 0, log=False)(0.5) == 0.5
    assert Flicker(Constant(2.0))(0.003) == 2.0  # off by default
    assert Flicker(depth=1.0, freq_hz=100)(0.005) == pytest.approx(0.0)
    assert Product((Constant(2.0), Constant(0.5)))(1.0) == 1.0
    for bad in (lambda: Steps((1.0,), (1.0,)), lambda: Ramp(1, 0), lambda: Constant(-1),
                lambda: Flicker(depth=2), lambda: Steps((2.0, 1.0), (1, 1, 1))):
        with pytest.raises(ValueError):
            bad()


def test_paths_are_smooth_and_overlap():
    p = Lissajous(1000, 700, ax=500, ay=200, period_x_s=20, period_y_s=13)
    xs = np.array([p(t)[:2] for t in np.arange(0, 20, 1 / 30)])
    assert np.max(np.hypot(*np.diff(xs, axis=0).T)) < 10  # < 10 px per frame at 30 fps
    assert Still(1, 2, 3)(5.0) == (1, 2, 3)
    d = Dolly(0, 0, 10, 10, 1.0, 2.0, 0.0, 1.0)
    assert d(-1) == (0, 0, 1.0) and d(2) == (10, 10, 2.0)
    with pytest.raises(ValueError):
        Lissajous(0, 0, zoom=0)


def test_corridor_lights_off_and_on():
    c = scenes.corridor()
    assert c.factors(1.0) == (1.0, 1.0)
    assert c.factors(5.0) == pytest.approx((0.1, 0.1))      # off from 3 s to 7 s
    assert c.factors(8.0) == (1.0, 1.0)
    assert scenes.sunset().factors(60.0)[0] == pytest.approx(0.01)
    t = scenes.tunnel()
    assert t.factors(3.0)[0] == 1.0 and t.factors(5.0)[0] == pytest.approx(0.03)
    assert t.factors(17.0)[0] == pytest.approx(1.0)


def test_scene_validation():
    with pytest.raises(ValueError, match="2-D"):
        scenes.Scene("x", np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="float"):
        scenes.Scene("x", np.zeros((32, 32), np.uint8))
    with pytest.raises(ValueError, match="finite"):
        scenes.Scene("x", np.full((32, 32), np.nan, np.float32))
    with pytest.raises(ValueError, match="lux"):
        scenes.Scene("x", np.zeros((32, 32), np.float32), lux=0)


def test_bad_scene_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        scenes.from_file(tmp_path / "none.hdr")
    junk = tmp_path / "junk.hdr"
    junk.write_bytes(b"hello world" * 10)
    with pytest.raises(ValueError, match="RADIANCE"):
        scenes.get(str(junk))
    png = tmp_path / "ldr.png"
    cv2.imwrite(str(png), np.zeros((20, 20), np.uint8))
    with pytest.raises(ValueError, match="floating-point"):
        scenes.from_file(png)
    good = tmp_path / "ok.hdr"
    rad = np.random.default_rng(0).random((40, 60, 3)).astype(np.float32) + 0.01
    cv2.imwrite(str(good), rad)
    scene = scenes.from_file(good, lux=50)
    assert scene.shape == (40, 60) and scene.lux == 50
    assert np.median(scene.reflectance) == pytest.approx(0.18, rel=0.02)
    broken = tmp_path / "broken.hdr"
    broken.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ValueError, match="cannot decode"):
        scenes.from_file(broken)


def test_memorial_hdr_loads_and_renders():
    path = data_path("memorial", "memorial.hdr")
    bgr = scenes.load_hdr(path)  # header starts with VIEW=, not #?RADIANCE
    assert bgr.shape == (768, 512, 3) and bgr.dtype == np.float32
    # Debevec's map: the brightest window pixels are thousands of times the median
    assert bgr.max() / np.median(bgr) > 1000
    scene = scenes.get("memorial", path=path)
    assert scene.shape == (768, 512)
    rad = scene.reflectance
    assert np.percentile(rad, 99.9) / np.median(rad) > 100  # a real HDR church interior
    cam = SimulatedCamera(scene, width=320, height=240, latency_frames=0)
    cam.set(Command(10_000.0, 0.0))
    img = cam.grab().image
    assert img.shape == (240, 320) and 5 < img.mean() < 250 and img.std() > 10


def test_data_dir_follows_gcac_data_for_installed_copies(monkeypatch, tmp_path):
    """An installed package (site-packages, a cluster node) finds the data via $GCAC_DATA."""
    from gcac._files import data_dir
    from conftest import DATA
    monkeypatch.delenv("GCAC_DATA", raising=False)
    assert data_dir().resolve() == DATA.resolve()     # the checkout's ../shared/data
    monkeypatch.setenv("GCAC_DATA", str(tmp_path))
    assert data_dir() == tmp_path
