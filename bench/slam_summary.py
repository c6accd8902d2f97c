"""Over every ORB-SLAM3 scenario: does ORB-SLAM3 track better with GT than with AE?

Reads the per-scenario results of ``bench/slam.py`` (bench/results/slam_<name>.json, one
scenario each, the same rows, seeds and repeats) and puts them side by side: per scenario and
mode, the fixed grid's worst and best share of frames tracked (``tracked_all``: OK frames
over all frames; does the judge tell settings apart there), each controller's, and GT's
paired differences against AE in frames tracked, ATE, rotation RPE and initialisation frame
(:mod:`gcac.evaluate.slam_report`: a difference is marked when its Student-t interval over
seeds excludes 0 and it is larger than the repeat spread of both rows). Then the count of
scenario-modes where GT (and the camera's AE) is better, worse or even than AE: frames
tracked first, when the difference is marked and at least :data:`MIN_TRACKED_POINTS`; else
ATE (on a turn in place, the rotation RPE) when marked.

    python bench/slam_summary.py        # writes bench/results/slam_summary.md
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
sys.path.insert(0, str(ROOT / "src"))

from gcac.evaluate.slam_report import (discrimination, oracle_groups, paired_rows,  # noqa: E402
                                       resummarise, slam_groups)

#: scenario -> (results stem, the commit its controllers ran at, what happens in it).
SCENARIOS = {
    "hall-lights": ("slam_hall", "2fab110", "a hall walk at night, the lights off (-4.6 stops) and on"),
    "cellar-walk": ("slam_cellar_walk", "2fab110", "from the sunlit entrance into a cellar (-6 stops) and out"),
    "night-walk": ("slam_night", "2fab110", "a brisk walk right after sunset, fading a stop over 8 s"),
    "tunnel-drive": ("slam_tunnel", "2fab110", "driving into a tunnel (-6.5 stops in 0.4 s) and out"),
    "dusk-drive": ("slam_dusk_drive", "2fab110", "a drive at 8 m/s at dusk, -3 stops over 6 s"),
    "sun-walk": ("slam_sun_walk", "2fab110", "out of a building's shade into the sun, +5 stops over 1 s"),
    "night-street": ("slam_night_street", "2fab110", "a night walk between street lamps"),
    "steady-walk": ("slam_steady_walk", "2fab110", "an indoor walk at constant light (control)"),
    "window-turn": ("slam_window_turn", "0a3f8d3", "turning in place from dark machinery to bright windows and back, 45 deg/s"),
    "sun-glare": ("slam_sun_glare", "0a3f8d3", "a turn in place across the low sun, 80 deg/s"),
}
#: Scenarios that turn in place: no translation, so monocular ORB-SLAM3 cannot initialise
#: and there is no ATE (the rotation error judges the trajectory there).
TURNS = ("window-turn", "sun-glare")
#: Controller columns, in order.
COLUMNS = (("GT", ""), ("GT", "preset=paper"), ("AE", ""), ("camera-AE", ""),
           ("shim2014", ""), ("zhang2017", ""))


def _pct(stat) -> str:
    m = stat["mean"] * 100.0
    return "-" if not math.isfinite(m) else f"{m:.0f}"


def _diff(p, metric, scale, nd) -> str:
    d, h = p[metric]["diff"] * scale, p[metric]["half_width"] * scale
    if not math.isfinite(d):
        return "-"
    text = f"{d:+.{nd}f} ± {h:.{nd}f}" if math.isfinite(h) else f"{d:+.{nd}f}"
    return f"**{text}**" if p[metric]["differs"] else text


#: The smallest difference in frames tracked (points of all frames) a verdict counts: 4
#: frames of 200. Smaller marked differences are deterministic start-up offsets (GT's first
#: decision comes after a one-stop calibration probe, so stereo starts 2 frames after AE's:
#: -1 point), listed but read as even.
MIN_TRACKED_POINTS = 2.0


def _verdict(p, turn: bool) -> tuple[int, str]:
    """(+1: the row tracks more frames than AE, or as many with a smaller ATE -- on a turn
    in place, a smaller rotation error --; -1 the other way; 0 even, the deciding metric)."""
    t, m = p["tracked_all"], "rpe_deg" if turn else "ate_m"
    if t["differs"] and abs(t["diff"]) * 100 >= MIN_TRACKED_POINTS:
        return (1 if t["diff"] > 0 else -1), "tracked_all"
    if p[m]["differs"]:
        return (1 if p[m]["diff"] < 0 else -1), m
    return 0, "tracked_all" if t["differs"] else ""


def main() -> int:
    rows, verdicts, missing, unjudged = [], {"GT": [], "camera-AE": []}, [], []
    for scene, (stem, commit, what) in SCENARIOS.items():
        path = RESULTS / f"{stem}.json"
        if not path.is_file():
            missing.append(scene)
            continue
        runs = resummarise(json.loads(path.read_text())["runs"])
        groups = slam_groups(runs)
        disc = {d["mode"]: d for d in discrimination(groups)}
        paired = {(p["mode"], p["controller"], p["variant"]): p for p in paired_rows(groups)}
        oracle = {g["mode"]: g for g in oracle_groups(groups)}
        by = {(g["mode"], g["controller"], g["variant"]): g for g in groups}
        for mode in ("mono", "stereo"):
            d = disc.get(mode)
            if d is None:
                continue
            fixed = [g for g in groups if g["mode"] == mode and g["controller"] == "fixed"]
            worst = min(g["tracked_all"]["mean"] for g in fixed) * 100
            best = max(g["tracked_all"]["mean"] for g in fixed) * 100
            cells = [_pct(by[(mode, c, v)]["tracked_all"]) if (mode, c, v) in by else "-"
                     for c, v in COLUMNS]
            gt, cam = paired.get((mode, "GT", "")), paired.get((mode, "camera-AE", ""))
            if not d["discriminates"]:      # no setting is better here: no verdict either
                unjudged.append(f"{scene} {mode}")
            for name, p in (("GT", gt), ("camera-AE", cam)):
                if p is not None and d["discriminates"]:
                    verdicts[name].append((scene, mode, *_verdict(p, scene in TURNS), p))
            rows.append(
                f"| {scene} | {mode} | {worst:.0f} -> {best:.0f} "
                f"({d['tracked_spread'] * 100:.0f}){'' if d['discriminates'] else ' no'} | "
                + " | ".join(cells)
                + f" | {_pct(oracle[mode]['tracked_all']) if mode in oracle else '-'} | "
                + (" | ".join((_diff(gt, "tracked_all", 100, 1),
                               _diff(gt, "ate_m", 100, 1),
                               _diff(gt, "rpe_deg", 1, 2),
                               _diff(gt, "init_frame", 1, 1))) if gt else "- | - | - | -")
                + f" | {commit} |")
    lines = ["# ORB-SLAM3 over every scenario: GT against AE", "",
             "Question: over the moving-world scenarios, does ORB-SLAM3 track better with GT "
             "than with AE (and with the camera's own AE)?", "",
             "Command: `python bench/slam_summary.py` (reads each scenario's "
             "bench/results/slam_<name>.json, written by `nice -n 10 python bench/slam.py "
             "--scenes SCENE --frames 200 --seeds 5 --repeats 2 --size 640 480 --workers 2`).",
             "", "Scenarios: " + "; ".join(f"**{s}** {w}" for s, (_, _, w) in SCENARIOS.items()
                                           if s not in missing) + ".",
             "", f"{' and '.join(TURNS)} turn in place: without translation monocular "
             "ORB-SLAM3 cannot initialise, and a path without extent has no ATE (its rotation "
             "error judges the trajectory)"
             + (f"; not run yet: {', '.join(missing)}" if missing else "") + ".", "",
             "## Per scenario and mode", "",
             "Tracked % of all frames (OK frames over all 200, so a late start counts; mean "
             "over 5 noise seeds x 2 identical repeats, 640x480); *fixed*: the grid's worst -> "
             "best setting (the largest repeat spread of the two; *no*: the difference is "
             "within it, the judge does not tell the settings apart there); *oracle*: the "
             "best fixed setting; GT - AE paired by seed, mean ± Student-t 95 % half-width, **bold** "
             "when the interval excludes 0 and the difference exceeds the repeat spread of "
             "both rows; *code*: the commit the controllers and the renderer ran at; each "
             "scenario's own file says what the current code differs by: the runs at 2fab110 "
             "left a world band moving under 2 px as rendered, the current renderer under 1 "
             "px (docs/decisions/065-world-speed.md); the controllers are the current ones.",
             "",
             "| scenario | mode | fixed: worst -> best (spread) | GT | paper GT | AE | "
             "camera-AE | shim2014 | zhang2017 | oracle | GT - AE tracked pts | "
             "GT - AE ATE cm | GT - AE RPE deg | GT - AE init frame | code |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|", *rows, ""]

    def how(p, metric) -> str:
        d, i = p[metric]["diff"], p["init_frame"]["diff"]
        text = {"tracked_all": f"{d * 100:+.1f} points of frames tracked",
                "ate_m": f"ATE {d * 100:+.1f} cm", "rpe_deg": f"RPE {d:+.2f} deg"}[metric]
        return text + (f", starts {i:+.0f} frames" if math.isfinite(i) else "")

    def count(name):
        v = [x for _, _, x, _, _ in verdicts[name]]
        better = [f"{s} {m}: {how(p, k)}" for s, m, x, k, p in verdicts[name] if x > 0]
        worse = [f"{s} {m}: {how(p, k)}" for s, m, x, k, p in verdicts[name] if x < 0]
        small = [f"{s} {m}: {how(p, k)}" for s, m, x, k, p in verdicts[name] if x == 0 and k]
        return (f"{name} against AE over {len(v)} scenario-modes: better on {len(better)}"
                + (f" ({'; '.join(better)})" if better else "") + f", worse on {len(worse)}"
                + (f" ({'; '.join(worse)})" if worse else "")
                + f", even on {v.count(0)}"
                + (f" (of which marked but under {MIN_TRACKED_POINTS:g} points: "
                   f"{'; '.join(small)})" if small else "")
                + ". Frames tracked first, then ATE; on a turn the rotation error.")

    lines += ["## Verdict", "", "- " + count("GT"), "- " + count("camera-AE")]
    if unjudged:
        lines += [f"- Not judged: {', '.join(unjudged)}: the best and the worst fixed setting "
                  "do not differ beyond the repeat spread there (the judge cannot tell images "
                  "apart), so no controller is better or worse."]
    lines += [""]
    out = RESULTS / "slam_summary.md"
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
