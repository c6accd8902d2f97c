"""AravisCamera through the real libaravis (PyGObject) and its in-process fake camera.

Skips when the Aravis typelib or PyGObject is missing (``.ci/run`` installs both and sets
``GCAC_REQUIRE_ARAVIS=1``, which turns that skip into a failure).
"""
from __future__ import annotations

import os
import sys
import time
import warnings

import numpy as np
import pytest

from _camera_checks import assert_close_releases, assert_times_out, run_cli

from gcac.cameras import (CameraError, GainCalibration, SettingIgnoredWarning,
                          UncalibratedGainWarning, open_camera)
from gcac.types import Command


def _aravis_missing() -> str:
    try:
        import gi
        gi.require_version("Aravis", "0.8")
        from gi.repository import Aravis  # noqa: F401
    except (ImportError, ValueError) as exc:
        return str(exc)
    return ""


_MISSING = _aravis_missing()
if _MISSING and os.environ.get("GCAC_REQUIRE_ARAVIS") == "1":
    raise ImportError(f"GCAC_REQUIRE_ARAVIS=1 but Aravis does not import: {_MISSING}")
pytestmark = pytest.mark.skipif(bool(_MISSING), reason=f"Aravis / PyGObject missing: {_MISSING}")

#: the fake's GainRaw has no unit; tests call one step 1 dB (stated, not measured)
CAL = GainCalibration.linear(0, 10, 1.0, source="aravis fake camera: unitless steps")


def fake(**kwargs):
    return open_camera("aravis:fake", gain_calibration=CAL, **kwargs)


def test_fake_camera_range_auto_off_and_no_chunks():
    with fake() as cam:
        assert cam.name == "aravis:Fake_1"
        b = cam.bounds
        assert (b.exposure_us_min, b.exposure_us_max) == (10.0, 10_000_000.0)
        assert (b.gain_db_min, b.gain_db_max, b.gain_db_step) == (0.0, 10.0, 1.0)
        nodes = cam.settings.nodes
        assert cam.settings.exposure_node == "ExposureTimeAbs"
        assert cam.settings.gain_node == "GainRaw"
        assert nodes.get(nodes.node("GainAuto")) == "Off"
        assert cam.chunks == set() and cam.grab().meta["settings"] == "tracked"


def test_gain_raw_without_calibration_warns():
    with pytest.warns(UncalibratedGainWarning, match="GainRaw"):
        open_camera("aravis:fake").close()


def test_set_reads_back_clips_and_snaps():
    with fake() as cam:
        assert cam.set(Command(40_000.0, 3.4)) == Command(40_000.0, 3.0)
        assert cam.settings.read() == Command(40_000.0, 3.0)
        assert cam.set(Command(5.0, -1.0)) == Command(10.0, 0.0)
        assert cam.set(Command(2e7, 20.0)) == Command(10_000_000.0, 10.0)


@pytest.mark.parametrize("fmt, dtype, bits", [("Mono8", np.uint8, 8), ("Mono16", np.uint16, 16)])
def test_grab_mono8_and_mono16(fmt, dtype, bits):
    with fake(pixel_format=fmt) as cam:
        frame = cam.grab()
        assert frame.image.shape == (512, 512) and frame.image.dtype == dtype
        assert frame.bits == bits and frame.meta["pixel_format"] == fmt
        assert len(np.unique(frame.image)) > 50


def test_brightness_follows_the_commanded_exposure_and_gain():
    with fake(latency_frames=0, initial=Command(10_000.0, 0.0)) as cam:
        means = {}
        for cmd in (Command(1_000.0, 0.0), Command(10_000.0, 0.0), Command(10_000.0, 4.0)):
            time.sleep(0.2)  # frames of the old settings queue up (25 fps); grab skips them
            cam.set(cmd)
            frame = cam.grab()
            assert (frame.exposure_us, frame.gain_db) == (cmd.exposure_us, cmd.gain_db)
            means[cmd] = float(frame.image.mean())
        a, b, c = means.values()
        assert a < 0.5 * b and c > 1.5 * b


def test_grab_times_out_when_the_device_sends_nothing():
    with fake(timeout_s=0.3) as cam:
        nodes = cam.settings.nodes
        cam.grab()
        nodes.put(nodes.node("AcquisitionFrameRate"), 0.1)  # one frame per 10 s
        assert_times_out(cam, 0.3)


def test_close_then_reopen_and_unknown_device():
    assert_close_releases(fake)
    with pytest.raises(CameraError, match="no Aravis device 'Nope-1'; found: .*Fake_1"):
        open_camera("aravis:Nope-1", gain_calibration=CAL)


def test_missing_aravis_gives_the_install_commands(monkeypatch):
    monkeypatch.setitem(sys.modules, "gi", None)
    with pytest.raises(CameraError, match="apt-get install gir1.2-aravis-0.8"):
        open_camera("aravis:fake")


@pytest.mark.parametrize("controller", ["GT", "AE"])
def test_gcac_run_on_the_fake_camera_end_to_end(tmp_path, capsys, controller):
    # the fake camera's exposure register truncates (7500 reads back 7499): reported once
    # (SettingIgnoredWarning), the run goes on with the read-back values
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SettingIgnoredWarning)
        with pytest.warns(UncalibratedGainWarning):
            rows = run_cli(capsys, tmp_path / controller, "aravis:fake", controller)
    assert len({r["exposure_us"] for r in rows}) > 1
