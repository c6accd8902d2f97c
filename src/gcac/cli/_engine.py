"""Options shared by the commands that run independent tasks (bench, sweep, study)."""
from __future__ import annotations

import sys

__all__ = ["add_engine_args", "engine_options", "parse_seeds", "parse_size", "report_failures"]


def add_engine_args(p) -> None:
    """``--workers N`` and ``--address ADDR`` (Ray)."""
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="tasks at once, one core each (default 1: in-process, no Ray; "
                        "N > 1: a local Ray with N CPUs; with --address: every CPU of the "
                        "cluster)")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="a running Ray cluster, e.g. auto or ray://head:10001 "
                        "(pip install 'gcac[ray]' on every node)")


def engine_options(args) -> dict:
    """``{"workers": ..., "address": ...}`` for :func:`gcac.evaluate.tasks.run_tasks`."""
    workers = args.workers
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    if workers is None and args.address is None:
        workers = 1
    return {"workers": workers, "address": args.address}


def parse_seeds(values, *, name: str = "--seeds") -> list[int] | None:
    """``["5"]`` -> seeds 0..4; ``["0", "3", "7"]`` -> those seeds; None -> None."""
    if values is None:
        return None
    try:
        seeds = [int(v) for v in values]
    except ValueError:
        raise ValueError(f"{name} takes a count N (seeds 0..N-1) or a list of seeds "
                         f"(integers >= 0), got {' '.join(values)}") from None
    if len(seeds) == 1:
        if seeds[0] < 1:
            raise ValueError(f"{name} N needs N >= 1, got {seeds[0]}")
        return list(range(seeds[0]))
    if min(seeds) < 0:
        raise ValueError(f"{name} must be integers >= 0, got {' '.join(values)}")
    return seeds


def parse_size(size, *, name: str = "--size") -> tuple[int, int]:
    """``(w, h)`` checked: at least 16 x 16 pixels."""
    w, h = (int(v) for v in size)
    if min(w, h) < 16:
        raise ValueError(f"{name} must be at least 16 16 pixels, got {w} {h}")
    return w, h


def report_failures(failed) -> int:
    """One ``failed: <parameters>: <error>`` line per failed task on stderr; exit status."""
    for f in failed:
        print("failed: " + " ".join(f"{k}={v}" for k, v in f.items() if k != "error")
              + ": " + f["error"].splitlines()[0], file=sys.stderr)
    return 1 if failed else 0
