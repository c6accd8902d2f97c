"""Does ORB-SLAM3 tell exposure settings apart, and which controller makes it track best?

    nice -n 10 python bench/slam.py --scenes SCENE ... --frames 200 --seeds 3 --repeats 2 \\
        --workers 2

Runs :func:`gcac.evaluate.bench.bench` with ``tracker="orbslam3"`` (each controller's stream
rendered once in stereo at 640x480; ORB-SLAM3 mono on the left images and stereo on both,
``--repeats`` identical runs each) over the default rows (GT, the paper's GT, AE, the
camera's AE where registered, shim2014, zhang2017) and the fixed grid, whose best per scene
is the oracle row. Writes bench/results/slam.md (the question, the command, the machine and
its load, the tables, the verdict: per scene and mode, do the best and the worst fixed
setting differ by more than the repeat spread) and bench/results/slam.json.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import code_commit, machine  # noqa: E402


def _load() -> str:
    return " ".join(open("/proc/loadavg").read().split()[:3])


def main() -> int:
    from gcac import control
    from gcac.cli.bench import _grid
    from gcac.evaluate.bench import (FIXED_GRID, SLAM_VARIANTS, bench, fixed_grid,
                                     parse_variant, to_markdown)

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", required=True)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--vocab", default=None)
    ap.add_argument("--slam-timeout", type=float, default=1800.0)
    ap.add_argument("--fixed-grid", nargs="+", default=None, metavar="US:DB",
                    help="fixed settings of the oracle row (default: the bench's FIXED_GRID)")
    ap.add_argument("--controllers", nargs="+", default=None,
                    help="controller rows (default: the bench's SLAM_VARIANTS)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "slam"))
    args = ap.parse_args()
    rows = ([parse_variant(c) for c in args.controllers] if args.controllers
            else [v for v in SLAM_VARIANTS if v[0] in control.names()])
    rows += fixed_grid(_grid(args.fixed_grid) if args.fixed_grid else FIXED_GRID)
    command = ("nice -n 10 python bench/slam.py --scenes " + " ".join(args.scenes)
               + f" --frames {args.frames} --seeds {args.seeds} --repeats {args.repeats}"
               + f" --size {args.size[0]} {args.size[1]} --workers {args.workers}"
               + (" --controllers " + " ".join(args.controllers) if args.controllers else "")
               + (" --fixed-grid " + " ".join(args.fixed_grid) if args.fixed_grid else ""))
    load0, t0 = _load(), time.perf_counter()
    result = bench(scenes=args.scenes, variants=rows, frames=args.frames,
                   sizes=[tuple(args.size)],
                   seeds=list(range(args.seeds)), tracker="orbslam3", repeats=args.repeats,
                   vocab=args.vocab, slam_timeout_s=args.slam_timeout, workers=args.workers,
                   progress=True)
    wall = time.perf_counter() - t0
    data = result.to_dict()
    per_task = [r.seconds for r in result.runs]
    slam_s = [x["seconds"] for r in result.runs for x in r.slam]
    task_s = statistics.median(per_task) + sum(slam_s) / max(1, len(result.runs))
    n_rows = len({(r.controller, r.variant) for r in result.runs})
    disc = data.get("fixed_discrimination", [])
    lines = ["# ORB-SLAM3 as the judge: controllers on moving worlds", "",
             "Question: on these scenes, does ORB-SLAM3 tell a good fixed exposure from a "
             "bad one by more than its own run-to-run spread, and how do the controllers "
             "compare under it?", "",
             f"Command: `{command}`", "",
             f"Code: the controllers and the renderer at commit {code_commit()}.", "",
             f"Machine: {machine()}; load average {load0} at the start, {_load()} at the end "
             f"(2 cores shared with other work). Whole run {wall / 60:.1f} min; per task "
             f"(one controller, scene and seed: render + control {statistics.median(per_task):.0f}"
             f" s median, then {2 * args.repeats} ORB-SLAM3 runs of "
             f"{statistics.median(slam_s) if slam_s else float('nan'):.0f} s median) about "
             f"{task_s / 60:.1f} min.", ""]
    lines += ["## Verdict", ""]
    for d in disc:
        lines.append(f"- {d['scene']} {d['mode']}: best fixed {d['best']} vs worst "
                     f"{d['worst']}: tracked {100 * d['tracked_diff']:+.1f} points (repeat "
                     f"spread {100 * d['tracked_spread']:.1f}), ATE "
                     f"{100 * d['ate_diff_m']:.2f} cm (spread {100 * d['ate_spread_m']:.2f}): "
                     + ("the judge discriminates." if d["discriminates"]
                        else "no difference beyond the repeat spread: too easy (or too hard) a scene."))
    if args.seeds < 5:                     # a verdict needs >= 5 seeds: what they cost
        target = 5 * len(args.scenes) * n_rows
        lines += ["", f"Cost of the full table (>= 5 seeds, these {n_rows} rows, "
                  f"{len(args.scenes)} scene(s), {args.repeats} repeats, mono + stereo): "
                  f"{target} tasks x ~{task_s / 60:.1f} min = ~{target * task_s / 3600:.1f} h "
                  "on one worker at this load."]
    lines += [""]
    md = to_markdown(result, command=command)
    lines += md.split("\n")[2:]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps(data, indent=1, default=float))
    print("\n".join(lines))
    print(f"wrote {out.with_suffix('.md')}")
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
