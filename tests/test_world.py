"""Worlds: the geometry of frames rendered while the camera moves (gcac.scenes.world)."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import gcac.scenes as scenes
from conftest import data_path
from gcac.cameras.simulated import SimulatedCamera
from gcac.scenes import trajectories
from gcac.scenes.world import Ground, Room, World
from gcac.scenes.world_render import Renderer
from gcac.types import Bounds, Command

WIDE = Bounds(10.0, 100_000.0, 0.0, 24.0)
ROOM = Room(8.0, 12.0, 3.5, 1.6)


def _dir(lon_deg, lat_deg):
    lon, lat = math.radians(lon_deg), math.radians(lat_deg)
    return np.array([math.cos(lat) * math.sin(lon), -math.sin(lat), math.cos(lat) * math.cos(lon)])


def _marker_map(markers, h=1024, sigma_px=1.2, level=0.2, peak=0.6):
    """A flat 2:1 map with Gaussian spots at (lon, lat) degrees (panorama conventions)."""
    w = 2 * h
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    m = np.full((h, w), level, np.float32)
    for lon, lat in markers:
        j = (math.radians(lon) + math.pi) / (2 * math.pi) * w - 0.5
        i = (math.pi / 2 - math.radians(lat)) / math.pi * h - 0.5
        m += (peak * np.exp(-((jj - j) ** 2 + (ii - i) ** 2) / (2 * sigma_px ** 2))).astype(
            np.float32)
    return m


def _box_point(direction, room=ROOM):
    """Where the ray from the capture point along ``direction`` meets the room's box."""
    lo, hi = room.bounds
    ts = [((hi[k] if direction[k] > 0 else lo[k]) / direction[k]) for k in range(3)
          if direction[k] != 0]
    return direction * min(t for t in ts if t > 0)


MARKERS = [(lon, lat) for lon in (-25, -12, 0, 12, 25) for lat in (-30, -12, 0, 10)]


def _marker_world(path, **kw):
    return World("markers", _marker_map(MARKERS), ROOM, path, lux=100.0, surfaces={}, **kw)


def _centroid(img, x, y, r=6):
    xi, yi = int(round(x)), int(round(y))
    h, w = img.shape
    if not (r <= xi < w - r and r <= yi < h - r):
        return None
    patch = img[yi - r:yi + r + 1, xi - r:xi + r + 1].astype(np.float64)
    patch = np.maximum(patch - np.median(img[max(0, yi - 3 * r):yi + 3 * r,
                                             max(0, xi - 3 * r):xi + 3 * r]), 0.0)
    if patch.sum() <= 0:
        return None
    gy, gx = np.mgrid[-r:r + 1, -r:r + 1]
    return xi + (gx * patch).sum() / patch.sum(), yi + (gy * patch).sum() / patch.sum()


def test_markers_land_where_pose_and_k_project_them_over_a_walk():
    path = trajectories.Walk(start=(0.0, 0.0, -4.5), speed_m_s=1.2, duration_s=6.0)
    cam = SimulatedCamera(_marker_world(path), width=320, height=240, motion_blur=False,
                          bounds=WIDE, noise=False)
    points = np.array([_box_point(_dir(*m)) for m in MARKERS]).T
    errors = []
    for t in np.linspace(0.0, 6.0, 25):
        rad, meta = cam.radiance(float(t), 1e-4)
        pose, k = meta["pose_wc"], meta["K"]
        cam_pts = pose[:3, :3].T @ (points - pose[:3, 3][:, None])
        uvw = k @ cam_pts
        for (u, v), z in zip((uvw[:2] / uvw[2]).T, cam_pts[2]):
            if z <= 0.5:
                continue
            c = _centroid(rad, u, v)
            if c is not None:
                errors.append(math.hypot(c[0] - u, c[1] - v))
    assert len(errors) > 200
    assert max(errors) < 0.5, f"max {max(errors):.3f} px, median {np.median(errors):.3f}"


