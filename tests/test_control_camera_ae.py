"""camera-AE: a machine-vision camera's own auto exposure (target grey, exposure before
gain, damping, latency, metering ROI), checked on an ideal camera whose answer is known and
on the simulated camera."""
import math

import numpy as np
import pytest

from gcac import control
from gcac.cameras.simulated import SimulatedCamera
from gcac.control.camera_ae import CameraAEController
from gcac.evaluate.loop import run_loop
from gcac.types import Bounds, Command, Frame, exposure_amount_us

BOX = Bounds(100.0, 20_000.0, 0.0, 12.0)


class IdealCamera:
    """Mean grey = ``light * amount / 10,000 us`` (clipped to 1), settings in force from the
    next frame on (no latency); ``image(light, amount)`` may make a picture of it."""

    def __init__(self, light=1.0, *, start=Command(1000.0, 0.0), image=None, bounds=BOX):
        self.light, self.current, self.bounds, self.i = light, start, bounds, 0
        self._image = image or (lambda level: np.full((24, 32), level, np.float32))

    def set(self, command):
        self.current = self.bounds.clip(command)
        return self.current

    def grab(self):
        amount = exposure_amount_us(self.current.exposure_us, self.current.gain_db)
        level = min(1.0, (self.light(self.i) if callable(self.light) else self.light)
                    * amount / 10_000.0)
        frame = Frame(np.clip(self._image(level), 0, 1).astype(np.float32),
                      self.current.exposure_us, self.current.gain_db, stamp_ns=self.i)
        self.i += 1
        return frame

    def close(self):
        pass


def _run(ctl, cam, frames):
    return run_loop(cam, ctl, frames)


@pytest.mark.parametrize("target", [0.3, 0.6])
def test_converges_to_its_target_grey_on_a_static_scene(target):
    cam = SimulatedCamera("static", width=160, height=120, seed=3)
    ctl = control.get("camera-AE", target=target, bounds=Bounds(1000, 20000, 0, 12))
    trace = _run(ctl, cam, 80)
    tail = trace.column("mean_intensity")[-20:]
    assert abs(np.median(tail) - target) < 0.02, (target, tail)
    assert trace.out_of_bounds == 0 and trace.clipped == 0


def test_exposure_first_then_gain_when_the_light_falls():
    light = lambda i: 1.0 if i < 10 else 0.05  # noqa: E731 - a 4.3-stop drop at frame 10
    ctl = control.get("camera-AE", bounds=BOX, exposure_upper_limit_us=8000.0,
                      settle_frames=0, delay_frames=0)
    trace = _run(ctl, IdealCamera(light, start=Command(3000.0, 0.0)), 60)
    exp, gain = trace.column("exposure_us"), trace.column("gain_db")
    assert gain.max() > 3.0                         # it needed gain in the end
    assert np.all(exp[gain > 1e-9] == pytest.approx(8000.0))   # only at the upper limit
    assert exp.max() == pytest.approx(8000.0)       # never beyond AutoExposureTimeUpperLimit
    # and the other profile spends gain first
    ctl = control.get("camera-AE", bounds=BOX, profile="MinimizeExposureTime",
                      settle_frames=0, delay_frames=0)
    trace = _run(ctl, IdealCamera(light, start=Command(100.0, 0.0)), 60)
    exp, gain = trace.column("exposure_us"), trace.column("gain_db")
    assert np.all(gain[exp > 100.0 + 1e-6] == pytest.approx(12.0))


def test_rising_light_lowers_gain_before_exposure():
    light = lambda i: 0.02 if i < 20 else 0.5  # noqa: E731
    ctl = control.get("camera-AE", bounds=BOX, settle_frames=0, delay_frames=0)
    trace = _run(ctl, IdealCamera(light, start=Command(20_000.0, 12.0)), 60)
    exp, gain = trace.column("exposure_us"), trace.column("gain_db")
    assert gain[19] > 5.0 and exp[19] == pytest.approx(20_000.0)
    assert np.all(exp[gain > 1e-9] == pytest.approx(20_000.0))  # gain goes before exposure
    assert gain[-1] == pytest.approx(0.0) and exp[-1] < 20_000.0


@pytest.mark.parametrize("step_fraction", [0.6836, 0.3, 1.0])
def test_each_cycle_closes_the_documented_fraction_of_the_error(step_fraction):
    """On the ideal camera the error in stops shrinks by (1 - step_fraction) per cycle."""
    ctl = control.get("camera-AE", bounds=BOX, step_fraction=step_fraction,
                      settle_frames=0, delay_frames=0)
    trace = _run(ctl, IdealCamera(1.0, start=Command(150.0, 0.0)), 6)
    err = np.log2(trace.column("mean_intensity") / 0.3)
    expected = err[0] * (1.0 - step_fraction) ** np.arange(6)
    np.testing.assert_allclose(err, expected, atol=1e-4)


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_a_light_change_reaches_the_commands_delay_frames_later(delay):
    light = lambda i: 1.0 if i < 30 else 0.25  # noqa: E731
    ctl = control.get("camera-AE", bounds=BOX, settle_frames=0, delay_frames=delay)
    trace = _run(ctl, IdealCamera(light, start=Command(3000.0, 0.0)), 45)
    cmd = trace.column("command_exposure_us")
    assert np.allclose(cmd[25:30 + delay], cmd[25])       # settled, and blind to frame 30 ...
    assert cmd[30 + delay] > 1.5 * cmd[25]                # ... until delay frames later


