"""``gcac sweep``: exhaustive metric landscapes over exposure x gain (the paper's figs. 3, 5).

Writes into ``--out``:

- ``landscapes.png``: one heatmap per metric (rows, in ``--metric`` order: EWG above NEWG
  by default) and lux level (columns), the optimum marked red (figure 5);
- ``gp_<metric>_<lux>lux.png``: the optimizer (:func:`gcac.optimize.maximize`) run on the
  NEWG landscape (else the first metric's), its posterior mean and query points beside the truth (fig. 3);
- ``<metric>_<lux>lux.csv``: each grid (rows gain, columns exposure);
- ``summary.json`` (and on stdout with ``--json``): axes and optima.

``--camera bracketed:borealhdr`` (or ``bracketed:memorial`` / ``bracketed:FOLDER``)
sweeps the real brackets of one time step (exposure only, 0 dB; ``--step``).

Each ``--lux`` level is an independent task: ``--workers N`` sweeps them on a local Ray with
N CPUs, ``--address`` on a running Ray cluster (``pip install 'gcac[ray]'``); the landscapes
are those of the serial run.
"""
from __future__ import annotations

import json
from pathlib import Path

from .. import metrics as _metrics
from ..types import Bounds
from ._engine import add_engine_args, engine_options

__all__ = ["add_parser", "run", "parse_grid"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="exhaustive metric landscape over exposure x gain",
                              description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="office", help="simulated scene (default office)")
    p.add_argument("--lux", type=float, nargs="+", default=None,
                   help="illuminance(s) in lux, one landscape each (default the scene's)")
    p.add_argument("--metric", nargs="+", default=["ewg", "newg"],
                   help=f"metrics (default ewg newg; known: {', '.join(_metrics.names())})")
    p.add_argument("--camera", default="sim",
                   help="sim (default) or bracketed:borealhdr | bracketed:memorial | "
                        "bracketed:FOLDER")
    p.add_argument("--grid", default="39x13",
                   help="EXPOSURESxGAINS grid size (default the authors' 39x13)")
    p.add_argument("--exposure-ms", type=float, nargs=2, default=(1.0, 20.0),
                   metavar=("MIN", "MAX"), help="exposure range, ms (default 1 20)")
    p.add_argument("--gain-db", type=float, nargs=2, default=(0.0, 12.0),
                   metavar=("MIN", "MAX"), help="gain range, dB (default 0 12)")
    p.add_argument("--t", type=float, default=0.0, dest="t_s",
                   help="scene time of every capture, s (default 0)")
    p.add_argument("--size", default="640x480", help="image WIDTHxHEIGHT (sim; default 640x480)")
    p.add_argument("--snr", choices=("iso", "photon"), default="iso",
                   help="NEWG's SNR definition (default iso)")
    p.add_argument("--snr-level", type=float, default=0.18,
                   help="L_ref of the iso SNR, fraction of full scale (default 0.18)")
    p.add_argument("--kappa", type=float, default=5.0, help="NEWG's kappa (default 5)")
    p.add_argument("--step", type=int, default=0, help="time step of a bracketed data set")
    p.add_argument("--seed", type=int, default=0, help="noise seed (sim)")
    p.add_argument("--no-motion-blur", action="store_true", help="sim: no motion blur")
    p.add_argument("--out", default="runs/sweep", help="output folder (default runs/sweep)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    add_engine_args(p)
    p.set_defaults(func=run)


def parse_grid(text: str, *, name: str = "--grid") -> tuple[int, int]:
    """``"39x13"`` -> ``(39, 13)`` (ValueError saying what is accepted)."""
    try:
        a, b = str(text).lower().split("x")
        a, b = int(a), int(b)
    except ValueError:
        raise ValueError(f"{name} must look like 39x13 (two integers), got {text!r}") from None
    if a < 1 or b < 1:
        raise ValueError(f"{name} sizes must be >= 1, got {text!r}")
    return a, b


def _lux_tag(lux) -> str:
    return "real" if lux is None else f"{lux:g}lux"


def _landscapes(args, names):
    from ..evaluate.sweep import sweep, sweep_levels
    from ..evaluate.tasks import RayMissing
    n_exp, n_gain = parse_grid(args.grid)
    width, height = parse_grid(args.size, name="--size")
    if args.camera.startswith("bracketed:"):
        from ..cameras.bracketed import BracketedCamera
        cam = BracketedCamera.open(args.camera.split(":", 1)[1])
        return [sweep(cam, metrics=names, step=args.step, snr=args.snr,
                      snr_level=args.snr_level, kappa=args.kappa)]
    if args.camera != "sim":
        raise ValueError(f"--camera must be sim or bracketed:NAME, got {args.camera!r}")
    bounds = Bounds(args.exposure_ms[0] * 1e3, args.exposure_ms[1] * 1e3, *args.gain_db)
    try:
        return sweep_levels(args.scene, args.lux or [None], metrics=names, t_s=args.t_s,
                            bounds=bounds, n_exposure=n_exp, n_gain=n_gain, width=width,
                            height=height, motion_blur=not args.no_motion_blur, snr=args.snr,
                            snr_level=args.snr_level, kappa=args.kappa, seed=args.seed,
                            **engine_options(args))
    except RayMissing as exc:
        raise ValueError(str(exc)) from None


def run(args) -> int:
    from ..evaluate import plots
    from ..evaluate.sweep import gp_estimate
    names = tuple(dict.fromkeys(args.metric))
    for name in names:
        _metrics.get(name)
    lands = _landscapes(args, names)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"scene": args.scene if args.camera == "sim" else None, "camera": args.camera,
               "metrics": list(names), "snr": args.snr, "snr_level": args.snr_level,
               "kappa": args.kappa, "landscapes": []}
    for land in lands:
        item = land.to_dict()
        item["csv"] = {}
        for name in names:
            path = out / f"{name}_{_lux_tag(land.lux)}.csv"
            land.to_csv(name, path)
            item["csv"][name] = str(path)
        if min(land.shape) >= 2:
            gp_metric = "newg" if "newg" in names else names[0]
            est = gp_estimate(land, gp_metric)
            item["gp"] = {"metric": gp_metric,
                          "decision": est.optimum.to_dict(), "truth": est.truth.to_dict(),
                          "n_evaluations": est.n_evaluations}
            if not args.no_plots:
                path = out / f"gp_{item['gp']['metric']}_{_lux_tag(land.lux)}.png"
                plots.plot_gp_estimate(land, est, path, metric=item["gp"]["metric"])
                item["gp"]["png"] = str(path)
        summary["landscapes"].append(item)
    if not args.no_plots:
        plots.plot_landscapes(lands, out / "landscapes.png", metrics=names)
        summary["png"] = str(out / "landscapes.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if args.json:
        print(json.dumps(summary))
        return 0
    for land in lands:
        head = f"{land.source} {land.lux:g} lux" if land.lux is not None else land.source
        print(head)
        for name, opt in land.optima.items():
            print(f"  {name:<15s} {opt.exposure_us / 1e3:6.2f} ms {opt.gain_db:5.1f} dB "
                  f"value {opt.value:.6g}")
    print(f"wrote {out}")
    return 0