def _orb_translation_errors(cam, times, gap_s, exposure_us):
    """Angle between the translation ORB + essential matrix recover between frames
    ``gap_s`` apart and the true one (from the poses), degrees, per start time. The matched
    keypoints are refined to sub-pixel corners (``cv2.cornerSubPix``, 11x11 window); a
    keypoint that moves more than 2 px is dropped."""
    orb = cv2.ORB_create(3000, fastThreshold=5)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)
    stop = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001)
    errs = []
    for t in times:
        f1 = cam.capture(exposure_us, 0.0, t_s=float(t))
        f2 = cam.capture(exposure_us, 0.0, t_s=float(t) + gap_s)
        k1, d1 = orb.detectAndCompute(f1.image, None)
        k2, d2 = orb.detectAndCompute(f2.image, None)
        good = [m for m, n in bf.knnMatch(d1, d2, k=2) if m.distance < 0.8 * n.distance]
        pairs = np.unique(np.float64([k1[m.queryIdx].pt + k2[m.trainIdx].pt for m in good]),
                          axis=0)          # ORB repeats keypoints; a repeat breaks RANSAC
        p1, p2, k = pairs[:, :2], pairs[:, 2:], f1.meta["K"]
        q1, q2 = (np.float32(p).reshape(-1, 1, 2) for p in (p1, p2))
        cv2.cornerSubPix(f1.image, q1, (5, 5), (-1, -1), stop)
        cv2.cornerSubPix(f2.image, q2, (5, 5), (-1, -1), stop)
        q1, q2 = (np.float64(q).reshape(-1, 2) for q in (q1, q2))
        keep = (np.hypot(*(q1 - p1).T) < 2.0) & (np.hypot(*(q2 - p2).T) < 2.0)
        p1, p2 = q1[keep], q2[keep]
        e, mask = cv2.findEssentialMat(p1, p2, k, cv2.USAC_MAGSAC, 0.9999, 1.0)
        _, _, t_est, _ = cv2.recoverPose(e[:3], p1, p2, k, mask=mask)
        rel = np.linalg.inv(f2.meta["pose_wc"]) @ f1.meta["pose_wc"]    # cam 1 -> cam 2
        t_true = rel[:3, 3] / np.linalg.norm(rel[:3, 3])
        errs.append(math.degrees(math.acos(float(np.clip(abs(t_est.ravel() @ t_true), 0, 1)))))
    return np.array(errs)


def test_essential_matrix_recovers_the_true_translation_direction():
    # A car at 6 m/s, frames 10 apart at 30 fps (2 m). ORB's keypoints, refined to
    # sub-pixel corners, need that much parallax: on a 0.4 m walk even exact
    # correspondences with 0.5 px of noise miss the direction by 1-9 degrees (forward
    # motion confounds it with rotation at a 60-degree view; a wall seen square on is a
    # plane). Unrefined, one pair in eight missed by 13 degrees; refined, all eight are
    # within 2 (a 0.1 m error in the second pose, 3 degrees of direction, fails it).
    path = trajectories.Drive(start=(-4.0, 0.3, -12.0), speed_m_s=6.0, duration_s=3.0,
                              pitch_deg=-8.0)
    world = scenes.get(str(data_path("hdri", "san_giuseppe_bridge_2k.hdr")), path=path,
                       lux=1000.0)
    cam = SimulatedCamera(world, width=640, height=480, motion_blur=False, bounds=WIDE,
                          noise=False)
    errs = _orb_translation_errors(cam, np.linspace(0.1, 2.4, 8), 10 / 30, 7000.0)
    assert np.median(errs) < 1.0 and np.all(errs < 2.0), errs


