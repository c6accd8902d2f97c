"""GenICamCamera (harvesters) against a fake node map / image acquirer at the SDK boundary."""
from __future__ import annotations

import sys
import time
import warnings

import numpy as np
import pytest
from _fake_genapi import FakeDevice, FakeHarvester

from gcac.cameras import (CameraDisconnected, CameraError, CameraTimeout, GainCalibration,
                          SettingIgnoredWarning, UncalibratedGainWarning)
from gcac.cameras._genapi import decode_pixels
from gcac.cameras.genicam import GenICamCamera
from gcac.types import Bounds, Command


def open_fake(device=None, **kwargs):
    device = device or FakeDevice()
    harvester = FakeHarvester({"S1": device})
    return GenICamCamera("/fake/producer.cti", harvester=harvester, **kwargs), device, harvester


def test_auto_modes_switched_off_and_chunks_enabled():
    cam, dev, _ = open_fake()
    assert dev.nodes["ExposureAuto"].value == "Off"
    assert dev.nodes["GainAuto"].value == "Off"
    assert dev.nodes["ChunkModeActive"].value is True
    assert cam.chunks == {"ExposureTime", "Gain"}
    cam.close()


def test_bounds_are_the_device_range_and_increment():
    cam, _, _ = open_fake()
    b = cam.bounds
    assert (b.exposure_us_min, b.exposure_us_max, b.exposure_us_step) == (20.0, 1e6, 10.0)
    assert (b.gain_db_min, b.gain_db_max, b.gain_db_step) == (0.0, 24.0, 0.1)
    cam.close()


def test_user_bounds_are_moved_onto_the_device_grid():
    cam, _, _ = open_fake(bounds=Bounds(1005, 20_003, 0, 12))
    b = cam.bounds
    assert b.exposure_us_min == pytest.approx(1010) and b.exposure_us_max == pytest.approx(20_000)
    assert b.gain_db_max == pytest.approx(12.0)
    cam.close()


def test_set_clips_to_range_and_snaps_to_increment():
    cam, dev, _ = open_fake()
    applied = cam.set(Command(1234.0, 3.14))
    assert dev.nodes["ExposureTime"].value == pytest.approx(1230.0)
    assert dev.nodes["Gain"].value == pytest.approx(3.1)
    assert applied == Command(pytest.approx(1230.0), pytest.approx(3.1))
    applied = cam.set(Command(5e7, -3.0))
    assert applied.exposure_us == pytest.approx(1e6) and applied.gain_db == 0.0
    cam.close()


def test_frames_carry_the_chunk_settings_they_were_captured_with():
    cam, dev, _ = open_fake(FakeDevice(latency=2), latency_frames=0)  # wrong latency on purpose
    cam.grab()
    cam.set(Command(8000.0, 6.0))
    frames = [cam.grab() for _ in range(4)]
    # the fake applies settings 2 frames late; chunks report the truth regardless
    assert [f.exposure_us for f in frames] == [5000.0, 5000.0, 8000.0, 8000.0]
    assert [int(f.image[0, 0]) for f in frames] == [50, 50, 80, 80]
    assert all(f.meta["settings"] == "chunk" for f in frames)
    assert frames[-1].gain_db == pytest.approx(6.0)
    cam.close()


def test_chunk_switch_without_chunks_is_switched_back_off():
    cam, dev, _ = open_fake(FakeDevice(chunks="switch only"))
    assert cam.chunks == set() and dev.nodes["ChunkModeActive"].value is False
    assert dev.nodes["ChunkModeActive"].writes == [True, False]
    assert cam.grab().meta["settings"] == "tracked"
    cam.close()


def test_without_chunks_settings_are_tracked_with_latency():
    cam, dev, _ = open_fake(FakeDevice(latency=2, chunks=False), latency_frames=2)
    assert cam.chunks == set()
    cam.grab()
    cam.set(Command(8000.0, 6.0))
    frames = [cam.grab() for _ in range(4)]
    assert [f.exposure_us for f in frames] == [5000.0, 5000.0, 8000.0, 8000.0]
    assert [int(f.image[0, 0]) for f in frames] == [50, 50, 80, 80]
    assert frames[0].meta["settings"] == "tracked"
    cam.close()


def test_read_only_gain_warns_and_reports_the_device_value():
    with pytest.warns(SettingIgnoredWarning, match="gain feature is not writable"):
        cam, dev, _ = open_fake(FakeDevice(gain_read_only=True))
    dev.nodes["Gain"]._value = 4.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        applied = cam.set(Command(2000.0, 10.0))
    assert applied.gain_db == 4.0 and dev.nodes["Gain"].writes == []
    assert applied.exposure_us == pytest.approx(2000.0)
    cam.close()


def test_read_only_auto_exposure_left_on_is_an_error():
    with pytest.raises(CameraError, match="ExposureAuto is 'Continuous' and cannot be set"):
        open_fake(FakeDevice(auto_read_only=True))


