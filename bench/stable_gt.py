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

import numpy as np  # noqa: E402

from gcac.evaluate.bench import LIGHT_CHANGES, REAL_SCENES, WINDOW_SUN  # noqa: E402

STEM = "stable_gt"
#: GT before issue 13's trigger / rate limit / short probe (the clip caps stay).
ALIASES = {"GT:v0.1": "GT:reoptimize=always,max_stops_per_step=None,probe_stops=2"}


_PARSE = clip_cap.parse_variant


def parse_variant(text: str):
    """As bench/clip_cap.py's, with the :data:`ALIASES`."""
    return _PARSE(ALIASES.get(text, text))




def _per_seed(rs, variant, scene, key):
    return {r["seed"]: r[key] for r in rs if r["variant"] == variant and r["scene"] == scene
            and r.get(key) is not None}


def verdict(data, phase: str, *, gt: str = "GT", ae: str = "AE") -> list:
    """Markdown lines: issue 13's targets, scene by scene, for ``phase``'s runs (mean over
    seeds; failure differences paired by seed with the Student-t 95 % interval)."""
    from gcac.evaluate.seeds import paired
    rs = [r for r in data["runs"] if r["phase"] == phase]
    if not any(r["variant"] == gt for r in rs) or not any(r["variant"] == ae for r in rs):
        return []
    seeds = sorted({r["seed"] for r in rs})
    scenes = [s for s in (*REAL_SCENES, *PROCEDURAL) if any(r["scene"] == s for r in rs)]
    mean = lambda d: float(np.mean(list(d.values()))) if d else float("nan")  # noqa: E731
    lines = [f"Issue 13's targets, {phase} runs (seeds {seeds}; `{gt}` against `{ae}`; "
             "failures: mean GT - AE paired by seed +- the 95 % interval, **worse** / "
             "**better** only where the interval excludes 0, n.s. where it does not):", "",
             "| scene | failures GT - AE | GT <= AE | inliers GT / AE | target | KLT GT / AE "
             "| >= 0.9 | saturated GT - AE, points | <= +2 |",
             "|---|---:|:-:|---:|:-:|---:|:-:|---:|:-:|"]
    met = {"fail": 0, "inl": 0, "klt": 0, "sat": 0}
    counted = {"sat": 0}
    for sc in scenes:
        f = paired(_per_seed(rs, gt, sc, "failures"), _per_seed(rs, ae, sc, "failures"))
        worse = f["differs"] and f["diff"] > 0
        fmark = ("**worse**" if worse else "**better**" if f["differs"] else
                 "yes" if f["diff"] <= 0 else "no (n.s.)")
        inl = mean(_per_seed(rs, gt, sc, "mean_inliers")) / mean(_per_seed(rs, ae, sc,
                                                                             "mean_inliers"))
        need = 1.2 if sc in LIGHT_CHANGES else 1.0
        klt = mean(_per_seed(rs, gt, sc, "track_length")) / mean(_per_seed(rs, ae, sc,
                                                                             "track_length"))
        sat = 100 * (mean(_per_seed(rs, gt, sc, "saturated"))
                     - mean(_per_seed(rs, ae, sc, "saturated")))
        ok_sat = sat <= 2.0
        met["fail"] += f["diff"] <= 0
        met["inl"] += inl >= need
        met["klt"] += klt >= 0.9
        if sc in WINDOW_SUN:
            met["sat"] += ok_sat
            counted["sat"] += 1
        lines.append(f"| {sc} | {f['diff']:+.1f} +- {f['half_width']:.1f} | {fmark} | "
                     f"{inl:.2f} | {'yes' if inl >= need else 'no'} (>= {need:g}) | {klt:.2f} | "
                     f"{'yes' if klt >= 0.9 else 'no'} | {sat:+.1f} | "
                     f"{('yes' if ok_sat else 'no') if sc in WINDOW_SUN else '(not a window / sun scene)'} |")
    totals = {}
    for v in dict.fromkeys(r["variant"] for r in rs):
        per = [sum(r["failures"] for r in rs if r["variant"] == v and r["seed"] == s)
               for s in seeds]
        totals[v] = per
    n = len(scenes)
    lines += ["", f"Met on {met['fail']} / {n} scenes (mean GT failures <= AE's), "
              f"{met['inl']} / {n} (inliers), {met['klt']} / {n} (KLT), {met['sat']} / "
              f"{counted['sat']} window / sun scenes (saturation).", "",
              "Total failures over all scenes, per seed (mean):", ""]
    lines += [f"- `{v}`: {' / '.join(map(str, per))} (mean {np.mean(per):.1f})"
              for v, per in sorted(totals.items(), key=lambda kv: np.mean(kv[1]))]
    return lines + [""]


