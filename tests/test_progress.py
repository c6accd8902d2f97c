"""gcac._progress.Progress: the tqdm adapter the CLI and the evaluators draw with."""
from __future__ import annotations

import io

from gcac._progress import Progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_quiet_when_the_stream_is_not_a_terminal():
    out = io.StringIO()
    with Progress(5, "sweep", stream=out) as bar:
        for _ in range(5):
            bar.update(status="3.0 ms")
    assert out.getvalue() == ""
    assert bar.count == 5


def test_terminal_shows_label_count_and_live_status():
    out = _Terminal()
    bar = Progress(4, "GT", stream=out, min_interval_s=0)
    bar.update(1, status="5.00 ms 0.0 dB")
    bar.update(3, status="7.25 ms 2.5 dB")
    bar.close()
    text = out.getvalue()
    last = text.rstrip("\n").split("\r")[-1]
    assert last.startswith("GT") and "4/4" in last and "7.25 ms 2.5 dB" in last
    assert text.endswith("\n")
    bar.close()  # idempotent
    bar.update(1)  # after close: counted, not drawn
    assert out.getvalue() == text and bar.count == 5


def test_forced_on_a_plain_stream_and_forced_off_on_a_terminal():
    out = io.StringIO()
    with Progress(2, "bench", stream=out, enabled=True, min_interval_s=0) as bar:
        bar.update(2)
    assert "2/2" in out.getvalue()
    term = _Terminal()
    with Progress(2, "bench", stream=term, enabled=False) as bar:
        bar.update(2)
    assert term.getvalue() == ""
