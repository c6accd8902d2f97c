"""gcac.evaluate.seeds: t-intervals over seeds and paired comparisons."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gcac.evaluate.seeds import compare_to, interval, paired, seed_tables, summarise_seeds

T_975_DF2 = 4.302652729911275       # Student-t 97.5 % quantile, 2 degrees of freedom (tables)


def test_interval_is_the_student_t_interval():
    mean, half, n = interval([1.0, 2.0, 3.0])
    assert (mean, n) == (2.0, 3)
    assert half == pytest.approx(T_975_DF2 * 1.0 / math.sqrt(3))
    assert interval([5.0, float("nan")])[2] == 1            # non-finite dropped
    assert math.isnan(interval([5.0])[1])                    # no interval from one value
    assert interval([])[2] == 0


def test_paired_sees_what_the_seeds_share():
    # seeds move both controllers a lot; B is always 1 above A: only pairing shows it
    a = {0: 10.0, 1: 30.0, 2: 50.0, 3: 20.0, 4: 40.0}
    b = {s: v + 1.0 + 0.1 * (s % 2) for s, v in a.items()}
    p = paired(b, a)
    assert p["differs"] and p["n"] == 5 and p["diff"] == pytest.approx(1.04)
    ma, ha, _ = interval(list(a.values()))
    mb, hb, _ = interval(list(b.values()))
    assert abs(mb - ma) < ha + hb                            # unpaired intervals overlap


def test_paired_does_not_mark_noise_or_one_seed():
    rng = np.random.default_rng(0)
    a = {s: float(v) for s, v in enumerate(rng.normal(0, 1, 5))}
    b = {s: float(v) for s, v in enumerate(rng.normal(0, 1, 5))}
    assert not paired(a, b)["differs"]
    assert not paired({0: 1.0}, {0: 0.0})["differs"]         # 1 vs 0 on one seed: noise
    assert paired({0: 1.0, 7: 2.0}, {7: 0.0, 9: 0.0})["n"] == 1   # only common seeds


def _row(scene, ctl, seed, failures, variant=""):
    return {"scene": scene, "controller": ctl, "variant": variant, "seed": seed,
            "width": 64, "height": 48, "failures": failures, "mean_inliers": 100.0 + seed,
            "mean_track_length": 10.0, "mean_saturated": 0.01, "photometric_step": 0.002}


def test_summaries_and_comparisons_by_scene():
    rows = ([_row("a", "AE", s, 5 + s) for s in range(3)]
            + [_row("a", "GT", s, 2 + s) for s in range(3)]
            + [_row("b", "GT", s, 1) for s in range(3)])         # no AE on b
    summ = summarise_seeds(rows)
    assert [(x["scene"], x["controller"]) for x in summ] == [("a", "AE"), ("a", "GT"), ("b", "GT")]
    assert summ[0]["failures"]["mean"] == 6.0 and summ[0]["seeds"] == [0, 1, 2]
    cmp = compare_to(rows, ("AE", ""))
    assert [(c["scene"], c["controller"]) for c in cmp] == [("a", "GT")]
    assert cmp[0]["failures"]["diff"] == -3.0 and cmp[0]["failures"]["differs"]
    assert not cmp[0]["mean_inliers"]["differs"]
    md = "\n".join(seed_tables(rows))
    assert "| a | 64x48 | GT | 3 | 3.0 ± 2.5 |" in md          # 2, 3, 4: t(2) * 1 / sqrt(3)
    assert "**-3.0 ± 0.0**" in md and "Paired differences against AE" in md
