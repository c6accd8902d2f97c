"""Soak run: many GT decisions on the simulated camera under random illumination.

Every frame is a decision (``settle_frames=0``). The illumination is a random script of
steps and log ramps (:class:`RandomLight`, levels log-uniform over ``--range`` stops
around the office's 320 lux), applied to the room light and the window alike; the camera
pans (the office scene's default path). Per window of ``--window`` decisions the script
records the decision rate, the process's resident memory (``/proc/self/statm``) and
Python-heap memory (``tracemalloc``, optional, slows the run), and counts commands that
leave the controller's box or are not finite (``run_loop``'s check). The loop is driven
here rather than through :func:`gcac.evaluate.loop.run_loop` because a Trace keeps one
row per frame (~100,000 rows would be the memory growth we want to rule out).

Writes ``bench/results/soak.md`` (tables, machine line, command) and ``soak.png``
(decisions/s and memory over the run), and prints one progress line per window (run it
with ``nohup ... > soak.log &``).

    python bench/soak.py --decisions 100000            # the full run (~hours on 2 shared cores)
    python bench/soak.py --decisions 2000 --window 200  # a quick look
    python bench/soak.py --properties --decisions 0     # only the property-test counts
"""
from __future__ import annotations

import argparse
import bisect
import math
import os
import resource
import sys
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

__all__ = ["RandomLight", "soak", "main"]

RESULTS = ROOT / "bench" / "results"


@dataclass(frozen=True)
class RandomLight:
    """A random illumination script: segments of 0.3-6 s, each a step to a new level or
    a log ramp to it. Deterministic under ``seed``; covers ``duration_s`` seconds (then
    it holds the last level).

    Parameters
    ----------
    duration_s : float
        Time covered, seconds.
    low, high : float
        Range of the light factor (log-uniform), relative to the scene's lux.
    seed : int
    """

    duration_s: float = 4000.0
    low: float = 0.01
    high: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        starts, a_levels, b_levels = [0.0], [], []
        level = 1.0
        t = 0.0
        while t < self.duration_s:
            new = float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
            ramp = rng.random() < 0.5
            a_levels.append(level if ramp else new)
            b_levels.append(new)
            level = new
            t += float(rng.uniform(0.3, 6.0))
            starts.append(t)
        object.__setattr__(self, "_starts", tuple(starts))
        object.__setattr__(self, "_a", tuple(a_levels))
        object.__setattr__(self, "_b", tuple(b_levels))

    def __call__(self, t_s: float) -> float:
        i = bisect.bisect_right(self._starts, t_s) - 1
        if i >= len(self._a):
            return self._b[-1]
        if i < 0:
            return self._a[0]
        t0, t1 = self._starts[i], self._starts[i + 1]
        a, b = self._a[i], self._b[i]
        if a == b:
            return a
        w = min(max((t_s - t0) / (t1 - t0), 0.0), 1.0)
        return math.exp((1 - w) * math.log(a) + w * math.log(b))


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def soak(decisions: int, *, width: int = 160, height: int = 120, window: int = 1000,
         seed: int = 0, trace_python: bool = False, curve: str = "online", log=None,
         checkpoint=None, checkpoint_every: int = 10) -> dict:
    """Run ``decisions`` GT steps; returns the per-window rows and the totals.

    Parameters
    ----------
    decisions : int
        Controller steps (one per frame, all decisions: ``settle_frames=0``).
    width, height : int
        Simulated image size, pixels.
    window : int
        Decisions per reported window.
    seed : int
        Seed of the light script and of the camera noise.
    trace_python : bool
        Also track the Python heap with tracemalloc (slower).
    curve : {"online", "linear"}
        GT's response: fitted online (the default controller) or given (linear, the sim's).
    log : callable(str), optional
        Progress sink (one line per window).
    checkpoint : callable(dict), optional
        Called with the result so far every ``checkpoint_every`` windows (partial reports
        of a run that is stopped early).

    Returns
    -------
    dict
        ``rows`` (window, decisions, seconds, decisions_per_s, rss_mb, heap_mb), totals.
    """
    import gcac.control
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.response import ResponseCurve
    from gcac.scenes import get as get_scene

    light = RandomLight(duration_s=decisions * 0.025 + 60.0, seed=seed)
    scene = get_scene("office", light=light, emit=light)
    cam = SimulatedCamera(scene, width=width, height=height, seed=seed)
    ctl = gcac.control.get("GT", settle_frames=0,
                           curve=ResponseCurve.linear() if curve == "linear" else None)
    bounds = ctl.bounds
    out_of_bounds = 0
    notes: dict[str, int] = {}
    rows = []
    if trace_python:
        tracemalloc.start()
    # controller time of every step, allocated once (a growing list would be the memory
    # growth this run looks for); kind 1 = a full decision (the optimizer ran), 0 = any
    # other step (clipped-frame fallback, calibration frame, hold)
    step_ms = np.zeros(decisions, np.float32)
    full = np.zeros(decisions, bool)
    hidden = {"failed": 0, "clipped": 0}   # what the base class's catch and clip hide
    t_start = time.perf_counter()
    t_win = t_start
    decided = 0
    for i in range(decisions):
        frame = cam.grab()
        cmd = ctl.step(frame)
        if not (bounds.contains(cmd) and math.isfinite(cmd.exposure_us)
                and math.isfinite(cmd.gain_db)):
            out_of_bounds += 1
            cmd = bounds.clip(cmd)
        cam.set(cmd)
        rec = ctl.last_record
        decided += bool(rec.decided)
        step_ms[i], full[i] = rec.total_ms, rec.evaluations > 0
        hidden["failed"] += bool(rec.failed)
        hidden["clipped"] += bool(rec.clipped)
        key = rec.note.split(":")[0].split("(")[0].strip() or "decision"
        notes[key] = notes.get(key, 0) + 1
        if (i + 1) % window == 0 or i + 1 == decisions:
            now = time.perf_counter()
            n = (i + 1) - (rows[-1]["decisions"] if rows else 0)
            heap = tracemalloc.get_traced_memory()[0] / 2 ** 20 if trace_python else float("nan")
            row = {"window": len(rows), "decisions": i + 1, "seconds": now - t_start,
                   "decisions_per_s": n / (now - t_win), "rss_mb": _rss_mb(), "heap_mb": heap,
                   "sim_s": frame.stamp_ns * 1e-9, "lux": float(frame.meta["lux"])}
            rows.append(row)
            t_win = now
            if log is not None:
                log(f"{i + 1}/{decisions} decisions, {row['seconds']:.0f} s, "
                    f"{row['decisions_per_s']:.1f}/s, rss {row['rss_mb']:.1f} MB, heap "
                    f"{heap:.2f} MB, out of bounds {out_of_bounds}")
            if checkpoint is not None and len(rows) % checkpoint_every == 0:
                checkpoint(_result(rows, i + 1, decided, out_of_bounds, notes, t_start,
                                   step_ms[:i + 1], full[:i + 1], hidden))
    if trace_python:
        tracemalloc.stop()
    return _result(rows, decisions, decided, out_of_bounds, notes, t_start, step_ms, full,
                   hidden)


