"""6-DoF camera paths (gcac.scenes.trajectories) and world names on the command line."""
from __future__ import annotations

import math

import numpy as np
import pytest

import gcac.scenes as scenes
from conftest import data_path
from gcac.cli.run import scene_name
from gcac.scenes import trajectories as tr
from gcac.scenes.world import World


def _yaw(p):
    return math.degrees(math.atan2(p[0, 2], p[2, 2]))


@pytest.mark.parametrize("path", [tr.Walk(), tr.Drive(), tr.Turn(), tr.Shake()])
def test_poses_are_rigid_and_periodic(path):
    for t in np.linspace(0.0, 2 * path.period_s, 57):
        p = path(float(t))
        assert p.shape == (4, 4) and np.allclose(p[:3, :3] @ p[:3, :3].T, np.eye(3))
        assert np.linalg.det(p[:3, :3]) == pytest.approx(1.0)
    if not isinstance(path, tr.Shake):     # the tremor is quasi-periodic
        np.testing.assert_allclose(path(0.7), path(0.7 + path.period_s), atol=1e-9)


def test_walk_covers_its_leg_at_its_speed_and_comes_back():
    walk = tr.Walk(start=(1.0, 0.0, -2.0), speed_m_s=1.5, duration_s=4.0, heading_deg=90.0)
    a, b = walk(0.0)[:3, 3], walk(4.0)[:3, 3]
    assert np.hypot(b[0] - a[0], b[2] - a[2]) == pytest.approx(6.0, abs=0.03)
    assert b[0] - a[0] == pytest.approx(6.0, abs=0.03)       # heading 90: east
    assert _yaw(walk(1.0)) == pytest.approx(90.0, abs=1.0)
    assert _yaw(walk(4.0 + 2.0 + 1.0)) % 360 == pytest.approx(270.0, abs=1.0)   # back west
    bob = [walk(float(t))[1, 3] for t in np.linspace(0, 4, 400)]
    assert 0.03 < max(bob) - min(bob) < 0.05                # 2 cm step bob


def test_drive_moves_at_its_speed_through_the_turns():
    drive = tr.Drive(speed_m_s=8.0, duration_s=2.0, radius_m=5.0, vibration_m=0.0)
    dt = 1e-3
    for t in np.linspace(0.1, drive.period_s - 0.1, 23):
        v = (drive(t + dt)[:3, 3] - drive(t - dt)[:3, 3]) / (2 * dt)
        assert np.linalg.norm(v) == pytest.approx(8.0, rel=0.01)
        fwd = drive(t)[:3, 2]        # the camera looks along the motion (pitch aside)
        assert np.dot(fwd[[0, 2]], v[[0, 2]]) / np.linalg.norm(fwd[[0, 2]]) / 8.0 > 0.99


def test_turn_peaks_at_its_rate_and_stays_in_place():
    turn = tr.Turn(start=(0.5, 0.0, 1.0), amplitude_deg=40.0, speed_deg_s=60.0)
    rate = max(abs(_yaw(turn(t + 1e-3)) - _yaw(turn(t - 1e-3))) / 2e-3
               for t in np.linspace(0, turn.period_s, 200))
    assert rate == pytest.approx(60.0, rel=0.01)
    np.testing.assert_allclose(turn(1.3)[:3, 3], (0.5, 0.0, 1.0))


def test_shake_trembles_by_centimetres_and_degrees():
    shake = tr.Shake(amplitude_deg=0.0)
    pos = np.array([shake(float(t))[:3, 3] for t in np.linspace(0, 10, 500)])
    yaw = np.array([_yaw(shake(float(t))) for t in np.linspace(0, 10, 500)])
    assert 0.005 < np.abs(pos).max() < 0.03 and 0.5 < np.abs(yaw).max() < 2.0
    strong = tr.Shake(amplitude_deg=0.0, speed=3.0)
    assert np.abs(strong(0.37)[:3, 3]).max() == pytest.approx(3 * np.abs(shake(0.37)[:3, 3]).max())


def test_make_path_names_bad_parameters():
    assert isinstance(tr.make_path("drive", speed=10.0), tr.Drive)
    assert tr.make_path("walk", speed=2.0, duration_s=3.0).speed_m_s == 2.0
    with pytest.raises(ValueError, match="path"):
        tr.make_path("fly")
    with pytest.raises(ValueError, match="speed_m_s"):
        tr.make_path("walk", speed=-1.0)
    with pytest.raises(ValueError, match="duration_s"):
        tr.make_path("turn", duration_s=3.0)
    with pytest.raises(ValueError, match="heading_deg"):
        tr.Turn(heading_deg=float("nan"))


def test_a_map_and_a_path_kind_name_a_world():
    file = str(data_path("hdri", "peppermint_powerplant_1k.hdr"))
    assert scene_name(file, "walk") == file + ":walk"
    world = scenes.get(scene_name(file, "turn"))
    assert isinstance(world, World) and isinstance(world.path, tr.Turn)
    assert isinstance(scenes.get(file, path="shake").path, tr.Shake)
    assert scenes.get(file).projection == "equirect"          # without a path: a panorama
    with pytest.raises(ValueError, match="--path"):
        scene_name("corridor", "walk")
    with pytest.raises(ValueError, match="path"):
        scenes.get(file, path="drive")                        # a room has no road
    with pytest.raises(ValueError, match="path must be one of"):
        scenes.get(file, path="jog")                          # a room map: named, not a KeyError


def test_a_world_name_carries_the_path_speed_and_duration():
    file = str(data_path("hdri", "peppermint_powerplant_1k.hdr"))
    name = scene_name(file, "walk", 0.5, 2.0)
    assert name == file + ":walk,speed=0.5,duration_s=2.0"
    slow, default = scenes.get(name), scenes.get(scene_name(file, "walk"))
    assert (slow.path.speed_m_s, slow.path.duration_s) == (0.5, 2.0)
    assert default.path.speed_m_s != 0.5
    step = np.linalg.norm(slow.pose(1.0)[:3, 3] - slow.pose(0.0)[:3, 3])
    assert step == pytest.approx(0.5, rel=0.1)                # metres in a second (bob aside)
    turn = scenes.get(scene_name(file, "turn", 30.0))
    assert turn.path.speed_deg_s == 30.0
    with pytest.raises(ValueError, match="--path-speed / --path-duration-s need --path"):
        scene_name(file, None, 0.5)
    with pytest.raises(ValueError, match="--path-speed must be a finite number > 0"):
        scene_name(file, "walk", -1.0)
    with pytest.raises(ValueError, match="--path-duration-s"):
        scene_name(file, "turn", None, 3.0)
    with pytest.raises(ValueError, match="path options"):
        scenes.get(file + ":walk,pace=2")
    with pytest.raises(ValueError, match="speed must be a finite number > 0"):
        scenes.get(file + ":walk,speed=fast")
    with pytest.raises(ValueError, match="duration_s must be a finite number > 0"):
        scenes.get(file + ":walk,duration_s=0")               # not the default's 4 s
    with pytest.raises(ValueError, match="each once"):
        scenes.get(file + ":walk,speed=1,speed=2")
    assert scenes.world_spec(file, "walk", duration_s=12.3456789).endswith("=12.3456789")
