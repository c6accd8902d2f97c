"""``gcac study GRID_FILE``: a parameter study, controller options x scenes x seeds.

GRID_FILE is JSON (see :mod:`gcac.evaluate.study`), e.g.::

    {"controller": "GT", "options": {"hysteresis": [0.05, 0.2]},
     "scenes": ["corridor", "office"], "seeds": 5, "frames": 200, "sizes": [[320, 240]],
     "baselines": ["AE"]}

Every combination of the options is run on every scene, size and seed (plus the
controller's defaults and the baselines), each run one task (``--workers N``: a local Ray
with N CPUs; ``--address``: a running Ray cluster). Writes ``DIR/study.md`` (every option
set: mean +- Student-t 95 % interval over seeds, paired differences against the defaults,
main effect of each option), ``DIR/study.json`` and ``DIR/study_effects.png``. To choose on
some seeds and report on others, run it again with ``--seeds`` (held-out seeds).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ._engine import add_engine_args, engine_options, parse_seeds, report_failures

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("study", help="parameter study: controller options x scenes x seeds",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("grid", metavar="GRID_FILE", help="JSON grid file")
    p.add_argument("--seeds", nargs="+", default=None, metavar="SEED",
                   help="override the grid's seeds: N (0..N-1) or a list")
    p.add_argument("--out", default="runs/study", help="output folder (default runs/study)")
    p.add_argument("--no-plots", action="store_true", help="skip the plot")
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    add_engine_args(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate.study import load_grid, plot_effects, study, to_markdown
    from ..evaluate.tasks import RayMissing

    grid = load_grid(args.grid, seeds=parse_seeds(args.seeds))
    try:
        result = study(grid, **engine_options(args))
    except RayMissing as exc:
        raise ValueError(str(exc)) from None
    command = f"gcac study {args.grid}" + (f" --seeds {' '.join(args.seeds)}"
                                           if args.seeds else "")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = to_markdown(result, command=command)
    (out / "study.md").write_text(md)
    (out / "study.json").write_text(json.dumps(result.to_dict(), indent=1, default=float))
    files = [out / "study.md", out / "study.json"]
    if not args.no_plots and result.bench.runs:
        files.append(plot_effects(result, out / "study_effects.png"))
    if args.json:
        json.dump(result.to_dict(), sys.stdout, default=float)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(md)
        print("wrote " + ", ".join(str(f) for f in files))
    return report_failures(result.bench.failed)
