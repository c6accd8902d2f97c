"""Property-based tests (hypothesis) over every public function that takes an image or
settings: random shapes (1x1 included), dtypes, value ranges, NaN / inf, constant images
and huge gains. The contract: a clear ``ValueError`` or a finite result -- never another
exception, a hang (each example has a deadline) or a NaN out.

Examples per test are set explicitly (``EXAMPLES``); ``derandomize=True`` makes CI runs
reproducible. ``bench/soak.py --properties`` records the counts hypothesis actually ran.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import gcac.control
from gcac import metrics, noise, synthesis
from gcac.buffers import ENCODINGS, image_from_buffer
from gcac.config import Config
from gcac.evaluate.tracking import track_pair
from gcac.response import ResponseCurve, fit_online
from gcac.types import Bounds, Command, Frame

#: max_examples of each test (the totals are reported in bench/results/soak.md);
#: "controller" is per controller (7 of them, GT twice: given and online response)
EXAMPLES = {"metric": 120, "details": 80, "prepared": 80, "noise": 100, "predict_snr": 300,
            "synthesis": 120, "seed_render": 120, "fit_online": 80, "curve": 120, "bounds": 300,
            "controller": 15, "track_pair": 60, "buffer": 300, "config": 300}

_SETTINGS = dict(deadline=5000, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                        HealthCheck.filter_too_much])


def prop(name: str):
    return settings(max_examples=EXAMPLES[name], **_SETTINGS)


# -- strategies ----------------------------------------------------------------------------
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
SETTING = st.one_of(st.floats(-1e3, 1e6), st.sampled_from([0.0, -0.0, 1e-300, 1e300, 1e12,
                    -1e12, float("nan"), float("inf"), -float("inf")]), st.integers(-10, 10**7))
GAIN = st.one_of(st.floats(-100, 400), st.sampled_from([0.0, 1e6, -1e6, 600.0, float("nan"),
                                                        float("inf"), -float("inf")]))
BITS = st.sampled_from([None, 8, 10, 12, 16, 0, 1, 17, 32, -3])
DTYPES = st.sampled_from([np.uint8, np.uint16, np.float32, np.float64, np.int32, np.int8,
                          np.bool_, np.float16, np.int64, np.uint32, np.complex64])
SHAPES = st.one_of(
    st.tuples(st.integers(1, 40), st.integers(1, 40)),                  # 2-D, 1x1 included
    st.tuples(st.integers(1, 24), st.integers(1, 24), st.just(3)),      # colour
    st.tuples(st.integers(1, 8), st.integers(1, 8), st.integers(1, 5)),  # odd channel counts
    hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=6))   # anything


@st.composite
def images(draw, *, shapes=SHAPES, dtypes=DTYPES, valid: bool = False):
    """Arrays of random shape and dtype: random, constant, extreme or with NaN/inf
    (``valid``: only values a gcac image may hold, floats in [0, 1])."""
    shape = draw(shapes)
    dtype = np.dtype(draw(dtypes))
    kind = draw(st.sampled_from(["random", "constant", "extreme", "nonfinite", "range"]))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    n = int(np.prod(shape)) if len(shape) else 1
    if valid and dtype.kind == "f":
        if kind == "constant":
            return np.full(shape, draw(st.floats(0, 1)), dtype)
        if kind == "extreme":
            return rng.choice(np.array([0.0, 1.0]), size=shape).astype(dtype)
        return rng.random(shape).astype(dtype)
    if dtype.kind in "ui":
        info = np.iinfo(dtype)
        if kind == "constant":
            arr = np.full(shape, draw(st.integers(int(info.min), int(info.max))), dtype)
        elif kind == "extreme":
            arr = rng.choice(np.array([info.min, info.max], dtype), size=shape)
        elif kind == "range":
            top = draw(st.sampled_from([1, 255, 1023, 4095, 65535]))
            arr = rng.integers(0, min(top, int(info.max)) + 1, size=shape).astype(dtype)
        else:
            arr = rng.integers(int(info.min), int(info.max), size=shape, endpoint=True,
                               dtype=np.int64 if dtype != np.uint64 else np.uint64).astype(dtype)
    elif dtype.kind == "b":
        arr = rng.random(shape) < 0.5 if kind != "constant" else np.ones(shape, bool)
    else:
        if kind == "constant":
            arr = np.full(shape, draw(FLOATS))
        elif kind == "extreme":
            arr = rng.choice(np.array([-1e30, 0.0, 1.0, 1e30]), size=shape)
        elif kind == "nonfinite":
            arr = rng.random(shape)
            if n:
                flat = arr.reshape(-1)
                flat[rng.integers(0, n, size=max(1, n // 7))] = draw(
                    st.sampled_from([np.nan, np.inf, -np.inf]))
        elif kind == "range":
            arr = rng.uniform(-0.5, 1.5, size=shape)
        else:
            arr = rng.random(shape)
        with np.errstate(over="ignore", invalid="ignore"):
            arr = np.asarray(arr).astype(dtype)
    return arr


GOOD_IMAGES = images(shapes=st.one_of(st.tuples(st.integers(1, 40), st.integers(1, 40)),
                                      st.tuples(st.integers(1, 24), st.integers(1, 24),
                                                st.just(3))),
                     dtypes=st.sampled_from([np.uint8, np.uint16, np.float32, np.float64]),
                     valid=True)


@st.composite
def mostly(draw, valid, wild, *, wild_one_in: int = 5):
    """``valid`` four times in five, ``wild`` otherwise (so both paths are exercised)."""
    return draw(wild) if draw(st.integers(1, wild_one_in)) == 1 else draw(valid)


ANY_IMAGE = mostly(GOOD_IMAGES, images())
#: valid settings most of the time: exposure 1 us .. 0.1 s; gain 0 .. 48 dB, sometimes huge
EXPOSURE = mostly(st.floats(1.0, 1e5), SETTING)
GAIN_DB = mostly(st.floats(0.0, 48.0), GAIN)
BITS_FOR = mostly(st.just(None), BITS)


# -- the contract --------------------------------------------------------------------------
def assert_finite(value, where: str = "result") -> None:
    """Every number in ``value`` (floats, arrays, dicts, tuples, dataclasses) is finite."""
    if value is None or isinstance(value, (str, bool, np.bool_)):
        return
    if isinstance(value, (int, np.integer)):
        return
    if isinstance(value, (float, np.floating)):
        assert math.isfinite(value), f"{where} is {value}"
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), f"{where} has non-finite values"
        return
    if isinstance(value, dict):
        for k, v in value.items():
            assert_finite(v, f"{where}[{k!r}]")
        return
    if isinstance(value, (tuple, list)):
        for i, v in enumerate(value):
            assert_finite(v, f"{where}[{i}]")
        return
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            assert_finite(getattr(value, f.name), f"{where}.{f.name}")
        return
    # other objects (a Seed, a ResponseCurve): their outputs are checked where used


#: function name -> [finite results, ValueErrors] over the whole module (COUNTS_ENV)
COUNTS: dict = {}
COUNTS_ENV = "GCAC_PROPERTY_COUNTS"


def outcome(fn, *args, **kwargs):
    """``fn(...)``: None if it raised ValueError, else the result, checked finite. Any other
    exception propagates (and fails the test)."""
    name = getattr(fn, "__qualname__", getattr(fn, "__name__", "result"))
    tally = COUNTS.setdefault(name, [0, 0])
    with np.errstate(all="ignore"):
        try:
            out = fn(*args, **kwargs)
        except ValueError as exc:
            assert str(exc), "a ValueError must say what is wrong"
            tally[1] += 1
            return None
    assert_finite(out, name)
    tally[0] += 1
    return out


@pytest.fixture(scope="module", autouse=True)
def _write_counts():
    """With $GCAC_PROPERTY_COUNTS set, write the per-function tallies there (JSON) at the
    end of the module (bench/soak.py --properties does this for bench/results/soak.md)."""
    yield
    path = os.environ.get(COUNTS_ENV)
    if path:
        with open(path, "w") as fh:
            total = sum(EXAMPLES.values()) + EXAMPLES["controller"] * len(gcac.control.names())
            json.dump({"examples": EXAMPLES, "examples_total": total, "calls": COUNTS}, fh,
                      indent=1, sort_keys=True)


# -- metrics -------------------------------------------------------------------------------
@prop("metric")
@given(image=ANY_IMAGE, bits=BITS_FOR, name=st.sampled_from(metrics.names()),
       snr_db=mostly(st.one_of(st.none(), st.floats(-20, 60)), FLOATS))
def test_registry_metrics(image, bits, name, snr_db):
    kwargs = {"bits": bits}
    if name == "newg":
        out = outcome(metrics.get(name), image, snr_db, **kwargs)
    else:
        out = outcome(metrics.get(name), image, **kwargs)
    neg = outcome(metrics.objective(name), image, **kwargs) if name != "newg" else None
    if out is not None and neg is not None:
        assert neg == (out if metrics.higher_is_better(name) else -out)


@prop("details")
@given(image=ANY_IMAGE, bits=BITS_FOR, which=st.sampled_from(["newg_details", "ewg_details",
                                                          "zhang2017_details", "shim2014_map"]),
       max_side=st.sampled_from([None, 1, 8, 320, 320, 0, -1]), snr_db=st.floats(-20, 60))
def test_metric_details(image, bits, which, max_side, snr_db):
    kwargs = {"snr_db": snr_db} if which == "newg_details" else {}
    outcome(getattr(metrics, which), image, bits=bits, max_side=max_side, **kwargs)


@prop("prepared")
@given(gray=images(shapes=st.tuples(st.integers(1, 40), st.integers(1, 40)),
                   dtypes=st.just(np.float32)),
       snr_db=st.floats(-1e6, 1e6), kappa=st.floats(1e-3, 1e3),
       with_mask=st.booleans(), which=st.sampled_from(["newg", "ewg"]))
def test_prepared_fast_paths(gray, snr_db, kappa, with_mask, which):
    """The fast paths do no validation by design (documented): their contract is a finite
    value for what they document, a 2-D float32 image in [0, 1] (any size, 1x1 and
    constants included), a finite SNR and kappa > 0."""
    gray = np.ascontiguousarray(np.clip(np.nan_to_num(gray, nan=0.5), 0, 1), np.float32)
    mask = (gray > 0.9) if with_mask else None
    if which == "newg":
        outcome(metrics.newg_prepared, gray, snr_db, kappa=kappa, saturated=mask)
    else:
        outcome(metrics.ewg_prepared, gray, saturated=mask)


# -- noise ---------------------------------------------------------------------------------
@prop("noise")
@given(image=ANY_IMAGE, bits=BITS_FOR, level=mostly(st.floats(0.01, 1), FLOATS))
def test_noise_estimates(image, bits, level):
    sigma = outcome(noise.estimate_noise, image, bits=bits)
    if sigma is not None:
        assert sigma >= 0
    outcome(noise.estimate_snr_db, image, bits=bits, level=level)


@prop("predict_snr")
@given(gain=st.one_of(GAIN_DB, hnp.arrays(np.float64, st.integers(0, 5), elements=GAIN_DB),
                     st.sampled_from([100.0, 300.0, 1e4])),
       snr=mostly(st.sampled_from(["iso", "photon"]), st.just("bogus")),
       level=mostly(st.floats(1e-6, 1), FLOATS), exposure=mostly(EXPOSURE, st.none()),
       seed_exposure=mostly(EXPOSURE, st.none()), seed_gain=mostly(GAIN_DB, st.none()),
       seed_level=mostly(st.floats(0, 1), st.one_of(st.none(), FLOATS)))
def test_predict_snr(gain, snr, level, exposure, seed_exposure, seed_gain, seed_level):
    outcome(noise.predict_snr_db, gain, snr=snr, level=level, exposure_us=exposure,
            seed_exposure_us=seed_exposure, seed_gain_db=seed_gain, seed_level=seed_level)


# -- synthesis -----------------------------------------------------------------------------
CURVES = st.sampled_from([ResponseCurve.linear(), ResponseCurve.gamma(2.2),
                          ResponseCurve.gamma(0.4)])


@prop("synthesis")
@given(image=ANY_IMAGE, bits=BITS_FOR, curve=CURVES, t0=EXPOSURE, g0=GAIN_DB, t=EXPOSURE,
       g=GAIN_DB, method=mostly(st.sampled_from(["lut", "kim2020", "linear"]), st.just("nope")))
def test_render(image, bits, curve, t0, g0, t, g, method):
    out = outcome(synthesis.render, image, t0, g0, t, g, curve, bits=bits, method=method,
                  return_mask=True)
    if out is not None:
        img, _ = out
        assert img.shape == image.shape[:2] and img.min() >= 0 and img.max() <= 1


@prop("seed_render")
@given(image=ANY_IMAGE, bits=BITS_FOR, curve=CURVES,
       max_side=st.sampled_from([None, 1, 16, 160, 160, 0]),
       renders=st.lists(st.tuples(EXPOSURE, GAIN_DB, EXPOSURE, GAIN_DB), min_size=1, max_size=4))
def test_prepare_seed_and_render(image, bits, curve, max_side, renders):
    seed = outcome(synthesis.prepare_seed, image, curve, bits=bits, max_side=max_side)
    if seed is None:
        return
    for t, g, t0, g0 in renders:
        out = outcome(seed.render, t, g, seed_exposure_us=t0, seed_gain_db=g0)
        if out is not None:
            img, _ = out
            assert img.dtype == np.float32 and img.shape == seed.shape
            assert img.min() >= 0 and img.max() <= 1


# -- response ------------------------------------------------------------------------------
@st.composite
def frame_pairs(draw):
    """Two frames of one random scene, the second ``k`` times the exposure of the first
    (a power-law response, 8-bit), or (one in five) two wild images."""
    if draw(st.integers(1, 5)) == 1:
        return (draw(images()), draw(images()), draw(SETTING), draw(SETTING), draw(GAIN_DB),
                draw(GAIN_DB))
    shape = draw(st.tuples(st.integers(1, 40), st.integers(1, 40)))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    lin = rng.random(shape) * draw(st.floats(0.0, 1.0))
    k = draw(st.floats(0.05, 20.0))
    gamma = draw(st.floats(0.3, 3.0))
    t = draw(st.floats(10.0, 5e4))
    g = draw(st.floats(0.0, 24.0))
    a = np.rint(np.clip(lin, 0, 1) ** (1 / gamma) * 255).astype(np.uint8)
    b = np.rint(np.clip(lin * k, 0, 1) ** (1 / gamma) * 255).astype(np.uint8)
    return a, b, t, t * k, g, g


@prop("fit_online")
@given(pair=frame_pairs(), bits=mostly(st.just(8), st.sampled_from([10, 12, 16, 0])),
       model=mostly(st.sampled_from(["gamma", "gamma_black"]), st.sampled_from(["emor", "what"])))
def test_fit_online(pair, bits, model):
    a, b, ta, tb, ga, gb = pair
    curve = outcome(fit_online, a, ta, b, tb, gain_a_db=ga, gain_b_db=gb, bits=bits, model=model)
    if curve is not None:
        x = np.linspace(0, 1, 11)
        assert_finite(curve.f(x))
        assert np.all(np.diff(curve.f(x)) >= 0)


@st.composite
def curve_samples(draw):
    """Monotonic samples in [0, 1] (valid, four in five) or arbitrary float arrays."""
    if draw(st.integers(1, 5)) == 1:
        return (draw(hnp.arrays(np.float64, st.integers(0, 12), elements=FLOATS)),
                draw(hnp.arrays(np.float64, st.integers(0, 12), elements=FLOATS)))
    n = draw(st.integers(2, 40))
    x = np.unique(np.concatenate([[0.0, 1.0], draw(hnp.arrays(np.float64, n - 2,
                                                               elements=st.floats(0, 1)))]))
    steps = draw(hnp.arrays(np.float64, x.size, elements=st.floats(0, 1)))
    y = np.cumsum(steps)
    y = y / y[-1] if y[-1] > 0 else x.copy()
    return x, y


@prop("curve")
@given(samples=curve_samples(),
       probe=hnp.arrays(np.float64, st.integers(0, 6), elements=mostly(st.floats(0, 1), FLOATS)),
       bits=mostly(st.sampled_from([8, 10, 12, 16]), st.sampled_from([1, 0, 40, -1])))
def test_response_curve(samples, probe, bits):
    curve = outcome(ResponseCurve, *samples)
    if curve is None:
        return
    for fn in (curve.f, curve.inverse, curve.g):
        outcome(fn, probe)
    outcome(curve.lut, bits)


# -- settings ------------------------------------------------------------------------------
@st.composite
def bounds_params(draw):
    """(exposure min, max, gain min, max, exposure step, gain step): ordered ranges with
    small steps (four in five) or arbitrary numbers."""
    if draw(st.integers(1, 5)) == 1:
        return draw(st.tuples(SETTING, SETTING, GAIN, GAIN, st.one_of(st.just(0.0), SETTING),
                              st.one_of(st.just(0.0), GAIN)))
    e = sorted(draw(st.tuples(st.floats(1.0, 1e6), st.floats(1.0, 1e6))))
    g = sorted(draw(st.tuples(st.floats(-10.0, 48.0), st.floats(-10.0, 48.0))))
    return (e[0], e[1], g[0], g[1], draw(st.sampled_from([0.0, 1.0, 10.0, 0.5])),
            draw(st.sampled_from([0.0, 0.1, 1.0])))


@prop("bounds")
@given(params=bounds_params(), cmds=st.lists(st.tuples(EXPOSURE, GAIN_DB), min_size=1, max_size=5))
def test_bounds_clip(params, cmds):
    b = outcome(Bounds, *params)
    for exp, gain in cmds:
        cmd = Command(exp, gain)  # a plain value: may hold NaN; clip() must not pass it on
        if b is None:
            continue
        clipped = outcome(b.clip, cmd)
        if clipped is not None:
            assert b.contains(clipped), (b, cmd, clipped)
        unit = outcome(b.to_unit, exp, gain)
        if unit is not None and clipped is not None:
            outcome(b.from_unit, *unit)


_CONTROLLERS: dict = {}


def _controller(name: str):
    """One controller per name for the whole module ("GT-online": GT fitting its response)."""
    if name not in _CONTROLLERS:
        if name == "GT-online":
            _CONTROLLERS[name] = gcac.control.get("GT", settle_frames=0)
        else:
            opts = {"curve": ResponseCurve.linear()} if name in ("GT", "T", "zhang2017") else {}
            _CONTROLLERS[name] = gcac.control.get(name, settle_frames=0, **opts)
    return _CONTROLLERS[name]


@pytest.mark.parametrize("name", gcac.control.names() + ["GT-online"])
@prop("controller")
@given(frames=st.lists(st.tuples(ANY_IMAGE, EXPOSURE, GAIN_DB,
                                 mostly(st.just(8), st.sampled_from([10, 12, 16, 0])),
                                 st.integers(-5, 2 ** 62)), min_size=1, max_size=4))
def test_controller_step_always_commands_in_bounds(name, frames):
    ctl = _controller(name)
    ctl.reset()
    for image, exp, gain, bits, stamp in frames:
        frame = Frame(image=image, exposure_us=exp, gain_db=gain, stamp_ns=stamp, bits=bits)
        with np.errstate(all="ignore"):
            cmd = ctl.step(frame)  # never raises: bad frames are held
        COUNTS.setdefault(f"{name}.step", [0, 0])[0] += 1
        assert math.isfinite(cmd.exposure_us) and math.isfinite(cmd.gain_db)
        assert ctl.last_record is not None
        assert ctl.bounds.contains(cmd), (name, cmd, ctl.last_record.note)
        # the base class catches every exception and holds, so the command above cannot
        # show a decision that raised: the record does (a bad frame is held, not failed)
        assert not ctl.last_record.failed, (name, ctl.last_record.note)


# -- tracking, buffers, config -------------------------------------------------------------
@prop("track_pair")
@given(prev=ANY_IMAGE, curr=ANY_IMAGE, same=st.booleans(),
       h=st.one_of(st.none(), hnp.arrays(np.float64, (3, 3), elements=FLOATS),
                   st.just(np.eye(3)), hnp.arrays(np.float64, st.integers(0, 9))))
def test_track_pair(prev, curr, same, h):
    if same:
        curr = prev.copy()
    tally = COUNTS.setdefault("track_pair", [0, 0])
    with np.errstate(all="ignore"):
        try:
            res = track_pair(prev, curr, true_h=h)
            tally[0] += 1
        except ValueError as exc:
            assert str(exc)
            tally[1] += 1
            res = None
    if res is not None:
        # the errors are NaN by design where not measured (no truth, no K, the other model)
        errors = ("motion_error_px", "support_error_px", "rotation_error_px", "sampson_px")
        assert_finite(dataclasses.replace(res, **dict.fromkeys(errors, 0.0)), "track_pair")
        assert res.n_keypoints >= 0 and res.n_inliers <= max(res.n_matches, 0)
        assert res.homography is None or np.all(np.isfinite(res.homography))
        for e in errors:
            assert math.isnan(getattr(res, e)) or getattr(res, e) >= 0, e


@st.composite
def buffers(draw):
    """(data, height, width, encoding, step): consistent (four in five) or arbitrary."""
    encoding = draw(mostly(st.sampled_from(sorted(ENCODINGS)),
                           st.sampled_from(["MONO8", "yuv422", "", "32FC1"])))
    if draw(st.integers(1, 5)) == 1:
        data = draw(st.one_of(st.binary(max_size=600), hnp.arrays(np.uint8, st.integers(0, 600)),
                              st.lists(st.integers(-3, 300), max_size=50)))
        return (data, draw(st.integers(-2, 12)), draw(st.integers(-2, 12)), encoding,
                draw(st.integers(-2, 100)))
    nbytes, channels, _ = ENCODINGS.get(encoding.lower(), (1, 1, None))
    h, w = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    step = w * nbytes * channels + draw(st.sampled_from([0, 0, 1, 3]))
    data = draw(st.binary(min_size=step * h, max_size=step * h))
    return data, h, w, encoding, step


@prop("buffer")
@given(buf=buffers(), bigendian=st.booleans(),
       bayer=mostly(st.sampled_from(["bgr", "gray", "raw"]), st.just("rgb")))
def test_image_from_buffer(buf, bigendian, bayer):
    data, height, width, encoding, step = buf
    img = outcome(image_from_buffer, data, height, width, encoding, step, bigendian, bayer=bayer)
    if img is not None:
        assert img.shape[:2] == (height, width)
        assert img.dtype in (np.uint8, np.uint16)


_WILD_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10, 10 ** 6), FLOATS,
                        st.text(max_size=12), st.lists(st.integers(), max_size=2),
                        st.dictionaries(st.text(), st.integers(), max_size=2))
_GOOD_VALUES = {
    "camera": st.sampled_from(["sim", "opencv:0"]), "exposure_time": EXPOSURE,
    "gain": GAIN_DB, "exposure_auto": st.sampled_from(["Off", "Once", "Continuous", True]),
    "gain_auto": st.sampled_from(["Off", False]), "exposure_time_min": st.floats(1, 5000),
    "exposure_time_max": st.floats(5000, 1e5), "gain_min": st.floats(0, 6),
    "gain_max": st.floats(6, 48), "controller": st.sampled_from(gcac.control.names()),
    "metric": st.sampled_from(["newg", "ewg"]), "kappa": st.floats(0.1, 50),
    "max_side": st.integers(8, 640), "synth_max_side": st.integers(8, 320),
    "n_max": st.integers(1, 30), "var_tol": st.floats(1e-4, 1), "settle_frames": st.integers(0, 5),
    "max_step_stops": st.floats(0, 4), "max_step_db": st.floats(0, 12)}


@st.composite
def config_dicts(draw):
    """Config dicts: valid values for known keys, with one wild value or key one in five."""
    keys = draw(st.lists(st.sampled_from(Config.names()), unique=True, max_size=8))
    values = {k: draw(_GOOD_VALUES[k]) for k in keys}
    if draw(st.integers(1, 5)) == 1:
        values[draw(mostly(st.sampled_from(Config.names()), st.text(max_size=8)))] = \
            draw(_WILD_VALUES)
    if draw(st.integers(1, 30)) == 1:
        return draw(st.lists(st.integers(), max_size=3))
    return values


@prop("config")
@given(values=config_dicts())
def test_config_from_dict(values):
    cfg = outcome(Config.from_dict, values)
    if cfg is not None:
        b = cfg.bounds()
        assert b.exposure_us_min <= b.exposure_us_max and b.gain_db_min <= b.gain_db_max
        outcome(cfg.controller_options)


def test_examples_are_set_explicitly():
    """Every property test above has its max_examples in EXAMPLES (the reported counts)."""
    assert sum(EXAMPLES.values()) >= 1000
    assert all(v > 0 for v in EXAMPLES.values())


@pytest.mark.parametrize("name", metrics.names())
def test_one_by_one_and_constant_images_are_finite(name):
    """The corner cases named in the issue, deterministic: 1x1, constant, all white/black."""
    fn = metrics.get(name)
    for img in (np.zeros((1, 1), np.uint8), np.full((7, 5), 255, np.uint8),
                np.full((16, 16), 0.5), np.zeros((3, 3, 3), np.float32)):
        try:
            value = fn(img)
        except ValueError as exc:  # e.g. NEWG cannot estimate an SNR from a 1x1 image
            assert img.size < 9 and "at least" in str(exc)
            continue
        assert math.isfinite(value)


def test_to_unit_of_a_denormal_box_is_a_value_error():
    """Found by test_bounds_clip: a gain range of 2e-311 dB made to_unit return inf."""
    b = Bounds(1.0, 2.0, 0.0, 2.225073858507e-311)
    with pytest.raises(ValueError, match="too narrow"):
        b.to_unit(1.0, 1.0)
    assert Bounds().to_unit(5000.0, 6.0) == pytest.approx((4000 / 19000, 0.5))


def test_response_curve_rejects_nan_input():
    """The example hypothesis found (in some orders of the full suite): f(NaN) was NaN."""
    curve = ResponseCurve.linear()
    for fn in (curve.f, curve.inverse, curve.g):
        with pytest.raises(ValueError, match="NaN"):
            fn(np.array([0.5, np.nan]))
    assert curve.f(np.inf) == 1.0 and curve.f(-np.inf) == 0.0


def test_exposure_ratio_out_of_range_is_a_value_error():
    """Found by hypothesis on a fresh install: a -1e6 dB seed gain overflowed."""
    from gcac.synthesis import exposure_ratio
    with pytest.raises(ValueError, match="out of range"):
        exposure_ratio(1.0, -1e6, 1.0, 0.0)
    assert exposure_ratio(1000.0, 0.0, 2000.0, 0.0) == pytest.approx(2.0)


def test_exposure_ratio_from_is_exposure_ratio_to_the_bit():
    """The decision's per-seed form: the same k for every candidate, the same errors."""
    from gcac.synthesis import exposure_ratio, exposure_ratio_from
    rng = np.random.default_rng(3)
    for t0, g0 in ((5000.0, 0.0), (1234.5, 7.25), (20.0, -3.0), (np.float32(800.0), 12),
                   (3333.3, np.float32(2.7))):
        ratio = exposure_ratio_from(t0, g0)
        for e, g in zip(rng.uniform(1.0, 1e5, 200), rng.uniform(-20.0, 40.0, 200)):
            assert ratio(float(e), float(g)) == exposure_ratio(t0, g0, float(e), float(g))
        assert ratio(np.int64(3000), np.float32(2.5)) == exposure_ratio(t0, g0, np.int64(3000),
                                                                         np.float32(2.5))
        for bad in ((0.0, 0.0), (-5.0, 0.0), (float("nan"), 0.0), (100.0, float("inf")),
                    ("100", 0.0), (1000.0, 1e7)):
            with pytest.raises(ValueError) as got:
                ratio(*bad)
            with pytest.raises(ValueError) as want:
                exposure_ratio(t0, g0, *bad)
            assert str(got.value) == str(want.value)
    with pytest.raises(ValueError, match="seed_exposure_us"):
        exposure_ratio_from(0.0, 0.0)
    with pytest.raises(ValueError, match="seed_gain_db"):
        exposure_ratio_from(100.0, float("nan"))
