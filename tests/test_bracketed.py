"""BracketedCamera on the real BorealHDR and memorial data (skipped when absent)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from gcac.cameras.base import Camera, CameraDisconnected
from gcac.cameras.bracketed import Bracket, BracketedCamera
from gcac.response.curve import ResponseCurve
from gcac.synthesis import SATURATION
from gcac.types import Command


@pytest.fixture(scope="module")
def boreal():
    return BracketedCamera.from_borealhdr(data_path("borealhdr"), latency_frames=0)


def test_borealhdr_loads_as_time_steps(boreal):
    assert isinstance(boreal, Camera)
    assert len(boreal.steps) == 10
    assert all([b.exposure_us for b in s] == [1000, 2000, 4000, 8000, 16000, 32000]
               for s in boreal.steps)
    assert boreal.bounds.exposure_us_min == 1000 and boreal.bounds.exposure_us_max == 32000


def test_exact_bracket_is_the_real_image(boreal):
    boreal.set(Command(8000.0, 0.0))
    f = boreal.grab()
    src = boreal.steps[f.meta["step"]]
    real = next(b for b in src if b.exposure_us == 8000.0)
    assert np.array_equal(f.image, real.image) and f.bits == 12 and f.exposure_us == 8000.0


def test_renders_a_real_bracket_from_its_neighbour(boreal):
    # Each bracket rendered from the next-shorter one of its cycle (~45 ms earlier,
    # the camera moves): compare with naive linear scaling of the same source.
    lut_err, lin_err = [], []
    for i in range(2):
        step = boreal.steps[i]
        for short, long_ in zip(step, step[1:]):
            others = tuple(b.exposure_us for b in step if b is not short)
            img, unknown, src = boreal.render(i, long_.exposure_us, exclude=others)
            assert src is short and unknown is None
            real = long_.image.astype(float)
            ok = real < SATURATION * 4095
            lut_err.append(np.abs(img.astype(float) - real)[ok].mean())
            lin = np.minimum(short.image.astype(float) * long_.exposure_us / short.exposure_us,
                             4095)
            lin_err.append(np.abs(lin - real)[ok].mean())
    # measured: lut 19-42 DN over these 10 pairs (bench/camera.py: all 50 pairs)
    assert np.mean(lut_err) < 60
    assert np.mean(lut_err) < 0.5 * np.mean(lin_err)


def test_choice_and_saturation_rule(boreal):
    step = boreal.steps[0]
    # 12 ms: nearest in log is 16 ms (k = 0.75) or 8 ms (k = 1.5); 16 ms has no
    # saturated pixels, so the nearest (16 ms) is used
    assert boreal.choose(0, 12_000.0).exposure_us == 16_000.0
    # make a toy set where the longer bracket is saturated: the shorter one wins
    short = Bracket(1000.0, np.full((20, 20), 1000, np.uint16), bits=12)
    long_ = Bracket(2000.0, np.full((20, 20), 4095, np.uint16), bits=12)
    cam = BracketedCamera([[short, long_]], response=ResponseCurve.linear(), bits=12)
    assert cam.choose(0, 1900.0) is short
    img, unknown, src = cam.render(0, 1500.0, exclude=(1000.0,))
    # unknown (saturated in the longer source): a flat plateau at the darkened
    # saturation level, the lower bound of what the camera would show (SPEC 2)
    assert src is long_ and unknown.all() and np.ptp(img) == 0 and 2000 < int(img.max()) < 4095
    img, unknown, src = cam.render(0, 1500.0)
    assert src is short and unknown is None and int(img[0, 0]) == 1500
    del step


def test_latency_loop_and_end(boreal):
    cam = BracketedCamera(boreal.steps[:2], response=boreal.response, bits=12, latency_frames=1,
                          loop=False, initial=Command(2000.0, 0.0))
    f0 = cam.grab()
    cam.set(Command(4000.0, 0.0))
    f1 = cam.grab()
    assert f0.exposure_us == f1.exposure_us == 2000.0
    with pytest.raises(CameraDisconnected):
        cam.grab()
    loop = BracketedCamera(boreal.steps[:2], response=boreal.response, bits=12)
    stamps = [loop.grab().stamp_ns for _ in range(5)]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))


def test_a_still_stack_replays_one_longest_exposure_a_frame():
    """A stack of one time step has no frame period: its frames are stamped one longest
    exposure apart (a camera starts no frame before the last one's exposure ended), so
    an image-motion rate read off them (GT's blur) is a shift over seconds, not over 1 ns."""
    stack = [[Bracket(1000.0, np.full((8, 8), 100, np.uint16), bits=12),
              Bracket(250_000.0, np.full((8, 8), 4000, np.uint16), bits=12)]]
    cam = BracketedCamera(stack, response=ResponseCurve.linear(), bits=12)
    stamps = [cam.grab().stamp_ns for _ in range(3)]
    assert np.diff(stamps).tolist() == [250_000_000, 250_000_000]


def test_digital_gain_doubles(boreal):
    # +6.02 dB at 2 ms is rendered like 4 ms: from the real 4-ms bracket ...
    b, _, src = boreal.render(0, 2000.0, 20 * np.log10(2))
    real = next(x for x in boreal.steps[0] if x.exposure_us == 4000.0)
    assert src is real and np.abs(b.astype(int) - real.image).max() <= 1
    # ... and, from the 2-ms bracket only, exactly like a doubled exposure
    only2 = (1000.0, 4000.0, 8000.0, 16000.0, 32000.0)
    g, _, _ = boreal.render(0, 2000.0, 20 * np.log10(2), exclude=only2)
    e, _, _ = boreal.render(0, 4000.0, exclude=only2)
    assert np.abs(g.astype(int) - e).max() <= 1


def test_memorial_stack_emulates():
    cam = BracketedCamera.from_memorial(data_path("memorial"), latency_frames=0)
    assert len(cam.steps) == 1 and len(cam.steps[0]) == 16
    assert cam.bounds.exposure_us_min == pytest.approx(1e6 / 1024)
    cam.set(Command(1e6 / 16 * 1.4, 0.0))
    f = cam.grab()
    assert f.image.dtype == np.uint8 and f.meta["source_exposure_us"] in (62_500.0, 125_000.0)
    lo = cam.render(0, 1e6 / 16)[0].astype(float)
    hi = cam.render(0, 1e6 / 8)[0].astype(float)
    assert f.image.mean() > lo.mean() and f.image.mean() < hi.mean()


def test_bad_folders(tmp_path):
    with pytest.raises(FileNotFoundError, match="frames.csv"):
        BracketedCamera.from_borealhdr(tmp_path)
    with pytest.raises(FileNotFoundError):
        BracketedCamera.from_memorial(tmp_path)
    with pytest.raises(ValueError, match="at least one"):
        BracketedCamera([], response=ResponseCurve.linear(), bits=8)


def test_open_by_name():
    data_path("borealhdr")
    cam = BracketedCamera.open("borealhdr")
    assert cam.name == "borealhdr" and len(cam.steps) == 10
    with pytest.raises(ValueError, match="open"):
        BracketedCamera("borealhdr", response=ResponseCurve.linear(), bits=12)
    with pytest.raises(ValueError, match="no bracketed data set"):
        BracketedCamera.open("/nonexistent")