def test_device_that_alters_a_value_warns_and_reads_back():
    cam, dev, _ = open_fake(FakeDevice(quantize_exposure=1000.0), initial=Command(5000.0, 0.0))
    with pytest.warns(SettingIgnoredWarning, match="reads back 7000"):
        applied = cam.set(Command(7770.0, 0.0))
    assert applied.exposure_us == 7000.0
    cam.close()


def test_an_altering_device_is_reported_once_per_axis():
    """A device that alters every exposure it is sent (a whole-microsecond register that
    truncates) warns on the first and then uses the read-back values quietly: one warning,
    not one a frame."""
    import warnings
    cam, dev, _ = open_fake(FakeDevice(quantize_exposure=1.0, exposure_inc=0.0),
                            initial=Command(5000.0, 0.0))
    with pytest.warns(SettingIgnoredWarning, match="1000.9 reads back 1000") as caught:
        assert cam.set(Command(1000.9, 0.0)).exposure_us == 1000.0
    assert len(caught) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cam.set(Command(2000.7, 0.0)).exposure_us == 2000.0
    cam.close()


def test_old_feature_names_with_gain_calibration():
    cal = GainCalibration.linear(0, 500, 0.0359, source="datasheet")
    cam, dev, _ = open_fake(FakeDevice(old_names=True, chunks=False), gain_calibration=cal)
    applied = cam.set(Command(3000.0, 3.0))
    assert dev.nodes["ExposureTimeAbs"].value == pytest.approx(3000.0)
    assert dev.nodes["GainRaw"].value == round(3.0 / 0.0359)
    assert applied.gain_db == pytest.approx(84 * 0.0359)
    assert cam.bounds.gain_db_max == pytest.approx(500 * 0.0359)
    cam.close()


def test_gain_raw_without_calibration_warns():
    with pytest.warns(UncalibratedGainWarning, match="GainRaw"):
        cam, _, _ = open_fake(FakeDevice(old_names=True, chunks=False))
    assert cam.bounds.gain_db_max == pytest.approx(12.0)
    cam.close()


def test_stall_raises_timeout_with_the_configured_timeout():
    cam, dev, h = open_fake(timeout_s=0.25)
    dev.stalled = True
    with pytest.raises(CameraTimeout):
        cam.grab()
    assert h.acquirers[0].fetch_timeouts[-1] == 0.25
    dev.stalled = False
    assert cam.grab().image.shape == (6, 8)  # recovers once frames flow again
    cam.close()


def test_disconnect_mid_run_is_a_clear_error_and_stays_one():
    cam, dev, h = open_fake()
    cam.grab()
    dev.gone = True
    t0 = time.monotonic()
    with pytest.raises(CameraDisconnected, match="device lost"):
        cam.grab()
    with pytest.raises(CameraDisconnected):
        cam.set(Command(2000.0, 1.0))
    assert time.monotonic() - t0 < 1.0
    cam.close()
    cam.close()  # idempotent
    assert h.acquirers[0].destroyed


def test_unknown_serial_and_no_device():
    with pytest.raises(CameraError, match="no GenICam device with serial 'X9'; found: S1"):
        GenICamCamera("/p.cti", serial="X9", harvester=FakeHarvester({"S1": FakeDevice()}))
    with pytest.raises(CameraError, match="no GenICam device found"):
        GenICamCamera("/p.cti", harvester=FakeHarvester({}))


def test_missing_harvesters_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "harvesters", None)
    monkeypatch.setitem(sys.modules, "harvesters.core", None)
    with pytest.raises(CameraError, match=r"pip install 'gcac\[genicam\]'"):
        GenICamCamera("/nonexistent.cti")


def test_pixel_format_mono12():
    cam, dev, _ = open_fake(pixel_format="Mono12")
    frame = cam.grab()
    assert frame.image.dtype == np.uint16 and frame.bits == 12
    cam.close()


@pytest.mark.parametrize("fmt, dtype, bits, shape", [
    ("Mono8", np.uint8, 8, (4, 6)), ("Mono10", np.uint16, 10, (4, 6)),
    ("Mono16", np.uint16, 16, (4, 6)), ("BayerRG8", np.uint8, 8, (4, 6, 3)),
    ("BayerGR12", np.uint16, 12, (4, 6, 3))])
def test_decode_pixels(fmt, dtype, bits, shape):
    raw = np.zeros((4, 6), dtype=dtype)
    image, got_bits = decode_pixels(raw, fmt)
    assert image.shape == shape and image.dtype == dtype and got_bits == bits


def test_decode_rgb8_to_bgr_and_packed_rejected():
    rgb = np.zeros((2, 6), np.uint8)
    rgb[:, 0::3] = 200  # red channel of RGB8
    image, _ = decode_pixels(rgb, "RGB8")
    assert image.shape == (2, 2, 3) and image[0, 0].tolist() == [0, 0, 200]
    with pytest.raises(ValueError, match="packed pixel format 'Mono12p'"):
        decode_pixels(np.zeros((2, 2), np.uint8), "Mono12p")
    with pytest.raises(ValueError, match="unsupported pixel format 'YUV422'"):
        decode_pixels(np.zeros((2, 2), np.uint8), "YUV422")
