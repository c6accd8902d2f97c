"""Progress bars on stderr from tqdm: ``Progress(total, "sweep")``, ``update(status=...)``.

A thin adapter, so the call sites (``gcac run``, ``sweep``, ``bench``, ``fidelity``) keep
one small interface while tqdm draws the bar, the rate and the remaining time. Quiet when
the stream is not a terminal unless ``enabled=True``, so logs and CI stay clean;
``status`` shows live values (current exposure, gain, metric) after the bar.
"""
from __future__ import annotations

import sys

from tqdm import tqdm

__all__ = ["Progress"]


class Progress:
    """Progress over ``total`` steps: ``update(n=1, status="...")``, then ``close()``.

    Parameters
    ----------
    total : int
        Number of steps (at least 1 is shown).
    label : str
        Text before the bar.
    enabled : bool, optional
        Draw the bar; default: only when ``stream`` is a terminal.
    stream : file-like, optional
        Where the bar goes (default ``sys.stderr``).
    min_interval_s : float
        Shortest time between two redraws, s.
    """

    def __init__(self, total: int, label: str = "", *, enabled: bool | None = None,
                 stream=None, min_interval_s: float = 0.1):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = (getattr(self.stream, "isatty", lambda: False)()
                        if enabled is None else bool(enabled))
        self.count = 0
        self._bar = tqdm(total=self.total, desc=label, file=self.stream,
                         disable=not self.enabled, mininterval=min_interval_s,
                         dynamic_ncols=True, leave=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1, status: str = "") -> None:
        """Advance by ``n`` steps; ``status`` replaces the text after the bar."""
        self.count += n
        if self.enabled:
            if status:
                self._bar.set_postfix_str(status, refresh=False)
            self._bar.update(n)

    def close(self) -> None:
        """Draw the final state and end the line (idempotent)."""
        if self.enabled:
            self._bar.close()
            self.enabled = False
