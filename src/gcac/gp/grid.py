"""Metric grids: a full exposure x gain sweep of a metric, and the authors' CSV reader."""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import read_text

__all__ = ["MetricGrid", "load_metric_grid"]


@dataclass(frozen=True)
class MetricGrid:
    """A full exposure x gain sweep of a metric.

    Attributes
    ----------
    values : ndarray of shape (n_gain, n_exposure)
        Metric values; rows are gain, columns exposure (the authors' CSV layout).
    exposure_us : ndarray of shape (n_exposure,)
        Column settings (microseconds), increasing.
    gain_db : ndarray of shape (n_gain,)
        Row settings (dB), increasing.
    name : str
    """

    values: np.ndarray
    exposure_us: np.ndarray
    gain_db: np.ndarray
    name: str = ""

    def unit_axes(self, *, log_exposure: bool = False):
        """Grid coordinates in the unit square of the grid's own range: ``(u (n_exp,), v (n_gain,))``."""
        t = np.log(self.exposure_us) if log_exposure else self.exposure_us
        u = (t - t[0]) / (t[-1] - t[0])
        v = (self.gain_db - self.gain_db[0]) / (self.gain_db[-1] - self.gain_db[0])
        return u, v

    def interpolator(self):
        """The grid as a function of the unit square: ``f(u, v) -> float``, bilinear
        between grid points (evenly spaced axes, as the authors' grids are); what a
        benchmark of the optimizer maximizes."""
        values = self.values
        nv, nu = values.shape

        def f(u: float, v: float) -> float:
            x, y = u * (nu - 1), v * (nv - 1)
            i, j = min(int(x), nu - 2), min(int(y), nv - 2)
            a, b = x - i, y - j
            return float((1 - b) * ((1 - a) * values[j, i] + a * values[j, i + 1])
                         + b * ((1 - a) * values[j + 1, i] + a * values[j + 1, i + 1]))
        return f

    def points(self, *, log_exposure: bool = False) -> np.ndarray:
        """All grid points ``(u, v)``, shape (n_gain * n_exposure, 2), in ``values.ravel()`` order."""
        u, v = self.unit_axes(log_exposure=log_exposure)
        uu, vv = np.meshgrid(u, v)
        return np.column_stack([uu.ravel(), vv.ravel()])


def load_metric_grid(path, table=None, *, name: str | None = None) -> MetricGrid:
    """Read one of the authors' metric grids (CSV, rows = gain index, cols = exposure index).

    Parameters
    ----------
    path : str or Path
        CSV of shape (n_gain, n_exposure).
    table : str or Path, optional
        Index-to-settings table, one ``exposure_us,gain`` row per grid point, exposure
        major (``exp_gain_table.csv``). ``None``: that file beside ``path`` if present,
        else index units (exposure 1..n_exp, gain 1..n_gain; fine for a linear-exposure fit,
        which only uses the unit square).

    Raises
    ------
    ValueError
        If the grid is not a finite 2-D table with at least 2 x 2 values, or the table does
        not describe a grid of the same shape.
    """
    path = Path(path)
    text = read_text(path, what="metric grid")
    if not text.strip():
        raise ValueError(f"{path}: the metric grid file is empty")
    try:
        values = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: not a numeric CSV grid ({exc})") from None
    if values.ndim != 2 or min(values.shape) < 2:
        raise ValueError(f"{path}: a metric grid needs >= 2 x 2 values, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{path}: the grid has non-finite values")
    n_gain, n_exp = values.shape
    if table is None and (path.parent / "exp_gain_table.csv").exists():
        table = path.parent / "exp_gain_table.csv"
    if table is None:
        exposure = np.arange(1.0, n_exp + 1)
        gain = np.arange(1.0, n_gain + 1)
    else:
        tab = np.loadtxt(table, delimiter=",", ndmin=2)
        if tab.shape != (n_gain * n_exp, 2):
            raise ValueError(f"{table}: expected {n_gain * n_exp} rows of 'exposure_us,gain' for "
                             f"a {n_gain} x {n_exp} grid, got shape {tab.shape}")
        tab = tab.reshape(n_exp, n_gain, 2)
        exposure, gain = tab[:, 0, 0], tab[0, :, 1]
        if not (np.allclose(tab[:, :, 0], exposure[:, None])
                and np.allclose(tab[:, :, 1], gain[None, :])):
            raise ValueError(f"{table}: rows are not an exposure-major grid")
        if np.any(np.diff(exposure) <= 0) or np.any(np.diff(gain) <= 0) or exposure[0] <= 0:
            raise ValueError(f"{table}: exposure (> 0) and gain must increase")
    return MetricGrid(values, np.asarray(exposure, float), np.asarray(gain, float),
                      name if name is not None else path.stem)
