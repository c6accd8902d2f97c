"""bench/oracle.py's bound: the grid spans the bench's box, the oracle takes the best
setting per pair and counts a failure only where every setting fails."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
oracle = pytest.importorskip("oracle")


def test_grid_spans_the_box_in_half_stops():
    g = oracle.grid((1000.0, 20000.0, 0.0, 12.0))
    amounts = sorted({round(e * 10 ** (db / 20.0), 1) for e, db in g})
    assert amounts[0] == pytest.approx(1000.0)
    assert amounts[-1] == pytest.approx(20000.0 * 10 ** 0.6, rel=1e-6)
    steps = np.diff(np.log2(amounts))
    assert np.all(steps <= 0.5 + 1e-4) and np.all(steps > 0)
    for e, db in g:
        assert 1000.0 - 1e-9 <= e <= 20000.0 + 1e-9 and -1e-9 <= db <= 12.0 + 1e-9
    # every amount but the least (1 ms: one way to spend it) and the box's top (20 ms at
    # 12 dB) is spent twice: exposure first, and gain first at the shortest exposure
    by_amount = {}
    for e, db in g:
        by_amount.setdefault(round(e * 10 ** (db / 20.0), 1), []).append((e, db))
    for amount, ways in by_amount.items():
        if amount in (amounts[0], amounts[-1]):
            assert len(ways) == 1
            continue
        assert len(ways) == 2, (amount, ways)
        (e1, g1), (e2, g2) = sorted(ways, key=lambda w: -w[0])
        assert e1 == pytest.approx(min(amount, 20000.0), rel=1e-4)
        assert e2 == pytest.approx(max(1000.0, amount / 10 ** 0.6), rel=1e-4)


def _run(label, inliers, failed, amount):
    n = len(inliers)
    return {"label": label, "inliers": inliers, "failed": failed,
            "saturated": [0.1 * (i + 1) for i in range(n + 1)],
            "mean": [0.5] * (n + 1), "amount_us": [amount] * (n + 1)}


def test_oracle_is_the_per_pair_best_and_fails_only_where_all_fail():
    runs = [_run("fixed a", [10, 50, 20], [True, False, True], 1000.0),
            _run("fixed b", [40, 5, 25], [False, True, True], 4000.0),
            _run("AE", [100, 100, 100], [False, False, False], 2000.0)]
    o = oracle.oracle(runs)
    assert list(o["inliers"]) == [40, 50, 25]                   # AE is not a grid setting
    assert o["failures"] == 1                                    # only pair 2 fails at both
    assert list(o["amount_us"]) == [4000.0, 1000.0, 4000.0]
    assert o["constant"] == pytest.approx(max(80 / 3, 70 / 3))
    assert o["constant_label"] == "fixed a"


def test_held_out_pick_scores_one_seeds_choice_on_the_other():
    a = [_run("fixed a", [10, 50, 20], [False, False, False], 1000.0),
         _run("fixed b", [40, 5, 25], [False, False, False], 4000.0)]
    b = [_run("fixed a", [11, 60, 9], [True, False, True], 1000.0),
         _run("fixed b", [30, 70, 35], [False, False, False], 4000.0)]
    inliers, failures = oracle.held_out_pick(a, b)
    assert inliers == pytest.approx((30 + 60 + 35) / 3)     # a picks b, a, b
    assert failures == 0
    inliers, failures = oracle.held_out_pick(b, a)           # b picks b, b, b
    assert inliers == pytest.approx((40 + 5 + 25) / 3) and failures == 0
