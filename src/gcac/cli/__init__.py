"""The ``gcac`` command line: one module per sub-command in this package.

Each sub-command module defines ``add_parser(subparsers)`` which registers its parser and
sets ``func=<callable(args) -> int>``. Errors a user can fix (bad input, missing file,
no device) are printed as one line on stderr with exit status 2.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from ..cameras.base import CameraError

__all__ = ["main", "build_parser"]

#: Sub-command modules, in the order ``gcac --help`` lists them.
COMMANDS = ("run", "metrics", "sweep", "bench", "study", "calibrate", "tune_gp", "vocab")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcac",
        description="Generic camera attribute control: exposure and gain by Bayesian optimization.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        modname = f"{__name__}.{name}"
        if importlib.util.find_spec(modname) is None:
            continue
        importlib.import_module(modname).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, OSError, CameraError) as exc:
        print(f"gcac {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gcac {args.command}: interrupted", file=sys.stderr)
        return 130
