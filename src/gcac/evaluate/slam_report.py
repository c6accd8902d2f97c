"""The ORB-SLAM3 bench's numbers: repeats, seeds, the oracle row and the tables.

A bench run with ``--tracker orbslam3-mono`` / ``orbslam3-stereo`` scores every
(scene, controller, noise seed) stream with ``repeats`` identical ORB-SLAM3 runs
(:func:`gcac.evaluate.slam.run_frames`). Here:

- :func:`summarise_repeats`: per stream, the mean over the repeats that ran of each metric
  and its **repeat spread** (max - min between identical repeats);
- :func:`slam_groups`: per (scene, size, controller, options), the mean and Student-t 95 %
  interval over seeds (:func:`gcac.evaluate.seeds.interval`), and the largest repeat spread
  of any of its seeds;
- :func:`oracle_groups`: the **oracle row**, per scene the best ``fixed`` setting of the
  grid (most frames tracked of all, ``tracked_all``, then lowest ATE; chosen on the reported
  seeds, so an optimistic reference);
- :func:`paired_rows`: controller minus reference paired by seed; a difference is marked
  only when its interval excludes 0 **and** it is larger than the repeat spread of both
  groups (a difference smaller than what identical runs differ by is no difference);
- :func:`discrimination`: per scene, the best and the worst fixed setting's difference in
  frames tracked of all and ATE against the repeat spread (does the judge tell images apart?);
- :func:`slam_tables`: the markdown.

``tracked_fraction`` (SPEC section 7: OK frames over frames from the first initialisation)
rates a setting that starts at frame 192 of 200 as tracking everything; ``tracked_all`` (OK
frames over all frames) counts the late start, so the oracle and the discrimination rank by
it.
"""
from __future__ import annotations

import math

import numpy as np

from .seeds import _cell as seed_cell, _diff_cell as seed_diff_cell, _name, interval
from .slam import repeat_spread

__all__ = ["SLAM_METRICS", "tracked_all", "summarise_repeats", "resummarise", "slam_groups", "oracle_groups",
           "paired_rows", "discrimination", "slam_tables"]

#: Metrics: summary key -> (label, display scale, decimals).
SLAM_METRICS = {
    "tracked_fraction": ("tracked %", 100.0, 1),
    "tracked_all": ("tracked % of all", 100.0, 1),
    "losses": ("losses", 1.0, 2),
    "init_frame": ("init frame", 1.0, 1),
    "ate_m": ("ATE cm", 100.0, 2),
    "rpe_m": ("RPE cm", 100.0, 2),
    "rpe_deg": ("RPE deg", 1.0, 2),
    "median_map_points": ("map points", 1.0, 0),
}
#: Metrics whose repeat spread decides whether a difference counts.
SPREAD_METRICS = ("tracked_fraction", "tracked_all", "losses", "ate_m", "rpe_m", "rpe_deg")


def tracked_all(run: dict) -> float:
    """OK frames over all frames of one scored run (:func:`gcac.evaluate.slam.state_metrics`),
    derived from ``frames``, ``init_frame`` and ``tracked_fraction`` where a stored run
    predates the key (exact: the tracked fraction counts from ``init_frame``)."""
    if "tracked_all" in run:
        return float(run["tracked_all"])
    init, n = float(run["init_frame"]), float(run["frames"])
    if init < 0 or n <= 0:
        return 0.0
    return float(run["tracked_fraction"]) * (n - init) / n


def summarise_repeats(repeats) -> dict:
    """Mean and spread over the repeats of one stream.

    Parameters
    ----------
    repeats : sequence of dict
        :func:`gcac.evaluate.slam.score_run` dicts (``error`` non-empty: a failed run).

    Returns
    -------
    dict
        Per :data:`SLAM_METRICS` key its mean over the repeats that ran (``init_frame``:
        over those that initialised; NaN when none) and ``<key>_spread``; ``repeats``,
        ``failed_repeats``, ``slam_seconds`` (median wall time per run), ``slam_errors``.
    """
    ran = [{**r, "tracked_all": tracked_all(r)} for r in repeats if not r.get("error")]
    out = {"repeats": len(repeats), "failed_repeats": len(repeats) - len(ran),
           "slam_seconds": float(np.median([r["seconds"] for r in repeats]))
           if repeats else float("nan"),
           "slam_errors": sorted({r["error"].splitlines()[0] for r in repeats if r.get("error")})}
    for m in SLAM_METRICS:
        vals = np.array([float(r[m]) for r in ran
                         if not (m == "init_frame" and r[m] < 0)], dtype=float)
        fin = vals[np.isfinite(vals)]
        out[m] = float(fin.mean()) if fin.size else float("nan")
        out[m + "_spread"] = repeat_spread(vals)
    return out


def resummarise(runs) -> list[dict]:
    """Stored run rows with their repeat summary recomputed from ``slam_runs`` (every
    repeat's metrics), so metrics added since the rows were written are there."""
    return [{**r, **summarise_repeats(r["slam_runs"])} for r in runs]


