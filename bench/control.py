"""Benchmark one GT control decision: gcac (numba and OpenCV paths) vs a plain implementation.

    python bench/control.py [--decisions 60] [--out bench/results/control.md]

One decision = what ``GTController.step`` does on a 640x480 uint8 frame of the simulated
camera (``SimulatedCamera("office", seed=0)``, first frame, 5 ms / 0 dB): prepare the seed
(downsample to 160x120, inverse response), 15 NEWG evaluations on synthesized images
(``var_tol=0``: the full budget; the two seed points -- the frame's own settings and the
previous decision -- count), GP-MI acquisition over the 39 x 13 grid, the decision.
The controller gets a linear response (``curve=ResponseCurve.linear()``: no online
calibration to time) and ``settle_frames=0``; the same frame is fed again and again, so
every step is a decision warm-started from the previous one (each frame gets a new
stamp, 33 ms apart, so the motion estimate correlates consecutive frames as it does on a
camera). Times come from the
controller's own ``StepRecord`` (synthesis incl. seed preparation, metric, GP, total).

Variants, each in its own subprocess, one thread (``cv2.setNumThreads(1)``,
``*_NUM_THREADS=1``), all in the same run:

- ``gcac GT, numba``: the default when numba is installed (``gcac[fast]``);
- ``gcac GT, numba, two threads``: ``threads=2`` (the local entropy in two row bands),
  ``NUMBA_NUM_THREADS=2``;
- ``gcac GT, OpenCV``: ``GCAC_NO_NUMBA=1``;
- ``straightforward``: the same decision written plainly in this script -- the same
  synthesis (:func:`gcac.synthesis.prepare_seed` and ``Seed.render``) and SNR
  (:func:`gcac.noise.predict_snr_db`), NEWG from ``skimage.filters.rank.entropy`` +
  ``skimage.filters.sobel`` (``bench/metrics.py::reference_newg``), and a scikit-learn
  ``GaussianProcessRegressor`` with the same fixed kernel refitted from scratch at each
  point (no incremental updates), same seeds (frame, previous decision, GT's anchors),
  same acquisition, same 15 evaluations, same hold rule.

Writes bench/results/control.md (the paper's per-module table format, its numbers beside).
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, median_time_s, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

N_EVAL = 15
VARIANTS = {
    "numba": ("gcac GT, numba (gcac[fast])", {}),
    "threads2": ("gcac GT, numba, two threads (threads=2)",
                 {"GCAC_BENCH_THREADS": "2", "NUMBA_NUM_THREADS": "2"}),
    "moving": ("gcac GT, numba, camera turning (every candidate rendered with its motion "
               "blur)", {"GCAC_BENCH_MOVING": "1"}),
    "opencv": ("gcac GT, OpenCV (GCAC_NO_NUMBA=1)", {"GCAC_NO_NUMBA": "1"}),
    "light": ("gcac GT, numba, preset=\"light\" (80x60 seed, 10 evaluations)",
              {"GCAC_BENCH_PRESET": "light"}),
    "plain": ("straightforward: skimage NEWG + sklearn GP refit per point", {}),
}
#: The paper's per-module table (Kim, Cho & Kim), per decision / per image.
PAPER = {"synthesis_ms_per_eval": 0.25, "metric_ms_per_eval": 13.0, "total_ms": "93-101",
         "hz": "~10"}


def test_frame():
    from gcac.cameras.simulated import SimulatedCamera
    with SimulatedCamera("office", seed=0) as cam:
        return cam.grab()


# ------------------------------------------------------------------ gcac GT

#: The IMU rate of the "moving" variant: 1.5 rad/s of yaw with a 554 px focal length (60 deg
#: across 640 px): 830 px/s, i.e. 208 px/s at the 160-px seed, 1-4 px of blur at 5-20 ms.
MOVING_META = {"angular_rate_rad_s": (0.0, 1.5, 0.0), "focal_px": 554.0}


def run_gt(n_decisions: int, warmup: int) -> dict:
    import gcac.control
    from gcac.metrics._filters import numba_kernels
    from gcac.response.curve import ResponseCurve
    from gcac.types import Frame
    frame = test_frame()
    if os.environ.get("GCAC_BENCH_MOVING"):
        frame = Frame(frame.image, frame.exposure_us, frame.gain_db, frame.stamp_ns,
                      frame.bits, {**frame.meta, **MOVING_META})
    t0 = time.perf_counter()
    kernels = numba_kernels()  # compile / load from cache outside the timing
    compile_s = time.perf_counter() - t0
    # reoptimize="always": every step a decision (the default GT optimises on events only,
    # and the same frame fed again is none); a held frame is timed in gt_overheads
    ctrl = gcac.control.get("GT", preset=os.environ.get("GCAC_BENCH_PRESET"),
                            curve=ResponseCurve.linear(), var_tol=0.0, settle_frames=0,
                            reoptimize="always",
                            threads=int(os.environ.get("GCAC_BENCH_THREADS", "1")))
    rows, first = [], None
    for i in range(warmup + n_decisions):
        # a new stamp each frame (33 ms apart), as from a camera: the motion estimate runs
        cmd = ctrl.step(Frame(frame.image, frame.exposure_us, frame.gain_db,
                              (i + 1) * 33_333_333, frame.bits, frame.meta))
        rec = ctrl.last_record
        if not rec.decided or rec.evaluations != ctrl.n_max:
            raise RuntimeError(f"decision {i} did not use the full budget: {rec}")
        if first is None:
            first = (cmd.exposure_us, cmd.gain_db)
        if i >= warmup:
            rows.append((rec.synthesis_ms, rec.metric_ms, rec.gp_ms, rec.total_ms))
    out = summarize(rows)
    out.update(first_decision=first, numba=kernels is not None, compile_s=compile_s,
               overheads=gt_overheads(ctrl, frame), n_eval=ctrl.n_max)
    return out


def gt_overheads(ctrl, frame) -> dict:
    """Per-evaluation pieces inside GT's metric timer, and the seed preparation."""
    from gcac._image import downsample, to_float, to_gray
    from gcac.metrics.newg import newg_prepared
    from gcac.noise import predict_snr_db
    from gcac.synthesis import prepare_seed

    def clipped_check():  # what GTController._decide does before prepare_seed
        small = to_float(downsample(to_gray(frame.image), ctrl.synth_max_side), None)
        return float(np.mean(small <= 2.0 / 255.0)), float(np.mean(small >= 1.0 - 2.0 / 255.0))
    import gcac.control
    from gcac.control.gt.blur import MotionBlur
    from gcac.types import Frame
    from gcac.control.gt.light_change import light_change_stops
    from gcac._accel import kernels
    lut = kernels("gcac.metrics._lut_numba")
    threads = ctrl.threads
    seed = prepare_seed(frame.image, ctrl.curve, max_side=ctrl.synth_max_side)
    img, mask = seed.render(3000.0, 6.0, seed_exposure_us=frame.exposure_us,
                            seed_gain_db=frame.gain_db)
    ms = lambda fn: 1e3 * median_time_s(fn, repeat=200, warmup=10)  # noqa: E731
    blur = MotionBlur()
    frames = (Frame(frame.image, frame.exposure_us, frame.gain_db, i * 33_333_333, frame.bits)
              for i in itertools.count(1))      # new stamps: every update correlates
    fixed = MotionBlur()
    fixed.rate_px_s = 250.0                     # 5 px at 20 ms

    def _blurred(image):
        return fixed.apply(image, 20000.0)
    current = prepare_seed(frame.image, ctrl.curve, max_side=ctrl.synth_max_side)
    held = gcac.control.get("GT", curve=ctrl.curve, settle_frames=0, max_stops_per_step=None,
                            max_interval=10 ** 9)
    held.step(frame)                            # decides once; the same frame then holds

    def held_step():
        held.step(frame)
        assert not held.last_record.decided
    return {
        # the reference's quantiles are kept from its decision; the frame's are new
        "light_change_ms": ms(lambda: (setattr(current, "_quantile_codes", None),
                                       light_change_stops(seed, 5000.0, current, 5000.0))),
        "blur_update_ms": ms(lambda: (blur.update(next(frames), seed, full_width=640),
                                      blur.rate_px_s)),     # reading the rate correlates
        "blur_apply_ms": ms(lambda: _blurred(img)),
        "held_step_ms": ms(held_step),
        "prepare_seed_ms": ms(lambda: prepare_seed(frame.image, ctrl.curve,
                                                   max_side=ctrl.synth_max_side)),
        "render_ms": ms(lambda: seed.render(3000.0, 6.0, seed_exposure_us=frame.exposure_us,
                                            seed_gain_db=frame.gain_db)),
        "newg_prepared_ms": ms(lambda: newg_prepared(img, 30.0, saturated=mask)),
        "lut_eval_ms": (ms(lambda: lut.ewg_terms_lut(seed, 0.6, seed.unknown(0.6), 32, 5, 0.05,
                                                     16.0, 4.0, 1e-6, threads=threads))
                        if lut is not None else float("nan")),
        "predict_snr_db_ms": ms(lambda: predict_snr_db(6.0, sensor=ctrl.sensor,
                                                       level=ctrl.snr_level)),
        "clipped_check_ms": ms(clipped_check),
        "seed_shape": list(seed.shape),
    }


