"""Plumbing shared by the real-device backends (OpenCV, GenICam, pylon).

- :class:`SettingIgnoredWarning`: the device did not apply what was asked.
- :class:`UncalibratedGainWarning`: a unitless gain is mapped to dB by a guess.
- :class:`SettingsTracker`: which settings a frame was captured with when the device
  does not say (settings take effect ``latency_frames`` late).
- :class:`TimedCall`: run a blocking SDK call with a timeout, so no wait can hang.
- :func:`import_optional`: import an optional SDK with a message naming the extra.
"""
from __future__ import annotations

import importlib
import threading
import warnings

from ..types import Command
from .base import CameraError, CameraTimeout

__all__ = ["SettingIgnoredWarning", "UncalibratedGainWarning", "SettingsTracker",
           "TimedCall", "import_optional"]


class SettingIgnoredWarning(UserWarning):
    """The device ignored or altered a setting (read back differs from the request)."""


class UncalibratedGainWarning(UserWarning):
    """A unitless device gain is mapped to dB without a calibration (a guess)."""


def import_optional(module: str, *, extra: str, what: str):
    """Import ``module`` or raise :class:`CameraError` telling how to install it.

    Parameters
    ----------
    module : str
        Dotted module name, e.g. ``"harvesters.core"``.
    extra : str
        The gcac extra that installs it, e.g. ``"genicam"``.
    what : str
        What needs it, for the message.
    """
    try:
        with warnings.catch_warnings():
            # pypylon's SWIG modules warn (DeprecationWarning) while they initialise; where
            # warnings are errors (python -W error, pytest's filterwarnings) that error
            # inside the extension's init is a segmentation fault, not an exception
            warnings.simplefilter("ignore", DeprecationWarning)
            return importlib.import_module(module)
    except ImportError as exc:
        raise CameraError(f"{what} needs the optional package {module.split('.')[0]!r}, which "
                          f"is not installed ({exc}); install it with: pip install "
                          f"'gcac[{extra}]'") from exc


class SettingsTracker:
    """The settings in force for each delivered frame, given a fixed latency.

    A command applied after ``n`` frames were delivered takes effect on frame index
    ``n + latency_frames`` (0-based; ``latency_frames=0``: the very next frame).

    Parameters
    ----------
    initial : Command
        Settings in force before any command.
    latency_frames : int
        Frames between applying a setting and the first frame captured with it (>= 0).
    """

    def __init__(self, initial: Command, *, latency_frames: int = 1):
        if not isinstance(latency_frames, int) or isinstance(latency_frames, bool) \
                or latency_frames < 0:
            raise ValueError(f"latency_frames must be an integer >= 0, got {latency_frames!r}")
        self.latency_frames = latency_frames
        self.current = initial
        self.delivered = 0
        self._pending: list[tuple[int, Command]] = []

    def applied(self, command: Command) -> None:
        """Record that ``command`` was applied now (before the next delivery)."""
        self._pending.append((self.delivered + self.latency_frames, command))

    def next_frame(self) -> Command:
        """The settings of the frame being delivered now; advances the frame counter."""
        while self._pending and self._pending[0][0] <= self.delivered:
            self.current = self._pending.pop(0)[1]
        self.delivered += 1
        return self.current

    def observed(self, command: Command) -> None:
        """The device reported the settings of the frame just delivered (chunk data)."""
        self.current = command


class TimedCall:
    """Call a blocking function on a daemon thread and wait at most a timeout.

    A call that times out keeps running; the next :meth:`__call__` waits for that same
    call again instead of starting a second one (SDK handles are rarely re-entrant).
    Daemon threads never keep the interpreter alive.
    """

    def __init__(self, fn, *, name: str = "camera read"):
        self._fn = fn
        self._name = name
        self._pending = None

    def __call__(self, timeout_s: float):
        """Result of ``fn()``; raises :class:`CameraTimeout` after ``timeout_s`` seconds."""
        if self._pending is None:
            box: dict = {}
            done = threading.Event()

            def run():
                try:
                    box["value"] = self._fn()
                except BaseException as exc:  # noqa: BLE001 - re-raised in the caller
                    box["error"] = exc
                finally:
                    done.set()

            thread = threading.Thread(target=run, name=self._name, daemon=True)
            self._pending = (done, box)
            thread.start()
        done, box = self._pending
        if not done.wait(max(0.0, timeout_s)):
            raise CameraTimeout(f"{self._name}: no frame within {timeout_s:g} s")
        self._pending = None
        if "error" in box:
            raise box["error"]
        return box["value"]

    @property
    def busy(self) -> bool:
        """True while a timed-out call is still running."""
        return self._pending is not None
