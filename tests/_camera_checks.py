"""Checks shared by the tests of real SDK backends (pylon emulator, Aravis fake)."""
from __future__ import annotations

import csv
import json
import time

import pytest

from gcac.cameras import CameraError, CameraTimeout


def assert_times_out(cam, timeout_s: float) -> None:
    """``cam`` was just told to send (almost) nothing: within three grabs (frames already
    queued or in flight come first) one raises CameraTimeout after about ``timeout_s``."""
    with pytest.raises(CameraTimeout, match=f"{timeout_s:g} s"):
        for _ in range(3):
            t0 = time.monotonic()
            cam.grab()
    assert 0.8 * timeout_s <= time.monotonic() - t0 < timeout_s + 1.7


def assert_close_releases(open_cam) -> None:
    """Close is idempotent and final, and frees the device for the next open."""
    cam = open_cam()
    cam.grab()
    cam.close()
    cam.close()
    with pytest.raises(CameraError, match="closed"):
        cam.grab()
    with open_cam() as again:
        assert again.grab().image.size > 0


def run_cli(capsys, out, camera: str, controller: str, frames: int = 60) -> list[dict]:
    """``gcac run --camera CAMERA --controller C --frames N --json``: the run succeeds with
    every frame, no out-of-bounds command, no timeout, and all four files; returns the
    trace rows."""
    from gcac.cli import main
    rc = main(["run", "--camera", camera, "--controller", controller, "--frames", str(frames),
               "--out", str(out), "--json"])
    assert rc == 0
    (summary,) = json.loads(capsys.readouterr().out)["controllers"]
    assert summary["frames"] == frames and summary["error"] == ""
    assert summary["out_of_bounds_commands"] == 0 and summary["timeouts"] == 0
    for name in ("trace.png", "frames.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    with open(out / "trace.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == frames
    return rows