#: What was chosen on the choice seeds (0-1), and why; the numbers are the choice tables'.
DECISION = """\
Chosen on noise seeds 0-1 (320x240, 200 frames, 11 scenes; the choice tables below), all
against AE (10 failures over both seeds: 4 / 6):

- **Rate limit 0.05 stop per frame.** With the hold margin of before (hysteresis 0.2):
  0.15 stop 9 / 6 failures and KLT track length below 0.9x AE's on 7 scenes (worst 0.31x,
  dusk); 0.1 stop 8 / 6 and 7 scenes; 0.05 stop 8 / 7 and 2 scenes (worst 0.65x). The
  trackers' own tolerance (bench/results/tracker_tolerance.md) says why: the KLT loss per
  step is convex in the step, so the thinnest spread costs least.
- **No hold margin (hysteresis 0)** once the trigger decides when to optimise: at 0.05 stop,
  5 / 5 failures without the margin against 8 / 7 with it (blur off), mean inliers 1.01x AE
  against 0.98x. At 0.1 stop without the margin 4 / 6 failures but KLT below 0.9x on 6
  scenes: 0.05 kept. Lost: GT walks NEWG's ridge to 1 ms / 9 dB in the 1000-lux office (a
  strict xfail says so), and it saturates more than with the margin (office +11 points over
  AE against +5.5).
- **Motion blur on:** 7 / 4 failures against 5 / 5 off, KLT below 0.9x on 3 scenes against
  4: no difference these scenes can show (their camera turns at most ~140 px/s at the
  160-px seed, 1-2 px of blur at 10 ms). It is on because it is what a camera turning fast
  needs (test_gt_trades_exposure_for_gain_when_the_camera_moves_fast) and it did not cost.
- **Trigger 0.25 stop / metric 0.5 / 30 frames kept:** 0.15 stop 9 / 5, 0.4 stop 7 / 4
  (KLT one scene worse), 10 frames 7 / 6, 90 frames 9 / 7, metric 0.25 identical.
- **Caps kept at 0.3 / 0.1:** saturation_cap 0.2 gave 9 / 11 failures and 0.15 9 / 9 (less
  saturation: entrance +2.8 / -0.4 points over AE instead of +9.3), black_cap 0.05 identical,
  white_guard 0.6 10 / 4. Lower saturation cost tracking on every cap tried.
- Light steps of >= 0.5 stop jump (jump_stops: the tracker tolerance's 0.6-0.7 median
  survival) and the probe of the calibration is 1 stop (was 2), reached in steps: neither
  was tuned on the bench.
- **Black lift on (session 5; `GT:black_lift=False` is GT without it):** a frame with more
  than `black_cap` of its pixels black is lifted towards the amount where no more than that
  is predicted black (at most a stop a decision, never past the saturation cap), because
  the synthesis cannot see into crushed shadows and NEWG asks for ~3 stops darker at night
  (bench/results/oracle.md: the trackers' best night frame is ~3 stops brighter than GT's).
  On seeds 0-1 it changed the night runs only (the other 9 scenes' runs identical): inliers
  445 -> 475 (AE 587), failures 0 / 0 both. With `black_cap=0.05` (a stronger lift) 487
  inliers at night but one failure more on lights: 0.1 kept.
- **Tried in session 5 and lost (seeds 0-1, before the lift, so shown with
  `black_lift=False`):** the oracle says the trackers' best frames are brighter than GT's on
  8 of 11 scenes, so four ways to let GT go brighter: `kappa=10` (a weaker SNR term) 7 / 6
  failures against GT's 5 / 5, `saturation_cap=0.4` 7 / 6 (KLT below 0.9x AE on 5 scenes
  against 3), `white_guard=0.5` 9 / 5, both of the first two 9 / 8. None raised the mean
  inliers (0.99-1.00x AE against 1.01x).
- **Capped probe on (session 5; `GT:cap_probe=False` is GT without it):** the calibration's
  brightening probe stops where a decision would (past `saturation_cap` of the pixels
  saturated), at least 0.25 stop from the first frame, and the fit takes the frame it
  reached. On 'lights' the probe used to take the frame from 26 % to 41 % saturated and the
  white guard then jumped a stop back, a tracking failure at frame 25 (seeds 2 and 3,
  bench/results/oracle.json.gz). On seeds 0-1 it changed lights and sunrise only: failures
  0 / 3 -> 1 / 2 and 1 / 0 -> 1 / 0, KLT tracks 34 -> 52 and 18 -> 22 frames, lights'
  inliers 495 -> 481.
- **A cheaper decision (issue 16, session 6), not a default:** the seed at 80 px instead of
  SPEC's 160 (`GT:synth_max_side=80`, 0.4x the decision time) gave 7 / 7 failures on seeds
  0-1 against GT's 6 / 4 (corridor 3 -> 5, sunset 1 -> 3, lights 3 -> 4, office 1 -> 0),
  inliers 1.00x AE against 1.01x; with 12 evaluations 7 / 9, with 10 (the budget that fits
  1.5 ms: `preset="light"`, `GT:synth_max_side=80,n_max=10`) 8 / 6. On the held-out seeds
  2-6 the light preset: 320x240 7.4 failures per seed against GT's 6.4 (+0.09 +- 0.21 per
  run; lights 6 -> 11), KLT tracks 4.1 +- 3.2 frames shorter; 640x480 37.6 against 33.4
  (+0.38 +- 0.48 per run), the office 9 failures against none on every seed. It ships as an
  opt-in preset for slow CPUs with these costs; the defaults stay SPEC's.
- The runs below were relabelled where a default changed after them (each command line
  says so): a run's options are what it ran with."""