def _split(step_ms: np.ndarray, full: np.ndarray) -> dict:
    """Controller time of full decisions and of the other steps: count, median ms, and
    the rate one would get if every step were of that kind (1000 / median)."""
    out = {}
    for kind, sel in (("full", full), ("other", ~full)):
        ms = step_ms[sel]
        med = float(np.median(ms)) if ms.size else float("nan")
        out[kind] = {"steps": int(ms.size), "median_ms": med,
                     "total_s": float(ms.sum()) / 1e3, "per_s": 1e3 / med if ms.size else 0.0}
    return out


def _result(rows, decisions, decided, out_of_bounds, notes, t_start, step_ms, full,
            hidden) -> dict:
    return {"rows": list(rows), "decisions": decisions, "decided": decided,
            "split": _split(step_ms, full), "hidden": dict(hidden),
            "out_of_bounds": out_of_bounds, "notes": dict(notes),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "seconds": time.perf_counter() - t_start}


def _plot(result: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = result["rows"]
    x = [r["decisions"] for r in rows]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a.plot(x, [r["decisions_per_s"] for r in rows], lw=1)
    a.set_ylabel("GT steps / s")
    a.set_ylim(bottom=0)
    a.grid(alpha=0.3)
    warm = rows[min(len(rows) - 1, max(1, len(rows) // 10))]
    b.plot(x, [r["rss_mb"] - warm["rss_mb"] for r in rows], lw=1,
           label=f"resident (RSS) - {warm['rss_mb']:.0f} MB")
    if any(math.isfinite(r["heap_mb"]) for r in rows):
        b.plot(x, [r["heap_mb"] - warm["heap_mb"] for r in rows], lw=1,
               label=f"Python heap (tracemalloc) - {warm['heap_mb']:.1f} MB")
    b.axvline(warm["decisions"], color="0.6", lw=0.8, ls="--")
    b.set_ylabel("memory growth since\nwarm-up (dashed), MB")
    b.set_xlabel("decisions")
    b.legend(loc="lower right")
    b.grid(alpha=0.3)
    fig.suptitle(f"Soak: {result['decisions']:,} GT decisions, out of bounds: "
                 f"{result['out_of_bounds']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write_csv(rows: list, path: Path) -> None:
    keys = list(rows[0]) if rows else []
    lines = [",".join(keys)] + [",".join(f"{r[k]:.6g}" if isinstance(r[k], float) else str(r[k])
                                        for k in keys) for r in rows]
    path.write_text("\n".join(lines) + "\n")


def rows_from_log(path) -> list:
    """Window rows parsed from a progress log of this script (to re-plot a run)."""
    import re
    pat = re.compile(r"(\d+)/\d+ decisions, (\d+) s, ([\d.]+)/s, rss ([\d.]+) MB, heap "
                     r"([\d.na]+) MB")
    rows = []
    for line in Path(path).read_text().splitlines():
        m = pat.match(line)
        if m:
            rows.append({"window": len(rows), "decisions": int(m.group(1)),
                         "seconds": float(m.group(2)), "decisions_per_s": float(m.group(3)),
                         "rss_mb": float(m.group(4)), "heap_mb": float(m.group(5))})
    return rows


def _report(result: dict, args, command: str) -> str:
    rows = result["rows"]
    warm = rows[min(len(rows) - 1, max(1, len(rows) // 10)):]  # after the first ~10 %
    rss = [r["rss_mb"] for r in warm]
    rates = np.array([r["decisions_per_s"] for r in rows])
    heap = [r["heap_mb"] for r in warm if math.isfinite(r["heap_mb"])]
    sp = result["split"]
    lines = [
        "# Soak: long GT runs on the simulated camera", "",
        f"Machine: {machine()}; one thread; load average at the end "
        f"{os.getloadavg()[0]:.2f} (a shared machine: the rate varies with the other jobs).",
        f"Command: `{command}`", "",
        f"Setup: `SimulatedCamera(office scene, {args.width}x{args.height}, 8-bit, latency 1 "
        f"frame, panning)` under a random light script (steps and log ramps every 0.3-6 s "
        f"between 1 % and 300 % of 320 lux, room and window alike, seed {args.seed}); "
        f"`gcac.control.get(\"GT\", settle_frames=0"
        f"{', curve=ResponseCurve.linear()' if args.curve == 'linear' else ''})` "
        f"(response {'given' if args.curve == 'linear' else 'fitted online, refitted when it stops predicting'}), "
        f"default box 1-20 ms / 0-12 dB. A small image keeps {args.decisions:,} decisions "
        "feasible: the seed is downsampled to 160 px anyway (synth_max_side), so a larger "
        "frame would mostly time the camera simulation.", "",
        "| quantity | value |", "|---|---:|",
        f"| decisions (controller steps) | {result['decisions']:,} |",
        f"| of which new decisions (`decided`) | {result['decided']:,} |",
        f"| out-of-bounds or non-finite commands | {result['out_of_bounds']} |",
        f"| decisions that raised (held instead) / asked outside the box (clipped) | "
        f"{result['hidden']['failed']} / {result['hidden']['clipped']} |",
        f"| wall time | {result['seconds']:.0f} s |",
        f"| steps/s, whole run (camera included; full decisions and fallback steps mixed) "
        f"| {result['decisions'] / result['seconds']:.1f} |",
        f"| steps/s per window: median (min-max) | {np.median(rates):.1f} "
        f"({rates.min():.1f}-{rates.max():.1f}) |",
        f"| full decisions (optimizer ran): steps, median controller ms, 1000 / median "
        f"| {sp['full']['steps']:,}, {sp['full']['median_ms']:.2f} ms, "
        f"{sp['full']['per_s']:.0f}/s |",
        f"| other steps (clipped-frame fallback, calibration, hold): steps, median ms, "
        f"1000 / median | {sp['other']['steps']:,}, {sp['other']['median_ms']:.3f} ms, "
        f"{sp['other']['per_s']:.0f}/s |",
        f"| full decision / other step, median time ratio | "
        f"{sp['full']['median_ms'] / sp['other']['median_ms']:.0f}x |",
        f"| peak RSS (getrusage) | {result['peak_rss_mb']:.1f} MB |",
        f"| RSS after warm-up (window {warm[0]['window']}) -> end | {rss[0]:.1f} -> "
        f"{rss[-1]:.1f} MB (max {max(rss):.1f}) |",
    ]
    if heap:
        lines.append(f"| Python heap after warm-up -> end (tracemalloc) | {heap[0]:.2f} -> "
                     f"{heap[-1]:.2f} MB (max {max(heap):.2f}) |")
    lines += ["", "## What the controller did", "", "Step notes, first word:", "",
              "| note | steps |", "|---|---:|"]
    for k, v in sorted(result["notes"].items(), key=lambda kv: -kv[1]):
        lines.append(f"| {k} | {v:,} |")
    lines += ["", "## Per window", "", f"Per window of {args.window} decisions (every "
              f"{max(1, len(rows) // 20)}th row shown):", "",
              "| decisions | wall s | decisions/s | RSS MB | heap MB | sim time s | lux |",
              "|---:|---:|---:|---:|---:|---:|---:|"]
    step = max(1, len(rows) // 20)
    for r in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        lines.append(f"| {r['decisions']:,} | {r['seconds']:.0f} | {r['decisions_per_s']:.1f} "
                     f"| {r['rss_mb']:.1f} | {r['heap_mb']:.2f} | {r['sim_s']:.0f} "
                     f"| {r['lux']:.1f} |")
    lines += ["", "![soak](soak.png)", ""]
    return "\n".join(lines)


PROPERTIES_MARK = "## Property-based tests"


def properties_section() -> str:
    """Run tests/test_properties.py with the call tallies switched on; a markdown section
    with the examples hypothesis was asked for and the calls each function received."""
    import json
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        counts = Path(tmp) / "counts.json"
        env = dict(os.environ, GCAC_PROPERTY_COUNTS=str(counts))
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               "tests/test_properties.py"], cwd=ROOT, env=env,
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        summary = (proc.stdout.strip().splitlines() or ["(no output)"])[-1]
        doc = json.loads(counts.read_text()) if counts.exists() else {"examples": {}, "calls": {}}
    lines = [PROPERTIES_MARK, "",
             "Command: `python bench/soak.py --properties --decisions 0` (runs "
             "`pytest tests/test_properties.py` with `GCAC_PROPERTY_COUNTS` set; hypothesis "
             f"`derandomize=True`, so CI runs the same examples). Result: {summary} "
             f"({wall:.0f} s wall on this shared machine).", "",
             f"Examples asked for (`max_examples` per property test; the controller test "
             f"runs once per controller, GT twice: "
             f"{doc.get('examples_total', sum(doc['examples'].values())):,} in all):", "",
             "| test | max_examples |", "|---|---:|"]
    lines += [f"| {k} | {v} |" for k, v in doc["examples"].items()]
    calls = doc["calls"]
    lines += ["", f"Calls per public function (a test calls several per example): "
              f"{sum(a + b for a, b in calls.values()):,} calls, each either a finite result "
              "or a ValueError with a message; any other exception, a NaN/inf out or a "
              "deadline overrun (5 s per example) fails the test.", "",
              "| function | finite results | ValueError |", "|---|---:|---:|"]
    lines += [f"| `{k}` | {a} | {b} |" for k, (a, b) in sorted(calls.items())]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=100_000)
    ap.add_argument("--window", type=int, default=1000)
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--curve", choices=("online", "linear"), default="online")
    ap.add_argument("--tracemalloc", action="store_true",
                    help="also track the Python heap (slower)")
    ap.add_argument("--out", default=str(RESULTS / "soak.md"))
    ap.add_argument("--properties", action="store_true",
                    help="also (re)write the property-test counts section; with --decisions 0 "
                         "only that section")
    args = ap.parse_args(argv)
    command = "python bench/soak.py " + " ".join(argv if argv is not None else sys.argv[1:])
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    old = out.read_text() if out.exists() else ""
    props = old[old.index(PROPERTIES_MARK):] if PROPERTIES_MARK in old else ""
    if args.properties:
        props = properties_section()
        print(props, flush=True)
    if args.decisions <= 0:
        head = old[:old.index(PROPERTIES_MARK)] if PROPERTIES_MARK in old else old
        out.write_text(head.rstrip() + "\n\n" + props)
        return 0

    def write(result: dict, partial: bool) -> None:
        # Checkpoints write text only: importing matplotlib and drawing a figure inside the
        # measured process added 23 MB once and ~0.85 MB per figure to its RSS (a
        # staircase every checkpoint in the first runs), which is not the controller's.
        if not partial:
            _plot(result, out.with_suffix(".png"))
        _write_csv(result["rows"], out.with_suffix(".csv"))
        text = _report(result, args, command.strip())
        if partial:
            text = text.replace("\n\n", f"\n\n**Partial: {result['decisions']:,} of "
                                f"{args.decisions:,} decisions so far (run in progress or "
                                "stopped).**\n\n", 1)
        out.write_text(text.rstrip() + "\n\n" + props if props else text)

    result = soak(args.decisions, width=args.width, height=args.height, window=args.window,
                  seed=args.seed, trace_python=args.tracemalloc, curve=args.curve,
                  log=lambda s: print(s, flush=True),
                  checkpoint=lambda r: write(r, True))
    write(result, False)
    print(f"wrote {out} and {out.with_suffix('.png')}", flush=True)
    return 0 if result["out_of_bounds"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
