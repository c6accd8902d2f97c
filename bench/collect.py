"""Assemble BENCHMARKS.md from the results in bench/results/*.md, one section per question.

Each bench script writes its own bench/results/<topic>.md (the question, the command, the
machine, the tables, the verdict); this script only copies the parts :data:`SECTIONS` names,
in its order, under the question they answer, so BENCHMARKS.md never holds a number no
script produced. A results file not in the registry stays out of BENCHMARKS.md (decision
records link such files directly).

    python bench/collect.py            # writes BENCHMARKS.md
    python bench/collect.py --check    # exit 1 if BENCHMARKS.md is not what it would write

To add a section, add one line to :data:`SECTIONS`:
``Section("The question a user asks?", "results_stem")`` takes the whole file;
``parts=("", "Some heading")`` takes the text before the file's first ``## `` heading
(``""``) and the named ``## `` sections; ``note`` is a line of markdown put under the
question (e.g. the ``gcac`` command that reproduces a file a removed script wrote).
"""
from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
OUT = ROOT / "BENCHMARKS.md"

SCENES11 = "corridor office sunset tunnel hall sunrise cloud lights entrance dusk night"


@dataclass(frozen=True)
class Section:
    """One question of BENCHMARKS.md and the results file (``bench/results/<stem>.md``)
    that answers it; ``parts``: the file's ``## `` sections to copy (``""`` = the text
    before the first one; empty = the whole file); ``note``: markdown under the title."""

    question: str
    stem: str
    parts: tuple = ()
    note: str = ""


#: The registry: question -> results file, in the order BENCHMARKS.md shows them.
SECTIONS = (
    Section("How fast is one GT decision?", "control", ("",),
            note="Where the time goes, piece by piece: the same file; stage by stage: "
                 "[bench/results/profile.md](bench/results/profile.md) "
                 "(`python bench/profile_decision.py`)."),
    Section("How fast is the default install, with and without numba?", "install"),
    Section("How good is the synthesis on real bracketed stacks?", "synthesis",
            ("", "memorial (8-bit film scans, 16 exposures 1/1024..32 s, factor 2)",
             "borealhdr (12-bit, walking camera, 60 frames, its own pcalib)")),
    Section("How good is the optimizer on the authors' real grids?", "optimizer",
            ("", "Quality on the authors' real grids"),
            note="GT's seed points (current frame, warm start, anchors) on the same grids: "
                 "[bench/results/optimizer_design.md](bench/results/optimizer_design.md)."),
    Section("How do the controllers compare on the bench (held-out seeds)?", "controllers",
            ("", "Over all scenes, judge `orbslam`", "Over all scenes, judge `fast5-grid`"),
            note="Reproduce: the `gcac bench` command below, then `python bench/controllers.py "
                 "OUT`. Per scene, paired against AE, and each controller's decision time: "
                 "[bench/results/controllers.md](bench/results/controllers.md). Other GT "
                 "option sets on the same seeds: "
                 "[bench/results/stable_gt.md](bench/results/stable_gt.md)."),
    Section("What would the best possible exposure give the trackers (the oracle)?",
            "judge_oracle",
            note="Under the current judge (SPEC section 7). The same question on all 11 "
                 "scenes under the `fast5-grid` judge: "
                 "[bench/results/oracle.md](bench/results/oracle.md)."),
    Section("Does the frame-pair judge fail pairs it should pass?", "judge", ("Verdict",),
            note="Command: `python bench/judge.py noise-free --size 320 240` (and `--worlds`, "
                 "`verdicts`); the judges, the noise-free tables and the verdicts they change: "
                 "[bench/results/judge.md](bench/results/judge.md)."),
    Section("How fast does a controller reach a good exposure from a bad start?",
            "convergence", ("", "Over every scene and start"),
            note="Per scene and start: [bench/results/convergence.md](bench/results/convergence.md); "
                 "what it costs the trackers: "
                 "[bench/results/convergence_tracking.md](bench/results/convergence_tracking.md); "
                 "limit cycles in every bench trace: [bench/results/reversals.md](bench/results/reversals.md)."),
    Section("With ORB-SLAM3 as the judge, on the moving worlds, does GT track better than AE?",
            "slam_summary", ("", "Per scenario and mode", "Verdict"),
            note="Each scenario's whole table (every row and metric, the repeat spreads, wall "
                 "time per run) and its verdict in words: "
                 "[hall-lights](bench/results/slam_hall.md), "
                 "[cellar-walk](bench/results/slam_cellar_walk.md), "
                 "[night-walk](bench/results/slam_night.md), "
                 "[tunnel-drive](bench/results/slam_tunnel.md), "
                 "[dusk-drive](bench/results/slam_dusk_drive.md), "
                 "[sun-walk](bench/results/slam_sun_walk.md), "
                 "[night-street](bench/results/slam_night_street.md), "
                 "[steady-walk](bench/results/slam_steady_walk.md), "
                 "[window-turn](bench/results/slam_window_turn.md), "
                 "[sun-glare](bench/results/slam_sun_glare.md); at constant light "
                 "(walks, 2 seeds): [bench/results/slam.md](bench/results/slam.md), "
                 "[bench/results/slam_cellar.md](bench/results/slam_cellar.md)."),
    Section("How does the camera's own auto exposure meet a light drop?", "camera_ae"),
    Section("How fast are the moving worlds, and how much detail do they hold?", "worlds",
            ("", "ORB features per frame (nfeatures 5000; median, min over 12 noise-free frames "
             "along the path, median pixel at 40 % of full scale)", "Verdict"),
            note="Every world's frame and stereo-pair time at two settings, and where a "
                 "frame's time goes, stage by stage: "
                 "[bench/results/worlds.md](bench/results/worlds.md)."),
    Section("How fast are the moving worlds on the machine's two cores?", "worlds_2threads",
            ("", "Verdict"),
            note="`SimulatedCamera(threads=2)` with OpenCV on two threads (what `gcac run` "
                 "uses on a machine with two cores): a stereo pair's right eye, or a frame's "
                 "bottom half, on a second thread; the same images. Every camera's time: "
                 "[bench/results/worlds_2threads.md](bench/results/worlds_2threads.md); "
                 "against OpenCV's and numba's own threads: "
                 "[bench/results/world_threads.md](bench/results/world_threads.md) "
                 "(`nice python bench/world_threads.py`)."),
    Section("Is it reliable over long runs?", "soak", ("",),
            note="Property-based tests of every public entry point (examples run, calls per "
                 "function, each a finite result or a ValueError): the same file; faults "
                 "(dropped, late, lost frames, light x1000, stalls): "
                 "[docs/failure_behaviour.md](docs/failure_behaviour.md); a decision against "
                 "the other steps of a long run: "
                 "[bench/results/soak_rates.md](bench/results/soak_rates.md); the bench on "
                 "two workers: [bench/results/parallel.md](bench/results/parallel.md)."),
)


