"""The Controller interface and the plumbing every controller shares.

``controller.step(frame) -> Command``: one call per captured frame. No I/O, threads or
sleeps inside; the caller owns timing (SPEC 4). Shared behaviour, implemented once here:

- **Bad frames** (wrong dtype/shape, NaN, non-finite or non-positive settings) never
  crash the loop: the controller holds its last command (or the frame's settings clipped
  to its bounds) and says why in :attr:`StepRecord.note`.
- **Settling**: settings take effect a few frames late on real cameras, and a frame carries
  the settings it was actually captured with; after a decision the controller waits
  ``settle_frames`` frames before deciding again (a controller may still step on towards
  its decision on those frames: :meth:`ControllerBase._between_decisions`).
- **Damping**: optional ``max_step_stops`` (log2 exposure) and ``max_step_db`` per decision.
- **Bounds**: every command is clipped to :attr:`bounds` (and its increments); a decision
  that raises falls back to holding, so no command ever leaves the box. Because the clip
  and the fallback hide what went wrong, the record says so: :attr:`StepRecord.clipped`
  (the decision asked for settings outside the box) and :attr:`StepRecord.failed` (the
  decision raised); tests and benchmarks count them (``Trace.clipped``, ``Trace.failed``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .._image import check_image
from ..types import Bounds, Command, Frame, exposure_amount_us
from ._options import check_instance, check_int, check_number

__all__ = ["Controller", "ControllerBase", "StepRecord"]


@dataclass
class StepRecord:
    """What one :meth:`Controller.step` did (for traces, plots and benchmarks).

    Attributes
    ----------
    index : int
        Frame counter since the last reset (0-based).
    command : Command
        The command returned.
    decided : bool
        True if a new decision was computed (False while settling or holding).
    metric : float
        The controller's metric of the incoming frame (NaN if not computed).
    evaluations : int
        Metric evaluations spent on this decision (synthesized images included).
    synthesis_ms, metric_ms, gp_ms, total_ms : float
        Wall time of this step per module, milliseconds.
    note : str
        Why the controller did what it did when it was not a plain decision
        ("settling", "bad frame: ...", "calibrating response", "fallback: ...").
    clipped : bool
        True if the decision's command (after damping) lay outside :attr:`bounds` and was
        clipped into it (snapping to the increments alone does not count).
    failed : bool
        True if the decision raised and the controller fell back to holding.
    """

    index: int
    command: Command
    decided: bool = False
    metric: float = float("nan")
    evaluations: int = 0
    synthesis_ms: float = 0.0
    metric_ms: float = 0.0
    gp_ms: float = 0.0
    total_ms: float = 0.0
    note: str = ""
    clipped: bool = False
    failed: bool = False
    extra: dict = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """One interface for every exposure/gain controller."""

    name: str
    bounds: Bounds
    last_record: StepRecord | None

    def step(self, frame: Frame) -> Command:
        """Decide the settings for the next frame from this one."""

    def reset(self) -> None:
        """Forget all state (as if freshly constructed)."""


class ControllerBase:
    """Shared settle / damping / clipping / fault handling. Subclasses implement
    :meth:`_decide` (and may extend :meth:`reset`).

    Parameters
    ----------
    bounds : Bounds, optional
        The box the controller commands within (default: the paper's 1-20 ms, 0-12 dB).
        Use the camera's bounds, or a tighter box.
    settle_frames : int
        Frames to wait after a decision before deciding again (>= 0).
    max_step_stops : float, optional
        Largest exposure change per decision, in stops (factor 2 each).
    max_step_db : float, optional
        Largest gain change per decision, dB.
    """

    name = "base"

    def __init__(self, *, bounds: Bounds | None = None, settle_frames: int = 1,
                 max_step_stops: float | None = None, max_step_db: float | None = None):
        self.bounds = Bounds() if check_instance("bounds", bounds, Bounds,
                                                 "a gcac.types.Bounds") is None else bounds
        self.settle_frames = check_int("settle_frames", settle_frames, lo=0)
        self.max_step_stops = check_number("max_step_stops", max_step_stops, lo=0,
                                           lo_open=True, none_ok=True)
        self.max_step_db = check_number("max_step_db", max_step_db, lo=0, lo_open=True,
                                        none_ok=True)
        self.last_record: StepRecord | None = None
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        self._index = -1
        self._since_decision = self.settle_frames  # decide on the first good frame
        self._last_command: Command | None = None

    # -- the loop step -------------------------------------------------------------------
    def step(self, frame: Frame) -> Command:
        t0 = time.perf_counter()
        self._index += 1
        record = StepRecord(index=self._index, command=Command(0.0, 0.0))
        try:
            image = self._check_frame(frame)
        except (ValueError, TypeError, AttributeError) as exc:
            return self._finish(record, self._hold(frame), t0, note=f"bad frame: {exc}")
        if self._since_decision < self.settle_frames:
            self._since_decision += 1
            try:
                between = self._between_decisions(frame)
            except Exception as exc:  # noqa: BLE001 - the loop must not crash (SPEC 4)
                record.failed = True
                return self._finish(record, self._hold(frame), t0,
                                    note=f"fallback: settling step failed ({exc})")
            if between is None:
                return self._finish(record, self._hold(frame), t0, note="settling")
            return self._finish(record, self._apply(between, frame, record), t0,
                                note="settling: stepping towards the decision")
        try:
            command = self._decide(frame, image, record)
        except Exception as exc:  # noqa: BLE001 - the loop must not crash (SPEC 4)
            record.failed = True
            return self._finish(record, self._hold(frame), t0,
                                note=f"fallback: decision failed ({type(exc).__name__}: {exc})")
        if command is None:  # the subclass chose to hold (e.g. waiting for a calibration frame)
            return self._finish(record, self._hold(frame), t0, note=record.note)
        command = self._apply(command, frame, record)
        record.decided = True
        self._since_decision = 0
        return self._finish(record, command, t0, note=record.note)

    def _apply(self, command: Command, frame: Frame, record: StepRecord) -> Command:
        """``command`` damped and clipped into the box (``record.clipped`` says whether the
        damped command lay outside it); the controller hears what damping made of it."""
        raw = self._damp(command, frame)
        if raw != command:
            self._damped(command, raw)
        record.clipped = not (math.isfinite(raw.exposure_us) and math.isfinite(raw.gain_db)
                              and self.bounds.contains(raw))
        return self.bounds.clip(raw)

    def _damped(self, wanted: Command, sent: Command) -> None:
        """Damping (``max_step_*``) changed ``wanted`` into ``sent``: a controller that
        steps towards a goal picks up from ``sent`` (GT's rate limit)."""

    def _decide(self, frame: Frame, image: np.ndarray, record: StepRecord) -> Command | None:
        raise NotImplementedError

    def _between_decisions(self, frame: Frame) -> Command | None:
        """The command of a settling frame (None: hold the last one). A controller that
        spreads a decision over frames steps on here (GT's rate limit)."""
        return None

    # -- helpers -------------------------------------------------------------------------
    def _check_frame(self, frame: Frame) -> np.ndarray:
        for label in ("exposure_us", "gain_db"):
            value = getattr(frame, label)
            if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
                raise ValueError(f"frame {label} is {value!r}, not a finite number")
        if frame.exposure_us <= 0:
            raise ValueError(f"frame exposure_us is {frame.exposure_us}, not > 0")
        try:
            amount = exposure_amount_us(frame.exposure_us, frame.gain_db)
        except OverflowError:
            amount = math.inf
        if not (math.isfinite(amount) and amount > 0):
            raise ValueError(f"frame settings ({frame.exposure_us} us, {frame.gain_db} dB) give "
                             f"an exposure amount of {amount}, not a finite number > 0")
        return check_image(frame.image, bits=frame.bits if frame.image.dtype == np.uint16 else None,
                           name="frame.image")

    def _hold(self, frame: Frame | None) -> Command:
        """The last command, or the frame's own settings clipped, or the box's lower corner."""
        if self._last_command is not None:
            return self._last_command
        try:
            return self.bounds.clip(Command(float(frame.exposure_us), float(frame.gain_db)))
        except (AttributeError, TypeError, ValueError):
            return self.bounds.clip(Command(self.bounds.exposure_us_min, self.bounds.gain_db_min))

    def _damp(self, command: Command, frame: Frame) -> Command:
        exp, gain = command.exposure_us, command.gain_db
        if self.max_step_stops is not None and frame.exposure_us > 0 and exp > 0:
            ratio = math.log2(exp / frame.exposure_us)
            ratio = max(-self.max_step_stops, min(self.max_step_stops, ratio))
            exp = frame.exposure_us * 2.0 ** ratio
        if self.max_step_db is not None:
            gain = frame.gain_db + max(-self.max_step_db, min(self.max_step_db, gain - frame.gain_db))
        return Command(exp, gain)

    def _finish(self, record: StepRecord, command: Command, t0: float, *, note: str = "") -> Command:
        command = self.bounds.clip(command)
        self._last_command = command
        record.command = command
        record.note = note
        record.total_ms = (time.perf_counter() - t0) * 1e3
        self.last_record = record
        return command
