"""Panorama scenes: a rotating pinhole in an equirectangular map (gcac.scenes.panorama)."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from scipy import ndimage

import gcac.scenes as scenes
from conftest import data_path
from gcac.cameras.simulated import SimulatedCamera
from gcac.evaluate.tracking import PairTruth, make_orb, relative_homographies, track_pair
from gcac.scenes import PHOTONS_PER_LUX_S, panorama
from gcac.scenes.paths import Sweep
from gcac.types import Bounds, Command

WIDE = Bounds(10.0, 100_000.0, 0.0, 24.0)


def _texture_map(h=512, seed=0):
    """A 2:1 radiance map with texture at every scale (sharp corners for ORB)."""
    from gcac.scenes import _texture as tx
    rng = np.random.default_rng(seed)
    m = (0.1 + 0.8 * tx.fractal((h, 2 * h), rng)).astype(np.float32)
    tx.rectangles(m, rng, 900, (0, 0, 2 * h, h), size=(4, 40), value=(0.02, 1.5))
    return m * tx.micro(m.shape, rng, amount=0.3)


def _still(yaw, pitch, hfov=60.0):
    return Sweep(yaw, pitch, 0.0, 0.0, hfov_deg=hfov)


def _direct_lookup(m, yaw, pitch, hfov, width, height):
    """Radiance along each pixel's ray, from the docstring's conventions alone (float64,
    exact atan2 per pixel, bilinear with longitude wrap), and the range (max - min) of the
    4 x 4 map pixels around each sample (what a sample a fraction of a pixel away mixes)."""
    h, w = m.shape
    f = (width / 2) / math.tan(math.radians(hfov) / 2)
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    rays = np.stack([(u - (width - 1) / 2) / f, (v - (height - 1) / 2) / f, np.ones_like(u)])
    y, p = math.radians(yaw), math.radians(pitch)
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    d = np.einsum("ij,jhw->ihw", ry @ rx, rays)
    lon = np.arctan2(d[0], d[2])
    lat = np.arctan2(-d[1], np.hypot(d[0], d[2]))
    col = (lon + math.pi) / (2 * math.pi) * w - 0.5
    row = (math.pi / 2 - lat) / math.pi * h - 0.5
    mf = m.astype(float)
    value = ndimage.map_coordinates(mf, [row, col], order=1, mode="grid-wrap")
    r0, c0 = np.clip(np.floor(row).astype(int), 0, h - 2), np.floor(col).astype(int)
    cell = [mf[np.clip(r0 + i, 0, h - 1), (c0 + j) % w] for i in (-1, 0, 1, 2)
            for j in (-1, 0, 1, 2)]
    return value, np.max(cell, axis=0) - np.min(cell, axis=0)


@pytest.mark.parametrize("view", [(0.0, 0.0, 60.0), (-170.0, 20.0, 60.0), (95.0, -35.0, 90.0)])
def test_rendered_view_inverted_through_sensor_matches_map_lookup(view):
    m = _texture_map()
    scene = scenes.Scene("tex", m, lux=100.0, path=_still(*view), projection="equirect")
    cam = SimulatedCamera(scene, width=320, height=240, output_bits=12, latency_frames=0,
                          bounds=WIDE, noise=False)
    exposure_us, gain_db = 4_000.0, 0.0
    cam.set(Command(exposure_us, gain_db))
    frame = cam.grab()
    dn = frame.image.astype(float)
    s = cam.sensor
    e_per_unit = scene.lux * PHOTONS_PER_LUX_S * s.quantum_efficiency * exposure_us * 1e-6
    dn_per_unit = e_per_unit * s.system_gain(gain_db)
    inverted = dn / dn_per_unit                       # radiance, white-diffuser units
    direct, cell_range = _direct_lookup(m, *view, 320, 240)
    ok = (dn < s.white_dn) & (direct * e_per_unit < s.full_well_e)
    assert ok.mean() > 0.9
    err_dn = (np.abs(inverted - direct) * dn_per_unit)[ok]
    # Quantisation: the ADC's half a DN, plus the interpolated ray grid's position error
    # (< 0.02 map pixel at 320 x 240 in x and y) times the local contrast.
    bound = 0.5 + 2 * 0.02 * (cell_range * dn_per_unit)[ok] + 1e-3
    assert np.all(err_dn <= bound), float(np.max(err_dn - bound))
    assert np.median(err_dn) < 0.5


def test_interpolated_ray_grid_is_within_a_hundredth_of_a_map_pixel():
    r = panorama.Renderer([np.ones((512, 1024), np.float32)], 640, 480)
    for view in [(0, 0, 60), (123, 25, 60), (-60, -30, 75)]:
        mx, my = r.coordinates(view)
        ex, ey = r.coordinates(view, exact=True)
        assert max(np.abs(mx - ex).max(), np.abs(my - ey).max()) < 0.01


def test_orb_on_two_noise_free_views_recovers_the_true_homography():
    m = _texture_map(h=1024)
    # a 12-deg/s pan with a slow nod: consecutive frames ~0.2 deg apart
    scene = scenes.Scene("tex", m, lux=200.0, path=Sweep(10.0, 5.0, 20.0, 6.0, 10.0, 7.0),
                         projection="equirect")
    cam = SimulatedCamera(scene, width=640, height=480, latency_frames=0, bounds=WIDE,
                          noise=False, motion_blur=False)
    cam.set(Command(1_500.0, 0.0))
    frames = [cam.grab() for _ in range(2)]
    cam.set(Command(1_500.0, 0.0))
    for _ in range(20):                # 20 frames later: a bigger rotation, ~4 deg
        frames.append(cam.grab())
    for a, b in ((frames[0], frames[1]), (frames[1], frames[-1])):
        true_h = relative_homographies([a.meta["homography"], b.meta["homography"]])[0]
        k = panorama.intrinsics(60, 640, 480)
        res = track_pair(a.image, b.image, detector=make_orb(fast_threshold=5),
                         truth=PairTruth(homography=true_h, K=k))
        assert res.n_inliers > 100
        assert res.motion_error_px < 0.5 and res.rotation_error_px < 0.5
    # and the truth is a real rotation, not the identity
    moved = relative_homographies([frames[1].meta["homography"], frames[-1].meta["homography"]])[0]
    assert np.abs(moved @ [320, 240, 1] / (moved @ [320, 240, 1])[2] - [320, 240, 1]).max() > 20


def test_true_homography_is_k_r2_r1t_k_inverse():
    k = panorama.intrinsics(60, 640, 480)
    r1, r2 = panorama.rotation(10, 5), panorama.rotation(13, 4)   # camera -> world
    a1, a2 = panorama.homography((10, 5, 60), 640, 480), panorama.homography((13, 4, 60), 640, 480)
    w1, w2 = r1.T, r2.T                                            # world -> camera
    np.testing.assert_allclose(relative_homographies([a1, a2])[0],
                               k @ w2 @ w1.T @ np.linalg.inv(k), atol=1e-9)
    # yaw right moves the picture left
    p = relative_homographies([a1, a2])[0] @ [319.5, 239.5, 1]
    assert p[0] / p[2] < 319.5 - 25         # 3 deg x f = 554 px: ~29 px


def test_motion_blur_follows_the_true_angular_rate():
    m = (0.2 + np.random.default_rng(3).random((512, 1024))).astype(np.float32)  # grain
    rate = 2 * math.pi * 30.0 / 4.0               # deg/s at t = 0 (sin' = 1)
    scene = scenes.Scene("tex", m, lux=100.0, path=Sweep(0.0, 0.0, 30.0, 0.0, 4.0, 1.0),
                         projection="equirect")
    cam = SimulatedCamera(scene, width=320, height=240, bounds=WIDE, noise=False)
    f_px = panorama.intrinsics(60.0, 320, 240)[0, 0]
    exp_s = 0.02
    rad, meta = cam.radiance(-exp_s / 2, exp_s)
    expected = f_px * math.radians(rate) * exp_s  # ~22 px to the left
    assert meta["blur_px"][0] == pytest.approx(-expected, rel=0.01)
    assert abs(meta["blur_px"][1]) < 0.01 * expected
    sharp = SimulatedCamera(scene, width=320, height=240, bounds=WIDE, noise=False,
                            motion_blur=False).radiance(-exp_s / 2, exp_s)[0]
    gx = lambda img: np.abs(np.diff(img, axis=1)).mean()   # noqa: E731
    gy = lambda img: np.abs(np.diff(img, axis=0)).mean()   # noqa: E731
    assert gx(rad) < 0.6 * gx(sharp)           # smeared along the motion
    assert gy(rad) > 0.8 * gy(sharp) * gx(rad) / gx(sharp)   # less across it


def test_bad_panorama_input_names_the_parameter(tmp_path):
    good = np.ones((64, 128), np.float32)
    with pytest.raises(ValueError, match="reflectance.*finite"):
        scenes.Scene("x", np.where(np.eye(64, 128) > 0, np.nan, 1).astype(np.float32),
                     projection="equirect")
    with pytest.raises(ValueError, match="reflectance.*positive"):
        scenes.Scene("x", np.zeros((64, 128), np.float32), projection="equirect")
    with pytest.raises(ValueError, match="reflectance.*2:1.*96x64"):
        scenes.Scene("x", np.ones((64, 96), np.float32), projection="equirect")
    with pytest.raises(ValueError, match="projection"):
        scenes.Scene("x", good, projection="fisheye")
    for hfov in (0.0, 180.0, -10.0, 250.0, float("nan")):
        with pytest.raises(ValueError, match="hfov_deg"):
            Sweep(hfov_deg=hfov)
    pano = scenes.Scene("x", good, projection="equirect", path=Sweep(0, 70, 0, 0))
    with pytest.raises(ValueError, match="path.*vertical range"):
        SimulatedCamera(pano, width=64, height=48)     # 70 + vfov/2 (23.4) > 90
    with pytest.raises(ValueError, match="path.*vertical range"):
        SimulatedCamera(pano.replace(path=Sweep(0, 20, 0, 60)), width=64, height=48)
    wild = pano.replace(path=lambda t: (0.0, 0.0, 200.0 if t > 1 else 60.0))
    with pytest.raises(ValueError, match="path.*hfov_deg"):
        SimulatedCamera(wild, width=64, height=48)
    file = tmp_path / "wide.hdr"
    cv2.imwrite(str(file), np.ones((40, 60, 3), np.float32))
    with pytest.raises(ValueError, match="2:1"):
        scenes.from_file(file, projection="equirect")
    with pytest.raises(ValueError, match="transition"):
        scenes.transition(scenes.get("flat"), pano, t_s=1.0)


def test_a_2_to_1_file_is_a_panorama_and_others_stay_flat(tmp_path):
    pano, pic = tmp_path / "pano.hdr", tmp_path / "pic.hdr"
    rng = np.random.default_rng(1)
    cv2.imwrite(str(pano), rng.random((100, 200, 3)).astype(np.float32) + 0.01)
    cv2.imwrite(str(pic), rng.random((100, 150, 3)).astype(np.float32) + 0.01)
    assert scenes.get(str(pano)).projection == "equirect"
    assert isinstance(scenes.get(str(pano)).path, Sweep)
    flat = scenes.get(str(pic))
    assert flat.projection == "flat" and len(flat.view(0.0)) == 3
    cam = SimulatedCamera(flat, width=64, height=48)
    assert cam.grab().meta["homography"][2].tolist() == [0.0, 0.0, 1.0]  # a similarity


def test_exr_through_openexr(tmp_path):
    OpenEXR = pytest.importorskip("OpenEXR")
    rgb = np.random.default_rng(2).random((50, 100, 3)).astype(np.float32) + 0.01
    rgb[0, 0] = -1e-3                                   # ringing: becomes 0
    path = tmp_path / "pano.exr"
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                      {"RGB": rgb}) as f:
        f.write(str(path))
    bgr = scenes.load_hdr(path)
    np.testing.assert_allclose(bgr[1:, 1:], rgb[1:, 1:, ::-1], rtol=1e-6)
    assert bgr[0, 0].tolist() == [0.0, 0.0, 0.0]
    assert scenes.get(str(path)).projection == "equirect"
    bad = tmp_path / "nan.exr"
    rgb[3, 3] = np.nan
    with OpenEXR.File({"type": OpenEXR.scanlineimage}, {"RGB": rgb}) as f:
        f.write(str(bad))
    with pytest.raises(ValueError, match="NaN"):
        scenes.load_hdr(bad)


def test_real_exr_photograph_is_flat():
    pytest.importorskip("OpenEXR")
    scene = scenes.get(str(data_path("hdri", "StillLife.exr")))
    assert scene.projection == "flat" and scene.shape == (846, 1240)
    assert np.percentile(scene.reflectance, 99.9) / np.median(scene.reflectance) > 20


def test_transition_keeps_true_relative_brightness():
    a = scenes.Scene("out", np.full((32, 64), 0.18, np.float32), lux=2000.0,
                     projection="equirect")
    b = scenes.Scene("in", np.full((16, 32), 0.18, np.float32), lux=25.0,
                     projection="equirect")
    s = scenes.transition(a, b, t_s=2.0, duration_s=0.5)
    before, mid, after = (float(np.median(s.radiance(t))) * s.lux for t in (1.0, 2.25, 3.0))
    assert before == pytest.approx(0.18 * 2000, rel=1e-5)
    assert after == pytest.approx(0.18 * 25, rel=1e-5)
    assert mid == pytest.approx(0.18 * (2000 + 25) / 2, rel=1e-5)   # linear cross-fade
    assert math.log2(before / after) > 6


def test_real_scenes_registry_and_bench_sets():
    from gcac.evaluate import bench
    assert set(scenes.REAL_SCENES) <= set(scenes.names())
    real = [s for s in bench.SCENES if s in scenes.REAL_SCENES]
    assert len(real) >= 6 and any(s in scenes.REAL_SCENES for s in bench.QUICK_SCENES)
    data_path("hdri")
    for name in scenes.REAL_SCENES:
        scene = scenes.get(name)
        assert scene.projection == "equirect"
        assert 5.0 <= scene.path.peak_rate_deg_s <= 90.0
        cam = SimulatedCamera(scene, width=160, height=120)   # the path stays on the map
        assert cam.grab().image.std() > 1
    ent = scenes.get("entrance")
    # 2000 lux outside, 25 inside: >= 6 stops at true relative brightness
    out_in = (np.median(ent.radiance(0.0)), np.median(ent.radiance(5.0)))
    assert math.log2(out_in[0] / out_in[1]) >= 6
    dusk = scenes.get("dusk")
    assert math.log2(dusk.factors(0.0)[0] / dusk.factors(5.0)[0]) == pytest.approx(7)
    cloud = scenes.get("cloud")
    assert [round(math.log2(cloud.factors(t)[0]), 6) for t in (1.4, 2.0, 3.4, 4.1)] == [0, -2, -2, 0]
    assert 0.25 < cloud.factors(1.75)[0] < 1                   # 0.5 s to go down 2 stops
    lights = scenes.get("lights")
    assert math.log2(lights.factors(2.0)[0]) == -3 and lights.factors(4.0)[0] == 1


def test_panorama_file_in_the_bench_keeps_the_motion_check():
    file = data_path("hdri", "st_fagans_interior_1k.hdr")
    from gcac.evaluate.bench import run_controller
    run = run_controller(str(file), "fixed", frames=8, width=320, height=240)
    # the default Sweep (47 deg/s): 8-px steps, scored against K R2 R1^T K^-1
    assert np.all(run.stats.motion_error_px < 2.0) and run.stats.mean_inliers > 100
    assert run.stats.failures == 0


def test_cli_run_and_bench_take_any_panorama_file(tmp_path, capsys):
    from gcac.cli import main
    file = tmp_path / "tex.hdr"
    cv2.imwrite(str(file), np.repeat(_texture_map(h=256)[..., None], 3, axis=2))
    out = tmp_path / "run"
    assert main(["run", "--scene", str(file), "--frames", "4", "--controller", "AE",
                 "--no-plots", "--out", str(out)]) == 0
    assert (out / "trace.csv").exists()
    bench_out = tmp_path / "bench"
    assert main(["bench", "--scenes", str(file), "--controllers", "fixed", "--frames", "3",
                 "--size", "160", "120", "--no-optimizer", "--out", str(bench_out)]) == 0
    assert len(list(bench_out.glob("controllers_*tex.hdr.png"))) == 1   # a file name, no folders
    capsys.readouterr()
    bad = tmp_path / "picture.hdr"
    cv2.imwrite(str(bad), np.ones((40, 60, 3), np.float32))
    assert main(["run", "--scene", str(bad), "--frames", "2", "--no-plots",
                 "--out", str(out)]) == 0                              # 3:2: a flat picture
