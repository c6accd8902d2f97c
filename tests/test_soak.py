"""CI-sized soak (bench/soak.py is the 100,000-decision run): 2,000 GT decisions on the
simulated camera under a random light script (steps and ramps, 1 %..300 % of the
office's 320 lux). Asserts that no command leaves the box or is non-finite, that no
decision raised (``StepRecord.failed``) or asked for settings outside the box
(``StepRecord.clipped``: the base class clips, so the command alone cannot show it), that the
resident memory grows by less than MAX_RSS_GROWTH_MB after a warm-up, and that no
container in the controller's or camera's state grows without bound. No timing
assertions (speed is measured in bench/soak.py)."""
from __future__ import annotations

import collections
import math
import os
import sys

import numpy as np
import pytest

import gcac.control
from gcac.cameras.simulated import SimulatedCamera
from gcac.scenes import get as get_scene
from gcac.scenes.light import Ramp, Steps

STEPS = 2000
WARMUP = 300
MAX_RSS_GROWTH_MB = 8.0
MAX_CONTAINER = 4096


def _rss_mb() -> float:
    """Resident memory now (Linux), else the peak so far (getrusage), MB."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except OSError:
        import resource
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / 2 ** 20 if sys.platform == "darwin" else peak / 1024


def random_light(seed: int, duration_s: float):
    """Random steps every 0.3-3 s between 1 % and 300 %, times a slow log ramp."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.3, 3.0, size=int(duration_s / 0.3) + 2))
    times = tuple(float(t) for t in times[times < duration_s])
    levels = tuple(float(v) for v in np.exp(rng.uniform(np.log(0.01), np.log(3.0),
                                                           size=len(times) + 1)))
    steps = Steps(times_s=times, levels=levels)
    ramp = Ramp(0.0, duration_s, 1.0, 0.3, log=True)
    return lambda t: steps(t) * ramp(t)


def _sizes(obj) -> dict:
    out = {}
    for name, value in vars(obj).items():
        if isinstance(value, (list, dict, set, tuple, collections.deque)):
            out[name] = len(value)
    return out


@pytest.mark.parametrize("reoptimize, min_optimized", [
    ("always", STEPS // 4),   # every frame optimises (but clipped-frame fallbacks)
    ("event", 40),            # the default: on light events only (88 measured, seed 0)
])
def test_soak_2000_gt_decisions_in_bounds_and_bounded_memory(reoptimize, min_optimized):
    light = random_light(0, STEPS * 0.03)
    scene = get_scene("office", light=light, emit=light)
    cam = SimulatedCamera(scene, width=96, height=72, seed=0)
    ctl = gcac.control.get("GT", settle_frames=0, reoptimize=reoptimize)
    bounds = ctl.bounds
    bad = 0
    decided = 0
    clipped = failed = optimized = 0
    lux = []
    rss0 = None
    for i in range(STEPS):
        frame = cam.grab()
        cmd = ctl.step(frame)
        if not (math.isfinite(cmd.exposure_us) and math.isfinite(cmd.gain_db)
                and bounds.contains(cmd)):
            bad += 1
        cam.set(cmd)
        rec = ctl.last_record
        # a decision, or a decision frame that kept the last one for want of an event
        decided += rec.decided or bool(rec.extra.get("held"))
        # what the clip in ControllerBase would hide: a decision outside the box, or one
        # that raised and was replaced by a hold
        clipped += rec.clipped
        failed += rec.failed
        optimized += rec.evaluations > 0
        lux.append(frame.meta["lux"])
        if i == WARMUP:
            rss0 = _rss_mb()
    growth = _rss_mb() - rss0
    assert bad == 0
    assert failed == 0, f"{failed} decisions raised and fell back to holding"
    assert clipped == 0, f"{clipped} decisions asked for settings outside the box"
    assert decided == STEPS  # settle_frames=0: every frame decides (or keeps, no event)
    assert optimized >= min_optimized  # not all fallbacks or holds: the optimizer ran
    assert max(lux) / min(lux) > 50  # the light really changed
    assert growth < MAX_RSS_GROWTH_MB, f"RSS grew {growth:.1f} MB after warm-up"
    for owner in (ctl, cam):
        for name, size in _sizes(owner).items():
            assert size <= MAX_CONTAINER, f"{type(owner).__name__}.{name} holds {size} items"
