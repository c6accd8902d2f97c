"""Offline fit of the GP hyper-parameters: maximum log marginal likelihood on metric grids."""
from __future__ import annotations

import math

import numpy as np
from scipy import linalg, optimize

from .grid import MetricGrid
from .model import HyperParams

__all__ = ["fit_hyperparams", "log_marginal_likelihood"]


def _as_training_set(grid, log_exposure: bool):
    if isinstance(grid, MetricGrid):
        x, y = grid.points(log_exposure=log_exposure), grid.values.ravel()
    else:
        x, y = grid
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float).ravel()
    if x.ndim != 2 or x.shape[1] != 2 or x.shape[0] != y.shape[0] or y.shape[0] < 3:
        raise ValueError("a training set is a MetricGrid or (points (n, 2), values (n,)), n >= 3; "
                         f"got points {x.shape}, values {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("training points and values must be finite")
    std = y.std()
    if not std > 0:
        raise ValueError("a training set's values are all equal: nothing to fit")
    return x, (y - y.mean()) / std


def _nlml(theta, sets, want_grad=True):
    """Negative summed log marginal likelihood and its gradient in log parameters."""
    ls = np.exp(theta[:2])
    sf2, sn2 = np.exp(theta[2]), np.exp(theta[3])
    total, grad = 0.0, np.zeros(4)
    for x, z, sq in sets:
        kf = sf2 * np.exp(-0.5 * (sq[0] / ls[0] ** 2 + sq[1] / ls[1] ** 2))
        K = kf + sn2 * np.eye(len(z))
        try:
            c = linalg.cho_factor(K, lower=True, check_finite=False)
        except linalg.LinAlgError:
            return (1e25, np.zeros(4)) if want_grad else 1e25
        alpha = linalg.cho_solve(c, z, check_finite=False)
        total += 0.5 * z @ alpha + np.log(np.diag(c[0])).sum() + 0.5 * len(z) * math.log(2 * math.pi)
        if want_grad:
            W = linalg.cho_solve(c, np.eye(len(z)), check_finite=False) - np.outer(alpha, alpha)
            # d nlml / d theta = 0.5 tr(W dK)
            grad[0] += 0.5 * np.sum(W * kf * sq[0]) / ls[0] ** 2
            grad[1] += 0.5 * np.sum(W * kf * sq[1]) / ls[1] ** 2
            grad[2] += 0.5 * np.sum(W * kf)
            grad[3] += 0.5 * sn2 * np.trace(W)
    return (total, grad) if want_grad else total


def log_marginal_likelihood(hyper: HyperParams, grids) -> float:
    """Summed log marginal likelihood of z-scored training sets under ``hyper``."""
    sets = []
    for g in grids:
        x, z = _as_training_set(g, hyper.log_exposure)
        sets.append((x, z, [np.subtract.outer(x[:, d], x[:, d]) ** 2 for d in range(2)]))
    theta = np.log([*hyper.length_scales, hyper.signal_var, max(hyper.noise_var, 1e-300)])
    return -float(_nlml(theta, sets, want_grad=False))


def fit_hyperparams(grids, *, log_exposure: bool = False, n_restarts: int = 4,
                    length_scale_range=(0.01, 3.0), signal_var_range=(0.05, 20.0),
                    noise_var_range=(1e-6, 1.0), rng=None) -> HyperParams:
    """Fit SE-ARD hyper-parameters by maximum log marginal likelihood.

    Each training set is z-scored on its own (so sets of different scale share one
    ``s_f^2``); the objective is the sum of the sets' log marginal likelihoods (shared
    hyper-parameters, independent functions). L-BFGS-B in log parameters with the
    analytic gradient, from a fixed start and ``n_restarts`` random ones; the best wins.

    Why scipy and not scikit-learn: scikit-learn is not a core dependency, and its
    ``GaussianProcessRegressor`` fits one data set, not shared parameters over several.

    Parameters
    ----------
    grids : sequence of MetricGrid or (points (n, 2), values (n,))
    log_exposure : bool
        Fit in log-exposure coordinates (MetricGrid inputs only change).
    n_restarts : int
        Random restarts besides the fixed start (>= 0).
    length_scale_range, signal_var_range, noise_var_range : pair of float
        Search box of each parameter.
    rng : numpy Generator or int, optional

    Returns
    -------
    HyperParams
        With ``meta`` holding the log marginal likelihood and the set names.
    """
    grids = list(grids)
    if not grids:
        raise ValueError("fit_hyperparams needs at least one training grid")
    if int(n_restarts) < 0:
        raise ValueError(f"n_restarts must be >= 0, got {n_restarts}")
    sets, names = [], []
    for g in grids:
        x, z = _as_training_set(g, log_exposure)
        sets.append((x, z, [np.subtract.outer(x[:, d], x[:, d]) ** 2 for d in range(2)]))
        names.append(getattr(g, "name", "") or f"set{len(names)}")
    box = np.log([length_scale_range, length_scale_range, signal_var_range, noise_var_range])
    if not np.all(box[:, 0] < box[:, 1]):
        raise ValueError("each search range must be (low, high) with 0 < low < high")
    rng = np.random.default_rng(rng)
    starts = [np.log([0.1, 0.3, 1.0, 1e-2])]
    starts += [rng.uniform(box[:, 0], box[:, 1]) for _ in range(int(n_restarts))]
    best = None
    for start in starts:
        start = np.clip(start, box[:, 0], box[:, 1])
        res = optimize.minimize(_nlml, start, args=(sets,), jac=True, method="L-BFGS-B",
                                bounds=box)
        if best is None or res.fun < best.fun:
            best = res
    p = np.exp(best.x)
    return HyperParams((float(p[0]), float(p[1])), float(p[2]), float(p[3]),
                       log_exposure=bool(log_exposure),
                       meta={"log_marginal_likelihood": float(-best.fun), "training": names,
                             "n_points": [len(s[1]) for s in sets],
                             "standardisation": "per-set z-score"})
