"""How a controller's exposure amount moves: limit cycles and convergence, from a trace.

The exposure amount of a frame is ``exposure_us x 10^(gain_db / 20)`` (us at 0 dB), read
in stops (``log2``).

- :func:`reversals`: a **reversal** is a move of more than ``stops`` in one direction
  followed by one of more than ``stops`` back, all within ``frames`` frames (the signature
  of a limit cycle: a camera that settles never does this in a static light). Windows in
  which the scene's light itself moved by more than ``light_tol_stops`` are left out: a
  light that goes off and comes back is answered by moves both ways.
- :func:`settled_stops` and :func:`frames_to_settle`: **where a run settles** is the
  median exposure amount (stops) over its last ``last`` frames; the run has **converged**
  at the first frame from which every later frame stays within ``tol_stops`` of that.
  Decision record: docs/decisions/052-convergence-measure.md.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["Reversal", "amount_stops", "reversals", "settled_stops", "frames_to_settle"]


class Reversal(NamedTuple):
    """One reversal: frames ``start < turn < end``, the moves out and back, stops."""

    start: int
    turn: int
    end: int
    out_stops: float
    back_stops: float


def _columns(trace) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(exposure_us, gain_db, light)`` of a :class:`~gcac.evaluate.loop.Trace` (its
    ``column``), a :class:`~gcac.evaluate.bench.ControllerRun` or a mapping of arrays."""
    if hasattr(trace, "column"):
        get = trace.column
    elif isinstance(trace, dict):
        get = trace.__getitem__
    else:
        def get(name):
            return getattr(trace, name)
    exposure_us = np.asarray(get("exposure_us"), dtype=float)
    gain_db = np.asarray(get("gain_db"), dtype=float)
    try:
        light = np.asarray(get("light"), dtype=float)
    except (KeyError, AttributeError):
        light = None
    if exposure_us.shape != gain_db.shape or exposure_us.ndim != 1:
        raise ValueError(f"trace: exposure_us and gain_db must be 1-D of one length, got "
                         f"{exposure_us.shape} and {gain_db.shape}")
    if light is not None and light.shape != exposure_us.shape:
        raise ValueError(f"trace: light must have one value a frame, got {light.shape}")
    return exposure_us, gain_db, light


def amount_stops(exposure_us, gain_db) -> np.ndarray:
    """``log2`` of the exposure amount ``exposure_us x 10^(gain_db / 20)``, stops."""
    exposure_us = np.asarray(exposure_us, dtype=float)
    return np.log2(exposure_us) + np.asarray(gain_db, dtype=float) / (20.0 * math.log10(2.0))


def reversals(trace, *, stops: float = 1.0, frames: int = 10,
              light_tol_stops: float = 0.25) -> list[Reversal]:
    """The exposure-amount reversals of a run (module docstring), earliest first and not
    overlapping (the search resumes after each one's end).

    Parameters
    ----------
    trace : Trace, ControllerRun or dict
        Per frame ``exposure_us`` (us) and ``gain_db`` (dB); ``light`` (the scene's light
        factor or lux, > 0; NaN or absent: no light is known and no window is left out).
    stops : float
        Smallest move each way, stops (> 0).
    frames : int
        Longest span from the start of the move out to the end of the move back, frames
        (>= 2).
    light_tol_stops : float
        A window whose light (max / min) spans more than this many stops is left out
        (> 0).

    Returns
    -------
    list of Reversal

    Raises
    ------
    ValueError
        A parameter out of range or a malformed trace.

    Examples
    --------
    >>> reversals({"exposure_us": [1e4, 1e4, 2e3, 1e4, 1e4], "gain_db": [0.0] * 5})
    [Reversal(start=0, turn=2, end=3, out_stops=-2.32..., back_stops=2.32...)]
    """
    if not (isinstance(stops, (int, float)) and math.isfinite(stops) and stops > 0):
        raise ValueError(f"stops must be a finite number > 0, got {stops!r}")
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
        raise ValueError(f"frames must be an integer >= 2, got {frames!r}")
    if not (isinstance(light_tol_stops, (int, float)) and light_tol_stops > 0):
        raise ValueError(f"light_tol_stops must be a number > 0, got {light_tol_stops!r}")
    exposure_us, gain_db, light = _columns(trace)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = amount_stops(exposure_us, gain_db)
        level = (np.log2(light) if light is not None
                 else np.full(s.shape, np.nan))
    n = s.size
    out = []
    i = 0
    while i < n - 2:
        found = _first_reversal(s, level, i, min(n - 1, i + frames), stops, light_tol_stops)
        if found is None:
            i += 1
            continue
        out.append(found)
        i = found.end
    return out


def _first_reversal(s, level, i, last, stops, light_tol) -> Reversal | None:
    """The reversal starting at frame ``i`` that ends first (within ``last``), if any."""
    if not math.isfinite(s[i]):
        return None
    for k in range(i + 2, last + 1):
        window = level[i:k + 1]
        known = window[np.isfinite(window)]
        if known.size and float(known.max() - known.min()) > light_tol:
            return None                      # the light moved: later windows hold it too
        for j in range(i + 1, k):
            out, back = s[j] - s[i], s[k] - s[j]
            if out * back < 0 and abs(out) > stops and abs(back) > stops:
                return Reversal(int(i), int(j), int(k), float(out), float(back))
    return None


def settled_stops(exposure_us, gain_db, *, last: int = 20) -> float:
    """Where a run settles: the median exposure amount over its last ``last`` frames, stops
    (``log2`` of us at 0 dB).

    Raises
    ------
    ValueError
        ``last`` not an integer >= 1, or longer than the run.
    """
    s = amount_stops(exposure_us, gain_db)
    if isinstance(last, bool) or not isinstance(last, (int, np.integer)) or last < 1:
        raise ValueError(f"last must be an integer >= 1, got {last!r}")
    if last > s.size:
        raise ValueError(f"last ({last}) is longer than the run ({s.size} frames)")
    return float(np.median(s[-last:]))


def frames_to_settle(exposure_us, gain_db, *, last: int = 20, tol_stops: float = 1.0) -> int:
    """Frames until the run stays within ``tol_stops`` of where it settles
    (:func:`settled_stops` over its last ``last`` frames): the index of the first frame
    from which every frame is that close (0: the run started there).

    Parameters
    ----------
    exposure_us, gain_db : array_like of shape (frames,)
        Settings each frame was captured with (us, dB).
    last : int
        Frames at the end that define where the run settles (>= 1).
    tol_stops : float
        Distance that counts as arrived, stops (> 0).

    Examples
    --------
    >>> frames_to_settle([1e3, 2e3, 4e3, 8e3, 8e3, 8e3], [0.0] * 6, last=3)
    2
    """
    if not (isinstance(tol_stops, (int, float)) and tol_stops > 0):
        raise ValueError(f"tol_stops must be a number > 0, got {tol_stops!r}")
    s = amount_stops(exposure_us, gain_db)
    target = settled_stops(exposure_us, gain_db, last=last)
    away = np.flatnonzero(~(np.abs(s - target) <= tol_stops))
    return 0 if away.size == 0 else int(away[-1]) + 1
