"""One control decision: Bayesian optimization of a function on the unit square (SPEC 3).

The loop (paper III-B, "incremental learning with a maximum variance acquisition"):

1. seed points enter the GP (their values given, or evaluated);
2. repeat: ``x* = argmax a(x)`` over the candidates, evaluate ``objective(x*)``, add it to
   the GP (one Cholesky row, no refactorisation);
3. stop when ``max sigma^2 / s_f^2 < var_tol`` or after ``n_max`` objective calls;
4. decide ``argmax mu(x)`` over the candidates.

Acquisitions ``a(x)`` are objects of :mod:`gcac.acquisition` (posterior in, scores out):
``"max_variance"`` (:class:`~gcac.acquisition.MaxVariance`, the paper's choice) and
``"gp_mi"`` (:class:`~gcac.acquisition.GPMI`, the authors' T-RO code).

Objective values that are NaN / inf, or calls that raise, are skipped (reported in
:attr:`OptimizeResult.skipped`, never added to the model) and their candidate is not
proposed again. Every call counts against ``n_max``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, NamedTuple

import numpy as np
from scipy import optimize as _sopt

from ._registry import validate_method
from .acquisition import ACQUISITION_METHODS, Acquisition
from .acquisition import get as get_acquisition
from .gp import GaussianProcess, HyperParams, default_hyperparams

__all__ = ["maximize", "OptimizeResult", "Skipped", "grid_candidates", "ACQUISITIONS", "CORNERS"]

#: Names of the registered acquisitions (:data:`gcac.acquisition.ACQUISITION_METHODS`).
ACQUISITIONS = tuple(ACQUISITION_METHODS)

#: The four corners of the unit square, an initial design to add to the seeds (4 of the
#: 15 evaluations; GT uses the first three). Why: docs/decisions/003-anchors.md.
CORNERS = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
_STOP = ("var_tol", "budget", "candidates_exhausted", "all_failed")


class Skipped(NamedTuple):
    """An evaluation left out of the model: ``point`` (u, v) and ``reason`` (text)."""

    point: tuple
    reason: str


@dataclass(frozen=True)
class OptimizeResult:
    """Outcome of :func:`maximize`.

    Attributes
    ----------
    x : tuple of 2 floats
        Decision ``(u, v)``: the arg-max of the posterior mean over the candidates (or
        the best seed when no evaluation succeeded).
    value : float
        Posterior mean at ``x`` (raw units); the best seed's value (or NaN) on fallback.
    n_evaluations : int
        Objective calls made (including the failed ones and evaluated seeds).
    points : ndarray of shape (k, 2)
        Points in the model, in insertion order (seeds first).
    values : ndarray of shape (k,)
        Their values (raw units).
    stop_reason : str
        ``"var_tol"``, ``"budget"``, ``"candidates_exhausted"`` or ``"all_failed"`` (every
        objective call failed: ``x`` is the best seed).
    skipped : tuple of Skipped
        Evaluations that returned NaN / inf or raised.
    max_var : float
        ``max sigma^2 / s_f^2`` over the candidates when the loop stopped.
    index : int or None
        Candidate index of ``x`` (None on fallback or continuous refinement).
    """

    x: tuple
    value: float
    n_evaluations: int
    points: np.ndarray
    values: np.ndarray
    stop_reason: str
    skipped: tuple = ()
    max_var: float = float("nan")
    index: int | None = None


@lru_cache(maxsize=32)
def _grid(n_u: int, n_v: int, box: tuple) -> np.ndarray:
    (u0, u1), (v0, v1) = box
    uu, vv = np.meshgrid(np.linspace(u0, u1, n_u), np.linspace(v0, v1, n_v))
    out = np.column_stack([uu.ravel(), vv.ravel()])
    out.setflags(write=False)
    return out


def grid_candidates(n_u: int = 39, n_v: int = 13, *, bounds=None) -> np.ndarray:
    """Regular candidate grid, the authors' 39 (exposure) x 13 (gain) by default.

    Returns
    -------
    ndarray of shape (n_u * n_v, 2)
        ``(u, v)`` with ``u`` varying fastest, so ``reshape(n_v, n_u)`` gives the authors'
        layout (rows gain, columns exposure). Read-only (cached).
    """
    if int(n_u) < 1 or int(n_v) < 1:
        raise ValueError(f"grid sizes must be >= 1, got {n_u} x {n_v}")
    return _grid(int(n_u), int(n_v), _check_bounds(bounds))


def _check_bounds(bounds) -> tuple:
    if bounds is None:
        return ((0.0, 1.0), (0.0, 1.0))
    try:
        (u0, u1), (v0, v1) = bounds
        u0, u1, v0, v1 = map(float, (u0, u1, v0, v1))
    except (TypeError, ValueError):
        raise ValueError("bounds must be ((u_min, u_max), (v_min, v_max)) in the unit square, "
                         f"got {bounds!r}") from None
    for lo, hi, axis in ((u0, u1, "u"), (v0, v1, "v")):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"bounds on {axis} must be finite, got ({lo}, {hi})")
        if not lo < hi:
            raise ValueError(f"bounds on {axis}: min must be < max, got {lo} >= {hi}")
        if lo < 0.0 or hi > 1.0:
            raise ValueError(f"bounds on {axis} must lie in [0, 1], got ({lo}, {hi})")
    return ((u0, u1), (v0, v1))


def _parse_seeds(seeds):
    """-> list of ((u, v), value or None)."""
    out = []
    for item in seeds or ():
        try:
            first = item[0]
            if np.ndim(first) == 1:            # ((u, v), value)
                pt, val = item
            else:                              # (u, v)
                pt, val = item, None
            u, v = map(float, pt)
        except (TypeError, ValueError, IndexError):
            raise ValueError("each seed must be (u, v) or ((u, v), value_or_None), got "
                             f"{item!r}") from None
        if not (math.isfinite(u) and math.isfinite(v)):
            raise ValueError(f"seed point must be finite, got ({u}, {v})")
        if val is not None:
            val = float(val)
        out.append(((u, v), val))
    return out


def _call(objective, u, v):
    """-> (value, None) or (None, reason)."""
    try:
        val = float(objective(u, v))
    except Exception as exc:  # noqa: BLE001 - any failure of the user's function is skipped
        return None, f"raised {type(exc).__name__}: {exc}"
    if math.isnan(val):
        return None, "nan"
    if math.isinf(val):
        return None, "inf"
    return val, None


def _refine(gp, x0, bounds, fn):
    """Continuous refinement of ``fn`` ("var" or "mean") from ``x0`` by L-BFGS-B."""
    def neg(x):
        mean, var, gmean, gvar = gp.predict(x, return_grad=True)
        if fn == "var":
            return -var[0], -gvar[0]
        return -mean[0], -gmean[0]
    res = _sopt.minimize(neg, np.asarray(x0, float), jac=True, method="L-BFGS-B",
                         bounds=bounds, options={"maxiter": 30})
    better = res.fun <= neg(np.asarray(x0, float))[0]
    return tuple(map(float, res.x)) if better else tuple(map(float, x0))


def maximize(objective: Callable[[float, float], float], *, seeds=(), hyper: HyperParams | None = None,
             candidates="grid", acquisition="max_variance", var_tol: float = 0.05,
             n_max: int = 15, gp_mi_alpha: float = math.log(2 / 1e-6), bounds=None,
             rng=None) -> OptimizeResult:
    """Maximize ``objective(u, v)`` over the unit square by GP Bayesian optimization.

    Parameters
    ----------
    objective : callable(u, v) -> float
        Function of unit-square coordinates. NaN / inf results and exceptions are skipped.
    seeds : sequence
        Points the model starts from, each ``(u, v)`` (evaluated through ``objective``) or
        ``((u, v), value)`` with a known value (e.g. the current frame's real
        evaluation; ``value=None`` means evaluate). Known values cost no call. May be empty.
    hyper : HyperParams, optional
        Fixed kernel parameters; ``None``: the shipped defaults
        (:func:`gcac.gp.default_hyperparams`; call :func:`gcac.gp.load_hyperparams` once and
        pass the result to use a user's fit).
    candidates : "grid", "continuous" or ndarray of shape (c, 2)
        Acquisition and decision set. ``"grid"``: 39 x 13 over ``bounds``;
        ``"continuous"``: that grid, then L-BFGS-B refinement of each arg-max.
    acquisition : {"max_variance", "gp_mi"} or Acquisition
        A name of :data:`gcac.acquisition.ACQUISITION_METHODS` or an acquisition object
        (:class:`~gcac.acquisition.MaxVariance`, :class:`~gcac.acquisition.GPMI`, ...;
        reset at the start of the decision).
    var_tol : float
        Stop when ``max sigma^2 < var_tol * s_f^2`` (>= 0).
    n_max : int
        Budget of objective calls (>= 1).
    gp_mi_alpha : float
        GP-MI exploration weight ``alpha`` (> 0) of ``acquisition="gp_mi"``; default
        ``log(2 / 1e-6)``.
    bounds : ((u_min, u_max), (v_min, v_max)), optional
        Sub-box of the unit square to search (default the whole square).
    rng : unused
        Accepted for interface stability (the loop is deterministic: ties go to the lowest
        candidate index).

    Returns
    -------
    OptimizeResult

    Raises
    ------
    ValueError
        Bad ``n_max``, ``var_tol``, ``gp_mi_alpha``, ``acquisition``, ``bounds``, seeds or
        candidates.

    Examples
    --------
    The maximum of a smooth bump at (0.3, 0.7), from one seed, in 15 evaluations:

    >>> result = maximize(lambda u, v: -(u - 0.3) ** 2 - (v - 0.7) ** 2,
    ...                   seeds=[(0.5, 0.5)], acquisition="gp_mi", n_max=15)
    >>> [round(c, 2) for c in result.x], result.n_evaluations <= 15
    ([0.32, 0.67], True)
    """
    acq, box, cand, continuous = _check_inputs(acquisition, gp_mi_alpha, var_tol, n_max,
                                               bounds, candidates)
    seed_list = _parse_seeds(seeds)
    hyper = default_hyperparams_cached() if hyper is None else hyper
    gp = GaussianProcess(hyper.length_scales, hyper.signal_var, hyper.noise_var,
                         candidates=cand, capacity=len(seed_list) + n_max)
    run = _Run(objective, n_max)
    best_seed = run.add_seeds(gp, seed_list)
    stop = run.loop(gp, acq, cand, var_tol * hyper.signal_var, box if continuous else None)
    max_var = gp.max_var / hyper.signal_var
    points, values = gp.X, gp.y
    if run.ok_calls == 0 and run.calls > 0:
        stop = "all_failed"
    skipped = tuple(run.skipped)
    if run.loop_ok == 0:                               # nothing learnt: keep the best seed
        if best_seed is not None:
            val, pt = best_seed
        else:
            val, pt = float("nan"), seed_list[0][0] if seed_list else (0.5, 0.5)
        return OptimizeResult(tuple(pt), float(val), run.calls, points, values, stop,
                              skipped, max_var, None)
    mean = gp.mean
    j = int(np.argmax(mean))
    x, value, index = (float(cand[j, 0]), float(cand[j, 1])), float(mean[j]), j
    if continuous:
        x = _refine(gp, x, box, "mean")
        value, index = float(gp.predict(x)[0][0]), None
    return OptimizeResult(x, value, run.calls, points, values, stop, skipped, max_var, index)


def _check_inputs(acquisition, gp_mi_alpha, var_tol, n_max, bounds, candidates):
    """-> (acquisition object, box, candidates array, continuous?) or ValueError."""
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)) or n_max < 1:
        raise ValueError(f"n_max (evaluation budget) must be an integer >= 1, got {n_max!r}")
    if not (isinstance(var_tol, (int, float)) and math.isfinite(var_tol) and var_tol >= 0):
        raise ValueError(f"var_tol must be a finite number >= 0, got {var_tol!r}")
    if not (math.isfinite(gp_mi_alpha) and gp_mi_alpha > 0):
        raise ValueError(f"gp_mi_alpha must be > 0, got {gp_mi_alpha!r}")
    if isinstance(acquisition, Acquisition):
        acq = acquisition
    else:
        key = validate_method(acquisition, ACQUISITION_METHODS, "acquisition")
        acq = get_acquisition(key, **({"alpha": gp_mi_alpha} if key == "gp_mi" else {}))
    acq.reset()
    box = _check_bounds(bounds)
    continuous = isinstance(candidates, str) and candidates == "continuous"
    if isinstance(candidates, str):
        if candidates not in ("grid", "continuous"):
            raise ValueError(f"candidates must be 'grid', 'continuous' or an (c, 2) array, "
                             f"got {candidates!r}")
        return acq, box, grid_candidates(bounds=box), continuous
    cand = np.asarray(candidates, dtype=float)
    accepted = _ACCEPTED[0]
    if accepted is not None and box == accepted[1] and cand.shape == accepted[2] \
            and cand.tobytes() == accepted[0]:
        return acq, box, cand, continuous          # a search space's grid, every decision
    if cand.ndim != 2 or cand.shape[1] != 2 or cand.shape[0] < 1 or not np.all(np.isfinite(cand)):
        raise ValueError(f"candidates must be a finite array of shape (c, 2), c >= 1, "
                         f"got shape {cand.shape}")
    (u0, u1), (v0, v1) = box
    if np.any((cand[:, 0] < u0) | (cand[:, 0] > u1) | (cand[:, 1] < v0) | (cand[:, 1] > v1)):
        raise ValueError(f"candidates must lie inside bounds {box}")
    _ACCEPTED[0] = (cand.tobytes(), box, cand.shape)
    return acq, box, cand, continuous


#: The bytes, box and shape of the last candidate set accepted: a controller passes its
#: space's grid to every decision, so the same numbers are checked once (a byte compare,
#: ~1 us against ~25 us; any change to the array is a new check).
_ACCEPTED: list = [None]


class _Run:
    """The objective calls of one decision: budget, failures, counters."""

    def __init__(self, objective, n_max: int):
        self.objective, self.n_max = objective, n_max
        self.skipped: list[Skipped] = []
        self.calls = 0          # objective calls, failed ones included
        self.ok_calls = 0       # successful calls (seeds included)
        self.loop_ok = 0        # successful acquisitions

    def call(self, pt):
        """-> value, or None (the failure recorded in :attr:`skipped`)."""
        self.calls += 1
        val, why = _call(self.objective, *pt)
        if why is not None:
            self.skipped.append(Skipped(pt, why))
            return None
        self.ok_calls += 1
        return val

    def add_seeds(self, gp, seed_list):
        """Seeds into the model (known values cost no call) -> best (value, point) or None."""
        best = None
        for pt, val in seed_list:
            if val is None:
                if self.calls >= self.n_max:
                    continue
                val = self.call(pt)
                if val is None:
                    continue
            elif not math.isfinite(val):
                self.skipped.append(Skipped(pt, "seed value nan" if math.isnan(val)
                                            else "seed value inf"))
                continue
            gp.add(pt, val)
            if best is None or val > best[0]:
                best = (val, pt)
        return best

    def loop(self, gp, acq, cand, var_floor: float, refine_box) -> str:
        """Acquire, evaluate, add until a stop rule fires -> the stop reason."""
        taken = np.zeros(cand.shape[0], dtype=bool)
        while True:
            if gp.max_var < var_floor:
                return "var_tol"
            if self.calls >= self.n_max:
                return "budget"
            i, best = acq.argmax(gp, taken)
            if not math.isfinite(best):
                return "candidates_exhausted"
            taken[i] = True
            pt = (float(cand[i, 0]), float(cand[i, 1]))
            if refine_box is not None:
                pt = _refine(gp, pt, refine_box, "var")
            acq.chosen(gp, i)
            val = self.call(pt)
            if val is None:
                continue
            self.loop_ok += 1
            gp.add(pt, val, index=None if refine_box is not None else i)


@lru_cache(maxsize=1)
def default_hyperparams_cached() -> HyperParams:
    """:func:`gcac.gp.default_hyperparams`, read once per process."""
    return default_hyperparams()
