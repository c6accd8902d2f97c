"""``gcac bench [--quick] [--out DIR] [--json]``: every controller on every built-in scene.

Runs GT, T, AE, camera-AE (the camera firmware's own AE), shim2014, zhang2017 and fixed (the
manual reference) on the simulated scenes (procedural: corridor, office, sunset, tunnel;
real-map panoramas: hall, sunrise, cloud, lights, entrance, dusk, night; moving worlds:
hall-lights, night-walk, dusk-drive, tunnel-drive, cellar-walk, window-turn, sun-walk,
sun-glare, steady-walk, night-street) and the BorealHDR emulation (exposure only), each
controller on its own camera with the same scene and noise seed, and scores the frame streams by downstream tracking (ORB + RANSAC inliers, failures under
the pair rule of ``--judge``, KLT track length, errors against the true motion; see
docs/judge.md); adds each controller's
decision time per module and the optimizer's quality on the authors' metric grids.
Writes ``DIR/controllers.md`` (BENCHMARKS.md-ready tables), ``DIR/controllers.json`` and
plots (``controllers_<scene>.png``: inliers per frame with the light; and
``controllers_failures.png``).

``--seeds N`` (seeds 0..N-1) or ``--seeds 0 3 7`` runs every scene and controller once per
noise seed and reports mean +- Student-t 95 % interval over seeds, and paired differences
against AE (same seed = same noise) marked where the interval excludes 0. ``--size W H``
may be repeated. The work is split into independent tasks (scene x size x controller x
seed, plus the optimizer); ``--workers N`` runs them on a local Ray with N CPUs,
``--address`` on a running Ray cluster (``pip install 'gcac[ray]'``); the numbers are those
of the serial run. A failed task is listed with its parameters (exit status 1); the others
are kept.

``--tracker orbslam3-mono`` or ``orbslam3-stereo`` judges the streams with ORB-SLAM3
instead (``pip install 'gcac[slam]'``; moving worlds, whose frames carry their true poses):
tracked fraction, initialisation frame, losses, ATE and RPE per run, ``--repeats N``
identical ORB-SLAM3 runs per stream with their spread, and the best of a fixed grid
(``--fixed-grid``) as the oracle row; writes ``DIR/controllers.md`` / ``.json`` as well
(no plots). ``--vocab FILE`` (or ``$PYORBSLAM3_VOCAB``) names ORB-SLAM3's ``ORBvoc.txt``;
without it a vocabulary is trained from the real images once and cached (``gcac vocab``).
See docs/slam.md.

``--quick`` (CI): corridor, office and entrance, 200 frames at 320x240 (102 s measured on the
2-core machine at load 5.6); the full run: 450 frames at 640x480 on the 22 default scenes and
8 controllers (not timed: several hours serially on a 2-core machine, about half with
``--workers 2``).
"""
from __future__ import annotations

import argparse
import json
import sys