# ------------------------------------------------------------------ straightforward

class PlainGT:
    """The GT decision written plainly: skimage NEWG, sklearn GP refitted at each point."""

    def __init__(self):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel

        from gcac.gp import load_hyperparams
        from gcac.response.curve import ResponseCurve
        from gcac.types import Bounds
        import gcac.control
        hp = load_hyperparams()
        gt = gcac.control.get("GT", curve=ResponseCurve.linear())  # its seeds and hold rule
        self.anchors, self.hysteresis = gt.anchors, gt.hysteresis
        kernel = ConstantKernel(hp.signal_var, "fixed") * RBF(list(hp.length_scales), "fixed")
        self.make_gp = lambda: GaussianProcessRegressor(  # noqa: E731
            kernel, alpha=hp.noise_var, optimizer=None, normalize_y=True)
        self.bounds, self.curve = Bounds(), ResponseCurve.linear()
        u, v = np.linspace(0, 1, 39), np.linspace(0, 1, 13)
        uu, vv = np.meshgrid(u, v)
        self.cand = np.column_stack([uu.ravel(), vv.ravel()])
        self.alpha_sqrt = math.sqrt(math.log(2 / 1e-6))  # GP-MI, as gcac's default
        self.prev = None

    def decide(self, frame) -> tuple[tuple[float, float], dict]:
        from metrics import reference_newg

        from gcac.noise import predict_snr_db
        from gcac.synthesis import prepare_seed
        t = {"synthesis": 0.0, "metric": 0.0}
        start = time.perf_counter()
        seed = prepare_seed(frame.image, self.curve, max_side=160)
        t["synthesis"] += time.perf_counter() - start
        t0, g0, b = frame.exposure_us, frame.gain_db, self.bounds

        def evaluate(u, v):
            exposure_us, gain_db = b.from_unit(u, v)
            ts = time.perf_counter()
            img, mask = seed.render(float(exposure_us), float(gain_db), seed_exposure_us=t0,
                                    seed_gain_db=g0)
            tm = time.perf_counter()
            value = reference_newg(img, predict_snr_db(float(gain_db)), saturated=mask)
            t["synthesis"] += tm - ts
            t["metric"] += time.perf_counter() - tm
            return value

        u0, v0 = b.to_unit(t0, g0)
        points = [(float(u0), float(v0))] + ([self.prev] if self.prev else [])
        for a in self.anchors:  # GT's fixed anchor seeds, where not already a seed
            if all(abs(a[0] - p[0]) + abs(a[1] - p[1]) > 1e-9 for p in points):
                points.append(a)
        values = [evaluate(*p) for p in points]
        taken = np.zeros(len(self.cand), bool)
        gamma = 0.0
        while len(values) < N_EVAL:
            gp = self.make_gp().fit(np.array(points), np.array(values))
            mu, sd = gp.predict(self.cand, return_std=True)
            y_mean, y_std = gp._y_train_mean, gp._y_train_std
            var = (sd / y_std) ** 2
            score = (mu - y_mean) / y_std + self.alpha_sqrt * (np.sqrt(var + gamma)
                                                               - math.sqrt(gamma))
            score[taken] = -np.inf
            i = int(np.argmax(score))
            taken[i] = True
            gamma += float(var[i])
            points.append((float(self.cand[i, 0]), float(self.cand[i, 1])))
            values.append(evaluate(*points[-1]))
        gp = self.make_gp().fit(np.array(points), np.array(values))
        mu = gp.predict(self.cand)
        j = int(np.argmax(mu))
        self.prev = (float(self.cand[j, 0]), float(self.cand[j, 1]))
        if mu[j] - values[0] <= self.hysteresis * (max(values) - min(values)):
            self.prev = (float(u0), float(v0))  # GT's hold rule
        total = time.perf_counter() - start
        exposure_us, gain_db = b.from_unit(*self.prev)
        rec = {"synthesis_ms": 1e3 * t["synthesis"], "metric_ms": 1e3 * t["metric"],
               "gp_ms": 1e3 * (total - t["synthesis"] - t["metric"]), "total_ms": 1e3 * total}
        return (float(exposure_us), float(gain_db)), rec


