"""gcac.optimize: the BO loop on real metric grids, synthetic functions and bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from functools import lru_cache

from conftest import data_path
from gcac.gp import GaussianProcess, HyperParams, default_hyperparams, fit_hyperparams, load_metric_grid
from gcac.optimize import CORNERS, OptimizeResult, grid_candidates, maximize

C = grid_candidates()


@lru_cache(maxsize=None)
def grid_fraction(name, acquisition, design=()):
    """Fraction of the way from min to max reached, from every grid point as start
    (plus the points of ``design``, evaluated, within the same 15-evaluation budget)."""
    grid = load_metric_grid(data_path("metric_grids", f"{name}.csv"))
    objective = grid.interpolator()

    lo, hi = grid.values.min(), grid.values.max()
    fractions, evals = [], []
    for start in grid.points():
        extra = [(p, None) for p in design if np.abs(np.asarray(p) - start).sum() > 1e-9]
        r = maximize(objective, seeds=[(tuple(start), None)] + extra, acquisition=acquisition,
                     n_max=15)
        fractions.append((objective(*r.x) - lo) / (hi - lo))
        evals.append(r.n_evaluations)
    return np.array(fractions), np.array(evals)


@pytest.mark.parametrize("name", ["2pm_750", "6pm_344"])
def test_real_grids_gp_mi_reaches_near_the_maximum(name):
    frac, evals = grid_fraction(name, "gp_mi")
    assert evals.max() <= 15                      # the start point is one of the 15
    assert np.median(frac) >= 0.95
    assert np.percentile(frac, 10) >= 0.90


def test_real_grid_2pm_meets_98_percent():
    frac, _ = grid_fraction("2pm_750", "gp_mi")
    assert np.median(frac) >= 0.98


@pytest.mark.xfail(strict=True, reason="6pm_344 from the start alone: only one grid point (of "
                   "507) is >= 98 % of the way to the maximum; GP-MI's median is ~0.966")
def test_real_grid_6pm_from_the_start_alone_meets_98_percent():
    frac, _ = grid_fraction("6pm_344", "gp_mi")
    assert np.median(frac) >= 0.98


@pytest.mark.parametrize("name", ["2pm_750", "6pm_344"])
def test_real_grids_with_the_corner_design_meet_98_percent(name):
    """The start plus the four corners (gcac.optimize.CORNERS), 15 evaluations in all."""
    frac, evals = grid_fraction(name, "gp_mi", CORNERS)
    assert evals.max() <= 15
    assert np.median(frac) >= 0.98
    assert np.percentile(frac, 10) >= 0.95


def test_real_grids_max_variance_is_a_reasonable_baseline():
    frac, _ = grid_fraction("2pm_750", "max_variance")
    assert np.median(frac) >= 0.9


# -- synthetic functions with known maxima -------------------------------------------------
FUNCS = {
    "corner00": lambda u, v: np.exp(-0.5 * ((u / 0.2) ** 2 + (v / 0.4) ** 2)),
    "corner11": lambda u, v: np.exp(-0.5 * (((u - 1) / 0.2) ** 2 + ((v - 1) / 0.4) ** 2)),
    "interior": lambda u, v: np.exp(-0.5 * (((u - 0.35) / 0.15) ** 2 + ((v - 0.6) / 0.3) ** 2)),
    "ridge": lambda u, v: np.exp(-0.5 * ((u + 0.4 * v - 0.5) / 0.12) ** 2) * (1 + 0.3 * v),
}


@lru_cache(maxsize=None)
def synthetic_hyper(name):
    """Hyper-parameters fitted to a (slightly noisy) sweep of the function, as tune-gp would."""
    sweep = C[::3]
    vals = FUNCS[name](sweep[:, 0], sweep[:, 1])
    noisy = vals + 0.01 * np.random.default_rng(5).standard_normal(len(vals))
    return fit_hyperparams([(sweep, noisy)], n_restarts=0)


@pytest.mark.parametrize("noise", [0.0, 0.02])
@pytest.mark.parametrize("name", sorted(FUNCS))
def test_synthetic_functions(name, noise):
    f = FUNCS[name]
    vals = f(C[:, 0], C[:, 1])
    rng = np.random.default_rng(7)
    hyper = synthetic_hyper(name)
    lo, hi = vals.min(), vals.max()
    frac = []
    for start in C[::9]:
        r = maximize(lambda u, v: float(f(u, v) + noise * rng.standard_normal()),
                     seeds=[(tuple(start), None)], hyper=hyper, acquisition="gp_mi")
        frac.append((f(*r.x) - lo) / (hi - lo))
    assert np.median(frac) >= 0.95
    assert np.percentile(frac, 10) >= (0.6 if name == "ridge" else 0.9)


def test_continuous_candidates_find_an_off_grid_maximum():
    hyper = HyperParams((0.3, 0.3), 1.0, 1e-4)
    best = (0.4123, 0.5377)                       # not on the 39 x 13 grid

    def f(u, v):
        return -((u - best[0]) ** 2 + (v - best[1]) ** 2)

    r = maximize(f, seeds=[((0.1, 0.1), None)], hyper=hyper, candidates="continuous",
                 acquisition="gp_mi", n_max=15)
    assert r.index is None
    nearest_grid = min(math.dist(c, best) for c in C)
    assert math.dist(r.x, best) < 0.75 * nearest_grid
    assert 0 <= r.x[0] <= 1 and 0 <= r.x[1] <= 1


# -- the loop's mechanics --------------------------------------------------------------------
def test_max_variance_points_match_a_hand_made_model():
    hyper = HyperParams((0.25, 0.5), 1.0, 1e-3)
    r = maximize(lambda u, v: u - v, seeds=[((0.5, 0.5), 0.0)], hyper=hyper, n_max=5, var_tol=0)
    gp = GaussianProcess(hyper.length_scales, 1.0, 1e-3, candidates=C)
    gp.add((0.5, 0.5), 0.0)
    for pt in r.points[1:]:
        i = int(np.argmax(gp.var))
        np.testing.assert_allclose(pt, C[i])
        gp.add(C[i], C[i, 0] - C[i, 1])
    j = int(np.argmax(gp.mean))
    assert r.x == tuple(C[j]) and r.value == pytest.approx(gp.mean[j])
    assert r.n_evaluations == 5 and r.stop_reason == "budget" and len(r.points) == 6


def test_gp_mi_acquisition_matches_formula():
    hyper = HyperParams((0.2, 0.4), 1.0, 1e-3)
    alpha = 2.0
    f = lambda u, v: math.sin(3 * u) + v      # noqa: E731
    r = maximize(f, seeds=[((0.2, 0.8), None)], hyper=hyper, acquisition="gp_mi",
                 gp_mi_alpha=alpha, n_max=6, var_tol=0)
    gp = GaussianProcess(hyper.length_scales, 1.0, 1e-3, candidates=C)
    gp.add((0.2, 0.8), f(0.2, 0.8))
    gamma, taken = 0.0, np.zeros(len(C), bool)
    for pt in r.points[1:]:
        score = gp.mean_std + math.sqrt(alpha) * (np.sqrt(gp.var + gamma) - math.sqrt(gamma))
        score[taken] = -np.inf
        i = int(np.argmax(score))
        np.testing.assert_allclose(pt, C[i])
        taken[i] = True
        gamma += gp.var[i]
        gp.add(C[i], f(*C[i]))


def test_var_tol_stops_early_on_a_smooth_model():
    hyper = HyperParams((2.0, 2.0), 1.0, 1e-4)
    r = maximize(lambda u, v: u + v, seeds=[((0.5, 0.5), 1.0)], hyper=hyper, n_max=15)
    assert r.stop_reason == "var_tol" and r.n_evaluations < 15 and r.max_var < 0.05
    assert r.x == (1.0, 1.0)


def test_known_seed_value_costs_no_call_and_plain_seed_does():
    calls = []

    def f(u, v):
        calls.append((u, v))
        return u

    maximize(f, seeds=[((0.3, 0.3), 0.3)], n_max=3, var_tol=0)
    assert len(calls) == 3 and (0.3, 0.3) not in calls
    calls.clear()
    r = maximize(f, seeds=[(0.3, 0.3)], n_max=3, var_tol=0)
    assert calls[0] == (0.3, 0.3) and r.n_evaluations == 3


# -- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_skipped_and_reported(bad):
    def f(u, v):
        return bad if u > 0.5 else -((u - 0.3) ** 2) - (v - 0.5) ** 2

    r = maximize(f, seeds=[((0.3, 0.5), 0.0)], n_max=15, var_tol=0)
    assert r.skipped and all(s.reason in ("nan", "inf") for s in r.skipped)
    assert np.all(np.isfinite(r.values)) and np.all(r.points[:, 0] <= 0.5)
    assert math.isfinite(r.value) and r.n_evaluations == 15
    assert len(r.points) + len(r.skipped) == 16
    skipped_pts = {s.point for s in r.skipped}
    assert len(skipped_pts) == len(r.skipped)        # a failed candidate is not retried


def test_raising_objective_is_skipped_and_the_loop_goes_on():
    n = [0]

    def f(u, v):
        n[0] += 1
        if n[0] % 2:
            raise RuntimeError("camera hiccup")
        return u

    r = maximize(f, seeds=[((0.0, 0.0), 0.0)], n_max=10, var_tol=0)
    assert r.n_evaluations == 10 and len(r.skipped) == 5
    assert r.skipped[0].reason == "raised RuntimeError: camera hiccup"
    assert r.stop_reason == "budget"


def test_every_evaluation_failing_falls_back_to_best_seed():
    def f(u, v):
        raise OSError("gone")

    r = maximize(f, seeds=[((0.2, 0.3), 1.0), ((0.7, 0.8), 2.0)], n_max=4)
    assert r.stop_reason == "all_failed" and r.x == (0.7, 0.8) and r.value == 2.0
    assert r.n_evaluations == 4 and len(r.skipped) == 4
    r = maximize(lambda u, v: float("nan"), seeds=[(0.2, 0.3)], n_max=2)
    assert r.stop_reason == "all_failed" and r.x == (0.2, 0.3) and math.isnan(r.value)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_max=0), "n_max"), (dict(n_max=2.5), "n_max"), (dict(n_max=True), "n_max"),
    (dict(var_tol=-1), "var_tol"), (dict(var_tol=float("nan")), "var_tol"),
    (dict(acquisition="ei"), "acquisition"), (dict(gp_mi_alpha=0), "gp_mi_alpha"),
    (dict(bounds=((0.5, 0.5), (0, 1))), "min must be < max"),
    (dict(bounds=((0.6, 0.2), (0, 1))), "min must be < max"),
    (dict(bounds=((0, 1), (0, 2))), r"\[0, 1\]"), (dict(bounds=((0, np.nan), (0, 1))), "finite"),
    (dict(bounds=(0, 1)), "bounds"), (dict(candidates="random"), "candidates"),
    (dict(candidates=np.zeros((0, 2))), "candidates"), (dict(candidates=np.ones(5)), "candidates"),
    (dict(candidates=np.array([[0.1, np.nan]])), "candidates"),
    (dict(candidates=np.array([[0.1, 0.9]]), bounds=((0, 1), (0, 0.5))), "inside bounds"),
    (dict(seeds=[(0.1, np.inf)]), "seed"), (dict(seeds=["ab"]), "seed"),
])
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        maximize(lambda u, v: 0.0, **kwargs)


def test_non_finite_seed_value_is_skipped():
    r = maximize(lambda u, v: u, seeds=[((0.1, 0.1), float("nan"))], n_max=3)
    assert r.skipped[0].reason == "seed value nan" and r.n_evaluations == 3


def test_bounds_restrict_the_search_and_decision():
    r = maximize(lambda u, v: u + v, seeds=[((0.2, 0.2), None)], bounds=((0.1, 0.4), (0.0, 0.5)),
                 hyper=HyperParams((0.3, 0.3), 1.0, 1e-3), n_max=8)
    assert 0.1 <= r.x[0] <= 0.4 and 0.0 <= r.x[1] <= 0.5
    assert r.x == pytest.approx((0.4, 0.5))


def test_result_type_and_default_hyper():
    r = maximize(lambda u, v: -abs(u - 0.5), n_max=3)
    assert isinstance(r, OptimizeResult) and r.n_evaluations == 3
    assert default_hyperparams().length_scales[0] < default_hyperparams().length_scales[1]


def test_candidates_are_checked_again_when_they_change():
    """A controller's grid is checked on its first decision, not every one; the same
    array edited in place (a writeable one, or a read-only view of a writeable base), a
    new array, or the same one against another box, is checked again."""
    from gcac import optimize as opt
    grid = opt.grid_candidates(5, 3)
    opt.maximize(lambda u, v: u - v, candidates=grid, n_max=3)
    assert opt._ACCEPTED[0][0] == grid.tobytes()
    with pytest.raises(ValueError, match="inside bounds"):
        opt.maximize(lambda u, v: u - v, candidates=grid, n_max=3,
                     bounds=((0.0, 0.5), (0.0, 1.0)))
    base = np.array(grid)
    view = base.view()
    view.setflags(write=False)
    calls = []
    opt.maximize(lambda u, v: calls.append((u, v)) or u - v, candidates=view, n_max=3)
    base[2] = (7.0, -3.0)
    with pytest.raises(ValueError, match="inside bounds"):
        opt.maximize(lambda u, v: calls.append((u, v)) or u - v, candidates=view, n_max=3)
    writable = np.array(grid)
    opt.maximize(lambda u, v: u - v, candidates=writable, n_max=3)
    writable[1, 0] = 1.5
    with pytest.raises(ValueError, match="inside bounds"):
        opt.maximize(lambda u, v: u - v, candidates=writable, n_max=3)
    assert all(0.0 <= u <= 1.0 and 0.0 <= v <= 1.0 for u, v in calls)
