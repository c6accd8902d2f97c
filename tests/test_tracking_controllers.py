"""Behaviour claims and a CI-sized tracking benchmark, on the simulated camera.

Every controller runs on its own camera (same scene, noise seed 0) at 320x240 through
:func:`gcac.evaluate.bench.run_controller`, with its default options (GT and T calibrate
their response online, as ``gcac run`` does). The comparison over seeds with intervals is
``gcac bench`` (BENCHMARKS.md); one seed here is a regression check, not a verdict.
"""
from __future__ import annotations

import numpy as np
import pytest

from gcac.cameras.simulated import SimulatedCamera
from gcac.evaluate.bench import run_controller
from gcac.evaluate.loop import frame_mean
from gcac.metrics import newg
from gcac.noise import predict_snr_db

W, H = 320, 240
CORRIDOR_FRAMES = 200          # lights go to 10 % at 3 s: about frame 180


def _newg(frame) -> float:
    return newg(frame.image, snr_db=predict_snr_db(frame.gain_db))


@pytest.fixture(scope="module")
def corridor():
    return {c: run_controller("corridor", c, frames=CORRIDOR_FRAMES, width=W, height=H,
                              keep_frames=True, judges=("orbslam", "fast5-grid"))
            for c in ("GT", "T", "AE")}


def _stats(run, judge):
    return run.stats if run.judge == judge else run.other_stats[judge]


def _switch(run) -> int:
    """Index of the first frame exposed (partly) after the lights went off."""
    off = np.flatnonzero(run.light < 0.99)
    assert off.size, "the run did not reach the switch"
    return int(off[0])


def _first_dark(run) -> int:
    """Index of the first frame exposed wholly in the dark (the switch frame is partly lit:
    its light is between full and the dark level)."""
    sw = _switch(run)
    dark = np.flatnonzero(run.light[sw:] <= 1.01 * run.light[sw:].min())
    return sw + int(dark[0])


def _best_fixed(times_s):
    """Best fixed (exposure, gain) for the dark corridor at ``times_s``: exhaustive search over
    the 1-20 ms x 0-12 dB box (11 x 7 settings), by NEWG averaged over the times."""
    cam = SimulatedCamera("corridor", seed=123, width=W, height=H)
    best = None
    for e in np.linspace(1000, 20000, 11):
        for g in np.linspace(0, 12, 7):
            v = np.mean([_newg(cam.capture(e, g, t_s=t)) for t in times_s])
            if best is None or v > best[0]:
                best = (v, e, g)
    return cam, best


def _usable(run, frames, cam, e_best, g_best, n=6) -> list:
    """Frames k = 0..n-1 after the first dark frame whose image is usable: mean intensity in
    [0.25, 0.75] and NEWG >= 0.9 x the best fixed setting's at the same scene time."""
    k0 = _first_dark(run)
    out = []
    for k in range(k0, min(k0 + n, run.frames)):
        f = frames[k]
        ref = np.mean([_newg(cam.capture(e_best, g_best, t_s=f.meta["t_s"])) for _ in range(3)])
        m = frame_mean(f)
        # ref > 0: where the reference is not positive (the partly lit switch frame) the
        # ratio is no bar at all
        if ref > 0 and 0.25 <= m <= 0.75 and _newg(f) >= 0.9 * ref:
            out.append(k - k0)
    return out


def test_gt_recovers_after_lights_off_where_t_cannot(corridor):
    gt, gt_frames = corridor["GT"]
    t, t_frames = corridor["T"]
    k0 = _first_dark(gt)
    times = [gt_frames[k].meta["t_s"] for k in range(k0, k0 + 3)]
    cam, (_, e_best, g_best) = _best_fixed(times)
    assert g_best >= 6                                        # the dark needs gain
    recovered = _usable(gt, gt_frames, cam, e_best, g_best)
    assert recovered and recovered[0] <= 5, "GT did not recover within 5 frames of the dark"
    # the same criterion on T (exposure only, gain fixed at 0 dB): never usable in the dark
    assert _usable(t, t_frames, cam, e_best, g_best) == []
    t_means = [frame_mean(f) for f in t_frames[_first_dark(t):]]
    assert max(t_means) < 0.25
    assert np.all(t.gain_db == t.gain_db[0])


def test_ci_tracking_corridor(corridor):
    """Seed 0 (the seed GT's guards were tuned on), 200 frames: GT below T, within three
    failures of AE, under 5 % of the pairs, with a healthy median of inliers."""
    gt, ae, t = corridor["GT"][0], corridor["AE"][0], corridor["T"][0]
    assert gt.stats.failures < t.stats.failures               # T loses the dark corridor
    assert gt.stats.failures <= ae.stats.failures + 3
    assert gt.stats.failures <= 0.05 * (gt.frames - 1)
    assert gt.stats.median_inliers > 100