def report(decision: str = DECISION) -> str:
    data = clip_cap._load_all(STEM)
    lines = ["# The stable GT (`bench/stable_gt.py`)", "",
             __doc__.split("\n\n", 3)[2].replace("\n", " "), "",
             f"Machine: {machine()}.", ""]
    if decision:
        lines += ["## Decision", "", decision, ""]
    for phase, title in (("report", "320x240"), ("report640", "640x480")):
        v = verdict(data, phase)
        if v:
            lines += [f"## Verdict, {title} (held-out seeds)", "", *v]
    lines += phase_tables(data, (("report", "Report seeds, 320x240 (not used for any choice)"),
                                 ("report640", "Report seeds, 640x480 (not used for any "
                                  "choice)"),
                                 ("choice", "Choice seeds (defaults chosen here)")),
                          baselines=("GT", "AE"))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--phase", choices=("choice", "report", "report640"), required=True,
                   help="choice: defaults chosen here; report / report640: held-out seeds "
                   "at 320x240 / 640x480 (kept apart: one table per size)")
    p.add_argument("--size", type=int, nargs=2, default=(320, 240))
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--scenes", nargs="+", default=[*REAL_SCENES, *PROCEDURAL])
    p.add_argument("--variants", nargs="+", default=["GT", "AE"])
    p.add_argument("--part", default="", help=f"write {STEM}_<part>.json (parallel runs)")
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--decision", default="", help="a file replacing the Decision section")
    args = p.parse_args()
    for v in args.variants:
        parse_variant(v)
    clip_cap.parse_variant = parse_variant      # the runs resolve the aliases too
    if not args.report_only:
        clip_cap.run(args, STEM, "bench/stable_gt.py")
    decision = Path(args.decision).read_text().strip() if args.decision else DECISION
    text = report(decision)
    (RESULTS / f"{STEM}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
