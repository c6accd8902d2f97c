"""The default install's GT decision time against the OpenCV-only path, in the same run.

    PYTHONPATH=src python bench/install.py [--frames 150] [--rounds 5] [--venv DIR] [--out bench/results/install.md]

Makes a fresh virtual environment (or reuses ``--venv``), installs the project into it
with a plain ``pip install .`` (no extras), then runs the README's main command there,
``gcac run --controller GT --frames N --no-plots --json`` on the default simulated scene
(corridor, seed 0), alternately as installed and with ``GCAC_NO_NUMBA=1``, ``--rounds``
times each (interleaved, so the load of this shared machine falls on both alike). Reports
the median decision time that ``gcac run`` prints (``median_decision_ms`` of its
summary), per round and as the median of the rounds with their range, and the ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine  # noqa: E402

from tqdm import tqdm  # noqa: E402

VARIANTS = {"default": ("default install (`pip install .`: numba kernels)", {}),
            "opencv": ("same install, `GCAC_NO_NUMBA=1` (OpenCV only)", {"GCAC_NO_NUMBA": "1"})}


def install(venv: Path) -> Path:
    """A fresh venv at ``venv`` with a plain ``pip install .``; returns its ``gcac``."""
    gcac = venv / "bin" / "gcac"
    if not gcac.exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "."],
                       cwd=ROOT, check=True)
    return gcac


def one_run(gcac: Path, env_extra: dict, frames: int, out: Path) -> dict:
    env = {**os.environ, **env_extra}
    env.pop("PYTHONPATH", None)  # the installed package, not the source tree
    proc = subprocess.run([str(gcac), "run", "--controller", "GT", "--frames", str(frames),
                           "--no-plots", "--json", "--out", str(out)], env=env, cwd=out.parent,
                          check=True, capture_output=True, text=True)
    (summary,) = json.loads(proc.stdout)["controllers"]
    return summary


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=150)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--venv", default=None, help="venv to (re)use; default a temporary one")
    p.add_argument("--out", default=str(ROOT / "bench" / "results" / "install.md"))
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="gcac-install-") as tmp:
        venv = Path(args.venv) if args.venv else Path(tmp) / "venv"
        t0 = time.perf_counter()
        gcac = install(venv)
        install_s = time.perf_counter() - t0
        kernels = subprocess.run([str(venv / "bin" / "python"), "-c",
                                  "from gcac.metrics._filters import numba_kernels;"
                                  "print(numba_kernels() is not None)"],
                                 capture_output=True, text=True, check=True, cwd=tmp,
                                 env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
        ms = {k: [] for k in VARIANTS}
        decisions = {}
        with tqdm(total=args.rounds * len(VARIANTS), desc="install bench") as bar:
            for r in range(args.rounds):
                for key, (_, env_extra) in VARIANTS.items():
                    s = one_run(gcac, env_extra, args.frames, Path(tmp) / f"run_{key}_{r}")
                    ms[key].append(s["median_decision_ms"])
                    decisions[key] = s["decisions"]
                    bar.set_postfix_str(f"{key} {s['median_decision_ms']:.2f} ms")
                    bar.update()
    load = os.getloadavg()
    med = {k: statistics.median(v) for k, v in ms.items()}
    lines = [
        "# Default install: GT decision time with and without numba",
        "",
        f"Machine: {machine()}; load average at the end {load[0]:.2f} {load[1]:.2f} "
        f"{load[2]:.2f} (a shared machine inflates every row alike).",
        f"Command: `PYTHONPATH=src python bench/install.py --frames {args.frames} --rounds {args.rounds}`: a fresh "
        "venv, plain `pip install .` (no extras; "
        f"{'reused venv' if args.venv else f'{install_s:.0f} s with pip cache'}), numba kernels "
        f"active by default: {kernels.stdout.strip()}. Each round runs "
        f"`gcac run --controller GT --frames {args.frames} --no-plots --json` (corridor, seed 0) "
        "once per variant, interleaved; the figure is the median decision time `gcac run` "
        f"prints ({decisions['default']} decisions per run).",
        "",
        "| variant | median of rounds, ms | range over rounds, ms | per round, ms |",
        "|---|---:|---:|---|",
    ]
    for key, (label, _) in VARIANTS.items():
        v = ms[key]
        lines.append(f"| {label} | {med[key]:.2f} | {min(v):.2f}-{max(v):.2f} | "
                     + ", ".join(f"{x:.2f}" for x in v) + " |")
    ratios = [o / d for o, d in zip(ms["opencv"], ms["default"])]
    lines += ["", f"OpenCV-only / default: {med['opencv'] / med['default']:.2f}x (medians of "
              f"{args.rounds} rounds, same run); per round {min(ratios):.2f}-{max(ratios):.2f}x, "
              f"median {statistics.median(ratios):.2f}x."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
