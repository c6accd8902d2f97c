"""The exposure-amount judges (gcac.evaluate.convergence): reversals (limit cycles) and
frames to settle, tested on traces with a known answer, and T in the dark corridor."""
import math

import numpy as np
import pytest

from gcac.evaluate.convergence import (Reversal, amount_stops, frames_to_settle, reversals,
                                       settled_stops)


def trace_of(stops, light=None):
    stops = np.asarray(stops, dtype=float)
    out = {"exposure_us": 2.0 ** stops, "gain_db": np.zeros(stops.size)}
    if light is not None:
        out["light"] = np.asarray(light, dtype=float)
    return out


def test_amount_counts_gain_in_stops():
    assert amount_stops([1000.0], [20 * math.log10(2.0)])[0] == pytest.approx(
        math.log2(2000.0))


def test_a_cycle_is_found_and_a_ramp_or_a_step_is_not():
    cycle = [13, 13, 11, 11, 13, 13, 11, 11, 13, 13]
    found = reversals(trace_of(cycle))
    assert found and found[0] == Reversal(0, 2, 4, -2.0, 2.0)
    assert reversals(trace_of(np.linspace(10, 14, 40))) == []
    assert reversals(trace_of([10] * 5 + [14] * 20)) == []
    # a move back of less than a stop, or out of less than a stop, is no reversal
    assert reversals(trace_of([12, 12, 10, 10.5, 10.5])) == []
    assert reversals(trace_of([12, 12.8, 10, 10, 10])) == []


def test_a_swing_slower_than_the_window_is_not_a_reversal():
    slow = [12] * 3 + [10] * 12 + [12] * 5          # out, then back 12 frames later
    assert reversals(trace_of(slow), frames=10) == []
    assert len(reversals(trace_of(slow), frames=14)) == 1


def test_a_light_change_window_is_left_out():
    stops = [12, 12, 15, 15, 12, 12, 12]
    light = [1.0, 1.0, 0.125, 0.125, 1.0, 1.0, 1.0]   # the light went off and came back
    assert reversals(trace_of(stops, light)) == []
    assert len(reversals(trace_of(stops, [1.0] * 7))) == 1
    assert len(reversals(trace_of(stops, [np.nan] * 7))) == 1     # no light known


def test_false_failure_rate_on_settling_traces_and_detection_of_cycles():
    """200 settling runs (exponential approach from 3 stops off, 0.15-stop frame jitter,
    an overshoot of 0.6 stop) give no reversal; 200 cycles of 1.5-2.5 stops, period
    4-8 frames, with the same jitter, are all found."""
    rng = np.random.default_rng(0)
    false = 0
    for _ in range(200):
        t = np.arange(120)
        start = rng.choice([-3.0, 3.0])
        path = start * np.exp(-t / rng.uniform(1, 8)) - 0.6 * np.sign(start) * (
            np.exp(-t / 10) - np.exp(-t / 3))
        false += bool(reversals(trace_of(12 + path + rng.normal(0, 0.15, t.size))))
    assert false == 0
    found = 0
    for _ in range(200):
        period = int(rng.integers(4, 9))
        amp = rng.uniform(1.5, 2.5)
        t = np.arange(120)
        wave = amp * (np.floor(2 * t / period) % 2)
        found += bool(reversals(trace_of(12 + wave + rng.normal(0, 0.15, t.size))))
    assert found == 200


@pytest.mark.parametrize("kw, name", [({"stops": 0}, "stops"), ({"frames": 1}, "frames"),
                                      ({"frames": 2.5}, "frames"),
                                      ({"light_tol_stops": -1}, "light_tol_stops")])
def test_reversal_parameters_are_checked(kw, name):
    with pytest.raises(ValueError, match=name):
        reversals(trace_of([12] * 5), **kw)


def test_a_malformed_trace_is_a_value_error():
    with pytest.raises(ValueError, match="exposure_us and gain_db"):
        reversals({"exposure_us": [1.0, 2.0], "gain_db": [0.0]})
    with pytest.raises(ValueError, match="light"):
        reversals({"exposure_us": [1.0, 2.0], "gain_db": [0.0, 0.0], "light": [1.0]})