def test_the_first_images_are_not_affected_and_cycles_skip_every_other_image():
    ctl = control.get("camera-AE", bounds=BOX, delay_frames=2)   # settle_frames=1 default
    trace = _run(ctl, IdealCamera(1.0, start=Command(500.0, 0.0)), 12)
    decided = trace.column("decided").astype(bool)
    assert not decided[:2].any() and decided[2]
    assert list(decided[2:]) == [True, False] * 5
    assert trace.rows[0].note.startswith("auto function starting")


def _halves(level):
    img = np.full((24, 32), level, np.float32)
    img[:, 16:] *= 0.5       # the right half is a stop darker
    return img


def test_roi_meters_only_its_region():
    cmds = {}
    for side, roi in (("left", (0, 0, 16, 24)), ("right", (16, 0, 16, 24)), ("all", None)):
        ctl = control.get("camera-AE", bounds=BOX, settle_frames=0, delay_frames=0, roi_px=roi)
        trace = _run(ctl, IdealCamera(1.0, start=Command(500.0, 0.0), image=_halves), 30)
        cmds[side] = exposure_amount_us(trace.rows[-1].exposure_us, trace.rows[-1].gain_db)
        if roi is not None:
            assert trace.rows[-1].mean_intensity == pytest.approx(
                0.3 * (0.75 if side == "left" else 1.5), rel=1e-3)
    assert cmds["right"] / cmds["left"] == pytest.approx(2.0, rel=1e-3)
    assert cmds["left"] < cmds["all"] < cmds["right"]


def test_an_roi_outside_the_image_holds_the_settings():
    ctl = control.get("camera-AE", bounds=BOX, settle_frames=0, delay_frames=0,
                      roi_px=(100, 100, 10, 10))
    trace = _run(ctl, IdealCamera(1.0, start=Command(500.0, 0.0)), 5)
    assert np.all(trace.column("exposure_us") == 500.0)
    assert trace.rows[-1].note == "metering ROI outside the image: holding"
    # partly outside: the part inside is metered
    ctl = control.get("camera-AE", bounds=BOX, settle_frames=0, delay_frames=0,
                      roi_px=(28, 20, 100, 100))
    ctl.step(Frame(np.full((24, 32), 0.075, np.float32), 500.0, 0.0))
    assert not ctl.last_record.note and ctl.last_record.command.exposure_us > 1000.0


@pytest.mark.parametrize("options, name", [
    ({"target": 0}, "target"), ({"target": 1.0}, "target"), ({"target": float("nan")}, "target"),
    ({"step_fraction": 0}, "step_fraction"), ({"step_fraction": 1.5}, "step_fraction"),
    ({"delay_frames": -1}, "delay_frames"), ({"delay_frames": 1.5}, "delay_frames"),
    ({"profile": "MinimizeNoise"}, "profile"), ({"profile": None}, "profile"),
    ({"exposure_upper_limit_us": 0}, "exposure_upper_limit_us"),
    ({"exposure_lower_limit_us": float("inf")}, "exposure_lower_limit_us"),
    ({"exposure_lower_limit_us": 5000.0, "exposure_upper_limit_us": 4000.0},
     "exposure_lower_limit_us"),
    ({"exposure_upper_limit_us": 50.0}, "exposure_upper_limit_us"),   # below the box
    ({"gain_upper_limit_db": float("nan")}, "gain_upper_limit_db"),
    ({"gain_lower_limit_db": 6.0, "gain_upper_limit_db": 3.0}, "gain_lower_limit_db"),
    ({"roi_px": (0, 0, 10)}, "roi_px"), ({"roi_px": (0, 0, 0, 10)}, "roi_px"),
    ({"roi_px": (-1, 0, 10, 10)}, "roi_px"), ({"roi_px": (0.5, 0, 10, 10)}, "roi_px"),
    ({"roi_px": "centre"}, "roi_px"),
])
def test_bad_options_are_value_errors_naming_them(options, name):
    with pytest.raises(ValueError, match=name):
        control.get("camera-AE", bounds=BOX, **options)


@pytest.mark.parametrize("profile", ["MinimizeGain", "MinimizeExposureTime"])
def test_commands_never_leave_the_bounds(profile):
    """Limits beyond the box, black and white frames, wild frame settings: always inside."""
    box = Bounds(1000.0, 8000.0, 0.0, 6.0, exposure_us_step=10.0, gain_db_step=0.1)
    ctl = CameraAEController(bounds=box, profile=profile, exposure_lower_limit_us=10.0,
                             exposure_upper_limit_us=1e9, gain_upper_limit_db=48.0,
                             settle_frames=0, delay_frames=0)
    rng = np.random.default_rng(0)
    for i in range(200):
        level = rng.choice([0.0, 1.0, rng.uniform()])
        frame = Frame(np.full((8, 8), level, np.float32), float(10 ** rng.uniform(0, 7)),
                      float(rng.uniform(-20, 60)))
        cmd = ctl.step(frame)
        assert box.contains(cmd), (i, cmd)
        assert math.isfinite(cmd.exposure_us) and math.isfinite(cmd.gain_db)
        assert not ctl.last_record.failed


def test_presets_take_the_vendors_values():
    flir = control.get("camera-AE", preset="flir", bounds=Bounds(10, 100_000, 0, 24))
    assert flir.step_fraction == 0.5
    assert flir.exposure_limits_us == (100.0, 15_000.0) and flir.gain_limits_db == (0.0, 18.0)
    basler = control.get("camera-AE", preset="basler")
    assert basler.step_fraction == 0.6836 and basler.target == 0.3
    assert basler.profile == "MinimizeGain" and basler.settle_frames == 1
