"""How large a brightness step between two frames do the bench's trackers survive?

    nice -n 5 python bench/tracker_tolerance.py --size 320 240 --seeds 0 1

GT's rate limit (gcac.control.gt.rate_limit) rests on this measurement of the trackers: KLT (pyramidal Lucas-Kanade, the bench's ``KLTTracker`` with its
forward-backward check) assumes brightness constancy, ORB's FAST test uses an absolute
threshold; both lose features when the exposure amount jumps between frames.

For every scene of the bench (procedural and real-map) and noise seed, at ``--times``
instants, a frame A is captured at the exposure amount that gives mean intensity ~0.4
(found by bisection on noise-free captures, exposure first then gain, as AE would split
it) and the next frame B (one frame period later, the camera still moving) at that amount
x 2^s for steps s (stops). Reported per s: the fraction of A's KLT corners still tracked in
B (forward-backward within 1 px), relative to s = 0, and ORB/RANSAC inliers relative to
s = 0 (median over scenes, instants and seeds, with the 10th percentile). Writes
bench/results/tracker_tolerance.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac._progress import Progress  # noqa: E402
from gcac.cameras import open_camera  # noqa: E402
from gcac.control.ae import split_exposure_amount  # noqa: E402
from gcac.evaluate.bench import SCENES, _controller_bounds  # noqa: E402
from gcac.evaluate.tracking import KLTTracker, to_uint8, track_pair  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
STEPS = (0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.75, 1.0)


def _mean(frame) -> float:
    return float(to_uint8(frame.image, bits=frame.bits).mean()) / 255.0


def _amount_for(camera, bounds, t_s, target=0.4) -> float:
    """Exposure amount (us) whose capture has mean ~target (bisection in log amount)."""
    lo, hi = np.log2(bounds.exposure_us_min), np.log2(bounds.exposure_us_max) + 2.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        cmd = split_exposure_amount(2.0 ** mid, bounds)
        if _mean(camera.capture(cmd.exposure_us, cmd.gain_db, t_s=t_s)) < target:
            lo = mid
        else:
            hi = mid
    return 2.0 ** (0.5 * (lo + hi))


def klt_survival(a, b) -> float:
    """Fraction of A's KLT corners tracked into B (the bench tracker's rules)."""
    tracker = KLTTracker()
    tracker.update(a.image, bits=a.bits)
    n = tracker.n_tracks
    if n == 0:
        return float("nan")
    tracker.min_tracks = 1            # no re-detection in B: count survivors only
    tracker.update(b.image, bits=b.bits)
    return tracker.n_tracks / n


def measure(scene: str, seed: int, *, size, times, bar) -> list:
    """Rows (scene, seed, t_s, step, klt, inliers) for one scene and seed."""
    rows = []
    noisy = open_camera("sim", scene=scene, seed=seed, width=size[0], height=size[1])
    quiet = open_camera("sim", scene=scene, seed=seed, width=size[0], height=size[1],
                        noise=False)
    try:
        bounds = _controller_bounds(noisy, scene)
        period_s = 1.0 / 30.0
        for t_s in times:
            amount = _amount_for(quiet, bounds, t_s)
            cmd_a = split_exposure_amount(amount, bounds)
            a = noisy.capture(cmd_a.exposure_us, cmd_a.gain_db, t_s=t_s)
            for sign in (1, -1):
                for s in STEPS:
                    if sign < 0 and s == 0:
                        continue
                    cmd_b = split_exposure_amount(amount * 2.0 ** (sign * s), bounds)
                    b = noisy.capture(cmd_b.exposure_us, cmd_b.gain_db, t_s=t_s + period_s)
                    inl = track_pair(a.image, b.image, bits=a.bits).n_inliers
                    rows.append((scene, seed, t_s, sign * s, klt_survival(a, b), inl))
                bar.update(1, status=f"{scene} s{seed}")
    finally:
        noisy.close()
        quiet.close()
    return rows


def summarise(rows) -> dict:
    """step -> (klt median, klt p10, inlier-ratio median, inlier-ratio p10)."""
    base = {(r[0], r[1], r[2]): (r[4], r[5]) for r in rows if r[3] == 0.0}
    by_step: dict = {}
    for scene, seed, t_s, s, klt, inl in rows:
        k0, i0 = base[(scene, seed, t_s)]
        if not (k0 > 0 and i0 > 0):
            continue
        by_step.setdefault(s, []).append((klt / k0, inl / i0))
    out = {}
    for s, vals in sorted(by_step.items()):
        v = np.array(vals, float)
        out[s] = (np.nanmedian(v[:, 0]), np.nanpercentile(v[:, 0], 10),
                  np.nanmedian(v[:, 1]), np.nanpercentile(v[:, 1], 10), len(v))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--times", type=float, nargs="+", default=[1.0, 3.5, 6.0])
    p.add_argument("--out", default=str(RESULTS / "tracker_tolerance.md"))
    a = p.parse_args(argv)
    scenes = [s for s in SCENES if not s.startswith("bracketed:")]
    t0 = time.perf_counter()
    rows = []
    with Progress(total=len(scenes) * len(a.seeds) * len(a.times) * 2,
                  label="tolerance") as bar:
        for scene in scenes:
            for seed in a.seeds:
                rows += measure(scene, seed, size=tuple(a.size), times=a.times, bar=bar)
    table = summarise(rows)
    # The largest step at which the median KLT survival stays >= 95 % and its 10th
    # percentile >= 80 % (both directions).
    ok = [abs(s) for s, v in table.items() if v[0] >= 0.95 and v[1] >= 0.80]
    bad = [abs(s) for s, v in table.items() if not (v[0] >= 0.95 and v[1] >= 0.80)]
    safe = max([s for s in ok if all(b > s for b in bad)], default=0.0)
    lines = [
        "# Tracker tolerance to a brightness step (`bench/tracker_tolerance.py`)", "",
        __doc__.split("\n\n", 2)[2].strip(), "",
        f"Machine: {machine()}. Command: `python bench/tracker_tolerance.py --size "
        f"{a.size[0]} {a.size[1]} --seeds {' '.join(map(str, a.seeds))} --times "
        f"{' '.join(map(str, a.times))}` ({time.perf_counter() - t0:.0f} s); "
        f"{len(scenes)} scenes.", "",
        "| step (stops) | KLT survival, median | KLT p10 | ORB inliers / step 0, median "
        "| inliers p10 | pairs |", "|---:|---:|---:|---:|---:|---:|"]
    for s, (km, kp, im, ip, n) in table.items():
        lines.append(f"| {s:+.2f} | {km:.3f} | {kp:.3f} | {im:.3f} | {ip:.3f} | {n} |")
    lines += ["", f"Largest step with median KLT survival >= 95 % and p10 >= 80 % in both "
              f"directions (all smaller steps too): **{safe:.2f} stops**. The loss grows "
              "faster than the step (convex), so a change costs the tracker least spread "
              "thinly: GT's `max_stops_per_step` is chosen at or below this row, among "
              "0.05 / 0.1 / 0.15, on the bench's choice seeds (bench/results/stable_gt.md: "
              "0.05); a light step of 0.5 stop or more (median survival 0.6-0.7, already "
              "lost) is compensated at once (`jump_stops`).", ""]
    Path(a.out).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
