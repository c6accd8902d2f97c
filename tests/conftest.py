"""Shared test fixtures: the real data folder ``../shared/data`` (skipped when absent)."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def data_path(*parts: str) -> Path:
    """Path under ../shared/data, or skip the test with the reason when it is absent."""
    path = DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not available: {path} is absent (it lives in ../shared/data "
                    "beside the project)")
    return path


@pytest.fixture
def shared_data():
    return data_path()


#: test files that drive a real SDK without hardware (pypylon's camera emulator, libaravis's
#: fake camera); the run's summary counts them so a CI log shows they ran, not skipped
REAL_SDK_FILES = ("test_cameras_pylon_emulator.py", "test_cameras_aravis.py")


def pytest_terminal_summary(terminalreporter):
    counts = {}
    for outcome in ("passed", "failed", "skipped", "error"):
        for report in terminalreporter.stats.get(outcome, []):
            name = Path(str(report.fspath)).name
            if name in REAL_SDK_FILES:
                counts.setdefault(name, {}).setdefault(outcome, 0)
                counts[name][outcome] += 1
    for name in REAL_SDK_FILES:
        got = counts.get(name)
        text = ", ".join(f"{n} {o}" for o, n in sorted(got.items())) if got else "not run"
        terminalreporter.write_line(f"real SDK tests {name}: {text}")
