"""Metric fidelity: tracking quality at each metric's optimum, and NEWG's defaults from it.

For each condition (scene, base lux, scene time) the moving simulated camera is swept over
a 13 x 7 exposure x gain grid (1-20 ms, 0-12 dB); per setting ``--pairs`` consecutive frame
pairs are tracked (ORB + ratio test + RANSAC homography, gcac.evaluate.tracking.track_pair,
ground-truth motion) and every metric is evaluated on the same frames
(gcac.evaluate.fidelity). Reported: the mean inliers at each metric's arg-max as a fraction
of the best setting's on the grid; then NEWG over SNR definition x L_ref x kappa.

Writes ``bench/results/fidelity.md`` and ``bench/results/fidelity.png`` (``--out``); the
measured grids are cached in ``--cache`` (default /tmp/gcac_<out>.pkl) so ``--analyse`` re-scores them.

    python bench/fidelity.py [--quick] [--pairs 3] [--features 4000] [--seeds 0 1] [--analyse]
    python bench/fidelity.py --features 1000 --pairs 4 --seeds 0 --out fidelity_orb1000
"""
from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, one_thread  # noqa: E402

one_thread()

import numpy as np  # noqa: E402

from gcac.evaluate.fidelity import fidelity  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: (label, scene, base lux, scene time s)
CONDITIONS = (
    ("office 80 lux", "office", 80.0, 0.0),
    ("office 320 lux", "office", 320.0, 0.0),
    ("office 1000 lux", "office", 1000.0, 0.0),
    ("corridor lit", "corridor", 250.0, 1.0),
    ("corridor lights off", "corridor", 250.0, 5.0),
    ("sunset t=10 s", "sunset", 1000.0, 10.0),
    ("sunset t=40 s", "sunset", 1000.0, 40.0),
    ("tunnel outside", "tunnel", 1000.0, 2.0),
    ("tunnel inside", "tunnel", 1000.0, 8.0),
)
QUICK = ("office 320 lux", "corridor lights off", "tunnel inside")
BASE = (("NEWG iso L=0.18 k=5", "newg", dict(snr="iso", snr_level=0.18, kappa=5.0)),
        ("NEWG photon k=5", "newg", dict(snr="photon", kappa=5.0)),
        ("EWG", "ewg", {}), ("shim2014", "shim2014", {}), ("zhang2017", "zhang2017", {}),
        ("mean intensity", "mean_intensity", {}))
