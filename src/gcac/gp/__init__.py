"""Gaussian process of the optimizer (SPEC 3), split by job:

- :mod:`gcac.gp.model`: :class:`HyperParams`, :class:`GaussianProcess` (fixed
  hyper-parameters, one point at a time), :func:`se_kernel`;
- :mod:`gcac.gp.fit`: :func:`fit_hyperparams`, :func:`log_marginal_likelihood` (offline);
- :mod:`gcac.gp.grid`: :class:`MetricGrid`, :func:`load_metric_grid` (the authors' grids);
- :mod:`gcac.gp.files`: the hyper-parameter files (:func:`load_hyperparams`, ...).

Everything is importable from ``gcac.gp`` as before.
"""
from __future__ import annotations

from .files import (PARAMS_ENV, default_hyperparams, default_params_path, load_hyperparams,
                    save_hyperparams)
from .fit import fit_hyperparams, log_marginal_likelihood
from .grid import MetricGrid, load_metric_grid
from .model import GaussianProcess, HyperParams, se_kernel

__all__ = [
    "HyperParams",
    "GaussianProcess",
    "MetricGrid",
    "se_kernel",
    "fit_hyperparams",
    "log_marginal_likelihood",
    "load_metric_grid",
    "load_hyperparams",
    "save_hyperparams",
    "default_hyperparams",
    "default_params_path",
    "PARAMS_ENV",
]
