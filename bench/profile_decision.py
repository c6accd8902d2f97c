"""Where one GT decision's time goes: every stage, per evaluation and per decision.

    python bench/profile_decision.py [--decisions 200] [--label NAME] [--out FILE.md]
        [--json FILE.json] [--threads 1]

The decision is the one ``bench/control.py`` times (the first 640x480 frame of
``SimulatedCamera("office", seed=0)``, GT with a linear response, ``var_tol=0`` so every
decision spends its 15 evaluations, ``settle_frames=0``, ``reoptimize="always"``, the
same image fed again and again with a new stamp, 33 ms apart: a warm-started decision
each step, and the motion estimate correlates every frame as on a real camera).

Every stage is a function of gcac wrapped, in this process only, by a timer that keeps a
stack: a stage's *self* time is its wall time minus the stages called inside it, so the
rows add up to the instrumented decision and nothing is counted twice. The wrapper costs
~0.3 us per call; the un-instrumented median of the same decisions is printed beside
("instrumented - plain" is that cost). Functions that do not exist in the tree being
profiled (a stage added or removed by a change) are skipped, so the same script profiles
the code before and after a change. ``glue`` is the time of ``GTController.step`` not in
any stage below it (Python between the stages).

One thread by default (``cv2.setNumThreads(1)``, ``NUMBA_NUM_THREADS=1``); ``--threads 2``
profiles the two-thread configuration (GT ``threads=2``, ``NUMBA_NUM_THREADS=2``).
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _threads_from_argv() -> int:
    if "--threads" in sys.argv:
        return int(sys.argv[sys.argv.index("--threads") + 1])
    return 1


_THREADS = _threads_from_argv()
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = str(_THREADS)

from _common import ROOT, machine  # noqa: E402

#: (stage name, module, attribute path, per: "decision" or "evaluation"), outermost first.
#: A stage's time is its own (inner stages subtracted).
STAGES = (
    ("step (frame check, record)", "gcac.control.base", "ControllerBase.step", "decision"),
    ("prepare_seed", "gcac.synthesis", "prepare_seed", "decision"),
    ("motion estimate (MotionBlur.update)", "gcac.control.gt.blur", "MotionBlur.update",
     "decision"),
    ("motion estimate: phase correlation", "gcac.control.gt.blur", "MotionBlur._resolve",
     "decision"),
    ("clip guard", "gcac.control.gt.guards", "ClipGuard.step", "decision"),
    ("trigger", "gcac.control.gt.trigger", "ChangeTrigger.due", "decision"),
    ("trigger: remember", "gcac.control.gt.trigger", "ChangeTrigger.remember", "decision"),
    ("monitor: remember", "gcac.control.gt.monitor", "PredictionMonitor.remember", "decision"),
    ("clip cap", "gcac.control.gt.clip_cap", "ClipCap.limit", "decision"),
    ("rate limit", "gcac.control.gt.rate_limit", "RateLimit.limit", "decision"),
    ("maximize (set-up, loop, argmax)", "gcac.optimize", "maximize", "decision"),
    ("GP: new model", "gcac.gp.model", "GaussianProcess.__init__", "decision"),
    ("GP: add a point", "gcac.gp.model", "GaussianProcess.add", "evaluation"),
    ("GP: acquisition scores", "gcac.acquisition", "GPMI.scores", "evaluation"),
    ("GP: acquisition argmax", "gcac.acquisition", "GPMI.argmax", "evaluation"),
    ("search space: unit -> settings", "gcac.control.gt.space", "ExposureGainBox.settings",
     "evaluation"),
    ("render (Seed.render)", "gcac.synthesis", "Seed.render", "evaluation"),
    ("render: table T_k", "gcac.synthesis", "Seed.table", "evaluation"),
    ("SNR of the candidate", "gcac.control.gt.objective", "RenderedMetric._snr_db",
     "evaluation"),
    ("NEWG wrapper (newg_prepared)", "gcac.metrics.newg", "newg_prepared", "evaluation"),
    ("EWG wrapper (numba ewg_terms)", "gcac.metrics._entropy_numba", "ewg_terms",
     "evaluation"),
    ("kernel: entropy map", "gcac.metrics._entropy_numba", "entropy_map", "evaluation"),
    ("kernel: combine (Sobel, sums)", "gcac.metrics._entropy_numba", "combine", "evaluation"),
    ("LUT evaluation wrapper (ewg_terms_lut)", "gcac.metrics._lut_numba", "ewg_terms_lut",
     "evaluation"),
    ("LUT evaluation wrapper (LutTerms: the same, arguments gathered once a decision)",
     "gcac.metrics._lut_numba", "LutTerms.__call__", "evaluation"),
    ("kernel: table + render + entropy map", "gcac.metrics._lut_numba", "lut_entropy",
     "evaluation"),
    ("kernel: table + render + entropy map, two bands", "gcac.metrics._lut_numba",
     "lut_entropy_parallel", "evaluation"),
    ("kernel: GP add_point", "gcac.gp._kernels", "add_point", "evaluation"),
    ("kernel: GP-MI argmax", "gcac.gp._kernels", "gpmi_argmax", "evaluation"),
)


class Profiler:
    """Stack of running stages; self time per stage."""

    def __init__(self):
        self.stack: list[list] = []        # [name, start, child time]
        self.self_s: dict[str, float] = {}
        self.calls: dict[str, int] = {}

    def wrap(self, name, fn):
        stack, self_s, calls = self.stack, self.self_s, self.calls
        clock = time.perf_counter

        def timed(*args, **kwargs):
            frame = [name, clock(), 0.0]
            stack.append(frame)
            try:
                return fn(*args, **kwargs)
            finally:
                stack.pop()
                wall = clock() - frame[1]
                self_s[name] = self_s.get(name, 0.0) + wall - frame[2]
                calls[name] = calls.get(name, 0) + 1
                if stack:
                    stack[-1][2] += wall
        timed.__wrapped__ = fn
        return timed

    def reset(self):
        self.self_s.clear()
        self.calls.clear()


def _resolve(module: str, path: str):
    try:
        obj = importlib.import_module(module)
    except ImportError:
        return None, None, None
    parts = path.split(".")
    owner = obj
    for p in parts[:-1]:
        owner = getattr(owner, p, None)
        if owner is None:
            return None, None, None
    fn = owner.__dict__.get(parts[-1]) if isinstance(owner, type) else getattr(owner, parts[-1],
                                                                              None)
    return (owner, parts[-1], fn) if fn is not None else (None, None, None)


def instrument(prof: Profiler) -> list[str]:
    """Wrap every stage that exists here; also rebind the names other modules imported."""
    present = []
    for name, module, path, _ in STAGES:
        owner, attr, fn = _resolve(module, path)
        if fn is None:
            continue
        wrapped = prof.wrap(name, fn)
        setattr(owner, attr, wrapped)
        if not isinstance(owner, type):        # module-level function: rebind importers
            for mod in list(sys.modules.values()):
                if getattr(mod, "__name__", "").startswith("gcac") and \
                        getattr(mod, attr, None) is fn:
                    setattr(mod, attr, wrapped)
        present.append(name)
    # the metric table the objective captured at import time
    import gcac.metrics as metrics
    for key, (fn, aware) in list(metrics.PREPARED_METRIC_METHODS.items()):
        inner = getattr(sys.modules["gcac.metrics.newg"], "newg_prepared", None)
        if key == "newg" and inner is not None and inner is not fn:
            metrics.PREPARED_METRIC_METHODS[key] = (inner, aware)
    return present


#: GT options beyond the decision's own (``--gt KEY=VALUE``), e.g. ``synth_max_side=80``.
GT_OPTIONS: dict = {}


def make_controller():
    import gcac.control
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.response.curve import ResponseCurve
    with SimulatedCamera("office", seed=0) as cam:
        frame = cam.grab()
    options = {"curve": ResponseCurve.linear(), "var_tol": 0.0, "settle_frames": 0,
               "reoptimize": "always", **({"threads": _THREADS} if _THREADS > 1 else {}),
               **GT_OPTIONS}                     # --gt overrides the decision's own
    ctrl = gcac.control.get("GT", **options)
    return ctrl, _Frames(frame)


def _gt_option(text: str):
    """``KEY=VALUE`` -> (key, value), the value read as a Python literal (else the string)."""
    import ast
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"--gt takes KEY=VALUE, got {text!r}")
    try:
        return key, ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return key, value                        # a bare word: a string option


class _Frames:
    """The same image with a new stamp each time (33 ms apart), so the motion estimate
    correlates every frame, as on a real camera (same image: no motion, no blur)."""

    def __init__(self, frame):
        self.frame, self.i = frame, 0

    def next(self):
        from gcac.types import Frame
        f = self.frame
        self.i += 1
        return Frame(f.image, f.exposure_us, f.gain_db, self.i * 33_333_333, f.bits, f.meta)


def plain_median_ms(n: int) -> float:
    ctrl, frames = make_controller()
    for _ in range(20):
        ctrl.step(frames.next())
    times = []
    for _ in range(n):
        frame = frames.next()
        t0 = time.perf_counter()
        ctrl.step(frame)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def profile(n: int) -> dict:
    from gcac.metrics._filters import numba_kernels
    numba_kernels()
    plain_ms = plain_median_ms(n)
    prof = Profiler()
    present = instrument(prof)
    ctrl, frames = make_controller()
    for _ in range(20):
        ctrl.step(frames.next())
    prof.reset()
    totals = []
    for _ in range(n):
        frame = frames.next()
        t0 = time.perf_counter()
        ctrl.step(frame)
        totals.append(time.perf_counter() - t0)
        rec = ctrl.last_record
        if not rec.decided or rec.evaluations != ctrl.n_max:
            raise RuntimeError(f"not a full decision: {rec}")
    rows = []
    per = {name: p for name, _, _, p in STAGES}
    for name in present:
        if name not in prof.self_s:
            continue
        rows.append({"stage": name, "ms_per_decision": 1e3 * prof.self_s[name] / n,
                     "calls_per_decision": prof.calls[name] / n, "per": per[name]})
    return {"rows": rows, "instrumented_ms": 1e3 * statistics.mean(totals),
            "plain_median_ms": plain_ms, "decisions": n, "threads": _THREADS,
            "numba": numba_kernels() is not None, "evaluations": ctrl.n_max,
            "seed_side": ctrl.synth_max_side}


def write_md(result: dict, label: str, out: Path, command: str) -> None:
    rows = result["rows"]
    total = sum(r["ms_per_decision"] for r in rows)
    lines = [f"# One GT decision, stage by stage ({label})", "",
             f"Machine: {machine()}; {result['threads']} thread(s); numba "
             f"{'on' if result['numba'] else 'off'}.",
             f"Command: `{command}`.",
             f"Decision: `bench/control.py`'s (640x480 office frame, "
             f"{result.get('evaluations', 15)} evaluations on the "
             f"{result.get('seed_side', 160)}x{round(result.get('seed_side', 160) * 3 / 4)} "
             "seed, warm-started, linear response"
             + (", GT options " + ", ".join(f"{k}={v!r}" for k, v in
                                            result.get("gt_options", {}).items())
                if result.get("gt_options") else "")
             + "). Self time of each stage (inner "
             f"stages subtracted), mean over {result['decisions']} decisions; 'step' is "
             "the glue of `GTController.step` not inside any stage below it.", "",
             "| stage | ms / decision | calls / decision | us / call | share |",
             "|---|---:|---:|---:|---:|"]
    for r in sorted(rows, key=lambda r: -r["ms_per_decision"]):
        us = 1e3 * r["ms_per_decision"] / max(r["calls_per_decision"], 1e-12)
        lines.append(f"| {r['stage']} | {r['ms_per_decision']:.3f} | "
                     f"{r['calls_per_decision']:.1f} | {us:.1f} | "
                     f"{100 * r['ms_per_decision'] / total:.0f} % |")
    lines += [f"| **sum (instrumented decision)** | **{total:.3f}** | | | |", "",
              f"Un-instrumented median of the same decisions: {result['plain_median_ms']:.3f} "
              f"ms (the timers cost {total - result['plain_median_ms']:.3f} ms).", ""]
    out.write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--label", default="HEAD")
    ap.add_argument("--gt", type=_gt_option, action="append", default=[],
                    metavar="KEY=VALUE", help="a GT option (e.g. synth_max_side=80); repeatable")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    import cv2
    cv2.setNumThreads(args.threads)
    GT_OPTIONS.update(dict(args.gt))
    result = profile(args.decisions)
    result["gt_options"] = GT_OPTIONS
    result["label"] = args.label
    command = "python bench/profile_decision.py " + " ".join(sys.argv[1:])
    out = args.out or ROOT / "bench" / "results" / f"profile_{args.label}.md"
    write_md(result, args.label, out, command.strip())
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    print(out.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