#: Conclusions written from the recorded run (re-check them after a re-run).
NOTES = """## Conclusions

Recorded runs: `fidelity.md` (ORB capped at 4000 features, 2 noise seeds x 9 conditions)
and `fidelity_orb1000.md` (1000 features -- the tracking module's default, the tracker
`gcac bench` counts failures with -- noise seed 0 only).

- **Headline, with the benchmark's own tracker (1000 features, seed 0): NEWG at the SPEC
  defaults does not beat the simple metrics.** Mean fraction of the tracking optimum: NEWG
  0.767, EWG 0.770, shim2014 0.809, mean intensity 0.824, zhang2017 0.869. One noise seed:
  no spread is known for this run (the 4000-feature seeds agree to +-0.02 per condition).
- **With 4000 features (seeds 0-1) the order changes**: NEWG 0.889, EWG 0.904, shim2014
  0.905, zhang2017 0.906, mean intensity 0.855. Which proxy is right is a judgement made
  after seeing both: with 1000 keypoints the inlier count saturates on well-exposed frames
  and the cap is then spent wherever texture is left, so the count hardly falls with
  saturation (office 320 lux: ~370 inliers at 15 ms / 0 dB with 86 % of the frame white,
  ~150 at a well-exposed 4.2 ms); with 4000 saturated frames lose inliers as they should.
  But 1000 is what the tracking benchmark uses, so the first figure is the one that
  matches the project's other results; the 4000-feature figure is the more favourable one
  for the gradient metrics and is reported as that, not as the headline.
- **With 4000 features every gradient metric lands at 0.89-0.91 of the tracking optimum**
  (on average: EWG 0.904, shim2014 0.905, zhang2017 0.906, NEWG at the SPEC defaults
  0.889; firmware-style mean intensity 0.855, worst 0.40 at sunset t = 10 s, where mid-grey
  under a bright sky underexposes the ground). The two seeds agree to +-0.02 per
  condition: the differences are systematic, not noise. No pair failed (< 30 inliers or
  > 5 px motion error) at any metric's arg-max: these conditions separate the metrics by
  how *much* they track, not whether.
- **Where the metrics fall short it is the exposure amount, not the gain split**: office
  80 lux (0.63 for EWG / NEWG, 0.64 zhang2017): they stop at ~18 ms-at-0-dB equivalent
  (5.8 ms / 10-12 dB) because a longer exposure saturates the window and lamp, which EWG's
  saturation term punishes; the tracker wants 20 ms / 8 dB (50 ms equivalent) and does not
  miss the window (shim2014 and mean intensity, at 18.4 ms / 0 dB, get 0.85). No NEWG parameter fixes that (its SNR term only moves along the
  iso-amount ridge).
- **SNR definition and L_ref: no measurable effect.** iso at L_ref 0.1 / 0.18 / 0.3 and the
  photon SNR pick the same 13 x 7 cells in all 18 condition-seeds with 4000 features (with
  1000 features photon differs in one condition, office 320 lux). With this sensor model
  (IMX174-like, 6.8 e- read noise) the SNR is above SNR_ref = 20 dB everywhere in the box,
  so the term is a small reward falling with gain; its shape matters less than its weight.
- **kappa: 10 or 20 beat 5; 1 and 2 are worse.** Mean fraction (4000 features): kappa 1:
  0.866, 2: 0.853, 5: 0.889, 10: 0.905, 20: 0.905; (1000 features, iso L 0.18): 0.793,
  0.784, 0.767, 0.766, 0.811. The gain for kappa >= 10 comes from sunset t = 10 s (0.94
  instead of 0.79-0.81: at kappa 5 NEWG drops to 0 dB and loses exposure amount); a strong
  SNR term (kappa <= 2) costs sunset t = 40 s (0.61: too little gain in the dark). At
  kappa >= 10 NEWG's choices equal EWG's on this tracker.

**Decisions.** `snr="iso"` and `L_ref = 0.18` stay the defaults (no setting tested does
better; iso depends on the gain alone and needs no seed level). `kappa` stays 5 for now
although 10 scored as well or better here -- it matches the best mean fraction with
4000 features (0.905 vs 0.889 at kappa 5, same minimum 0.63) and is neutral with 1000
(0.766 vs 0.767) -- because this tracker-fidelity run alone is one measure on one
simulated sensor; the change waits for the full tracking bench over several noise seeds
(the stable-GT bench chooses every default that way). kappa 20 scores the same with 4000 features and better with 1000
(0.811), but the 1000-feature score is the flawed one (above), and at 20 NEWG starts to
give back its preference for low gain, the paper's point (bench/results/lux_table.md,
kappa table: 17.0 ms / 2 dB instead of 19.0 / 1 at 100 lux); kappa 10 keeps all of it.
Caveats: the inlier landscapes have cliffs that are not about image quality as a person
sees it (sunset t = 40 s at 6 dB: 2,146 inliers at 2.6 ms, 573 at 4.2 ms, mean level 69
vs 76 of 255; the same with motion blur off), probably ORB corners on the 8-bit
quantisation contours of smooth dark gradients, which are scene-fixed and so trackable;
inliers are a proxy with its own bias. And: one simulated sensor with low read noise, a
13 x 7 grid and one feature pipeline; on a noisier camera (lower SNR at high gain) the SNR term will matter more, so
the number to keep under review is kappa, against a real camera's EMVA figures.
"""
KAPPAS = (1.0, 2.0, 5.0, 10.0, 20.0)
LEVELS = (0.1, 0.18, 0.3)


