"""gcac.types: Bounds (clip, snap, safe corner, unit maps), unit conversions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcac.types import (Bounds, Command, Frame, db_to_iso, db_to_linear, iso_to_db,
                        linear_to_db, us_to_v4l2, v4l2_to_us)


def test_defaults_are_the_papers():
    b = Bounds()
    assert (b.exposure_us_min, b.exposure_us_max, b.gain_db_min, b.gain_db_max) == \
        (1000.0, 20000.0, 0.0, 12.0)


def test_clip_into_box():
    b = Bounds()
    assert b.clip(Command(50.0, -3.0)) == Command(1000.0, 0.0)
    assert b.clip(Command(1e6, 40.0)) == Command(20000.0, 12.0)
    assert b.clip(Command(5000.0, 6.5)) == Command(5000.0, 6.5)


def test_clip_snaps_to_steps():
    b = Bounds(exposure_us_min=100.0, exposure_us_max=10_000.0, gain_db_min=0.0,
               gain_db_max=10.0, exposure_us_step=100.0, gain_db_step=0.5)
    c = b.clip(Command(1234.0, 3.3))
    assert c == Command(1200.0, 3.5)
    assert b.clip(Command(1260.0, 3.2)) == Command(1300.0, 3.0)
    top = b.clip(Command(9999.0, 9.9))
    assert top.exposure_us <= 10_000.0 and top.gain_db <= 10.0


def test_snap_never_leaves_the_box():
    b = Bounds(exposure_us_min=1000.0, exposure_us_max=1250.0, gain_db_min=0.0,
               gain_db_max=1.0, exposure_us_step=100.0, gain_db_step=0.3)
    for e in np.linspace(900, 1400, 23):
        for g in np.linspace(-1, 2, 17):
            c = b.clip(Command(float(e), float(g)))
            assert b.contains(c), c


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_goes_to_safe_corner(bad):
    b = Bounds()
    assert b.clip(Command(bad, 5.0)) == Command(1000.0, 5.0)
    assert b.clip(Command(3000.0, bad)) == Command(3000.0, 0.0)
    assert b.clip(Command(bad, bad)) == Command(1000.0, 0.0)


def test_contains():
    b = Bounds()
    assert b.contains(Command(1000.0, 12.0))
    assert not b.contains(Command(999.0, 0.0))
    assert not b.contains(Command(2000.0, 12.1))


@pytest.mark.parametrize("log", [False, True])
def test_unit_maps_round_trip(log):
    b = Bounds()
    exp = np.array([1000.0, 3000.0, 12_345.0, 20_000.0])
    gain = np.array([0.0, 1.5, 7.0, 12.0])
    u, v = b.to_unit(exp, gain, log_exposure=log)
    assert u[0] == pytest.approx(0) and u[-1] == pytest.approx(1)
    assert v[0] == 0 and v[-1] == 1 and np.all(np.diff(u) > 0)
    e2, g2 = b.from_unit(u, v, log_exposure=log)
    np.testing.assert_allclose(e2, exp)
    np.testing.assert_allclose(g2, gain)


def test_unit_map_values():
    b = Bounds()
    u, v = b.to_unit(10_500.0, 3.0)
    assert u == pytest.approx(0.5) and v == pytest.approx(0.25)
    u, _ = b.to_unit(math.sqrt(1000 * 20000), 0.0, log_exposure=True)
    assert u == pytest.approx(0.5)


@pytest.mark.parametrize("kwargs", [
    {"exposure_us_min": 0.0}, {"exposure_us_min": 5000.0, "exposure_us_max": 5000.0},
    {"gain_db_min": 12.0}, {"exposure_us_step": -1.0}, {"gain_db_max": math.nan},
])
def test_bounds_validation(kwargs):
    with pytest.raises(ValueError):
        Bounds(**kwargs)


def test_db_linear():
    assert db_to_linear(20.0) == pytest.approx(10.0)
    assert db_to_linear(6.0206) == pytest.approx(2.0, rel=1e-4)
    assert linear_to_db(2.0) == pytest.approx(6.0206, abs=1e-4)
    np.testing.assert_allclose(linear_to_db(db_to_linear([0.0, 3.0, 12.0])), [0, 3, 12])
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="> 0"):
            linear_to_db(bad)


def test_iso():
    assert db_to_iso(0.0) == pytest.approx(100.0)
    assert db_to_iso(6.0206) == pytest.approx(200.0, rel=1e-4)
    assert iso_to_db(400.0) == pytest.approx(12.041, abs=1e-3)
    assert iso_to_db(db_to_iso(7.5, base_iso=50.0), base_iso=50.0) == pytest.approx(7.5)


def test_v4l2():
    assert us_to_v4l2(10_000.0) == 100
    assert us_to_v4l2(149.0) == 1 and us_to_v4l2(151.0) == 2
    assert us_to_v4l2(10.0) == 1  # never 0
    assert v4l2_to_us(us_to_v4l2(5000.0)) == 5000.0
    for bad in (0.0, -5.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="exposure_us"):
            us_to_v4l2(bad)


def test_frame_and_command_are_frozen_values():
    f = Frame(np.zeros((2, 2), np.uint8), 1000.0, 0.0)
    assert f.stamp_ns == 0 and f.bits == 8 and f.meta == {}
    with pytest.raises(AttributeError):
        f.exposure_us = 5.0
    assert Command(1.0, 2.0) == Command(1.0, 2.0)


def test_to_unit_scalar_path_is_the_array_path_to_the_bit():
    """The controllers' scalar call takes a shorter path: the same numbers as arrays give,
    also for a box given in float32 (kept in float64, as Python floats)."""
    rng = np.random.default_rng(4)
    boxes = [Bounds(), Bounds(np.float32(1000.3), np.float32(19999.7), np.float32(0.1),
                          np.float32(11.9)), Bounds(250, 40_000, -3, 24)]
    for b in boxes:
        assert all(type(getattr(b, f)) is float for f in ("exposure_us_min", "gain_db_max"))
        for e, g in zip(rng.uniform(1.0, 50_000.0, 300), rng.uniform(-10.0, 30.0, 300)):
            u, v = b.to_unit(float(e), float(g))
            ua, va = b.to_unit(np.array([e]), np.array([g]))
            assert type(u) is float and (u, v) == (float(ua[0]), float(va[0]))
            assert b.from_unit(u, v) == tuple(float(x[0]) for x in b.from_unit(ua, va))
    with pytest.raises(ValueError, match="finite"):
        Bounds().to_unit(float("nan"), 0.0)