def test_stereo_disparity_matches_depth():
    world = scenes.get(str(data_path("hdri", "royal_esplanade_2k.hdr")), path="walk", lux=200.0)
    cam = SimulatedCamera(world, width=640, height=480, motion_blur=False, bounds=WIDE,
                          noise=False, depth=True, stereo_baseline_m=0.12, output_bits=16)
    f = cam.capture(8000.0, 6.0, t_s=1.0)
    left, right = f.image.astype(np.float32), f.meta["right_image"].astype(np.float32)
    depth, k = f.meta["depth_m"], f.meta["K"]
    assert np.allclose(f.meta["right_pose_wc"][:3, 3] - f.meta["pose_wc"][:3, 3],
                       0.12 * f.meta["pose_wc"][:3, 0])
    errs = []
    r = 8
    for y in range(40, 440, 16):
        for x in range(80, 600, 16):
            z = depth[y - r:y + r + 1, x - r:x + r + 1]
            patch = left[y - r:y + r + 1, x - r:x + r + 1]
            if z.max() / z.min() > 1.03 or patch.std() < 0.05 * patch.mean():
                continue       # a depth edge or no texture: no disparity to measure
            d_true = k[0, 0] * 0.12 / depth[y, x]
            lo = int(x - d_true) - r - 6
            strip = right[y - r:y + r + 1, max(lo, 0):x + r + 1]
            score = cv2.matchTemplate(strip, patch, cv2.TM_CCOEFF_NORMED)[0]
            i = int(np.argmax(score))
            if not 0 < i < len(score) - 1 or score[i] < 0.9:
                continue
            a, b, c = score[i - 1], score[i], score[i + 1]
            sub = i + 0.5 * (a - c) / (a - 2 * b + c)
            errs.append((x - (max(lo, 0) + sub + r)) - d_true)
    errs = np.abs(errs)
    assert len(errs) > 60
    assert np.percentile(errs, 95) < 0.5, (np.median(errs), np.percentile(errs, 95))


def _streak_length(img, sharp, x, y, direction, r=30):
    """Length of a box blur along ``direction`` from second moments (L^2 / 12 added)."""
    def var(im):
        xi, yi = int(round(x)), int(round(y))
        p = im[yi - r:yi + r + 1, xi - r:xi + r + 1].astype(np.float64)
        p = np.maximum(p - np.median(im), 0)
        gy, gx = np.mgrid[-r:r + 1, -r:r + 1]
        s = gx * direction[0] + gy * direction[1]
        m = (s * p).sum() / p.sum()
        return ((s - m) ** 2 * p).sum() / p.sum()
    return math.sqrt(12 * max(var(img) - var(sharp), 0.0))


@pytest.mark.parametrize("kind", ["turn", "walk"])
def test_blur_length_is_image_speed_times_exposure(kind):
    if kind == "turn":
        path = trajectories.Turn(start=(0.0, 0.0, 0.0), amplitude_deg=30.0, speed_deg_s=60.0)
        t_s, lon_lat = 0.0, (0, 0)
    else:
        # a side camera 2 m from the east wall, walking north at 3 m/s
        path = trajectories.Walk(start=(2.0, -0.8, -4.5), speed_m_s=3.0, duration_s=2.0,
                                 bob_m=0.0, sway_m=0.0, look_deg=90.0)
        t_s = 0.5
        wall = np.array([4.0, -0.8, -3.0])
        lon_lat = (math.degrees(math.atan2(wall[0], wall[2])),
                   math.degrees(math.atan2(-wall[1], math.hypot(wall[0], wall[2]))))
    world = World("m", _marker_map([lon_lat]), ROOM, path, lux=100.0, surfaces={})
    blur = SimulatedCamera(world, width=320, height=240, bounds=WIDE, noise=False)
    sharp = SimulatedCamera(world, width=320, height=240, bounds=WIDE, noise=False,
                            motion_blur=False)
    exp_s = 0.03
    rad, meta = blur.radiance(t_s - exp_s / 2, exp_s)
    ref, _ = sharp.radiance(t_s - exp_s / 2, exp_s)
    p = _box_point(_dir(*lon_lat))[:, None]
    ren = Renderer(world, 320, 240)
    dt = 1e-4
    a, b = (ren.project(world.pose(t_s + s), p)[:, 0] for s in (-dt, dt))
    speed = np.linalg.norm(b - a) / (2 * dt)
    x, y = ren.project(meta["pose_wc"], p)[:, 0]
    direction = (b - a) / np.linalg.norm(b - a)
    length = _streak_length(rad, ref, x, y, direction)
    assert speed * exp_s > 8.0       # a blur long enough to measure
    assert length == pytest.approx(speed * exp_s, rel=0.10)