def run_plain(n_decisions: int, warmup: int) -> dict:
    frame = test_frame()
    plain = PlainGT()
    rows, first = [], None
    for i in range(warmup + n_decisions):
        cmd, rec = plain.decide(frame)
        if first is None:
            first = cmd
        if i >= warmup:
            rows.append((rec["synthesis_ms"], rec["metric_ms"], rec["gp_ms"], rec["total_ms"]))
    out = summarize(rows)
    out.update(first_decision=first, other_ms=None)  # GP = the rest, by construction
    return out


def summarize(rows) -> dict:
    cols = list(zip(*rows))
    med = [statistics.median(c) for c in cols]
    other = statistics.median(t - a - b - c for a, b, c, t in rows)
    return {"n": len(rows), "synthesis_ms": med[0], "metric_ms": med[1], "gp_ms": med[2],
            "total_ms": med[3], "other_ms": other, "total_p10_ms": float(np.percentile(cols[3], 10)),
            "total_p90_ms": float(np.percentile(cols[3], 90))}


# ------------------------------------------------------------------ main

def child(variant: str, n: int) -> int:
    warmup = 3 if variant == "plain" else 10
    out = run_plain(n, warmup) if variant == "plain" else run_gt(n, warmup)
    print(json.dumps(out))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=60, help="timed decisions per variant")
    ap.add_argument("--plain-decisions", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3,
                    help="subprocess rounds per variant; the round with the lowest median "
                         "total is reported")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "control.md"))
    ap.add_argument("--cpu", type=int, default=None,
                    help="pin the one-thread variants to this core (a shared VM's cores can "
                         "differ by 1.5x from process to process; the two-thread one stays "
                         "free)")
    ap.add_argument("--child", choices=list(VARIANTS), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args.child, args.plain_decisions if args.child == "plain"
                     else args.decisions)
    if args.cpu is not None and shutil.which("taskset") is None:
        raise SystemExit("--cpu needs taskset (util-linux); run without it")
    results, rounds = {}, {name: [] for name in VARIANTS}
    for _ in range(args.rounds):  # variants interleaved, so load bursts hit all alike
        for name, (_, env) in VARIANTS.items():
            cmd = [sys.executable, __file__, "--child", name, "--decisions",
                   str(args.decisions), "--plain-decisions", str(args.plain_decisions)]
            if args.cpu is not None and name != "threads2":
                cmd = ["taskset", "-c", str(args.cpu), *cmd]
            proc = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True,
                                  text=True)
            if proc.returncode != 0:
                sys.stderr.write(proc.stderr)
                raise SystemExit(f"variant {name} failed")
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            rounds[name].append(r["total_ms"])
            print(name, f"{r['total_ms']:.3f} ms", file=sys.stderr)
            if name not in results or r["total_ms"] < results[name]["total_ms"]:
                results[name] = r
    for name in VARIANTS:
        results[name]["rounds"] = rounds[name]
    text = render(args, results)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