def _parts(text: str) -> dict:
    """The file's title (its first ``# `` line), the text before its first ``## `` heading
    (key ``""``) and each ``## `` section's body by heading."""
    lines = text.strip().splitlines()
    title = lines[0][2:].strip() if lines and lines[0].startswith("# ") else ""
    body = lines[1:] if title else lines
    out, key = {"": []}, ""
    for line in body:
        if line.startswith("## "):
            key = line[3:].strip()
            out[key] = []
        else:
            out[key].append(line)
    return {"title": title, **{k: "\n".join(v).strip() for k, v in out.items()}}


_RELATIVE = re.compile(r"\]\((?!https?:|/|#|bench/|docs/|\.\./)([^)]+)\)")


def _demote(text: str) -> str:
    """Headings one level down (a file's ``### `` becomes ``#### ``), and links relative to
    bench/results/ made relative to the project root, where BENCHMARKS.md is."""
    return "\n".join("#" + line if line.startswith("#") else _RELATIVE.sub(
        r"](bench/results/\1)", line) for line in text.splitlines())


def section(entry: Section) -> str:
    """The markdown of one question: ``## question``, the note, the file's parts."""
    path = RESULTS / f"{entry.stem}.md"
    if not path.exists():
        raise SystemExit(f"collect.py: {path.relative_to(ROOT)} (for {entry.question!r}) "
                         "does not exist")
    parts = _parts(path.read_text())
    names = entry.parts or tuple(k for k in parts if k != "title")
    missing = [n for n in names if n not in parts]
    if missing:
        raise SystemExit(f"collect.py: {path.name} has no section {missing[0]!r}; it has "
                         + ", ".join(repr(k) for k in parts if k not in ("", "title")))
    out = [f'<a id="{entry.stem}"></a>', f"## {entry.question}", "",
           f"*{parts['title']}* ([bench/results/{path.name}](bench/results/{path.name}))", ""]
    if entry.note:
        out += [entry.note, ""]
    for name in names:
        if name:
            out += [f"### {name}", ""]
        if parts[name]:
            out += [_demote(parts[name]), ""]
    return "\n".join(out)


def render() -> str:
    index = "\n".join(f"- [{s.question}](#{s.stem})" for s in SECTIONS)
    head = ("# gcac benchmarks\n\n"
            "Curated results, one section per question a user asks. Each section is copied "
            "from a results file in `bench/results/` that a script (or a `gcac` command) "
            "wrote, with the command that reproduces it and the machine it ran on; "
            "`python bench/collect.py` regenerates this file. Timings are medians; ratios "
            "compare against a reference measured in the same run. Why each default is "
            "what it is: [docs/decisions/](docs/decisions/README.md).\n\n" + index + "\n")
    return "\n".join([head] + [section(s) for s in SECTIONS]).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="exit 1 if BENCHMARKS.md differs from what would be written")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        same = OUT.exists() and OUT.read_text() == text
        print("BENCHMARKS.md is " + ("up to date" if same else "stale: run bench/collect.py"))
        return 0 if same else 1
    OUT.write_text(text)
    print(f"wrote BENCHMARKS.md: {len(SECTIONS)} sections, {text.count(chr(10))} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