@pytest.mark.parametrize("proxy", ["room", "ground", "room with an emitter"])
def test_numba_kernel_matches_the_numpy_reference(proxy):
    path = trajectories.Shake(start=(0.5, -0.2, 1.0))
    weights = (1.0,)
    if proxy == "ground":   # the sky's rows skip the texture lookups
        world = World("g", _marker_map(MARKERS, h=256), Ground(1.7), path,
                      surfaces={"ground": "asphalt"})
    else:   # with an emitter: two map layers in one 4-channel lookup
        glow = _marker_map(MARKERS[:2], h=256, level=0.0, peak=3.0) if "emitter" in proxy \
            else None
        weights = (1.0, 0.7) if glow is not None else weights
        world = World("m", _marker_map(MARKERS, h=256), ROOM, path, emission=glow,
                      surfaces={"floor": "concrete", "walls": "brick"})
    pytest.importorskip("numba")
    data_path("textures")
    from gcac._accel import kernels
    fast = kernels("gcac.scenes._world_numba")
    assert fast is not None                       # compiled, not the fallback
    from gcac.scenes.world_render import FLOW_STEP
    assert fast.FLOW_STEP == FLOW_STEP
    ren = Renderer(world, 160, 120)
    for t in (0.0, 1.3):
        pose = world.pose(t)
        flows = (world.pose(t - 0.01), world.pose(t + 0.01))
        a = ren.render(pose, weights, depth=True, flow_poses=flows, numba=False)
        b = ren.render(pose, weights, depth=True, flow_poses=flows, numba=True)
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-5)


def test_depth_is_the_z_distance_to_the_wall():
    path = trajectories.Turn(start=(0.0, 0.0, 1.0), amplitude_deg=1e-6, speed_deg_s=1.0)
    world = World("m", _marker_map([], h=64), ROOM, path, surfaces={})
    cam = SimulatedCamera(world, width=64, height=48, depth=True, noise=False, bounds=WIDE)
    depth = cam.grab().meta["depth_m"]
    # looking north from z = 1 at the wall z = 6: every pixel that sees it is 5 m deep
    assert depth.shape == (48, 64) and depth.dtype == np.float32
    centre = depth[16:32, 20:44]
    np.testing.assert_allclose(centre, 5.0, rtol=1e-5)


def test_ground_world_sees_sky_above_and_ground_below():
    sky, ground = 4.0, 0.1
    m = np.full((64, 128), ground, np.float32)
    m[:32] = sky
    path = trajectories.Walk(start=(0.0, 0.0, 0.0))
    world = World("g", m, Ground(1.7), path, surfaces={})
    ren = Renderer(world, 80, 60)
    rad, depth, _ = ren.render(world.pose(0.0), (1.0,), depth=True)
    assert rad[:20].mean() == pytest.approx(sky, rel=0.01)
    assert rad[-10:].mean() == pytest.approx(ground, rel=0.02)
    # the bottom row looks down vfov / 2: the ground 1.7 m below
    k = ren.K
    ray_y = (59 - k[1, 2]) / k[1, 1]
    assert depth[-1, 40] == pytest.approx(1.7 / ray_y, rel=0.03)


