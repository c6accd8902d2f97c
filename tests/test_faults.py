"""Fault injection (FaultyCamera) on the simulated camera with GT and AE.

Recovery is measured against a fault-free run of the same controller, camera and seed:
a run has *recovered* at the first frame after the fault clears from which every frame's
exposure amount ``t * 10**(g / 20)`` stays within one stop of the fault-free run's
median amount over its last 20 frames (GT alternates by about half a stop around that
median on the static scene even without faults, so a tighter band would measure GT's
own ripple). The bounds asserted (RECOVERY_BOUND) leave a margin over the measured
values listed in docs/failure_behaviour.md (GT is still being tuned).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import gcac.control
from gcac.cameras.base import CameraDisconnected, CameraTimeout
from gcac.cameras.faults import Fault, FaultyCamera
from gcac.cameras.simulated import SimulatedCamera
from gcac.evaluate.loop import run_loop
from gcac.response import ResponseCurve
from gcac.types import Bounds, Command, Frame

W, H = 128, 96
START, STOP = 15, 25
FRAMES = {"GT": 45, "AE": 100}

#: fault name -> the schedule (grab-call windows)
FAULTS = {
    "drop": (Fault("drop", START, STOP, 2),),
    "duplicate": (Fault("duplicate", START, STOP),),
    "late": (Fault("late", START, STOP, 3),),
    "lost": (Fault("lost", START, STOP),),
    "ignore": (Fault("ignore", START, STOP),),
    "light_x1000": (Fault("light", START, STOP, 1000.0),),
    "light_x0.001": (Fault("light", START, STOP, 0.001),),
    "stall": (Fault("stall", START, START + 3),),
}

#: frames after the fault clears within which the controller must have recovered
RECOVERY_BOUND = {
    ("GT", name): 12 for name in FAULTS
} | {("AE", name): 4 for name in FAULTS} | {("AE", "light_x0.001"): 60,
                                            ("AE", "light_x1000"): 12}
# every bound must be below what recovery_frames returns for a run that never recovers
# (FRAMES - STOP): the AE x0.001 bound was 80 with 75 possible, so it could not fail


def camera(seed: int = 1) -> SimulatedCamera:
    return SimulatedCamera("static", width=W, height=H, seed=seed)


def controller(name: str):
    if name == "GT":
        return gcac.control.get("GT", curve=ResponseCurve.linear())
    return gcac.control.get(name)


def amount(trace) -> np.ndarray:
    return trace.column("exposure_us") * 10.0 ** (trace.column("gain_db") / 20.0)


_REFS: dict = {}


def reference(name: str) -> float:
    if name not in _REFS:
        ref = run_loop(camera(), controller(name), FRAMES[name])
        _REFS[name] = float(np.median(amount(ref)[-20:]))
    return _REFS[name]


def recovery_frames(trace, ref_amount: float, clear_row: int) -> int:
    """Frames after ``clear_row`` until the amount stays within one stop of the reference;
    len(rows) - clear_row if it never settles."""
    err = np.abs(np.log2(amount(trace) / ref_amount))
    bad = np.nonzero(err[clear_row:] > 1.0)[0]
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def assert_in_bounds(trace, bounds: Bounds) -> None:
    assert trace.out_of_bounds == 0
    assert trace.failed == 0, "a decision raised and was replaced by a hold"
    for row in trace.rows:
        cmd = Command(row.command_exposure_us, row.command_gain_db)
        assert math.isfinite(cmd.exposure_us) and math.isfinite(cmd.gain_db)
        assert bounds.contains(cmd), cmd


@pytest.mark.parametrize("ctl_name", ["GT", "AE"])
@pytest.mark.parametrize("fault", list(FAULTS))
def test_fault_in_bounds_and_recovers(ctl_name, fault):
    ctl = controller(ctl_name)
    cam = FaultyCamera(camera(), FAULTS[fault])
    trace = run_loop(cam, ctl, FRAMES[ctl_name])
    assert len(trace.rows) == FRAMES[ctl_name]
    assert_in_bounds(trace, ctl.bounds)
    assert cam.events, "the fault was never injected"
    # the row index at which the fault has cleared (stalled grabs make no rows)
    clear_row = STOP if fault != "stall" else START
    n = recovery_frames(trace, reference(ctl_name), clear_row)
    assert RECOVERY_BOUND[(ctl_name, fault)] < len(trace.rows) - clear_row  # can fail
    assert n <= RECOVERY_BOUND[(ctl_name, fault)], (ctl_name, fault, n)


def test_light_x1000_drives_gt_to_the_least_exposure_amount():
    ctl = controller("GT")
    trace = run_loop(FaultyCamera(camera(), [Fault("light", 10, 30, 1000.0)]), ctl, 30)
    b = ctl.bounds
    assert amount(trace)[-1] == pytest.approx(b.exposure_us_min * 10 ** (b.gain_db_min / 20))
    assert trace.rows[-1].light == pytest.approx(1.0)
    assert trace.rows[-1].mean_intensity > 0.98  # still white: the box cannot go darker


def test_light_x0001_gt_climbs_to_the_top_of_its_box():
    """The black-frame fallback steps x4 up to within a stop of the largest amount
    (20 ms at 11-12 dB) while the light is out."""
    ctl = controller("GT")
    trace = run_loop(FaultyCamera(camera(), [Fault("light", 10, 30, 0.001)]), ctl, 30)
    b = ctl.bounds
    top = b.exposure_us_max * 10 ** (b.gain_db_max / 20)
    assert amount(trace)[10:].max() >= top / 2
    assert_in_bounds(trace, b)


def test_light_x0001_gt_holds_the_largest_exposure_amount():
    """In a scene too dark for the box GT stays near the top. Without the black cap, at the
    largest amount the amplified noise leaves the frame under 90 % black, GT optimizes
    from it and decides a ~10x smaller amount, then the black-frame fallback steps x4
    back up (a ~3-stop limit cycle). The black cap (``black_cap``,
    gcac.control.gt.clip_cap) forbids a decision that darkens a frame already more than 10 %
    black; with the caps off the cycle is still there (tests/test_clip_cap.py)."""
    ctl = controller("GT")
    trace = run_loop(FaultyCamera(camera(), [Fault("light", 10, 40, 0.001)]), ctl, 40)
    b = ctl.bounds
    top = b.exposure_us_max * 10 ** (b.gain_db_max / 20)
    assert np.all(amount(trace)[-10:] >= top / 2)


@pytest.mark.parametrize("ctl_name", ["GT", "AE"])
def test_disconnect_raises_with_trace(ctl_name):
    cam = FaultyCamera(camera(), [Fault("disconnect", 12)])
    with pytest.raises(CameraDisconnected, match="disconnected at grab 12") as info:
        run_loop(cam, controller(ctl_name), 40)
    trace = info.value.trace
    assert len(trace.rows) == 12
    assert "disconnected" in trace.error
    assert_in_bounds(trace, controller(ctl_name).bounds)
    with pytest.raises(CameraDisconnected):
        cam.set(Command(5000.0, 0.0))


def test_disconnect_in_set_also_carries_the_trace():
    """A device can vanish between grab and set: run_loop attaches the trace there too
    (it did not before this test: the exception escaped without ``.trace``)."""

    class DiesInSet(FaultyCamera):
        def set(self, command):
            if self._index >= 7:
                raise CameraDisconnected("gone while setting")
            return super().set(command)

    with pytest.raises(CameraDisconnected, match="gone while setting") as info:
        run_loop(DiesInSet(camera()), controller("AE"), 20)
    assert len(info.value.trace.rows) == 6
    assert "gone while setting" in info.value.trace.error


def test_short_stall_is_retried():
    cam = FaultyCamera(camera(), [Fault("stall", 5, 8)])
    trace = run_loop(cam, controller("AE"), 20, max_timeouts=5)
    assert trace.timeouts == 3
    assert len(trace.rows) == 20
    assert trace.error == ""
    assert trace.rows[5].stamp_ns > trace.rows[4].stamp_ns


def test_long_stall_ends_the_run_with_a_note():
    cam = FaultyCamera(camera(), [Fault("stall", 6)])
    trace = run_loop(cam, controller("GT"), 30, max_timeouts=4)
    assert len(trace.rows) == 6
    assert trace.timeouts == 5
    assert "timed out 5 times in a row" in trace.error


# -- the wrapper itself ----------------------------------------------------------------------
def test_drop_makes_the_stamp_jump():
    base, faulty = camera(), FaultyCamera(camera(), [Fault("drop", 2, 4, 2)])
    ref = [base.grab().stamp_ns for _ in range(12)]
    got = [faulty.grab().stamp_ns for _ in range(6)]
    assert got[:2] == ref[:2]
    assert got[2] == ref[4] and got[3] == ref[7] and got[4] == ref[8]


def test_duplicate_repeats_image_and_stamp():
    cam = FaultyCamera(camera(), [Fault("duplicate", 3, 5)])
    frames = [cam.grab() for _ in range(6)]
    assert frames[3] is frames[2] and frames[4] is frames[2]
    assert frames[5].stamp_ns > frames[2].stamp_ns
    assert [e[1] for e in cam.events] == ["duplicate", "duplicate"]


def test_late_lost_and_ignored_settings():
    new = Command(12_000.0, 3.0)
    # late: the 3 frames after it was set still carry the old settings
    late = FaultyCamera(SimulatedCamera("static", width=32, height=32, latency_frames=0),
                        [Fault("late", 0, 5, 3)])
    late.grab()
    late.set(new)
    exps = [late.grab().exposure_us for _ in range(5)]
    assert exps == [5000.0] * 3 + [12_000.0] * 2
    # lost: never arrives; the next command after the window does
    lost = FaultyCamera(SimulatedCamera("static", width=32, height=32, latency_frames=0),
                        [Fault("lost", 0, 2)])
    lost.grab()
    assert lost.set(new) == new
    assert [lost.grab().exposure_us for _ in range(3)] == [5000.0] * 3
    lost.set(new)
    assert lost.grab().exposure_us == 12_000.0
    # ignore: the frame is labelled with the request but captured with the old settings
    base = SimulatedCamera("static", width=32, height=32, latency_frames=0, seed=3)
    ign = FaultyCamera(SimulatedCamera("static", width=32, height=32, latency_frames=0,
                                       seed=3), [Fault("ignore", 0, 10)])
    base.grab()
    ign.grab()
    ign.set(new)
    f_ign, f_ref = ign.grab(), base.grab()
    assert (f_ign.exposure_us, f_ign.gain_db) == (12_000.0, 3.0)
    np.testing.assert_array_equal(f_ign.image, f_ref.image)


def test_light_on_simulated_scene_and_on_other_cameras():
    sim = FaultyCamera(camera(), [Fault("light", 1, 2, 1000.0)])
    lux = [sim.grab().meta["lux"] for _ in range(3)]
    assert lux[1] == pytest.approx(1000 * lux[0]) and lux[2] == pytest.approx(lux[0])

    class Plain:
        bounds = Bounds()

        def set(self, cmd):
            return cmd

        def grab(self):
            return Frame(np.full((8, 8), 100, np.uint8), 5000.0, 0.0)

        def close(self):
            pass

    plain = FaultyCamera(Plain(), [Fault("light", 0, 1, 1000.0), Fault("light", 1, 2, 0.001)])
    assert int(plain.grab().image.max()) == 255
    assert int(plain.grab().image.max()) == 0
    assert int(plain.grab().image.max()) == 100


def test_faulty_runs_are_deterministic():
    faults = [Fault("drop", 3, 6), Fault("late", 8, 12, 2), Fault("light", 14, 18, 0.01)]
    a = run_loop(FaultyCamera(camera(), faults), controller("AE"), 25)
    b = run_loop(FaultyCamera(camera(), faults), controller("AE"), 25)
    assert len(a.rows) == len(b.rows) == 25
    for ra, rb in zip(a.rows, b.rows):
        for name in ("stamp_ns", "exposure_us", "gain_db", "mean_intensity", "command_exposure_us",
                     "command_gain_db", "light", "note"):
            assert getattr(ra, name) == getattr(rb, name), name
    # (the timing columns differ run to run and are not compared)


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="melt", start=0), "unknown fault kind"),
    (dict(kind="drop", start=-1), "start"),
    (dict(kind="drop", start=5, stop=5), "stop"),
    (dict(kind="drop", start=0, param=0.5), "integer >= 1"),
    (dict(kind="late", start=0, param=float("nan")), "integer >= 1"),
    (dict(kind="light", start=0, param=0.0), "factor"),
    (dict(kind="light", start=0, param="x"), "number"),
])
def test_bad_fault_is_a_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Fault(**kwargs)


def test_bad_schedule_is_a_value_error():
    with pytest.raises(ValueError, match="Fault values"):
        FaultyCamera(camera(), [("drop", 1, 2)])


def test_timeout_is_a_camera_timeout():
    cam = FaultyCamera(camera(), [Fault("stall", 0, 1)])
    with pytest.raises(CameraTimeout, match="timed out"):
        cam.grab()
    assert cam.grab().image.shape == (H, W)