def render(args, res) -> str:
    def row(label, r):
        other = f"{r['other_ms']:.3f}" if r["other_ms"] is not None else "-"
        n = r.get("n_eval", N_EVAL)
        return (f"| {label} | {r['synthesis_ms']:.3f} | {r['synthesis_ms'] / n:.3f} | "
                f"{r['metric_ms']:.3f} | {r['metric_ms'] / n:.3f} | {r['gp_ms']:.3f} | "
                f"{other} | "
                f"{r['total_ms']:.3f} ({r['total_p10_ms']:.2f}-{r['total_p90_ms']:.2f}) | "
                f"{1e3 / r['total_ms']:.0f} |")
    p = PAPER
    out = ["# Control benchmark: one GT decision", "",
           f"Machine: {machine()}; one thread (cv2.setNumThreads(1), *_NUM_THREADS=1; the "
           "two-thread row: NUMBA_NUM_THREADS=2); "
           "each variant in its own subprocess, all in the same run; load average at "
           f"the end {os.getloadavg()[0]:.2f} (a shared machine inflates every row alike).",
           f"Command: `python bench/control.py --decisions {args.decisions} "
           f"--plain-decisions {args.plain_decisions} --rounds {args.rounds}"
           f"{'' if args.cpu is None else f' --cpu {args.cpu}'}` "
           f"({'one-thread variants pinned to core ' + str(args.cpu) + '; ' if args.cpu is not None else ''}"
           f"{args.rounds} "
           "rounds of one subprocess per variant, interleaved; each row is the round with "
           "the lowest median total, the medians of all rounds are listed below).",
           "Input: 640x480 uint8 frame of `SimulatedCamera(\"office\", seed=0)` (5 ms, 0 dB); "
           "every row but the light preset's (its own seed and budget, in its label): "
           f"`gcac.control.get(\"GT\", curve=ResponseCurve.linear(), var_tol=0, "
           f"settle_frames=0, reoptimize=\"always\")`: {N_EVAL} NEWG evaluations per decision on 160x120 "
           "synthesized images (seed points included: the frame's settings, the previous "
           "decision and GT's anchors), GP-MI over the 39x13 grid; the same frame fed "
           "repeatedly. "
           "Medians over the timed decisions (10th-90th percentile of the total in "
           "brackets); times from the controller's StepRecord.", "",
           "| implementation | synthesis ms | per eval | metric eval ms | per eval | GP ms | "
           "other ms | total control ms | Hz |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
           f"| paper (Kim, Cho & Kim; their table) | - | {p['synthesis_ms_per_eval']} | - | "
           f"{p['metric_ms_per_eval']} | - | - | {p['total_ms']} | {p['hz']} |"]
    for name, (label, _) in VARIANTS.items():
        r = res[name]
        if name == "numba" and not r.get("numba"):
            label += " -- numba NOT available, OpenCV path ran"
        out.append(row(f"{label} (n={r['n']})", r))
    num, cv, plain, moving = res["numba"], res["opencv"], res["plain"], res["moving"]
    ov = num["overheads"]
    ov_cv = cv["overheads"]
    med_num = statistics.median(num["rounds"])
    med_cv = statistics.median(cv["rounds"])
    two = res["threads2"]
    med_two = statistics.median(two["rounds"])
    light = res["light"]
    med_light = statistics.median(light["rounds"])
    out += ["", f"Target: one GT decision <= 1.5 ms median on one thread, and >= 60x "
            f"the straightforward version in the same run. numba, one thread: "
            f"{num['total_ms']:.2f} ms in the best round "
            f"({'met' if num['total_ms'] <= 1.5 else 'MISSED'}), {med_num:.2f} ms as the median "
            f"of the rounds ({'met' if med_num <= 1.5 else 'missed'}); two threads: "
            f"{two['total_ms']:.2f} ms best, {med_two:.2f} ms median of rounds; OpenCV only: "
            f"{cv['total_ms']:.2f} ms best, {med_cv:.2f} ms median of rounds. The rounds "
            "differ by the load of this shared machine, not by the code. "
            f"With the camera turning (every candidate rendered with its motion blur, "
            f"1-4 px at the seed): {moving['total_ms']:.2f} ms. "
            f"The `light` preset (80x60 seed, 10 evaluations: not SPEC's decision; its "
            f"tracking in bench/results/seed_size.md and stable_gt.md): "
            f"{light['total_ms']:.2f} ms best, {med_light:.2f} ms median of rounds "
            f"({'met' if med_light <= 1.5 else 'missed'}). "
            f"Speed-up over the straightforward implementation: "
            f"{plain['total_ms'] / num['total_ms']:.0f}x (numba, one thread; "
            f"{'met' if plain['total_ms'] / num['total_ms'] >= 60 else 'MISSED'}), "
            f"{plain['total_ms'] / two['total_ms']:.0f}x (two threads), "
            f"{plain['total_ms'] / cv['total_ms']:.0f}x (OpenCV).", "",
            "## Where the time of a gcac decision goes", "",
            "Pieces timed alone in the same subprocesses (median of 200 calls):", "",
            "| piece | numba ms | OpenCV ms | per decision |", "|---|---:|---:|---|",
            f"| prepare_seed (640x480 -> {ov['seed_shape'][1]}x{ov['seed_shape'][0]}, "
            f"inverse response) | {ov['prepare_seed_ms']:.3f} | {ov_cv['prepare_seed_ms']:.3f} "
            "| once |",
            f"| Seed.render (one LUT; the render path) | {ov['render_ms']:.3f} | "
            f"{ov_cv['render_ms']:.3f} | per such evaluation |",
            f"| newg_prepared at 160x120 (the render path: blurred candidates, no numba) | "
            f"{ov['newg_prepared_ms']:.3f} | {ov_cv['newg_prepared_ms']:.3f} | per such "
            "evaluation |",
            f"| one-call LUT evaluation (table + render + NEWG's terms, numba; two threads: "
            f"{two['overheads']['lut_eval_ms']:.3f}) | {ov['lut_eval_ms']:.3f} | - | "
            f"x{N_EVAL} |",
            f"| predict_snr_db (inside GT's metric timer) | {ov['predict_snr_db_ms']:.3f} | "
            f"{ov_cv['predict_snr_db_ms']:.3f} | x{N_EVAL} |",
            f"| GT's clipped-frame check (downsample 640x480 -> 160 + 2 means; not in a "
            f"module timer, so in 'other') | {ov['clipped_check_ms']:.3f} | "
            f"{ov_cv['clipped_check_ms']:.3f} | once |",
            f"| light change from matched quantiles (the trigger, every decision frame) | "
            f"{ov['light_change_ms']:.3f} | {ov_cv['light_change_ms']:.3f} | once |",
            f"| image motion by phase correlation (MotionBlur, read on every optimising frame) | "
            f"{ov['blur_update_ms']:.3f} | {ov_cv['blur_update_ms']:.3f} | once |",
            f"| a 5-px motion blur on a render (filter2D) | {ov['blur_apply_ms']:.3f} | "
            f"{ov_cv['blur_apply_ms']:.3f} | per evaluation of >= 1 px blur |",
            f"| a whole frame without an event (default GT: seed, guard, trigger, hold) | "
            f"{ov['held_step_ms']:.3f} | {ov_cv['held_step_ms']:.3f} | per frame |", "",
            "Synthesis = `prepare_seed` (+ the renders of the render path); metric = 15 x "
            "(the SNR + the one-call LUT evaluation, which renders inside its kernel; or "
            "`newg_prepared` on the render path); GP = `gcac.optimize.maximize` minus the objective calls (one "
            "rank-one update per evaluation, acquisitions over 507 candidates); other = the rest of "
            "`step` (frame check, the clipped-frame check, bookkeeping), median of the "
            "per-decision differences. With numba the metric is "
            f"{100 * num['metric_ms'] / num['total_ms']:.0f} % of a decision, the GP "
            f"{100 * num['gp_ms'] / num['total_ms']:.0f} %, synthesis "
            f"{100 * num['synthesis_ms'] / num['total_ms']:.0f} %, other "
            f"{100 * num['other_ms'] / num['total_ms']:.0f} % (GT now takes its clipped-frame "
            "check from the prepared seed, so the check's row above is no longer paid).", "",
            f"numba kernels ready in {num['compile_s']:.2f} s at the first use in that "
            "process (compiled, or loaded from numba's on-disk cache).", "",
            "Median total per round, ms: " + "; ".join(
                f"{n} " + ", ".join(f"{v:.2f}" for v in res[n]["rounds"]) for n in VARIANTS)
            + ".", "",
            "First decision (exposure us, gain dB): " + "; ".join(
                f"{n} ({res[n]['first_decision'][0]:.0f}, {res[n]['first_decision'][1]:.2f})"
                for n in VARIANTS) + ".", ""]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
