"""pylon's camera emulator driven in a closed loop: the simulated scene rendered into it.

``PYLON_CAMEMU=1`` makes pypylon enumerate "Basler Emulation (0815-0000)": a GenICam
device with the SFNC node map (``ExposureTime`` 1 .. 10,000,000 us, ``Gain`` 0 .. 48 dB,
``PixelFormat``, ``ExposureAuto`` / ``GainAuto``, no chunk data) that serves either a
test pattern or an image file (``ImageFileMode``, ``ImageFilename``). Its pictures do not
respond to exposure or gain, so a controller could not close a loop on it. This harness
does, honestly:

- Everything a real Basler camera goes through is real here: the pylon SDK opens the
  device, :class:`~gcac.cameras.pylon.PylonCamera` switches auto off, reads the range
  and increments, writes ``ExposureTime`` / ``Gain`` and reads them back, and grabs
  (``RetrieveResult``) and decodes Mono8 / Mono12 buffers.
- What is **emulated** is the sensor: before each grab the harness reads the settings
  the device holds (its nodes, after the device's own rounding), renders the frame a
  :class:`~gcac.cameras.simulated.SimulatedCamera` of the chosen scene captures with
  them (``latency_frames`` frames late, like a real camera's settings pipeline), writes
  it to a PNG the emulator serves (``ImageFilename``), and grabs that image back
  through the SDK. Frames carry ``meta["emulated"]`` (the scene) and the settings they
  were rendered with (``meta["rendered"]``).

The emulator reads ``ImageFilename`` only when grabbing starts and the node is locked
while grabbing, so each grab stops, points it at the new file and restarts (about 20 ms
at 640x480 here). The emulator advertises an ``ExposureTime`` increment of 0.1 us but
holds whole microseconds (1234.6 reads back 1235), so the harness keeps exposure on a
1-us grid.
"""
from __future__ import annotations

import os
import tempfile

import cv2
import numpy as np

from ..types import Bounds, Command
from .base import CameraError
from .pylon import EMULATOR_CLASS, PylonCamera
from .simulated import SimulatedCamera

__all__ = ["PylonEmulatorCamera"]

#: PixelFormat -> (simulated output bits, left shift into the 16-bit PNG the emulator
#: reads: it takes a 16-bit file's top 12 bits for Mono12)
_FORMATS = {"Mono8": (8, 0), "Mono12": (12, 4)}
#: the emulator's effective ExposureTime grid, us (module docstring)
_EXPOSURE_STEP_US = 1.0


class PylonEmulatorCamera(PylonCamera):
    """pylon's camera emulator fed frame by frame with a simulated scene.

    Parameters
    ----------
    scene : str
        Simulated scene (``gcac.scenes`` name or a ``.hdr`` file) the sensor sees.
    serial : str, optional
        The emulator's serial (default the first device; it must be an emulator).
    seed : int
        Noise seed of the simulated sensor.
    lux : float, optional
        Scene illuminance override, lux.
    pixel_format : {"Mono8", "Mono12"}
        Pixel format set on the device and rendered.
    width, height : int
        Rendered image size, pixels.
    bounds : Bounds, optional
        Settings box, intersected with the emulator's range (exposure on a 1-us grid).
    latency_frames : int
        Frames between a setting and the first frame rendered with it; the camera's
        tracker uses the same latency (the emulator has no chunk data).
    **kwargs
        ``timeout_s``, ``initial``, ``gain_calibration`` as :class:`PylonCamera`.

    Raises
    ------
    ValueError
        Unsupported ``pixel_format``.
    CameraError
        pypylon missing, no device, or the device is not pylon's emulator.
    """

    def __init__(self, scene: str = "corridor", *, serial: str | None = None, seed: int = 0,
                 lux: float | None = None, pixel_format: str = "Mono8", width: int = 640,
                 height: int = 480, bounds: Bounds | None = None, latency_frames: int = 1,
                 **kwargs):
        if pixel_format not in _FORMATS:
            raise ValueError(f"pixel_format must be one of {', '.join(_FORMATS)} for the "
                             f"emulator harness, got {pixel_format!r}")
        bits, self._shift = _FORMATS[pixel_format]
        box = bounds or Bounds(_EXPOSURE_STEP_US, 1e7, 0.0, 48.0)
        box = Bounds(box.exposure_us_min, box.exposure_us_max, box.gain_db_min,
                     box.gain_db_max, exposure_us_step=max(box.exposure_us_step,
                                                           _EXPOSURE_STEP_US),
                     gain_db_step=box.gain_db_step)
        super().__init__(serial, bounds=box, latency_frames=latency_frames,
                         use_chunks=False, pixel_format=pixel_format, **kwargs)
        try:
            device_class = str(self._cam.GetDeviceInfo().GetDeviceClass())
            if device_class != EMULATOR_CLASS:
                raise CameraError(f"{self.name} is a {device_class} device, not pylon's camera "
                                  f"emulator ({EMULATOR_CLASS}); open it with PylonCamera")
            self._cam.StopGrabbing()
            nodes = self.settings.nodes
            for name, value in (("TestImageSelector", "Off"), ("ImageFileMode", "On")):
                nodes.put(nodes.node(name), value)
            self._dir = tempfile.TemporaryDirectory(prefix="gcac-pylon-emu-")
            self._sim = SimulatedCamera(scene, seed=seed, lux=lux, bounds=self.bounds,
                                        width=width, height=height, output_bits=bits,
                                        latency_frames=latency_frames,
                                        initial=self.settings.read())
        except BaseException:
            self.close()
            raise
        self.scene = self._sim.scene.name
        self.name = f"{self.name} (emulator fed sim:{self.scene})"
        self._pushed = self.settings.read()
        self._count = 0
        self._rendered = None

    def _fetch(self, timeout_s: float):
        held = self.settings.read()  # what the device holds, after its own rounding
        if held != self._pushed:
            self._sim.set(held)
            self._pushed = held
        frame = self._sim.grab()
        self._rendered = frame
        path = os.path.join(self._dir.name, f"frame{self._count % 2}.png")
        self._count += 1
        image = frame.image if not self._shift else (frame.image << self._shift)
        if not cv2.imwrite(path, np.ascontiguousarray(image)):
            raise CameraError(f"{self.name}: cannot write the emulator's image {path}")
        self._cam.StopGrabbing()
        self.settings.nodes.put(self.settings.nodes.node("ImageFilename"), path)
        self._cam.StartGrabbing(self._pylon.GrabStrategy_LatestImageOnly)
        return super()._fetch(timeout_s)

    def grab(self):
        """The next frame through the SDK; ``meta["rendered"]`` holds the settings the
        simulated sensor captured it with, ``meta["emulated"]`` the scene."""
        frame = super().grab()
        rendered = self._rendered
        frame.meta.update(emulated=f"sim:{self.scene}", light=rendered.meta.get("light"),
                          rendered=Command(rendered.exposure_us, rendered.gain_db))
        return frame

    def _release(self) -> None:
        super()._release()
        workdir = getattr(self, "_dir", None)
        if workdir is not None:
            workdir.cleanup()