def test_frames_to_settle_is_the_first_frame_that_stays_close():
    stops = [9, 10, 11, 12, 13, 12, 12, 12, 12, 12]
    e = 2.0 ** np.asarray(stops, float)
    g = np.zeros(e.size)
    assert settled_stops(e, g, last=5) == 12
    assert frames_to_settle(e, g, last=5, tol_stops=1.0) == 2
    assert frames_to_settle(e, g, last=5, tol_stops=0.5) == 5    # 13 is 1 stop off
    # an excursion late in the run counts: the run had not settled before it
    stops2 = [12] * 5 + [14] + [12] * 10
    assert frames_to_settle(2.0 ** np.asarray(stops2, float), np.zeros(16), last=5) == 6
    assert frames_to_settle(e[3:], g[3:], last=5) == 0
    with pytest.raises(ValueError, match="last"):
        settled_stops(e, g, last=20)
    with pytest.raises(ValueError, match="tol_stops"):
        frames_to_settle(e, g, tol_stops=0)


def test_t_does_not_limit_cycle_in_the_dark_corridor():
    """T in the corridor after the lights go off (frame 180), 320x240, noise seed 0: no
    exposure-amount reversal of more than a stop within 10 frames. Without the dark floor
    and the hold margin (T as published) the same run swings 20 ms <-> 1.5-4 ms."""
    from gcac.evaluate.bench import run_controller
    run = run_controller("corridor", "T", frames=260, width=320, height=240, seed=0,
                         score=False)
    assert reversals(run) == []
    before = run_controller("corridor", "T", frames=260, width=320, height=240, seed=0,
                            options={"dark_floor": None, "hysteresis": 0.0}, score=False)
    assert len(reversals(before)) >= 1


@pytest.mark.parametrize("scene, frames, off", [
    ("lights", 40, {"saturation_cap": None, "hysteresis": 0.0}),  # decision and white guard
    ("dusk", 245, {"dark_floor": None, "hysteresis": 0.0})])      # a dive to 1 ms and back
def test_t_does_not_cycle_on_lights_or_dusk(scene, frames, off):
    """T, 320x240, noise seed 2: no reversal of more than a stop within 10 frames; without
    the saturation cap (lights: decision and white guard undo each other) or the dark floor
    (dusk: a dive to 1 ms and back from a mean of 0.18), and without the hold margin, the
    same run has one."""
    from conftest import data_path
    from gcac.evaluate.bench import run_controller
    if scene == "lights":
        data_path("hdri", "peppermint_powerplant_1k.hdr")
    kw = dict(frames=frames, width=320, height=240, seed=2, score=False)
    assert reversals(run_controller(scene, "T", **kw)) == []
    assert len(reversals(run_controller(scene, "T", options=off, **kw))) >= 1


def test_t_does_not_cycle_at_the_tunnel_exit(monkeypatch):
    """T on the tunnel drive, 320x240, noise seed 2, through the exit (frames 260-290): no
    reversal of more than a stop within 10 frames, with its hold margin and without it
    (the light-drift rule alone). Blind to the light's drift (the prediction check
    counting every failure) and without the margin, it recalibrates on the entry ramp,
    fits a gamma of ~2.8 to a linear sensor and cycles at the exit."""
    from conftest import data_path
    from gcac.control.gt import monitor
    from gcac.evaluate.bench import run_controller
    data_path("hdri", "noon_grass_1k.hdr")
    kw = dict(frames=300, width=320, height=240, seed=2, score=False)
    assert reversals(run_controller("tunnel-drive", "T", **kw)) == []
    no_margin = {"hysteresis": 0.0}
    assert reversals(run_controller("tunnel-drive", "T", options=no_margin, **kw)) == []
    monkeypatch.setattr(monitor, "held_drift", lambda *a: None)
    assert len(reversals(run_controller("tunnel-drive", "T", options=no_margin, **kw))) >= 1


def test_t_holds_in_the_dark_tunnel_where_its_metric_is_flat():
    """T in the dark tunnel (light 0.03), 320x240, noise seed 3: EWG is about 1e-4 over
    every exposure there; with the hold margin no reversal, without it (hysteresis 0)
    T jumps 20 ms -> 5 ms -> 20 ms on noise."""
    from gcac.evaluate.bench import run_controller
    kw = dict(frames=380, width=320, height=240, seed=3, score=False)
    assert reversals(run_controller("tunnel", "T", **kw)) == []
    assert len(reversals(run_controller("tunnel", "T", options={"hysteresis": 0.0}, **kw))) >= 1
