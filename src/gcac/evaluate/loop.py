"""The closed loop: camera -> controller -> camera, one frame at a time, with a trace.

:func:`run_loop` owns the timing (controllers never sleep or do I/O). A camera that
times out is retried (``max_timeouts`` in a row); one that disconnects ends the run
with :class:`~gcac.cameras.base.CameraDisconnected` carrying the trace so far.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._image import check_image, to_float, to_gray
from ..cameras.base import CameraDisconnected, CameraTimeout

__all__ = ["TraceRow", "Trace", "run_loop", "frame_mean"]

TRACE_COLUMNS = ("controller", "frame", "stamp_ns", "exposure_us", "gain_db", "mean_intensity",
                 "metric", "command_exposure_us", "command_gain_db", "decided", "evaluations",
                 "synthesis_ms", "metric_ms", "gp_ms", "total_ms", "light", "note")


@dataclass
class TraceRow:
    """One frame of a run (what ``trace.csv`` holds, one row each)."""

    controller: str
    frame: int
    stamp_ns: int
    exposure_us: float
    gain_db: float
    mean_intensity: float
    metric: float
    command_exposure_us: float
    command_gain_db: float
    decided: bool
    evaluations: int
    synthesis_ms: float
    metric_ms: float
    gp_ms: float
    total_ms: float
    light: float
    note: str

    def values(self) -> tuple:
        return tuple(getattr(self, c) for c in TRACE_COLUMNS)


@dataclass
class Trace:
    """A controller's run: the rows, sampled frames (for contact sheets) and counters."""

    controller: str
    rows: list = field(default_factory=list)
    samples: dict = field(default_factory=dict)  # frame index -> gray uint8 image
    timeouts: int = 0
    out_of_bounds: int = 0
    clipped: int = 0     # decisions whose command was outside the box (StepRecord.clipped)
    failed: int = 0      # decisions that raised and fell back to holding (StepRecord.failed)
    error: str = ""

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in self.rows])

    def decisions(self) -> np.ndarray:
        """Rows (bool mask, one per frame) that are decisions to time: the decided frames;
        for a controller that optimises (some decided frame spent metric evaluations) only
        those -- GT's steps towards a goal and its frames without an event are not."""
        if not self.rows:
            return np.array([], bool)
        decided = self.column("decided").astype(bool)
        optimised = decided & (self.column("evaluations") > 0)
        return optimised if optimised.any() else decided


_BAD = (ValueError, TypeError, AttributeError)


def _safe_float(value) -> float:
    try:
        return float(value)
    except _BAD:
        return float("nan")


def frame_mean(frame) -> float:
    """Mean intensity of a frame in [0, 1]; NaN if the image is unusable."""
    try:
        img = check_image(frame.image, bits=frame.bits if frame.image.dtype == np.uint16 else None)
    except _BAD:
        return float("nan")
    return float(to_float(to_gray(img), frame.bits if img.dtype == np.uint16 else None).mean())


def _thumb(frame, width: int = 160) -> np.ndarray | None:
    import cv2
    try:
        img = check_image(frame.image, bits=frame.bits if frame.image.dtype == np.uint16 else None)
    except _BAD:
        return None
    gray = to_float(to_gray(img), frame.bits if img.dtype == np.uint16 else None)
    h, w = gray.shape
    small = cv2.resize(gray, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    return (small * 255 + 0.5).astype(np.uint8)


def run_loop(camera, controller, frames: int, *, sample_every: int | None = None,
             max_timeouts: int = 5, on_frame=None, metric_fn=None, on_grab=None) -> Trace:
    """Run ``controller`` on ``camera`` for ``frames`` frames.

    Parameters
    ----------
    camera : Camera
    controller : Controller
    frames : int
        Number of frames to grab (>= 1).
    sample_every : int, optional
        Keep a thumbnail every this many frames (for the contact sheet).
    max_timeouts : int
        Consecutive grab timeouts tolerated before giving up (the run ends with a note).
    on_frame : callable(TraceRow), optional
        Called after every frame (progress bars).
    metric_fn : callable(Frame) -> float, optional
        Metric reported for every real frame in place of the controller's own (so the
        traces of different controllers are comparable).
    on_grab : callable(Frame), optional
        Called with every grabbed frame before the controller sees it (exporters,
        :mod:`gcac.evaluate.export`); what it raises ends the run.

    Returns
    -------
    Trace

    Raises
    ------
    CameraDisconnected
        If the camera disconnects; the exception's ``trace`` attribute holds the run so far.
    """
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    controller.reset()
    trace = Trace(controller=controller.name)
    bounds = controller.bounds
    consecutive_timeouts = 0
    i = 0
    while i < frames:
        try:
            frame = camera.grab()
        except CameraTimeout:
            trace.timeouts += 1
            consecutive_timeouts += 1
            if consecutive_timeouts > max_timeouts:
                trace.error = f"camera timed out {consecutive_timeouts} times in a row"
                break
            continue
        except CameraDisconnected as exc:
            trace.error = f"camera disconnected: {exc}"
            exc.trace = trace
            raise
        consecutive_timeouts = 0
        if on_grab is not None:
            on_grab(frame)
        command = controller.step(frame)
        if not (bounds.contains(command) and math.isfinite(command.exposure_us)
                and math.isfinite(command.gain_db)):
            trace.out_of_bounds += 1
            command = bounds.clip(command)
        try:
            camera.set(command)
        except CameraDisconnected as exc:  # a device can vanish between grab and set too
            trace.error = f"camera disconnected: {exc}"
            exc.trace = trace
            raise
        rec = controller.last_record
        if rec is not None:
            trace.clipped += bool(getattr(rec, "clipped", False))
            trace.failed += bool(getattr(rec, "failed", False))
        metric = rec.metric if rec is not None else float("nan")
        if metric_fn is not None:
            try:
                metric = float(metric_fn(frame))
            except _BAD:
                metric = float("nan")
        stamp = _safe_float(getattr(frame, "stamp_ns", 0))
        meta = getattr(frame, "meta", None) or {}
        row = TraceRow(
            controller=controller.name, frame=i, stamp_ns=int(stamp) if math.isfinite(stamp) else 0,
            exposure_us=_safe_float(frame.exposure_us), gain_db=_safe_float(frame.gain_db),
            mean_intensity=frame_mean(frame), metric=metric,
            command_exposure_us=command.exposure_us, command_gain_db=command.gain_db,
            decided=bool(rec.decided) if rec else False, evaluations=rec.evaluations if rec else 0,
            synthesis_ms=rec.synthesis_ms if rec else 0.0, metric_ms=rec.metric_ms if rec else 0.0,
            gp_ms=rec.gp_ms if rec else 0.0, total_ms=rec.total_ms if rec else 0.0,
            light=_safe_float(meta.get("light", meta.get("lux", float("nan")))),
            note=rec.note if rec else "")
        trace.rows.append(row)
        if sample_every and i % sample_every == 0:
            thumb = _thumb(frame)
            if thumb is not None:
                trace.samples[i] = thumb
        if on_frame is not None:
            on_frame(row)
        i += 1
    return trace