def _key(row) -> tuple:
    return (row["scene"], f"{row['width']}x{row['height']}", row.get("mode", ""),
            row["controller"], row.get("variant", ""))


def slam_groups(rows) -> list[dict]:
    """Mean +- t-interval over seeds per (scene, size, controller, options).

    Parameters
    ----------
    rows : sequence of dict
        Run summaries holding :func:`summarise_repeats` keys, ``seed`` and the group keys.

    Returns
    -------
    list of dict
        ``scene``, ``size``, ``controller``, ``variant``, ``seeds``, ``per_seed`` (metric ->
        {seed: value}), per metric ``{"mean", "half_width", "n", "spread"}`` (spread: the
        largest repeat spread over the seeds), ``failed_repeats``, ``slam_seconds``.
    """
    cells: dict = {}
    for r in rows:
        cells.setdefault(_key(r), []).append(r)
    out = []
    for (scene, size, mode, ctl, variant), rs in cells.items():
        item = {"scene": scene, "size": size, "mode": mode, "controller": ctl,
                "variant": variant,
                "seeds": sorted(int(r["seed"]) for r in rs),
                "failed_repeats": int(sum(r["failed_repeats"] for r in rs)),
                "repeats": int(sum(r["repeats"] for r in rs)),
                "slam_seconds": float(np.nanmedian([r["slam_seconds"] for r in rs])),
                "per_seed": {m: {int(r["seed"]): float(r[m]) for r in rs} for m in SLAM_METRICS}}
        for m in SLAM_METRICS:
            mean, half, n = interval([r[m] for r in rs])
            spreads = [r[m + "_spread"] for r in rs if math.isfinite(r[m + "_spread"])]
            item[m] = {"mean": mean, "half_width": half, "n": n,
                       "spread": max(spreads) if spreads else float("nan")}
        out.append(item)
    return out


def _rank(g: dict) -> tuple:
    """Sort key of a fixed setting, best first: more frames tracked of all, then lower ATE,
    then (a turn in place has no ATE) lower rotation error; NaN ranks last."""
    return (-np.nan_to_num(g["tracked_all"]["mean"], nan=-1.0),
            np.nan_to_num(g["ate_m"]["mean"], nan=np.inf),
            np.nan_to_num(g["rpe_deg"]["mean"], nan=np.inf))


def oracle_groups(groups) -> list[dict]:
    """Per (scene, size, mode), the best ``fixed`` group, relabelled ``oracle`` (its settings in
    ``variant``); none where the grid did not run."""
    best: dict = {}
    for g in groups:
        if g["controller"] != "fixed":
            continue
        k = (g["scene"], g["size"], g["mode"])
        if k not in best or _rank(g) < _rank(best[k]):
            best[k] = g
    return [{**g, "controller": "oracle", "variant": g["variant"] or "defaults"}
            for g in best.values()]


def discrimination(groups) -> list[dict]:
    """Per (scene, size, mode) with >= 2 fixed settings: the best and worst setting's difference
    in frames tracked of all (``tracked_all``, points) and ATE, against the largest repeat
    spread of the two.

    Returns
    -------
    list of dict
        ``scene``, ``size``, ``best``, ``worst`` (settings), ``tracked_diff``,
        ``tracked_spread``, ``ate_diff_m``, ``ate_spread_m``, ``discriminates`` (either
        difference larger than its spread).
    """
    by: dict = {}
    for g in groups:
        if g["controller"] == "fixed":
            by.setdefault((g["scene"], g["size"], g["mode"]), []).append(g)
    out = []
    for (scene, size, mode), gs in by.items():
        if len(gs) < 2:
            continue
        ranked = sorted(gs, key=_rank)
        best, worst = ranked[0], ranked[-1]
        td = best["tracked_all"]["mean"] - worst["tracked_all"]["mean"]
        ts = np.nanmax([best["tracked_all"]["spread"], worst["tracked_all"]["spread"]])
        ea, eb = best["ate_m"]["mean"], worst["ate_m"]["mean"]
        ed = abs(eb - ea) if math.isfinite(ea) and math.isfinite(eb) else float("nan")
        es = max((x for x in (best["ate_m"]["spread"], worst["ate_m"]["spread"])
                  if math.isfinite(x)), default=float("nan"))
        out.append({"scene": scene, "size": size, "mode": mode, "best": best["variant"],
                    "worst": worst["variant"], "tracked_diff": float(td),
                    "tracked_spread": float(ts), "ate_diff_m": float(ed),
                    "ate_spread_m": float(es),
                    "discriminates": bool(td > ts or (math.isfinite(ed) and ed > es))})
    return out