from ._engine import add_engine_args, engine_options, parse_seeds, parse_size, report_failures
from .run import add_path_options

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark the controllers by downstream tracking",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="CI subset: corridor + office + entrance, 200 frames at 320x240")
    p.add_argument("--out", default="runs/bench", help="output folder (default runs/bench)")
    p.add_argument("--scenes", nargs="+", default=None, metavar="SCENE",
                   help="scene names or .hdr/.exr files (default: corridor office sunset "
                   "tunnel hall sunrise cloud lights entrance dusk night, the moving worlds "
                   "hall-lights night-walk dusk-drive tunnel-drive cellar-walk window-turn "
                   "sun-walk sun-glare steady-walk night-street, bracketed:borealhdr)")
    p.add_argument("--path", default=None, choices=("walk", "drive", "turn", "shake"),
                   help="every .hdr map in --scenes becomes a world seen along this path")
    add_path_options(p)
    p.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                   help="controllers, each NAME or NAME:key=value,... with options "
                   "(e.g. GT:preset=paper; default: GT GT:preset=paper T AE camera-AE shim2014 "
                   "zhang2017 fixed)")
    p.add_argument("--frames", type=int, default=None, help="frames per run")
    p.add_argument("--size", type=int, nargs=2, default=None, metavar=("W", "H"),
                   action="append", help="simulated image size in pixels (repeat for several)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--seeds", nargs="+", default=None, metavar="SEED",
                   help="N: seeds 0..N-1; or a list of seeds (overrides --seed)")
    p.add_argument("--tracker", default="frame-pair",
                   choices=("frame-pair", "orbslam3-mono", "orbslam3-stereo", "orbslam3"),
                   help="the judge (default frame-pair; orbslam3: mono and stereo from one "
                        "stereo rendering; pip install 'gcac[slam]')")
    p.add_argument("--repeats", type=int, default=1,
                   help="identical ORB-SLAM3 runs per stream (default 1)")
    p.add_argument("--vocab", default=None, metavar="FILE",
                   help="ORB vocabulary for ORB-SLAM3 (default: $PYORBSLAM3_VOCAB, else one "
                        "trained from ../shared/data and cached)")
    p.add_argument("--fixed-grid", nargs="+", default=None, metavar="US:DB",
                   help="fixed settings exposure_us:gain_db of the ORB-SLAM3 oracle row "
                        "(default 1000:0 2800:0 8000:0 20000:0 20000:12)")
    p.add_argument("--slam-timeout", type=float, default=None, metavar="S",
                   help="timeout of one ORB-SLAM3 run, s (default 60 + 1 per frame)")
    p.add_argument("--no-optimizer", action="store_true",
                   help="skip the optimizer quality on the metric grids")
    p.add_argument("--judge", nargs="+", default=None, metavar="NAME",
                   help="frame-pair judges (gcac.evaluate.tracking.JUDGES): the first scores "
                   "the report, the others are recorded beside it in the JSON (default "
                   "orbslam: FAST 20 with fallback 7, SPEC section 7's pair rule; "
                   "fast5-grid: FAST 5 and the 5 x 5 grid rule, kept for comparisons)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    add_engine_args(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate.bench import (SLAM_VARIANTS, bench, fixed_grid, parse_variant,
                                  to_markdown, write_report)
    from ..evaluate.tasks import RayMissing

    if args.frames is not None and args.frames < 2:
        raise ValueError(f"--frames must be >= 2, got {args.frames}")
    from .run import check_path_options, scene_name
    sizes = [parse_size(s) for s in args.size] if args.size else None
    check_path_options(args.path, args.path_speed, args.path_duration_s)
    if args.path and not args.scenes:
        raise ValueError("--path needs --scenes with one or more .hdr maps")
    if args.path:
        args.scenes = [scene_name(s, args.path, args.path_speed, args.path_duration_s)
                       if s.lower().endswith((".hdr", ".pic", ".exr")) else s
                       for s in args.scenes]
    seeds = parse_seeds(args.seeds)
    try:
        variants = ([parse_variant(c, check=False) for c in args.controllers] if args.controllers
                    else None)
        if args.repeats < 1:
            raise ValueError(f"--repeats must be >= 1, got {args.repeats}")
        if args.tracker != "frame-pair" and (args.fixed_grid or variants is not None):
            from .. import control
            base = variants if variants is not None else [
                v for v in SLAM_VARIANTS if v[0] in control.names()]
            variants = list(base) + (fixed_grid(_grid(args.fixed_grid)) if args.fixed_grid
                                     else [])
        result = bench(quick=args.quick, scenes=args.scenes, variants=variants,
                       frames=args.frames, sizes=sizes, seed=args.seed, seeds=seeds,
                       optimizer=not args.no_optimizer, tracker=args.tracker,
                       repeats=args.repeats, vocab=args.vocab,
                       slam_timeout_s=args.slam_timeout, **engine_options(args),
                       **({"judges": args.judge} if args.judge else {}))
    except RayMissing as exc:
        raise ValueError(str(exc)) from None
    command = _command(args)
    files = write_report(result, args.out, command=command, plots=not args.no_plots)
    if args.json:
        json.dump(result.to_dict(), sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(to_markdown(result, command=command))
        print("wrote " + ", ".join(str(f) for f in files))
    return report_failures(result.failed)


def _grid(items) -> list:
    """``["1000:0", "20000:12"]`` -> ``[(1000.0, 0.0), (20000.0, 12.0)]``."""
    out = []
    for item in items:
        us, sep, db = item.partition(":")
        try:
            out.append((float(us), float(db) if sep else 0.0))
        except ValueError:
            raise ValueError(f"--fixed-grid takes exposure_us:gain_db items such as "
                             f"8000:0, got {item!r}") from None
    return out


def _command(args) -> str:
    """The command line that reproduces the numbers (``--workers`` / ``--address`` do not
    change them)."""
    command = "gcac bench" + (" --quick" if args.quick else "")
    if args.scenes:
        command += " --scenes " + " ".join(args.scenes)   # maps already carry their :path
    if args.controllers:
        command += " --controllers " + " ".join(args.controllers)
    if args.frames:
        command += f" --frames {args.frames}"
    for w, h in args.size or ():
        command += f" --size {w} {h}"
    if args.tracker != "frame-pair":
        command += f" --tracker {args.tracker} --repeats {args.repeats}"
        if args.fixed_grid:
            command += " --fixed-grid " + " ".join(args.fixed_grid)
    if args.seeds:
        command += " --seeds " + " ".join(args.seeds)
    elif args.seed:
        command += f" --seed {args.seed}"
    if args.judge:
        command += " --judge " + " ".join(args.judge)
    return command
