"""Check what ``gcac run --out DIR`` wrote, from a fresh ``pip install .`` (used by .ci/run).

    python .ci/check_run.py DIR FRAMES

Asserts trace.csv has FRAMES rows per controller with finite settings, trace.png and
frames.png decode as non-empty images, summary.json names every controller of the trace,
and that the installed gcac runs its fast (numba) metric path by default.
"""
from __future__ import annotations

import csv
import json
import math
import sys
from collections import Counter
from pathlib import Path

import cv2

from gcac.metrics._filters import numba_kernels


def main(out: Path, frames: int) -> None:
    with open(out / "trace.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    per = Counter(r["controller"] for r in rows)
    assert per and set(per.values()) == {frames}, f"trace.csv rows per controller: {dict(per)}"
    for r in rows:
        assert math.isfinite(float(r["exposure_us"])) and math.isfinite(float(r["gain_db"])), r
    for name in ("trace.png", "frames.png"):
        img = cv2.imread(str(out / name))
        assert img is not None and img.shape[0] > 100 and img.shape[1] > 100, name
    summary = json.loads((out / "summary.json").read_text())
    names = {c["controller"] for c in summary["controllers"]}
    assert names == set(per), (names, set(per))
    assert numba_kernels() is not None, "the default install does not run the numba kernels"
    print(f"fresh install OK: {dict(per)} frames, trace.png + frames.png + summary.json, "
          "numba kernels active")


if __name__ == "__main__":
    main(Path(sys.argv[1]), int(sys.argv[2]))