#: GT without the trigger and the rate limit (every frame optimised, decisions applied at
#: once, the 2-stop probe, hysteresis 0.2, no motion blur)
GT_V01 = {"reoptimize": "always", "max_stops_per_step": None, "probe_stops": 2.0,
          "hysteresis": 0.2, "motion_blur": False}


def test_gt_without_the_caps_fails_no_more_than_ae_on_corridor_tuning_seed(corridor):
    # in-sample: white_guard 0.4 / hysteresis 0.2 were chosen on this seed (0) without the
    # clip caps (docs/decisions/008-clip-guards.md)
    off = run_controller("corridor", "GT", frames=CORRIDOR_FRAMES, width=W, height=H,
                         options={**GT_V01, "saturation_cap": None, "black_cap": None})
    assert off.stats.failures <= corridor["AE"][0].stats.failures


@pytest.mark.xfail(strict=True, reason=(
    "claim false on this seed under both judges: GT fails 3 pairs (frames 179-181, the lights "
    "going off), AE 2; over seeds 2-6 the convergence rules leave GT's failures unchanged "
    "(bench/results/convergence_tracking.md)"))
@pytest.mark.parametrize("judge", ["fast5-grid", "orbslam"])
def test_claim_gt_fails_no_more_than_ae_on_corridor_tuning_seed(corridor, judge):
    """Corridor seed 0, 200 frames. One seed is a regression check, not a verdict (the
    bench's over seeds is)."""
    assert (_stats(corridor["GT"][0], judge).failures
            <= _stats(corridor["AE"][0], judge).failures)


def test_claim_gt_fails_no_more_than_ae_on_corridor_held_out_seed():
    """Held-out seed 3, 200 frames. One seed is a regression check, not a verdict (that is
    the bench's, over seeds: bench/results/stable_gt.md)."""
    runs = {c: run_controller("corridor", c, frames=CORRIDOR_FRAMES, width=W, height=H, seed=3)
            for c in ("GT", "AE")}
    assert runs["GT"].stats.failures <= runs["AE"].stats.failures


@pytest.fixture(scope="module")
def sunset_gain():
    return run_controller("sunset", "GT", frames=100, width=W, height=H, score=False).gain_db


def test_gt_keeps_gain_low_in_bright_light(sunset_gain):
    # sunset, early (bright, slowly dimming). Measured (seeds 0-2): 0 dB on every one of the
    # first 60 frames; then, as it dims, 2 dB from frame 68 (seed 0), 0 dB (seed 1), 9 dB
    # from frame 72 (seed 2); NEWG's own exhaustive optimum at t = 2 s is 8 ms / 2 dB.
    assert np.all(sunset_gain[:60] <= 1.0)
    assert np.median(sunset_gain) <= 1.0
    # office at 1000 lux: measured 2 dB at 2 ms (seeds 0-1), 0 dB at 3.5 ms (seed 2); NEWG's
    # exhaustive optimum there is 1 ms at 5 dB, so
    # GT lands at lower gain than the metric it optimizes



def test_gt_keeps_gain_low_in_bright_office():
    # office at 1000 lux: 3 ms / 1 dB in the last 50 of 100 frames (calibrated from the
    # start-up frame and one a stop darker, both taken at once); NEWG's exhaustive optimum
    # there is 1 ms at 5 dB (docs/decisions/014-hold-margin.md)
    office = run_controller("office", "GT", frames=100, width=W, height=H, lux=1000,
                            score=False)
    assert np.median(office.gain_db[-50:]) <= 3.0


@pytest.mark.xfail(strict=True, reason="claim false: a +1.6-stop far move at frame 66 takes "
                   "9 ms at 1.3-1.8 dB at once (the rate limit used to reach it at 0 dB first): "
                   "gain <= 1 dB on 70 % of the first 100 frames")
def test_gt_gain_at_most_1_db_on_80_percent_of_early_sunset(sunset_gain):
    # with the trigger GT keeps its setting while the light moves less than 0.25 stop (every
    # frame optimised with the hold rule: 68 %, 2 dB from frame 68)
    assert np.mean(sunset_gain <= 1.0) >= 0.8


@pytest.fixture(scope="module")
def office():
    return {c: run_controller("office", c, frames=100, width=W, height=H, score=False)
            for c in ("GT", "AE")}


def test_office_window_saturation(office):
    """What is true today: GT saturates *more* of the window scene than AE does (it settles
    about half a stop brighter than NEWG's own exhaustive optimum)."""
    gt, ae = office["GT"], office["AE"]
    sat_gt, sat_ae = gt.saturated[-50:].mean(), ae.saturated[-50:].mean()
    assert sat_ae > 0.05                                      # the window does clip under AE
    assert sat_gt > sat_ae


@pytest.mark.xfail(strict=True, reason="claim false: GT saturates ~26 % of the office view "
                   "vs AE's ~11 % (NEWG prefers the brighter frame)")
def test_claim_ae_overexposes_window_where_gt_does_not(office):
    gt, ae = office["GT"], office["AE"]
    assert gt.saturated[-50:].mean() < ae.saturated[-50:].mean()
