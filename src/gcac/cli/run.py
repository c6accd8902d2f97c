"""``gcac run``: the main job -- controllers driving a camera, with a trace, plots and a summary.

With no arguments it runs GT, AE and T side by side on the built-in simulated camera
(the night-corridor scene, lights switching off and on), each on its own camera instance
with the same scene and noise seed, and writes to ``runs/latest/``:

- ``trace.csv``  one row per controller and frame (settings, mean intensity, NEWG of the
  real frame, the decision's time per module, notes);
- ``trace.png``  exposure, gain, NEWG and mean intensity over time with the scene light;
- ``frames.png`` a contact sheet of sampled frames per controller;
- ``summary.json`` (and on stdout with ``--json``).

``--save-euroc DIR`` / ``--save-rosbag2 PATH`` also write each controller's frames for a
user's own SLAM (``DIR/<controller>/mav0/...``, ``PATH/<controller>/`` a rosbag2 bag;
docs/export.md); a destination that cannot be written is an error before the run starts.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["add_parser", "run", "summarize"]

DEFAULT_CONTROLLERS = ("GT", "AE", "T")


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run controllers on a camera (simulated by default)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", default="corridor",
                   help="simulated scene name, or a .hdr/.exr radiance map: a 2:1 panorama is "
                   "seen by a rotating camera, another map panned over (default: corridor)")
    p.add_argument("--path", default=None, choices=("walk", "drive", "turn", "shake"),
                   help="with a 2:1 .hdr map as --scene: a world (the map on a proxy room or "
                   "ground) seen by a camera moving along this path (docs/worlds.md)")
    add_path_options(p)
    p.add_argument("--controller", nargs="+", default=list(DEFAULT_CONTROLLERS),
                   metavar="NAME", help="one or several of: GT T AE camera-AE shim2014 zhang2017 "
                   "fixed (default: GT AE T)")
    p.add_argument("--frames", type=int, default=450,
                   help="frames per controller (default 450: the corridor lights go off and on)")
    p.add_argument("--camera", default="sim",
                   help="sim | bracketed:borealhdr | bracketed:memorial | opencv:INDEX | "
                   "genicam:CTI | pylon[:SERIAL] | aravis[:ID] | aravis:fake (default: sim; pylon "
                   "on pylon's emulator, PYLON_CAMEMU=1, is fed the --scene)")
    p.add_argument("--out", default="runs/latest", help="output folder (default runs/latest)")
    p.add_argument("--seed", type=int, default=0, help="noise seed of the simulated camera")
    p.add_argument("--lux", type=float, default=None, help="scene illuminance in lux (sim)")
    p.add_argument("--curve", default=None,
                   help="response-curve file for the controllers (default: fitted online)")
    p.add_argument("--config", default=None, help="JSON config (gcac.Config keys)")
    p.add_argument("--save-euroc", default=None, metavar="DIR",
                   help="also write each controller's frames as a EuRoC / ASL sequence "
                   "DIR/<controller>/mav0 (images, timestamps, exposure and gain, ground truth "
                   "when the frames carry poses); DIR must be new or empty")
    p.add_argument("--save-rosbag2", default=None, metavar="PATH",
                   help="also write each controller's frames as a rosbag2 PATH/<controller> "
                   "(image, camera_info, exposure_us, gain_db; pip install 'gcac[export]'); "
                   "PATH must be new or empty")
    p.add_argument("--no-plots", action="store_true", help="skip trace.png and frames.png")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.set_defaults(func=run)


def _usable_cores() -> int:
    """CPUs this process may run on (its affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _open_camera(args):
    from ..cameras import open_camera
    kwargs = {}
    # pylon: used only when the device is pylon's camera emulator (fed the simulated scene)
    if args.camera.split(":")[0] in ("sim", "pylon"):
        kwargs.update(scene=scene_name(args.scene, args.path, args.path_speed,
                                       args.path_duration_s), seed=args.seed)
        if args.lux is not None:
            kwargs["lux"] = args.lux
    if args.camera.split(":")[0] == "sim" and _usable_cores() >= 2:
        kwargs["threads"] = 2   # a world renders on two cores: the same images, sooner
    return open_camera(args.camera, **kwargs)


def add_path_options(p) -> None:
    """``--path-speed`` and ``--path-duration-s``: the path's own parameters."""
    p.add_argument("--path-speed", type=float, default=None, metavar="SPEED",
                   help="with --path: m/s for walk and drive, peak deg/s for turn, the tremor "
                   "scale for shake (default: the path's own)")
    p.add_argument("--path-duration-s", type=float, default=None, metavar="S",
                   help="with --path walk, drive or shake: a walk's leg, a drive's straight, "
                   "the shake's look-around, s (default: the path's own)")


def check_path_options(path: str | None, speed: float | None,
                       duration_s: float | None) -> None:
    """ValueError when ``--path-speed`` / ``--path-duration-s`` come without ``--path``."""
    if path is None and (speed is not None or duration_s is not None):
        raise ValueError("--path-speed / --path-duration-s need --path")


def scene_name(scene: str, path: str | None, speed: float | None = None,
               duration_s: float | None = None) -> str:
    """``scene``, or the world name of map ``scene`` along ``path`` (``--path``) with its
    ``speed`` and ``duration_s`` (``--path-speed``, ``--path-duration-s``).

    Raises
    ------
    ValueError
        ``--path`` with a scene that is not a radiance-map file; a path option without
        ``--path``, or not a finite number > 0.
    """
    check_path_options(path, speed, duration_s)
    if path is None:
        return scene
    from pathlib import Path as _Path
    from ..scenes import world_spec
    if _Path(scene).suffix.lower() not in (".hdr", ".pic", ".exr"):
        raise ValueError(f"--path applies to a radiance-map file (.hdr), not to the scene "
                         f"{scene!r}; the named moving scenarios have their own paths")
    if duration_s is not None and path == "turn":
        raise ValueError("--path-duration-s: a turn's duration follows from its amplitude "
                         "and speed")
    for flag, value in (("--path-speed", speed), ("--path-duration-s", duration_s)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{flag} must be a finite number > 0, got {value}")
    return world_spec(scene, path, speed=speed, duration_s=duration_s)


def _controller(name, camera, args, options):
    from .. import control
    from ..response import load_curve
    from ..types import Bounds
    cam = camera.bounds
    # The controller's box: the paper's 1-20 ms, 0-12 dB, intersected with the device's.
    lo_e, hi_e = max(1_000.0, cam.exposure_us_min), min(20_000.0, cam.exposure_us_max)
    lo_g, hi_g = max(0.0, cam.gain_db_min), min(12.0, cam.gain_db_max)
    if not lo_e < hi_e:
        lo_e, hi_e = cam.exposure_us_min, cam.exposure_us_max
    if not lo_g < hi_g:
        lo_g, hi_g = cam.gain_db_min, max(cam.gain_db_max, cam.gain_db_min + 1e-3)
    bounds = Bounds(lo_e, hi_e, lo_g, hi_g, cam.exposure_us_step, cam.gain_db_step)
    kwargs = dict(options)
    kwargs["bounds"] = bounds
    if args.curve and name.upper() in ("GT", "T", "SHIM2014", "ZHANG2017"):
        kwargs["curve"] = load_curve(args.curve)
    return control.get(name, **kwargs)


def _export_plan(args) -> dict:
    """``{kind: {controller: folder}}`` of the requested exports, checked before the run."""
    from ..control import controller_class
    from ..evaluate.export import check_destination
    plan = {}
    folders = [controller_class(n).name for n in args.controller]   # "ae" -> "AE"
    for kind, path in (("euroc", args.save_euroc), ("rosbag2", args.save_rosbag2)):
        if path is not None:
            by_name = check_destination(path, kind, folders)
            plan[kind] = {n: by_name[f] for n, f in zip(args.controller, folders)}
    if len(plan) == 2 and Path(args.save_euroc).resolve() == Path(args.save_rosbag2).resolve():
        raise ValueError("--save-euroc and --save-rosbag2 need two different folders")
    return plan


def _open_writers(exports: dict, name: str) -> list:
    from ..evaluate.export import EurocWriter, Rosbag2Writer
    kinds = {"euroc": EurocWriter, "rosbag2": Rosbag2Writer}
    writers = []
    try:
        for kind, plan in exports.items():
            writers.append(kinds[kind](plan[name]))
    except BaseException:
        for w in writers:   # the ones already open are finished, not left half-written
            w.close()
        raise
    return writers


def _write_all(writers):
    def write(frame):
        for w in writers:
            w.write(frame)
    return write


def summarize(trace) -> dict:
    """Per-controller summary numbers of a :class:`~gcac.evaluate.loop.Trace`."""
    mean = trace.column("mean_intensity")
    metric = trace.column("metric")
    total = trace.column("total_ms")
    decided = trace.decisions()
    usable = (mean >= 0.25) & (mean <= 0.75)
    last = trace.rows[-1] if trace.rows else None
    fin = metric[np.isfinite(metric)]
    return {
        "controller": trace.controller,
        "frames": len(trace.rows),
        "mean_newg": float(fin.mean()) if fin.size else None,
        "usable_fraction": float(usable.mean()) if mean.size else 0.0,
        "median_decision_ms": float(np.median(total[decided])) if decided.any() else None,
        "decisions": int(decided.sum()),
        # what the controller costs a frame on average, decisions and the rest together
        "mean_step_ms": float(np.mean(total[np.isfinite(total)])) if total.size else None,
        "final_exposure_us": last.exposure_us if last else None,
        "final_gain_db": last.gain_db if last else None,
        "out_of_bounds_commands": trace.out_of_bounds,
        "timeouts": trace.timeouts,
        "fallbacks": int(sum(1 for r in trace.rows if r.note.startswith(("fallback", "bad frame")))),
        "error": trace.error,
    }


def _write_csv(traces, path: Path) -> None:
    from ..evaluate.loop import TRACE_COLUMNS
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRACE_COLUMNS)
        for trace in traces:
            for row in trace.rows:
                w.writerow(["" if isinstance(v, float) and math.isnan(v) else v
                            for v in row.values()])


def run(args) -> int:
    from .._progress import Progress
    from ..config import Config
    from ..evaluate.loop import run_loop
    from ..metrics import newg
    from ..noise import predict_snr_db

    if args.frames < 1:
        raise ValueError(f"--frames must be >= 1, got {args.frames}")
    options = Config.from_file(args.config).controller_options() if args.config else {}
    if len(args.controller) > 1 and args.camera.split(":")[0] not in ("sim", "bracketed"):
        raise ValueError("several controllers run side by side only on sim or bracketed "
                         "cameras; give one --controller for a real device")
    exports = _export_plan(args)   # a bad destination fails here, before any frame
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    def metric_fn(frame):
        bits = frame.bits if frame.image.dtype == np.uint16 else None
        return newg(frame.image, snr_db=predict_snr_db(frame.gain_db), bits=bits)

    traces, export_notes = [], []
    sample_every = max(1, args.frames // 8)
    for name in args.controller:
        camera = _open_camera(args)
        camera_name = getattr(camera, "name", args.camera)  # says so when it is emulated
        with camera:
            controller = _controller(name, camera, args, options)
            bar = Progress(args.frames, f"{controller.name:>9}")

            def on_frame(row, bar=bar):
                bar.update(1, status=f"{row.exposure_us / 1e3:6.2f} ms {row.gain_db:5.1f} dB "
                                     f"NEWG {row.metric:.4g}")
            writers = _open_writers(exports, name)
            try:
                trace = run_loop(camera, controller, args.frames, sample_every=sample_every,
                                 on_frame=on_frame, metric_fn=metric_fn,
                                 on_grab=_write_all(writers) if writers else None)
            finally:
                bar.close()
                export_notes += [note for w in writers for note in w.close()]
        traces.append(trace)

    _write_csv(traces, out / "trace.csv")
    summary = {"scene": args.scene, "camera": args.camera, "camera_name": camera_name,
               "frames": args.frames,
               "seed": args.seed, "out": str(out),
               "controllers": [summarize(t) for t in traces]}
    if exports:
        summary["exports"] = {kind: {n: str(p) for n, p in plan.items()}
                              for kind, plan in exports.items()}
        summary["export_notes"] = export_notes
        for note in export_notes:
            print(f"export: {note}", file=sys.stderr)
    if not args.no_plots:
        from ..evaluate.plots import contact_sheet, plot_traces
        plot_traces(traces, out / "trace.png", title=f"{args.camera} / {args.scene}")
        contact_sheet(traces, out / "frames.png")
        summary["plots"] = [str(out / "trace.png"), str(out / "frames.png")]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"wrote {out}/trace.csv, summary.json" + ("" if args.no_plots else
                                                         ", trace.png, frames.png"))
        for s in summary["controllers"]:
            med, step = s["median_decision_ms"], s["mean_step_ms"]
            per_frame = "" if step is None else f" (per frame {step:.2f} ms)"
            print(f"  {s['controller']:>9}: usable {100 * s['usable_fraction']:5.1f} % of frames, "
                  f"mean NEWG {s['mean_newg'] if s['mean_newg'] is None else round(s['mean_newg'], 5)}, "
                  f"decision {'-' if med is None else f'{med:.2f} ms'}{per_frame}, "
                  f"out-of-bounds {s['out_of_bounds_commands']}")
    return 0