def measure(conds, args):
    grids = {}
    for seed in args.seeds:
        for label, scene, lux, t_s in conds:
            t0 = time.perf_counter()
            key = label if len(args.seeds) == 1 else f"{label} (seed {seed})"
            grids[key] = fidelity(scene, lux=lux, t_s=t_s, n_exposure=args.n_exp,
                                  n_gain=args.n_gain, n_pairs=args.pairs, seed=seed,
                                  n_features=args.features)
            print(f"{key}: {time.perf_counter() - t0:.0f} s, best {grids[key].best}",
                  flush=True)
    return grids


def variants():
    out = []
    for snr in ("iso", "photon"):
        for level in (LEVELS if snr == "iso" else (None,)):
            for kappa in KAPPAS:
                opts = dict(snr=snr, kappa=kappa)
                name = f"{snr} k={kappa:g}"
                if level is not None:
                    opts["snr_level"] = level
                    name = f"iso L={level:g} k={kappa:g}"
                out.append((name, opts))
    return out


def fmt_setting(s):
    return f"{s.exposure_us / 1e3:.1f}/{s.gain_db:.0f}"


def report(grids, args, elapsed_s):
    labels = list(grids)
    lines = ["# Metric fidelity: tracking quality at each metric's optimum", "",
             f"Machine: {machine()}. Measured in {elapsed_s:.0f} s.", "",
             f"Command: `python bench/fidelity.py{' --quick' if args.quick else ''} "
             f"--pairs {args.pairs} --features {args.features} "
             f"--seeds {' '.join(map(str, args.seeds))}"
             f"{'' if args.out == 'fidelity' else ' --out ' + args.out}`", "",
             f"Grid {args.n_exp} x {args.n_gain} over 1-20 ms x 0-12 dB, 640x480 frames of the "
             f"moving simulated camera (IMX174-like sensor, linear response, motion blur), "
             f"{args.pairs} consecutive frame pairs per setting at the camera's own frame "
             "period. Tracking quality of a setting = mean RANSAC-homography inliers of ORB "
             "matches (gcac.evaluate.tracking.track_pair, ORB capped at "
             f"{args.features} features per frame). A metric's score = inliers at its "
             "arg-max / best inliers on the grid (1.0 = it picks a tracking-optimal setting). "
             "Cells: fraction (exposure ms / gain dB of the arg-max).", "",
             "## Per condition", ""]
    head = "| condition | eff. lux | best setting (inliers) | " + " | ".join(b[0] for b in BASE) + " |"
    lines += [head, "|" + "---|" * (3 + len(BASE))]
    base_scores = {b[0]: [] for b in BASE}
    for label in labels:
        g = grids[label]
        t, gain, inl = g.best
        cells = []
        for name, metric, opts in BASE:
            s = g.score(metric, **opts)
            base_scores[name].append(s.fraction)
            cells.append(f"{s.fraction:.2f} ({fmt_setting(s)})")
        lines.append(f"| {label} | {g.lux * g.light:g} | {t / 1e3:.1f}/{gain:.0f} ({inl:.0f}) | "
                     + " | ".join(cells) + " |")
    lines.append("| **mean** | | | " + " | ".join(
        f"**{np.nanmean(v):.3f}**" for v in base_scores.values()) + " |")
    lines.append("| **min** | | | " + " | ".join(
        f"{np.nanmin(v):.2f}" for v in base_scores.values()) + " |")
    lines += ["", "## NEWG's parameters", "",
              "Mean and minimum of the fraction over the conditions, and mean failure rate "
              "(pairs with < 30 inliers or motion error > 5 px) at the arg-max.", "",
              "| variant | mean fraction | min fraction | mean failures | " + " | ".join(labels)
              + " |", "|" + "---|" * (4 + len(labels))]
    rows = []
    for name, opts in variants():
        sc = [grids[lb].score("newg", **opts) for lb in labels]
        fr = np.array([s.fraction for s in sc])
        rows.append((float(np.nanmean(fr)), name, sc, fr))
        lines.append(f"| {name} | {np.nanmean(fr):.3f} | {np.nanmin(fr):.2f} | "
                     f"{np.mean([s.failures for s in sc]):.2f} | "
                     + " | ".join(f"{s.fraction:.2f}" for s in sc) + " |")
    rows.sort(key=lambda r: -r[0])
    lines += ["", f"Best variant by mean fraction: **{rows[0][1]}** ({rows[0][0]:.3f}); "
              f"runner-up {rows[1][1]} ({rows[1][0]:.3f}); paper default iso L=0.18 k=5: "
              f"{[r[0] for r in rows if r[1] == 'iso L=0.18 k=5'][0]:.3f}.", ""]
    return lines, rows