def paired_rows(groups, reference=("AE", "")) -> list[dict]:
    """Every group minus ``reference`` on the same scene and size, paired by seed.

    Returns
    -------
    list of dict
        ``scene``, ``size``, ``controller``, ``variant``, per metric ``{"diff",
        "half_width", "n", "spread", "differs"}``: ``spread`` the larger repeat spread of
        the two groups, ``differs`` when the interval excludes 0 and ``|diff| > spread``.
    """
    ref = {(g["scene"], g["size"], g["mode"]): g for g in groups
           if (g["controller"], g["variant"]) == tuple(reference)}
    out = []
    for g in groups:
        r = ref.get((g["scene"], g["size"], g["mode"]))
        if r is None or g is r:
            continue
        item = {"scene": g["scene"], "size": g["size"], "mode": g["mode"],
                "controller": g["controller"], "variant": g["variant"]}
        for m in SLAM_METRICS:
            a, b = g["per_seed"][m], r["per_seed"][m]
            common = sorted(set(a) & set(b))
            mean, half, n = interval([a[s] - b[s] for s in common])
            spread = float(np.nanmax([g[m]["spread"], r[m]["spread"], 0.0]))
            item[m] = {"diff": mean, "half_width": half, "n": n, "spread": spread,
                       "differs": bool(n >= 2 and math.isfinite(half) and abs(mean) > half
                                       and abs(mean) > spread)}
        out.append(item)
    return out


def _cell(stat, m) -> str:
    return seed_cell(stat, m, SLAM_METRICS)


def _spread(stat, m) -> str:
    _, scale, nd = SLAM_METRICS[m]
    s = stat["spread"] * scale
    return f"{s:.{nd}f}" if math.isfinite(s) else "-"


def _diff_cell(p, m) -> str:
    return seed_diff_cell(p, m, SLAM_METRICS)


def slam_tables(rows, *, reference=("AE", "")) -> list[str]:
    """Markdown lines: per-group means with repeat spreads (oracle row included), the
    fixed grid's discrimination, and the paired differences against ``reference``."""
    groups = slam_groups(rows)
    groups += oracle_groups(groups)
    groups.sort(key=lambda g: (g["scene"], g["size"], g["mode"]))
    heads = " | ".join(SLAM_METRICS[m][0] for m in SLAM_METRICS)
    lines = ["Mean over noise seeds (each seed: the mean of its identical ORB-SLAM3 repeats) "
             "± half-width of the Student-t 95 % interval over seeds. *Repeat spread*: the "
             "largest max - min between identical repeats of one seed (ORB-SLAM3 is not "
             "repeatable to the bit). *oracle*: the best fixed setting of the grid per scene "
             "(most frames tracked of all, then least ATE), chosen on these seeds (optimistic). "
             "*tracked %* counts from the first initialisation, *tracked % of all* over every "
             "frame.", "",
             "| scene | size | mode | controller | seeds x repeats | " + heads
             + " | spread tracked % | spread ATE cm | failed runs | s / run |",
             "|---|---|---|---|---:|" + "---:|" * (len(SLAM_METRICS) + 4)]
    for g in groups:
        reps = g["repeats"] // max(1, len(g["seeds"]))
        lines.append(f"| {g['scene']} | {g['size']} | {g['mode']} | {_name(g)} | "
                     f"{len(g['seeds'])} x {reps} | "
                     + " | ".join(_cell(g[m], m) for m in SLAM_METRICS)
                     + f" | {_spread(g['tracked_fraction'], 'tracked_fraction')} | "
                     f"{_spread(g['ate_m'], 'ate_m')} | {g['failed_repeats']} | "
                     f"{g['slam_seconds']:.1f} |")
    disc = discrimination(groups)
    if disc:
        lines += ["", "### Does the judge tell settings apart (best vs worst fixed setting)", "",
                  "| scene | size | mode | best | worst | tracked % of all diff | repeat spread | "
                  "ATE diff cm | repeat spread cm | discriminates |",
                  "|---|---|---|---|---|---:|---:|---:|---:|---|"]
        for d in disc:
            lines.append(f"| {d['scene']} | {d['size']} | {d['mode']} | {d['best']} | "
                         f"{d['worst']} | "
                         f"{100 * d['tracked_diff']:.1f} | {100 * d['tracked_spread']:.1f} | "
                         f"{100 * d['ate_diff_m']:.2f} | {100 * d['ate_spread_m']:.2f} | "
                         f"{'yes' if d['discriminates'] else 'no'} |")
    cmp = paired_rows(groups, reference)
    if cmp:
        lines += ["", f"### Paired differences against {_name(dict(controller=reference[0], variant=reference[1]))}",
                  "", "Per seed, controller minus reference (same scene, size and noise "
                  "seed); mean ± Student-t 95 % half-width. **Bold**: the interval excludes "
                  "0 and the difference is larger than the repeat spread of both rows; a "
                  "difference within the repeat spread is no difference.", "",
                  "| scene | size | mode | controller | seeds | " + heads + " |",
                  "|---|---|---|---|---:|" + "---:|" * len(SLAM_METRICS)]
        for c in cmp:
            lines.append(f"| {c['scene']} | {c['size']} | {c['mode']} | {_name(c)} | "
                         f"{c['tracked_fraction']['n']} | "
                         + " | ".join(_diff_cell(c[m], m) for m in SLAM_METRICS) + " |")
    return lines
