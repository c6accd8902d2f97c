"""Every option of every controller is checked when the controller is built: a bad one is
a ValueError naming the option, never a controller that falls back on every frame."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcac import control
from gcac.acquisition import GPMI
from gcac.response import ResponseCurve
from gcac.types import Bounds

NAN, INF = float("nan"), float("inf")

#: (controller, option, bad values); each bad value must raise naming the option.
BAD = [
    # ControllerBase, for every controller
    *[(name, "settle_frames", (-1, 1.5, True, "2")) for name in control.names()],
    *[(name, "max_step_stops", (0, -1, NAN, INF, "1")) for name in control.names()],
    *[(name, "max_step_db", (0, -3, NAN)) for name in control.names()],
    *[(name, "bounds", ((1, 20000), "box")) for name in control.names()],
    # GT (T shares them)
    *[(name, option, values) for name in ("GT", "T") for option, values in [
        ("curve", ("linear", 2.2)),
        ("metric", ("nope", "shim2014", None)),
        ("sensor", ("imx174",)),
        ("snr", ("db", None)),
        ("snr_level", (0, 1, -0.1, NAN)),
        ("kappa", (0, -5, INF)),
        ("snr_ref", (0, -20, NAN)),
        ("synth_max_side", (4, 160.0, None)),
        ("hyper", ({"length_scales": (0.1, 0.3)},)),
        ("n_max", (0, -1, 2.5, True)),
        ("var_tol", (-1, NAN, INF, "0.05")),
        ("acquisition", ("ucb", "ei", None, 3)),
        ("log_exposure", (1, "yes", None)),
        ("warm_start", (0, "no")),
        ("refit_tol", (0, -0.1, 1.5, NAN)),
        ("refit_after", (0, 1.5, -2)),
        ("clipped_fraction", (0, 1.1, NAN)),
        ("clipped_factor", (1, 0.5, INF)),
        ("white_guard", (0, 1.5, -0.4)),
        ("hysteresis", (-0.1, 1, 2)),
        ("saturation_cap", (0, -0.3, 1.5, NAN, "0.3", True)),
        ("black_cap", (0, -0.3, 1.5, INF, "0.3", False)),
        ("black_lift", (1, "yes", None)),
        ("anchors", (((2.0, 0.0),), ((0.5,),), 5)),
        ("calibration", ("nope", None)),
        ("online_model", ("nope", "emor", None)),
        ("probe_stops", (0, 0.1, 5, NAN, "1")),
        ("reoptimize", ("sometimes", None, True)),
        ("light_tol_stops", (0, -0.25, NAN, "0.25")),
        ("metric_tol", (0, -1, INF)),
        ("max_interval", (0, 1.5, -3, True)),
        ("max_stops_per_step", (0, -0.1, NAN, INF, "0.1")),
        ("jump_stops", (0, -0.5, NAN, None)),
        ("far_stops", (0, -1, NAN, INF, "1")),
        ("bad_fraction", (0, 1.5, NAN, "0.5", True)),
        ("dark_floor", (0, 1, -0.1, NAN, "0.15")),
        ("motion_blur", (1, "yes", None)),
        ("white_guard_jumps", (0, "no", None)),
        ("cap_probe", (0, "no", None)),
        ("threads", (0, -1, 1.5, "2", None)),
        ("unknown_pixels", ("ignored", None, 1)),
    ]],
    ("T", "gain_db", (-1.0, 13.0, NAN)),
    # AE
    ("AE", "target", (0, 1, NAN)),
    ("AE", "k", (0, 1.5, -0.2)),
    ("AE", "max_factor", (1, 0.5, INF)),
    # camera-AE
    ("camera-AE", "target", (0, 1, NAN)),
    ("camera-AE", "step_fraction", (0, 1.5, -0.2, NAN)),
    ("camera-AE", "delay_frames", (-1, 1.5, True)),
    ("camera-AE", "profile", ("MinimizeNoise", None)),
    ("camera-AE", "exposure_lower_limit_us", (0, -5, NAN, 1e9)),
    ("camera-AE", "exposure_upper_limit_us", (0, INF, 10.0)),
    ("camera-AE", "gain_lower_limit_db", (NAN, INF, 40.0)),
    ("camera-AE", "gain_upper_limit_db", (NAN, -INF, -3.0)),
    ("camera-AE", "roi_px", ((0, 0, 10), (0, 0, 0, 5), "centre")),
    # shim2014
    ("shim2014", "kp", (0, -0.8, NAN)),
    ("shim2014", "gain_db", (-1.0, 30.0, NAN)),
    ("shim2014", "max_side", (4, 320.5)),
    ("shim2014", "curve", ("linear",)),
    # zhang2017
    ("zhang2017", "curve", ("linear",)),
    ("zhang2017", "step", (0, -1, NAN)),
    ("zhang2017", "max_log_step", (0, INF)),
    ("zhang2017", "h", (0, -0.15)),
    ("zhang2017", "gain_step_db", (-1, NAN)),
    ("zhang2017", "gain_release", (-0.1, 1.5)),
    ("zhang2017", "synth_max_side", (4, 16.5)),
    # fixed
    ("fixed", "exposure_us", (0, -100, NAN)),
    ("fixed", "gain_db", (NAN, INF, "0")),
]
CASES = [(name, option, value) for name, option, values in BAD for value in values]


@pytest.mark.parametrize("name, option, value", CASES,
                         ids=[f"{n}-{o}-{v!r}" for n, o, v in CASES])
def test_a_bad_option_raises_at_construction_naming_it(name, option, value):
    with pytest.raises(ValueError, match=option):
        control.get(name, **{option: value})


def test_every_option_of_every_controller_has_a_bad_value_case():
    """The table above covers each keyword every controller accepts."""
    import inspect
    covered = {(n, o) for n, o, _ in BAD}
    for name in control.names():
        cls = control.controller_class(name)
        for klass in cls.__mro__:
            init = klass.__dict__.get("__init__")
            if init is None or klass is object:
                continue
            for p in inspect.signature(init).parameters.values():
                if p.kind is inspect.Parameter.KEYWORD_ONLY:
                    assert (name, p.name) in covered, f"{name}: no bad-value test for {p.name}"


@pytest.mark.parametrize("options", [dict(acquisition="ucb"), dict(var_tol=-1),
                                     dict(online_model="nope"), dict(preset="nope")])
def test_the_issues_misconfigurations_raise_when_built(options):
    """Misconfigurations raise when the controller is built, not on every frame."""
    with pytest.raises(ValueError, match=next(iter(options))):
        control.get("GT", **options)


@pytest.mark.parametrize("name", control.names())
def test_defaults_construct_and_decide(name):
    from gcac.types import Frame
    c = control.get(name, settle_frames=0)
    frame = Frame((np.arange(64 * 48, dtype=np.uint32) % 251).astype(np.uint8).reshape(48, 64),
                  5000.0, 0.0)
    command = c.step(frame)
    assert c.bounds.contains(command)
    assert not c.last_record.note.startswith("fallback: decision failed")


def test_good_values_are_accepted_and_kept():
    gt = control.get("GT", acquisition=GPMI(alpha=4.0), var_tol=0, hysteresis=0.0,
                     white_guard=1.0, clipped_fraction=1.0, online_model="gamma_black",
                     calibration="bounds", n_max=np.int64(7), curve=ResponseCurve.linear(),
                     bounds=Bounds(100, 20000, 0, 24))
    assert gt.acquisition.alpha == 4.0 and gt.n_max == 7 and gt.hysteresis == 0.0
    assert gt.online_model == "gamma_black" and gt.calibration == "bounds"
    t = control.get("T", gain_db=24.0, bounds=Bounds(100, 20000, 0, 24))
    assert np.all(t.space.candidates[:, 1] == 1.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_hysteresis_accepted_exactly_on_zero_to_one(value):
    ok = math.isfinite(value) and 0 <= value < 1
    if ok:
        assert control.get("GT", hysteresis=value).hysteresis == value
    else:
        with pytest.raises(ValueError, match="hysteresis"):
            control.get("GT", hysteresis=value)


@settings(max_examples=40, deadline=None)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5)))
def test_var_tol_accepted_exactly_when_finite_and_not_negative(value):
    if math.isfinite(value) and value >= 0:
        assert control.get("GT", var_tol=value).var_tol == value
    else:
        with pytest.raises(ValueError, match="var_tol"):
            control.get("GT", var_tol=value)


@settings(max_examples=30, deadline=None)
@given(st.integers(-3, 40))
def test_n_max_accepted_exactly_from_one(value):
    if value >= 1:
        assert control.get("GT", n_max=value).n_max == value
    else:
        with pytest.raises(ValueError, match="n_max"):
            control.get("GT", n_max=value)


@settings(max_examples=30, deadline=None)
@given(st.text(max_size=12))
def test_acquisition_names_outside_the_registry_raise(name):
    from gcac.acquisition import ACQUISITION_METHODS
    if name in ACQUISITION_METHODS:
        assert control.get("GT", acquisition=name).acquisition.name == name
    else:
        with pytest.raises(ValueError, match="acquisition"):
            control.get("GT", acquisition=name)