def plot(grids, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    labels = list(grids)
    cols = min(3, len(labels))
    rows = (len(labels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    marks = {"NEWG iso L=0.18 k=5": ("o", "red"), "EWG": ("s", "orange"),
             "zhang2017": ("^", "cyan"), "mean intensity": ("x", "white")}
    for ax, label in zip(axes.ravel(), labels):
        g = grids[label]
        ex, ga = g.exposure_us / 1e3, g.gain_db
        im = ax.imshow(g.inliers, origin="lower", aspect="auto", cmap="viridis",
                       extent=(ex[0], ex[-1], ga[0], ga[-1]))
        fig.colorbar(im, ax=ax, fraction=0.046)
        for name, metric, opts in BASE:
            if name in marks:
                s = g.score(metric, **opts)
                m, c = marks[name]
                ax.plot(s.exposure_us / 1e3, s.gain_db, m, color=c, mec="k", label=name)
        t, gain, _ = g.best
        ax.plot(t / 1e3, gain, "*", color="magenta", ms=12, mec="k", label="tracking best")
        ax.set_title(f"{label}: inliers", fontsize=9)
        ax.set_xlabel("exposure [ms]")
        ax.set_ylabel("gain [dB]")
    for ax in axes.ravel()[len(labels):]:
        ax.axis("off")
    axes[0][0].legend(fontsize=6, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--pairs", type=int, default=3, help="frame pairs per setting")
    ap.add_argument("--n-exp", type=int, default=13)
    ap.add_argument("--n-gain", type=int, default=7)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                    help="noise seeds (each condition is measured once per seed)")
    ap.add_argument("--features", type=int, default=4000,
                    help="ORB features per frame (the tracking module's default is 1000)")
    ap.add_argument("--out", default="fidelity", help="results name (bench/results/NAME.md)")
    ap.add_argument("--cache", default=None, help="default /tmp/gcac_<out>.pkl")
    ap.add_argument("--analyse", action="store_true", help="re-score the cached grids only")
    ap.add_argument("--notes-only", action="store_true",
                    help="only rewrite the Conclusions section of bench/results/NAME.md "
                         "(the recorded tables are kept; nothing is measured)")
    args = ap.parse_args()
    if args.notes_only:
        path = RESULTS / f"{args.out}.md"
        text = path.read_text()
        start, end = text.index("## Conclusions"), text.index("![tracking inliers")
        path.write_text(text[:start] + NOTES + "\n\n" + text[end:])
        print(f"rewrote the conclusions of {path}")
        return 0
    args.cache = args.cache or f"/tmp/gcac_{args.out}.pkl"
    t0 = time.perf_counter()
    if args.analyse:
        with open(args.cache, "rb") as fh:
            grids, elapsed = pickle.load(fh)
    else:
        conds = [c for c in CONDITIONS if not args.quick or c[0] in QUICK]
        grids = measure(conds, args)
        elapsed = time.perf_counter() - t0
        with open(args.cache, "wb") as fh:
            pickle.dump((grids, elapsed), fh)
    lines, rows = report(grids, args, elapsed)
    RESULTS.mkdir(exist_ok=True)
    lines += ["", NOTES]
    plot(grids, RESULTS / f"{args.out}.png")
    lines += ["", f"![tracking inliers per setting, metric arg-maxes]({args.out}.png)", ""]
    (RESULTS / f"{args.out}.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