def test_panorama_frames_carry_a_rotation_pose_and_k():
    cam = SimulatedCamera("night", width=160, height=120)
    f = cam.grab()
    pose, k = f.meta["pose_wc"], f.meta["K"]
    assert np.allclose(pose[:3, 3], 0) and np.allclose(pose[3], [0, 0, 0, 1])
    np.testing.assert_allclose(k @ pose[:3, :3].T, f.meta["homography"], atol=1e-9)


def test_world_frames_have_mid_exposure_pose_and_time():
    path = trajectories.Walk(start=(0.0, 0.0, -4.0))
    world = World("m", _marker_map([], h=64), ROOM, path, surfaces={})
    cam = SimulatedCamera(world, width=64, height=48)
    f0, f1 = cam.grab(), cam.grab()
    for f in (f0, f1):
        t_mid = f.stamp_ns * 1e-9 + f.exposure_us * 1e-6 / 2
        assert f.meta["t_s"] == pytest.approx(t_mid)
        np.testing.assert_allclose(f.meta["pose_wc"], world.pose(t_mid))
        assert f.meta["K"].shape == (3, 3) and f.meta["pose_wc"].dtype == np.float64


def test_stereo_right_image_has_its_own_noise():
    path = trajectories.Turn()
    world = World("m", _marker_map(MARKERS, h=128), ROOM, path, surfaces={})
    cam = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.12)
    f = cam.grab()
    right = f.meta["right_image"]
    assert right.shape == f.image.shape and right.dtype == f.image.dtype
    assert f.meta["baseline_m"] == 0.12
    assert cam.noise_backend == "numba"            # "auto" in a world
    twin = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.12, noise=False)
    g = twin.grab()
    assert not np.array_equal(f.meta["right_image"], g.meta["right_image"])
    # at a baseline of a micrometre both eyes see the same radiance: what differs is noise,
    # and it is not the left image's draw
    near = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=1e-6, seed=3)
    h = near.capture(5_000.0, 12.0, t_s=0.5)             # mid-grey, not clipped
    left, right = h.image.astype(np.float64), h.meta["right_image"].astype(np.float64)
    assert np.mean(left != right) > 0.5
    clean = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=1e-6, noise=False)
    c = clean.capture(5_000.0, 12.0, t_s=0.5).image.astype(np.float64)
    noise_l, noise_r = (left - c).ravel(), (right - c).ravel()
    assert abs(np.corrcoef(noise_l, noise_r)[0, 1]) < 0.2


def test_the_right_camera_must_stay_in_the_world():
    world = World("m", _marker_map([], h=64), ROOM, trajectories.Turn(), surfaces={})
    with pytest.raises(ValueError, match="stereo_baseline_m = 5.0 m .*leaves the world"):
        SimulatedCamera(world, width=64, height=48, stereo_baseline_m=5.0)


def test_a_right_camera_leaving_the_world_past_the_checked_horizon_is_refused():
    def drift(t):                  # 1 cm/s towards the +x wall after a minute (x = 3.8 m)
        p = np.eye(4)
        p[0, 3] = 0.01 * max(0.0, t - 60.0)
        return p
    world = World("m", _marker_map([], h=64), ROOM, drift, surfaces={})   # checked to 60 s
    cam = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.5)
    cam.capture(10_000.0, 0.0, t_s=300.0)      # left at 2.4 m, right at 2.9 m: inside
    with pytest.raises(ValueError, match="stereo_baseline_m = 0.5 m .*leaves the world"):
        cam.capture(10_000.0, 0.0, t_s=400.0)  # left at 3.4 m (inside), right at 3.9 m


def test_a_pose_past_the_checked_horizon_is_refused_when_rendered():
    def late_nan(t):
        p = np.eye(4)
        p[0, 3] = np.nan if t > 100.0 else 0.0
        return p
    world = World("m", _marker_map([], h=64), ROOM, late_nan, surfaces={})   # checked to 60 s
    cam = SimulatedCamera(world, width=64, height=48)
    cam.grab()
    with pytest.raises(ValueError, match="path: at t = 150.00 s the pose is not a finite"):
        cam.capture(10_000.0, 0.0, t_s=150.0)


