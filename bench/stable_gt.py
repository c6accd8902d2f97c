"""The stable GT (issue 13): GT's trigger, rate limit and calibration probe against the
paper's GT, GT before issue 13 and AE, on many noise seeds.

    # choose on seeds 0 1 ...
    nice -n 5 python bench/stable_gt.py --phase choice --seeds 0 1 \
        --variants GT GT:max_stops_per_step=0.05 GT:max_stops_per_step=0.1 AE
    # ... report the chosen default on seeds it was not chosen on
    nice -n 5 python bench/stable_gt.py --phase report --seeds 2 3 4 5 6 \
        --variants GT GT:preset=paper GT:v0.1 AE

A variant is a controller name, optionally followed by ``:key=value,...`` controller
options (``GT:preset=paper`` is Kim et al.'s GT; ``GT:v0.1`` is GT as it was before issue
13's trigger and rate limit: ``reoptimize=always, max_stops_per_step=None,
probe_stops=2``). Runs, numbers and tables as bench/clip_cap.py (whose machinery this
uses): per scene and seed the tracking failures, mean ORB inliers, KLT track length,
moves of >= 1 stop, photometric stability (median |change of mean intensity| per frame and
frames where it exceeds 0.05) and saturation. Writes bench/results/stable_gt.md (+ .json).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clip_cap  # noqa: E402
from clip_cap import PROCEDURAL, RESULTS, machine, phase_tables  # noqa: E402

from gcac.evaluate.bench import REAL_SCENES  # noqa: E402

STEM = "stable_gt"
#: GT before issue 13's trigger / rate limit / short probe (the clip caps stay).
ALIASES = {"GT:v0.1": "GT:reoptimize=always,max_stops_per_step=None,probe_stops=2"}


_PARSE = clip_cap.parse_variant


def parse_variant(text: str):
    """As bench/clip_cap.py's, with the :data:`ALIASES`."""
    return _PARSE(ALIASES.get(text, text))


def report(decision: str = "") -> str:
    data = clip_cap._load_all(STEM)
    lines = ["# The stable GT (`bench/stable_gt.py`)", "",
             __doc__.split("\n\n", 3)[2].replace("\n", " "), "",
             f"Machine: {machine()}.", ""]
    if decision:
        lines += ["## Decision", "", decision, ""]
    lines += phase_tables(data, (("choice", "Choice seeds (defaults chosen here)"),
                                 ("report", "Report seeds (not used for any choice)")),
                          baselines=("GT", "AE"))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--phase", choices=("choice", "report"), required=True)
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--scenes", nargs="+", default=[*REAL_SCENES, *PROCEDURAL])
    p.add_argument("--variants", nargs="+", default=["GT", "AE"])
    p.add_argument("--part", default="", help=f"write {STEM}_<part>.json (parallel runs)")
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--decision", default="", help="text of the Decision section (a file)")
    args = p.parse_args()
    for v in args.variants:
        parse_variant(v)
    clip_cap.parse_variant = parse_variant      # the runs resolve the aliases too
    if not args.report_only:
        clip_cap.run(args, STEM, "bench/stable_gt.py")
    decision = Path(args.decision).read_text().strip() if args.decision else ""
    text = report(decision)
    (RESULTS / f"{STEM}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
