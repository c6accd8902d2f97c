"""Moving-world scenarios (gcac.scenes.scenarios): registered, built, lit as described."""
from __future__ import annotations

import numpy as np
import pytest

import gcac.scenes as scenes
from conftest import data_path
from gcac.cameras.simulated import SimulatedCamera
from gcac.evaluate.bench import SCENES
from gcac.scenes.scenarios import SCENARIOS, add_lamps
from gcac.scenes.world import Room, World
from gcac.scenes import trajectories


def test_at_least_eight_scenarios_are_registered_and_benched():
    assert len(SCENARIOS) >= 8
    for name in SCENARIOS:
        assert name in scenes.names()
        assert name in SCENES


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_renders_moving_frames(name):
    data_path("hdri")
    world = scenes.get(name)
    assert isinstance(world, World) and world.name == name
    cam = SimulatedCamera(world, width=64, height=48)
    f0 = cam.grab()
    for _ in range(20):
        f1 = cam.grab()
    assert f0.image.shape == (48, 64)
    moved = np.linalg.norm(f1.meta["pose_wc"] - f0.meta["pose_wc"])
    assert moved > 1e-3          # every scenario moves the camera


@pytest.mark.parametrize("name, t0, t1, stops", [("hall-lights", 1.0, 3.0, -4.6),
                                                 ("tunnel-drive", 1.0, 3.0, -6.5),
                                                 ("cellar-walk", 1.0, 3.0, -6.0),
                                                 ("sun-walk", 1.0, 4.0, 5.0)])
def test_light_changes_by_the_stated_stops(name, t0, t1, stops):
    data_path("hdri")
    world = scenes.get(name)
    got = np.log2(world.light(t1) / world.light(t0))
    assert got == pytest.approx(stops, abs=0.1)


def test_lamps_light_the_ground_below_them():
    m = np.full((64, 128), 0.01, np.float32)
    world = World("g", m, scenes.world.Ground(1.7), trajectories.Walk(start=(0, 0, -3)),
                  surfaces={})
    lit = add_lamps(world, [(0.0, -3.3, 0.0)])
    # straight down from the capture point: under the lamp, full pool
    assert lit.emission[-1].mean() == pytest.approx(1.0, rel=0.05)
    assert lit.emission[40:50].max() < lit.emission[-1].mean()
    with pytest.raises(ValueError, match="Ground"):
        add_lamps(World("r", m, Room(), trajectories.Turn(), surfaces={}), [(0, -1, 0)])