@pytest.mark.parametrize("baseline", [0.0, -0.1, float("nan")])
def test_stereo_baseline_must_be_positive(baseline):
    world = World("m", _marker_map([], h=64), ROOM, trajectories.Turn(), surfaces={})
    with pytest.raises(ValueError, match="stereo_baseline_m"):
        SimulatedCamera(world, width=64, height=48, stereo_baseline_m=baseline)


def test_stereo_and_depth_need_a_world():
    with pytest.raises(ValueError, match="stereo_baseline_m"):
        SimulatedCamera("corridor", width=64, height=48, stereo_baseline_m=0.12)
    with pytest.raises(ValueError, match="depth"):
        SimulatedCamera("corridor", width=64, height=48, depth=True)


def test_a_map_that_is_not_2_to_1_is_refused(tmp_path):
    with pytest.raises(ValueError, match="radiance"):
        World("m", np.ones((64, 100), np.float32), ROOM, trajectories.Turn())
    file = tmp_path / "flat.hdr"
    cv2.imwrite(str(file), np.ones((40, 60, 3), np.float32))
    with pytest.raises(ValueError, match="map"):
        scenes.get(str(file), path="walk")


def test_a_path_leaving_the_room_is_refused():
    out = trajectories.Walk(start=(0.0, 0.0, -4.0), speed_m_s=2.0, duration_s=6.0)
    with pytest.raises(ValueError, match="path.*leaves the world"):
        World("m", _marker_map([], h=64), ROOM, out)
    with pytest.raises(ValueError, match="path.*extent_m"):
        World("m", _marker_map([], h=64), Ground(), trajectories.Drive(speed_m_s=30.0))


def test_non_finite_poses_are_refused():
    def bad(t):
        p = np.eye(4)
        p[0, 3] = np.nan if t > 1.0 else 0.0
        return p
    with pytest.raises(ValueError, match="path.*finite"):
        World("m", _marker_map([], h=64), ROOM, bad)
    with pytest.raises(ValueError, match="path.*rigid"):
        World("m", _marker_map([], h=64), ROOM, lambda t: np.diag([2.0, 1, 1, 1]))
    with pytest.raises(ValueError, match="start"):
        trajectories.Walk(start=(0.0, float("inf"), 0.0))


def test_motion_bound_is_an_upper_bound_of_the_image_motion():
    world = World("m", _marker_map([], h=64), ROOM, trajectories.Shake(speed=3.0), surfaces={})
    ren = Renderer(world, 80, 60)
    for t in np.linspace(0.0, 5.0, 11):
        a, b = world.pose(t), world.pose(t + 0.02)
        _, _, flow = ren.render(a, (1.0,), flow_poses=(a, b), numba=False)
        assert np.hypot(*flow).max() <= ren.motion_bound_px(a, b)
    still = world.pose(1.0)
    assert ren.motion_bound_px(still, still) == 0.0


def test_a_frame_is_not_overwritten_by_the_next_render():
    # the renderer reuses its work buffers from frame to frame: what it returns must not be
    # one of them (a stereo pair renders the left frame, then the right one)
    path = trajectories.Shake(start=(0.5, -0.2, 1.0))
    world = World("m", _marker_map(MARKERS, h=256), ROOM, path, surfaces={})
    ren = Renderer(world, 160, 120)
    a, b = world.pose(0.2), world.pose(1.1)
    flows = (world.pose(0.19), world.pose(0.21))
    first = ren.render(a, (1.0,), depth=True, flow_poses=flows)
    kept = [x.copy() for x in first]
    second = ren.render(b, (1.0,), depth=True, flow_poses=(b, world.pose(1.2)))
    assert not np.array_equal(second[0], kept[0])          # a different view
    for x, y in zip(first, kept):
        np.testing.assert_array_equal(x, y)
    again = ren.render(a, (1.0,), depth=True, flow_poses=flows)
    for x, y in zip(again, kept):                            # and the same view renders the same
        np.testing.assert_array_equal(x, y)


