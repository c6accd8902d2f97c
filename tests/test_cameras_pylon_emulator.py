"""PylonCamera through the real pypylon SDK and pylon's camera emulator (PYLON_CAMEMU=1).

No fakes: the pylon runtime shipped in the pypylon wheel opens "Basler Emulation
(0815-0000)". With ``CI`` set a missing pypylon is a failure, not a skip (it is in the
test extra). The closed-loop tests use :class:`PylonEmulatorCamera`, which renders the
simulated scene into the emulator's image file before each grab.
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

if os.environ.get("CI") and importlib.util.find_spec("pypylon") is None:
    raise ImportError("CI: pypylon (in the test extra) must be installed")
# importorskip, not a plain import: it silences the DeprecationWarnings pypylon's SWIG
# modules emit at init, which as errors (filterwarnings) crash the interpreter
pytest.importorskip("pypylon.pylon", reason="pypylon (gcac[pylon] / gcac[test]) missing")

from _camera_checks import assert_close_releases, assert_times_out, run_cli

from gcac.cameras import SettingIgnoredWarning, open_camera
from gcac.cameras.pylon import PylonCamera
from gcac.cameras.pylon_emulator import PylonEmulatorCamera
from gcac.cameras.simulated import SimulatedCamera
from gcac.types import Bounds, Command


@pytest.fixture(autouse=True)
def emulator(monkeypatch):
    monkeypatch.setenv("PYLON_CAMEMU", "1")  # read by pylon at each enumeration


def test_opens_the_emulator_with_its_range_increments_and_no_chunks():
    with PylonCamera() as cam:
        assert cam.name == "pylon:0815-0000"
        b = cam.bounds
        assert (b.exposure_us_min, b.exposure_us_max) == (1.0, 10_000_000.0)
        assert b.exposure_us_step == pytest.approx(0.1)  # what the device advertises
        assert b.gain_db_min == 0.0 and b.gain_db_max == pytest.approx(48.0, abs=1e-6)
        assert b.gain_db_step == 0.0  # Gain has no increment
        # the emulator has ChunkModeActive but no chunks: left off, settings tracked
        nodes = cam.settings.nodes
        assert cam.chunks == set() and nodes.get(nodes.node("ChunkModeActive")) is False
        assert nodes.get(nodes.node("ExposureAuto")) == "Off"
        assert cam.grab().meta["settings"] == "tracked"


def test_set_reads_back_through_the_sdk_clips_to_limits():
    with PylonCamera(initial=Command(5000.0, 0.0)) as cam:
        assert cam.set(Command(8000.0, 6.0)) == Command(8000.0, pytest.approx(6.0, abs=1e-4))
        assert cam.settings.read().exposure_us == 8000.0
        high = cam.set(Command(5e7, 60.0))
        assert high.exposure_us == 10_000_000.0 and high.gain_db == pytest.approx(48.0, abs=1e-4)
        low = cam.set(Command(0.2, -5.0))
        assert low == Command(1.0, 0.0)
        # the device advertises a 0.1-us increment but holds whole microseconds
        with pytest.warns(SettingIgnoredWarning, match="1234.6 reads back 1235"):
            assert cam.set(Command(1234.56, 0.0)).exposure_us == 1235.0


@pytest.mark.parametrize("fmt, dtype, bits", [("Mono8", np.uint8, 8), ("Mono12", np.uint16, 12)])
def test_grab_test_pattern_in_mono8_and_mono12(fmt, dtype, bits):
    with PylonCamera(pixel_format=fmt) as cam:
        frame = cam.grab()
        assert frame.image.dtype == dtype and frame.bits == bits
        assert frame.meta["pixel_format"] == fmt
        assert frame.image.ndim == 2 and frame.image.shape[0] > 100
        assert 0 < int(frame.image.max()) <= 2 ** bits - 1
        assert len(np.unique(frame.image)) > 50  # a pattern, not a constant


def test_grab_times_out_when_the_device_sends_nothing():
    with PylonCamera(timeout_s=0.3) as cam:
        nodes = cam.settings.nodes
        nodes.put(nodes.node("AcquisitionFrameRateEnable"), True)
        nodes.put(nodes.node("AcquisitionFrameRate"), 0.1)  # one frame per 10 s
        assert_times_out(cam, 0.3)


def test_close_releases_the_device_for_the_next_open():
    assert_close_releases(PylonCamera)


@pytest.mark.parametrize("fmt, bits", [("Mono8", 8), ("Mono12", 12)])
def test_emulator_loop_serves_exactly_the_simulated_frames(fmt, bits):
    """Frames grabbed through the SDK equal a SimulatedCamera fed the same commands."""
    commands = [None, Command(2000.0, 0.0), None, None, Command(9000.0, 6.0), None, None]
    ref = SimulatedCamera("office", seed=3, output_bits=bits, width=160, height=120,
                          bounds=Bounds(1.0, 1e7, 0.0, 48.0, exposure_us_step=1.0),
                          initial=Command(5000.0, 0.0))
    with PylonEmulatorCamera("office", seed=3, pixel_format=fmt, width=160, height=120,
                             initial=Command(5000.0, 0.0)) as cam:
        means = []
        for cmd in commands:
            if cmd is not None:
                applied = cam.set(cmd)
                ref.set(applied)
            frame, want = cam.grab(), ref.grab()
            assert frame.image.dtype == want.image.dtype and frame.bits == bits
            np.testing.assert_array_equal(frame.image, want.image)
            # the tracked settings (no chunks) are the ones the frame was rendered with
            assert (frame.exposure_us, frame.gain_db) == (want.exposure_us, want.gain_db)
            assert frame.meta["rendered"] == Command(want.exposure_us, want.gain_db)
            assert frame.meta["emulated"] == "sim:office"
            means.append(float(frame.image.mean()))
    # one frame of latency: 2 ms shows from the 3rd frame, 9 ms + 6 dB from the 6th
    assert means[2] < 0.6 * means[0] and means[5] > 3 * means[2]


def test_open_camera_pylon_on_the_emulator_is_the_fed_loop():
    with open_camera("pylon", scene="corridor", seed=1, lux=None) as cam:
        assert isinstance(cam, PylonEmulatorCamera) and "emulator fed sim:corridor" in cam.name


@pytest.mark.parametrize("controller", ["GT", "AE"])
def test_gcac_run_on_the_emulator_end_to_end(tmp_path, capsys, controller):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rows = run_cli(capsys, tmp_path / controller, "pylon", controller)
    summary = json.loads((tmp_path / controller / "summary.json").read_text())
    assert summary["camera_name"] == "pylon:0815-0000 (emulator fed sim:corridor)"
    exposures = {float(r["exposure_us"]) for r in rows}
    assert len(exposures) > 2  # the controller moved the device, and the frames followed
    means = [float(r["mean_intensity"]) for r in rows]
    assert 0.2 < np.median(means[-20:]) < 0.8  # settled to a usable exposure


def test_pylon_imports_where_warnings_are_errors():
    """pypylon's SWIG init warns; as an error that is a segfault unless import_optional
    silences it (checked in a subprocess, which the crash would kill)."""
    code = ("from gcac.cameras._common import import_optional; "
            "import_optional('pypylon.pylon', extra='pylon', what='test'); print('imported')")
    proc = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True,
                          text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.returncode == 0 and "imported" in proc.stdout, proc.stderr[-500:]
