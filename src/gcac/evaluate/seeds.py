"""Mean and spread over noise seeds, and paired comparisons: :func:`summarise_seeds`.

A benchmark run per seed gives one number per (scene, controller) and metric. Over ``n``
seeds this module reports the mean and a **Student-t 95 % interval** of the mean,
``mean +- t_{0.975, n-1} s / sqrt(n)`` (``s`` the sample standard deviation over seeds).

Two controllers are compared **paired by seed**: the same seed is the same sensor noise on
the same scene, so the per-seed difference ``d_i = x_i(A) - x_i(B)`` removes what the
seed does to both; its mean and t-interval say whether A and B differ. A difference is
marked only when that interval excludes 0 (95 % per comparison; no correction for the
number of comparisons in a table, so among 100 comparisons of equal controllers about 5
would be marked by chance). With one seed there is no interval and nothing is marked; with
differences all equal the interval has zero width (the seeds agree exactly).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["METRICS", "interval", "paired", "summarise_seeds", "compare_to", "seed_tables"]

#: Metrics over seeds: summary key -> (label, scale for display, decimals).
METRICS = {
    "failures": ("failures", 1.0, 1),
    "mean_inliers": ("ORB inliers", 1.0, 0),
    "mean_track_length": ("KLT track length", 1.0, 1),
    "mean_saturated": ("saturated %", 100.0, 2),
    "photometric_step": ("photometric step (8-bit levels)", 255.0, 2),
}


def interval(values, *, confidence: float = 0.95) -> tuple[float, float, int]:
    """``(mean, half_width, n)`` of a Student-t interval of the mean of ``values``.

    Non-finite values are dropped; ``half_width`` is NaN for fewer than two values.
    """
    from scipy import stats
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return float("nan"), float("nan"), 0
    mean = float(np.mean(x))
    if n < 2:
        return mean, float("nan"), n
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * np.std(x, ddof=1) / math.sqrt(n))
    return mean, half, n


def paired(a: dict, b: dict, *, confidence: float = 0.95) -> dict:
    """Paired difference ``a - b`` over the seeds both hold.

    Parameters
    ----------
    a, b : dict of int -> float
        Value per seed.

    Returns
    -------
    dict
        ``diff`` (mean of ``a_i - b_i``), ``half_width``, ``n`` (common seeds) and
        ``differs`` (True when the interval excludes 0).
    """
    common = sorted(set(a) & set(b))
    d = [a[s] - b[s] for s in common]
    mean, half, n = interval(d, confidence=confidence)
    differs = bool(n >= 2 and math.isfinite(half) and abs(mean) > half)
    return {"diff": mean, "half_width": half, "n": n, "differs": differs}


def _key(row: dict) -> tuple:
    return (row["scene"], f"{row['width']}x{row['height']}", row["controller"],
            row.get("variant", ""))


def _per_seed(rows) -> dict:
    """``{(scene, size, controller, variant): {metric: {seed: value}}}``."""
    out: dict = {}
    for r in rows:
        cell = out.setdefault(_key(r), {m: {} for m in METRICS})
        for m in METRICS:
            cell[m][int(r["seed"])] = float(r[m])
    return out


def summarise_seeds(rows, *, confidence: float = 0.95) -> list[dict]:
    """Mean and t-interval over seeds per (scene, size, controller, option set).

    Parameters
    ----------
    rows : sequence of dict
        Run summaries (:meth:`ControllerRun.summary`): ``scene``, ``width``, ``height``,
        ``controller``, ``variant``, ``seed`` and the :data:`METRICS` keys.

    Returns
    -------
    list of dict
        ``scene``, ``size``, ``controller``, ``variant``, ``seeds`` and per metric
        ``{"mean", "half_width", "n"}``, in first-seen order.
    """
    out = []
    for (scene, size, ctl, variant), cell in _per_seed(rows).items():
        item = {"scene": scene, "size": size, "controller": ctl, "variant": variant,
                "seeds": sorted(cell["failures"])}
        for m, per in cell.items():
            mean, half, n = interval(list(per.values()), confidence=confidence)
            item[m] = {"mean": mean, "half_width": half, "n": n}
        out.append(item)
    return out


def compare_to(rows, reference, *, confidence: float = 0.95) -> list[dict]:
    """Paired comparison of every run group against ``reference`` on the same scene and size.

    Parameters
    ----------
    rows : sequence of dict
        Run summaries, as :func:`summarise_seeds`.
    reference : (controller, variant)
        The group compared against (e.g. ``("AE", "")``).

    Returns
    -------
    list of dict
        ``scene``, ``size``, ``controller``, ``variant`` and per metric the :func:`paired`
        result of (group - reference); the reference itself is left out.
    """
    cells = _per_seed(rows)
    out = []
    for (scene, size, ctl, variant), cell in cells.items():
        ref = cells.get((scene, size, *reference))
        if ref is None or (ctl, variant) == tuple(reference):
            continue
        item = {"scene": scene, "size": size, "controller": ctl, "variant": variant}
        for m in METRICS:
            item[m] = paired(cell[m], ref[m], confidence=confidence)
        out.append(item)
    return out


def _cell(stat: dict, m: str, metrics=None) -> str:
    """``mean ± half`` of ``stat`` for metric ``m`` of ``metrics`` (default :data:`METRICS`)."""
    _, scale, nd = (metrics or METRICS)[m]
    mean, half = stat["mean"] * scale, stat["half_width"] * scale
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.{nd}f}" + (f" ± {half:.{nd}f}" if math.isfinite(half) else "")


def _diff_cell(p: dict, m: str, metrics=None) -> str:
    """A :func:`paired` result as ``+d ± h``, bold when it ``differs``."""
    _, scale, nd = (metrics or METRICS)[m]
    if not math.isfinite(p["diff"]):
        return "-"
    text = f"{p['diff'] * scale:+.{nd}f}"
    if math.isfinite(p["half_width"]):
        text += f" ± {p['half_width'] * scale:.{nd}f}"
    return f"**{text}**" if p["differs"] else text


def _name(item: dict) -> str:
    return item["controller"] + (f" ({item['variant']})" if item["variant"] else "")


def seed_tables(rows, *, reference=("AE", ""), confidence: float = 0.95) -> list[str]:
    """Markdown lines: the mean +- interval table and the paired table against ``reference``."""
    summary = summarise_seeds(rows, confidence=confidence)
    pct = f"{100 * confidence:g} %"
    heads = " | ".join(METRICS[m][0] for m in METRICS)
    lines = ["| scene | size | controller | seeds | " + heads + " |",
             "|---|---|---|---:|" + "---:|" * len(METRICS)]
    for s in summary:
        lines.append(f"| {s['scene']} | {s['size']} | {_name(s)} | {len(s['seeds'])} | "
                     + " | ".join(_cell(s[m], m) for m in METRICS) + " |")
    lines = [f"Mean over noise seeds ± half-width of the Student-t {pct} interval of the "
             "mean (no interval with one seed: a bracketed data set is one real sequence, "
             "seeds do not apply). Failures: pairs per run; saturated: pixels >= 250/255; "
             "photometric step: median over frames of the absolute change of mean "
             "intensity from the previous frame (photometric stability; lower is "
             "steadier).", ""] + lines
    cmp = compare_to(rows, reference, confidence=confidence)
    if cmp:
        ref_name = _name({"controller": reference[0], "variant": reference[1]})
        lines += ["", f"### Paired differences against {ref_name}",
                  "", f"Per seed, controller minus reference on the same scene, size and "
                  f"noise seed; mean ± Student-t {pct} half-width of the difference. "
                  f"**Bold**: the interval excludes 0 (a difference the seeds support; "
                  f"{pct} per cell, no multiplicity correction).", "",
                  "| scene | size | controller | seeds | " + heads + " |",
                  "|---|---|---|---:|" + "---:|" * len(METRICS)]
        for c in cmp:
            lines.append(f"| {c['scene']} | {c['size']} | {_name(c)} | {c['failures']['n']} | "
                         + " | ".join(_diff_cell(c[m], m) for m in METRICS) + " |")
    return lines