def _blurring_worlds():
    """A textured room turning fast (blur over the whole frame), a textured ground with its
    sky walking, and a room with an emitter (two map layers) shaking."""
    pytest.importorskip("numba")
    data_path("textures")
    turn = trajectories.Turn(start=(0.0, 0.0, 1.0), speed_deg_s=120.0)
    glow = _marker_map(MARKERS[:2], h=256, level=0.0, peak=3.0)
    return [World("turn", _marker_map(MARKERS, h=256), ROOM, turn,
                  surfaces={"floor": "concrete", "walls": "brick"}),
            World("walk", _marker_map(MARKERS, h=256), Ground(1.7),
                  trajectories.Walk(start=(0.0, 0.0, 0.0)), surfaces={"ground": "asphalt"}),
            World("glow", _marker_map(MARKERS, h=256), ROOM,
                  trajectories.Shake(start=(0.5, -0.2, 1.0)), emission=glow,
                  surfaces={"floor": "concrete", "walls": "brick"})]


@pytest.mark.parametrize("stereo", [None, 0.12])
def test_two_threads_render_the_same_frames(stereo):
    """threads=2 (the right eye, or a single camera's bottom half, on a second thread)
    changes no code of any image, depth or pose: the noise is keyed per eye and row."""
    for world in _blurring_worlds():
        cams = [SimulatedCamera(world, width=160, height=120, seed=4, depth=True,
                                stereo_baseline_m=stereo, threads=n) for n in (1, 2)]
        assert cams[1]._split and (cams[1]._right is not None) == (stereo is not None)
        blurred = 0
        for cam in cams:
            cam.set(Command(20_000.0, 12.0))
        for _ in range(4):
            one, two = (cam.grab() for cam in cams)
            np.testing.assert_array_equal(one.image, two.image)
            np.testing.assert_array_equal(one.meta["depth_m"], two.meta["depth_m"])
            np.testing.assert_array_equal(one.meta["pose_wc"], two.meta["pose_wc"])
            if stereo:
                np.testing.assert_array_equal(one.meta["right_image"], two.meta["right_image"])
                np.testing.assert_array_equal(one.meta["right_depth_m"],
                                              two.meta["right_depth_m"])
            blurred += np.hypot(*one.meta["blur_px"]) >= 1.0
        assert blurred or world.name != "turn"        # the blur's halves were exercised
        cams[1].close()
        assert cams[1]._pool is None


def test_two_threads_fall_back_to_one_with_a_stream_noise_generator():
    world = _blurring_worlds()[0]
    for backend in ("opencv", "numpy"):
        cams = [SimulatedCamera(world, width=64, height=48, seed=2, stereo_baseline_m=0.12,
                                noise_backend=backend, threads=n) for n in (1, 2)]
        assert not cams[1]._split                  # its draws follow the generator's order
        one, two = (cam.grab() for cam in cams)
        np.testing.assert_array_equal(one.meta["right_image"], two.meta["right_image"])


def test_two_threads_without_numba_render_the_same_frames(monkeypatch):
    world = _blurring_worlds()[0]
    monkeypatch.setenv("GCAC_NO_NUMBA", "1")      # the NumPy renderer and noise twin
    for stereo in (None, 0.12):
        cams = [SimulatedCamera(world, width=48, height=36, seed=2, stereo_baseline_m=stereo,
                                threads=n) for n in (1, 2)]
        one, two = (cam.grab() for cam in cams)
        np.testing.assert_array_equal(one.image, two.image)
        if stereo:
            np.testing.assert_array_equal(one.meta["right_image"], two.meta["right_image"])


