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

    python bench/slam.py --report bench/results/slam_NAME.json

re-renders that file's Markdown tables and verdict lines from its JSON with the current
report code (:mod:`gcac.evaluate.slam_report`), keeping the rest of the Markdown (the
command, code, machine and any text written beside the tables).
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


def _verdict_lines(disc) -> list[str]:
    """One line per scene and mode: do the best and the worst fixed setting differ?"""
    return [f"- {d['scene']} {d['mode']}: best fixed {d['best']} vs worst {d['worst']}: "
            f"tracked {100 * d['tracked_diff']:+.1f} points of all frames (repeat spread "
            f"{100 * d['tracked_spread']:.1f}), ATE {100 * d['ate_diff_m']:.2f} cm (spread "
            f"{100 * d['ate_spread_m']:.2f}): "
            + ("the judge discriminates." if d["discriminates"]
               else "no difference beyond the repeat spread: too easy (or too hard) a scene.")
            for d in disc]


TABLES_HEAD = "## ORB-SLAM3 per scene and controller"


def report(json_path: Path) -> int:
    """Re-render ``json_path``'s Markdown twin from the JSON (module docstring)."""
    from gcac.evaluate.slam_report import (discrimination, oracle_groups, resummarise,
                                           slam_groups, slam_tables)
    md = json_path.with_suffix(".md")
    runs = resummarise(json.loads(json_path.read_text())["runs"])
    lines = md.read_text().split("\n")
    groups = slam_groups(runs)
    verdict = _verdict_lines(discrimination(groups + oracle_groups(groups)))
    old = [i for i, line in enumerate(lines) if line.startswith("- ") and " best fixed " in line]
    if not old or TABLES_HEAD not in lines:
        raise SystemExit(f"{md}: no verdict lines or no '{TABLES_HEAD}' section to replace")
    lines[old[0]:old[-1] + 1] = verdict
    start = lines.index(TABLES_HEAD)
    body = start + 1 + next(i for i, line in enumerate(lines[start + 1:]) if line.startswith("Mean "))
    end = next((i for i in range(body, len(lines)) if lines[i].startswith("## ")), len(lines))
    lines[body:end] = slam_tables(runs) + [""]
    from gcac.scenes.real import DATA       # map paths as the commands give them
    md.write_text("\n".join(lines).replace(str(Path(DATA).resolve()), "../shared/data"))
    print(f"wrote {md}")
    return 0


def main() -> int:
    from gcac import control
    from gcac.cli.bench import _grid
    from gcac.evaluate.bench import (FIXED_GRID, SLAM_VARIANTS, bench, fixed_grid,
                                     parse_variant, to_markdown)

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--report", type=Path, default=None, metavar="JSON",
                    help="only re-render this result's Markdown from its JSON")
    ap.add_argument("--scenes", nargs="+", default=None)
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
    if args.report is not None:
        return report(args.report)
    if not args.scenes:
        ap.error("--scenes is required (or --report JSON)")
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
    lines += ["## Verdict", "", *_verdict_lines(disc)]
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