def test_a_refused_right_camera_leaves_the_noise_as_it_was():
    def drift(t):                  # as the right-camera horizon test: right eye leaves at 400 s
        p = np.eye(4)
        p[0, 3] = 0.01 * max(0.0, t - 60.0)
        return p
    world = World("m", _marker_map([], h=64), ROOM, drift, surfaces={})
    cams = [SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.5, threads=n)
            for n in (1, 2)]
    for cam in cams:
        with pytest.raises(ValueError, match="stereo_baseline_m = 0.5 m .*leaves the world"):
            cam.capture(10_000.0, 0.0, t_s=400.0)
    one, two = (cam.capture(10_000.0, 0.0, t_s=300.0) for cam in cams)
    np.testing.assert_array_equal(one.image, two.image)
    np.testing.assert_array_equal(one.meta["right_image"], two.meta["right_image"])
    fresh = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.5)
    np.testing.assert_array_equal(fresh.capture(10_000.0, 0.0, t_s=300.0).image, one.image)


def test_in_bands_covers_every_row_once_and_raises_either_half():
    from concurrent.futures import ThreadPoolExecutor
    from gcac._accel import in_bands
    pool = ThreadPoolExecutor(max_workers=1)
    seen = []
    in_bands(lambda v0, v1: seen.append((v0, v1)), 10, pool,
             cost=np.array([0.0] * 6 + [1.0] * 4))   # the cost in the last 4 rows: split there
    assert sorted(seen) == [(0, 8), (8, 10)]
    done = []

    def fails_at(row):
        def band(v0, v1):
            if v0 == row:
                raise RuntimeError(f"band at {row}")
            __import__("time").sleep(0.05)
            done.append(v0)
        return band
    with pytest.raises(RuntimeError, match="band at 5"):    # the pool's half
        in_bands(fails_at(5), 10, pool)
    with pytest.raises(RuntimeError, match="band at 0"):    # the caller's, after the pool's
        in_bands(fails_at(0), 10, pool)
    assert done == [0, 5]
    pool.shutdown()


def test_each_eye_has_its_own_work_arrays():
    world = _blurring_worlds()[0]
    cam = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=0.12, threads=2)
    left, right = cam._world, cam._right.renderer
    assert right.tiles is left.tiles and right.cubes is left.cubes    # the atlases shared
    assert right._buffers()[0][0] is not left._buffers()[0][0]
    assert cam._right.noise_full is not cam._noise_full
    assert cam._right.blur_work is not cam._blur_work


def test_two_threads_leave_numba_parallel_kernels_to_one_caller(monkeypatch):
    """With GCAC_NUMBA_PARALLEL the kernels run on numba's threads: the camera does not add
    its own (numba's workqueue layer aborts on two callers at once)."""
    world = _blurring_worlds()[0]
    monkeypatch.setenv("GCAC_NUMBA_PARALLEL", "1")
    for stereo in (None, 0.12):
        cams = [SimulatedCamera(world, width=64, height=48, seed=1, stereo_baseline_m=stereo,
                                threads=n) for n in (1, 2)]
        one, two = (cam.grab() for cam in cams)
        np.testing.assert_array_equal(one.image, two.image)
        assert cams[1]._pool is None


def test_a_camera_with_two_threads_pickles_and_forks():
    import multiprocessing
    import pickle
    world = _blurring_worlds()[0]
    cam = SimulatedCamera(world, width=64, height=48, seed=3, stereo_baseline_m=0.12,
                          threads=2)
    cam.grab()
    assert cam._pool is not None
    copy = pickle.loads(pickle.dumps(cam))
    a, b = cam.grab(), copy.grab()
    np.testing.assert_array_equal(a.meta["right_image"], b.meta["right_image"])
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    child = multiprocessing.get_context("fork").Process(target=cam.grab)
    child.start()
    child.join(timeout=60)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive and child.exitcode == 0     # the child starts its own second thread


@pytest.mark.parametrize("bad", [0, 3, True, 1.5, "2"])
def test_threads_must_be_one_or_two(bad):
    with pytest.raises(ValueError, match="threads must be 1 or 2"):
        SimulatedCamera("office", threads=bad)
