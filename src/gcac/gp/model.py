"""Gaussian process with fixed hyper-parameters, updated one point at a time (SPEC 3).

Model: a zero-mean GP on the *standardised* metric ``z = (y - m) / s`` over the unit
square, squared-exponential kernel with one length scale per axis (ARD)::

    k(x, x') = s_f^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2) + s_n^2 delta(x, x')

Hyper-parameters ``(l_u, l_v, s_f^2, s_n^2)`` are fixed online; they are fitted offline
by :func:`fit_hyperparams` (maximum log marginal likelihood) on full metric grids.

Online standardisation. Training grids are z-scored one by one, so the fitted ``s_f^2``
is in units of a grid's own spread. Online the offset ``m`` is the running mean of the
observed values and the scale ``s`` their running standard deviation (or fixed numbers
given by the caller, ``y_offset`` / ``y_scale``). Because the posterior mean is linear in
the observations, the model keeps ``L^-1 y`` and ``L^-1 1`` separately, so ``m`` and ``s``
may change at every point without any re-solve. The arg-max of the posterior mean and the
posterior variance do not depend on ``s`` at all; only GP-MI (which adds mean and
standard deviation) does.

Incremental algebra (``K + s_n^2 I = L L^T``, ``n`` points, ``c`` candidates):

- adding a point appends one row to ``L`` (and to ``L^-1``): O(n^2);
- ``V = L^-1 K(X, C)`` gains one row: O(n c); the posterior variance over the candidates
  is downdated by that row squared, the mean is updated by that row times one number;
- a new point that is itself a candidate takes ``L^-1 k(X, x)`` from ``V``'s column, so no
  triangular solve at all.

A pivot ``d^2 = k(x, x) + s_n^2 - |L^-1 k(X, x)|^2`` that is not above
``min_pivot * s_f^2`` (a duplicate point with no noise, round-off) is raised to that floor:
the point is treated as slightly noisier (jitter), counted in :attr:`n_jitter`.
"""
from __future__ import annotations

import math
import threading
from dataclasses import asdict, dataclass, field

import numpy as np

from .._accel import kernels

__all__ = ["HyperParams", "GaussianProcess", "se_kernel"]

#: Stand-ins for the candidate arrays of a model without candidates (numba's add_point).
_NO_CANDIDATES = (np.zeros((1, 1)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.zeros(1),
                  np.zeros(1))
_NO_K = (np.zeros((1, 1)), np.zeros(1, np.uint8))
#: Largest candidate set whose kernel rows are kept (1024^2 float64: 8 MiB).
K_MAX_CANDIDATES = 1024
_CANDIDATE_SETS_MAX = 8
_LOCAL = threading.local()


def _candidate_set(cand: np.ndarray, length_scales: np.ndarray, signal_var: float, fast):
    """``(C / l, kc0, K)`` of a candidate set, kept for the next models on it (the calling
    thread's last few sets; a decision builds a model on the same grid every time):
    ``k(C, x) = exp(C.x + kc0 - |x|^2 / 2)``, one mat-vec per point (``kc0 = log s_f^2 -
    |C|^2 / 2``), and, with numba and at most :data:`K_MAX_CANDIDATES` candidates,
    ``K = (rows (c, c) float64, known (c,) uint8)``: the kernel rows of the candidates
    added so far on this set (:func:`gcac.gp._kernels.add_point` fills a row the first time
    a candidate is added and reads it afterwards; a set used once costs what it did), else
    None. Per thread, so no two threads share the arrays."""
    sets = getattr(_LOCAL, "sets", None)
    if sets is None:
        sets = _LOCAL.sets = {}
    key = (cand.shape, cand.tobytes(), length_scales.tobytes(), float(signal_var),
           fast is not None)
    hit = sets.pop(key, None)
    if hit is None:
        if not np.all(np.isfinite(cand)):
            raise ValueError("candidates must be finite")
        cs = cand / length_scales
        kc0 = math.log(signal_var) - 0.5 * (cs * cs).sum(axis=1)
        k = None
        if fast is not None and cs.shape[0] <= K_MAX_CANDIDATES:
            k = (np.empty((cs.shape[0], cs.shape[0])), np.zeros(cs.shape[0], np.uint8))
        if len(sets) >= _CANDIDATE_SETS_MAX:
            sets.pop(next(iter(sets)))                 # the least recently used
        hit = (cs, kc0, k)
    sets[key] = hit                                    # most recently used last
    return hit


def _check_positive(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


@dataclass(frozen=True)
class HyperParams:
    """Fixed GP hyper-parameters over the unit square.

    Attributes
    ----------
    length_scales : tuple of 2 floats
        ``(l_u, l_v)``: exposure and gain length scales, unit-square units (> 0).
    signal_var : float
        ``s_f^2``, prior variance of the standardised metric (> 0).
    noise_var : float
        ``s_n^2``, observation noise variance, standardised units (>= 0).
    log_exposure : bool
        True if ``u`` is log exposure (the mapping the length scales were fitted in).
    meta : dict
        Provenance (training files, log marginal likelihood, ...); not used by the model.
    """

    length_scales: tuple = (0.1, 0.3)
    signal_var: float = 1.0
    noise_var: float = 1e-3
    log_exposure: bool = False
    meta: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        ls = tuple(self.length_scales)
        if len(ls) != 2:
            raise ValueError(f"length_scales must be 2 numbers (l_u, l_v), got {ls!r}")
        object.__setattr__(self, "length_scales",
                           tuple(_check_positive("length_scales", v) for v in ls))
        object.__setattr__(self, "signal_var", _check_positive("signal_var", self.signal_var))
        noise = float(self.noise_var)
        if not (math.isfinite(noise) and noise >= 0):
            raise ValueError(f"noise_var must be a finite number >= 0, got {self.noise_var!r}")
        object.__setattr__(self, "noise_var", noise)

    def to_dict(self) -> dict:
        """JSON-ready dict (the format of ``gp_defaults.json``)."""
        out = asdict(self)
        out["length_scales"] = list(self.length_scales)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "HyperParams":
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        if not isinstance(data, dict):
            raise ValueError(f"GP hyper-parameters must be a JSON object, got {type(data).__name__}")
        known = {"length_scales", "signal_var", "noise_var", "log_exposure", "meta"}
        extra = set(data) - known
        if extra:
            raise ValueError(f"unknown GP hyper-parameter keys {sorted(extra)}; accepted: "
                             f"{sorted(known)}")
        missing = {"length_scales", "signal_var", "noise_var"} - set(data)
        if missing:
            raise ValueError(f"GP hyper-parameters miss {sorted(missing)}")
        return cls(**data)


def se_kernel(a: np.ndarray, b: np.ndarray, length_scales, signal_var: float) -> np.ndarray:
    """Squared-exponential ARD kernel matrix (no noise term).

    Parameters
    ----------
    a : ndarray of shape (n, 2)
    b : ndarray of shape (m, 2)
    length_scales : pair of float
    signal_var : float

    Returns
    -------
    ndarray of shape (n, m)
    """
    ls = np.asarray(length_scales, dtype=float)
    a = np.asarray(a, dtype=float) / ls
    b = np.asarray(b, dtype=float) / ls
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    return signal_var * np.exp(-0.5 * d2)


class GaussianProcess:
    """Fixed-hyper-parameter GP on the unit square with O(n^2) point insertion.

    Parameters
    ----------
    length_scales : pair of float
        ``(l_u, l_v)``, unit-square units.
    signal_var : float
        ``s_f^2`` (standardised units).
    noise_var : float
        ``s_n^2`` (standardised units).
    candidates : ndarray of shape (c, 2), optional
        Fixed candidate set whose posterior mean / variance are kept up to date
        incrementally (:attr:`mean`, :attr:`var`). ``None``: only :meth:`predict`.
    capacity : int
        Initial room for points; grows by doubling.
    y_offset, y_scale : float, optional
        Fixed standardisation ``z = (y - y_offset) / y_scale``. ``None``: running mean /
        running standard deviation of the observed values (1 until two differ).
    min_pivot : float
        Jitter floor of a Cholesky pivot, relative to ``signal_var``.

    Examples
    --------
    Two observations; the posterior over three candidates (the third is far from both:
    the prior mean, the running mean of the values, and the prior variance):

    >>> gp = GaussianProcess((0.1, 0.3), 1.0, 1e-3,
    ...                      candidates=[[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]])
    >>> gp.add((0.5, 0.5), 2.0)
    >>> gp.add((0.0, 0.0), 1.0)
    >>> gp.mean.round(3).tolist(), gp.var.round(3).tolist()
    ([1.0, 2.0, 1.5], [0.001, 0.001, 1.0])
    """

    def __init__(self, length_scales, signal_var, noise_var, *, candidates=None,
                 capacity: int = 16, y_offset=None, y_scale=None, min_pivot: float = 1e-6):
        hp = HyperParams(length_scales, signal_var, noise_var)
        self.length_scales = np.asarray(hp.length_scales)
        self._ls = tuple(map(float, self.length_scales))
        self.signal_var = hp.signal_var
        self.noise_var = hp.noise_var
        self._min_pivot = float(min_pivot) * hp.signal_var
        self.y_offset = None if y_offset is None else float(y_offset)
        self.y_scale = None if y_scale is None else _check_positive("y_scale", y_scale)
        self.n_jitter = 0
        self.n = 0
        cap = max(int(capacity), 1)
        self._Xs = np.empty((cap, 2))        # points divided by the length scales
        self._y = np.empty(cap)
        self._L = np.zeros((cap, cap))
        self._Linv = np.zeros((cap, cap))
        self._w = np.empty(cap)              # L^-1 y
        self._w1 = np.empty(cap)             # L^-1 1
        self._fast = kernels("gcac.gp._kernels")   # looked up once per model
        if candidates is None:
            self._Cs = self._K = None
        else:
            cand = np.asarray(candidates, dtype=float)
            if cand.ndim != 2 or cand.shape[1] != 2 or cand.shape[0] < 1:
                raise ValueError(f"candidates must have shape (c, 2) with c >= 1, got {cand.shape}")
            self._Cs, self._kc0, self._K = _candidate_set(cand, self.length_scales,
                                                          self.signal_var, self._fast)
            c = cand.shape[0]
            self._V = np.empty((cap, c))     # L^-1 K(X, C)
            self._var = np.full(c, self.signal_var)
            self._my = np.zeros(c)           # V^T L^-1 y
            self._m1 = np.zeros(c)           # V^T L^-1 1
        self._sum = 0.0
        self._sumsq = 0.0
        self._max_var = None                 # max of _var, when known (numba's add)

    # -- state ---------------------------------------------------------------------
    @property
    def X(self) -> np.ndarray:
        """Points added so far, shape (n, 2), unit square."""
        return self._Xs[:self.n] * self.length_scales

    @property
    def y(self) -> np.ndarray:
        """Observed values so far (raw units), shape (n,)."""
        return self._y[:self.n].copy()

    @property
    def offset(self) -> float:
        """Current standardisation offset ``m`` (raw units)."""
        if self.y_offset is not None:
            return self.y_offset
        return self._sum / self.n if self.n else 0.0

    @property
    def scale(self) -> float:
        """Current standardisation scale ``s`` (raw units)."""
        if self.y_scale is not None:
            return self.y_scale
        if self.n < 2:
            return 1.0
        var = self._sumsq / self.n - (self._sum / self.n) ** 2
        return math.sqrt(var) if var > 1e-24 * max(1.0, self._sumsq / self.n) else 1.0

    @property
    def var(self) -> np.ndarray:
        """Posterior variance of the latent function at the candidates (standardised
        units, no noise term), shape (c,). A view: do not modify; entries at observed
        points may be a round-off below zero."""
        self._need_candidates()
        return self._var

    @property
    def max_var(self) -> float:
        """``max(var)`` over the candidates (standardised units)."""
        self._need_candidates()
        if self._max_var is None:
            self._max_var = float(self._var.max())
        return self._max_var

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean at the candidates, raw units, shape (c,)."""
        self._need_candidates()
        m = self.offset
        return m + self._my - m * self._m1

    @property
    def mean_std(self) -> np.ndarray:
        """Posterior mean at the candidates, standardised units, shape (c,)."""
        self._need_candidates()
        m = self.offset
        return (self._my - m * self._m1) / self.scale

    def _need_candidates(self) -> None:
        if self._Cs is None:
            raise ValueError("this GaussianProcess has no candidate set; use predict(x)")

    # -- update --------------------------------------------------------------------
    def _grow(self) -> None:
        cap = 2 * self._y.shape[0]
        n = self.n

        def grow(a, shape):
            b = np.zeros(shape)
            b[tuple(slice(0, s) for s in a.shape)] = a
            return b

        self._Xs = grow(self._Xs[:n], (cap, 2))
        self._y = grow(self._y[:n], (cap,))
        self._L = grow(self._L[:n, :n], (cap, cap))
        self._Linv = grow(self._Linv[:n, :n], (cap, cap))
        self._w = grow(self._w[:n], (cap,))
        self._w1 = grow(self._w1[:n], (cap,))
        if self._Cs is not None:
            self._V = grow(self._V[:n], (cap, self._V.shape[1]))

    def add(self, x, y, *, index: int | None = None) -> None:
        """Add one observation: one new Cholesky row, O(n^2 + n c).

        Parameters
        ----------
        x : pair of float
            Point ``(u, v)``. Ignored when ``index`` is given.
        y : float
            Observed value, raw units; must be finite.
        index : int, optional
            Index of ``x`` in the candidate set: reuses the stored column of
            ``L^-1 K(X, C)`` instead of a triangular solve.

        Raises
        ------
        ValueError
            If ``y`` or ``x`` is not finite, or ``index`` is out of range.
        """
        y = float(y)
        if not math.isfinite(y):
            raise ValueError(f"GP observation must be finite, got {y}")
        if index is not None:
            self._need_candidates()
            if not 0 <= index < self._Cs.shape[0]:
                raise ValueError(f"candidate index {index} out of range 0..{self._Cs.shape[0] - 1}")
            xs = self._Cs[index]
        elif type(x) is tuple and len(x) == 2 and type(x[0]) is float and type(x[1]) is float:
            ls = self._ls           # the decision loop's (u, v): NumPy's quotients, no arrays
            xs = (x[0] / ls[0], x[1] / ls[1])
            if not (math.isfinite(xs[0]) and math.isfinite(xs[1])):
                raise ValueError(f"GP point must be finite, got {x!r}")
        else:
            xs = np.asarray(x, dtype=float).reshape(2) / self.length_scales
            if not np.all(np.isfinite(xs)):
                raise ValueError(f"GP point must be finite, got {x!r}")
        n = self.n
        if n == self._y.shape[0]:
            self._grow()
        self._max_var = None
        if self._fast is not None:
            self._add_fast(self._fast, n, xs, y, index)
            return
        xs = np.asarray(xs)
        if index is not None and n:
            l = self._V[:n, index]
        elif n:
            diff = self._Xs[:n] - xs
            kx = self.signal_var * np.exp(-0.5 * (diff * diff).sum(axis=1))
            l = self._Linv[:n, :n] @ kx
        else:
            l = np.empty(0)
        d2 = self.signal_var + self.noise_var - float(l @ l)
        if not d2 > self._min_pivot:
            d2 = self._min_pivot
            self.n_jitter += 1
        d = math.sqrt(d2)
        self._L[n, :n] = l
        self._L[n, n] = d
        # new row of L^-1: [-l^T L^-1, 1] / d
        self._Linv[n, :n] = -(l @ self._Linv[:n, :n]) / d
        self._Linv[n, n] = 1.0 / d
        wn = (y - l @ self._w[:n]) / d
        w1n = (1.0 - l @ self._w1[:n]) / d
        self._w[n] = wn
        self._w1[n] = w1n
        self._Xs[n] = xs
        self._y[n] = y
        if self._Cs is not None:
            row = self._V[n]
            np.dot(self._Cs, xs, out=row)
            row += self._kc0
            row -= 0.5 * float(xs @ xs)
            np.exp(row, out=row)
            if n:
                row -= l @ self._V[:n]
            row *= 1.0 / d
            self._var -= row * row          # rank-one downdate (>= -1e-15 by round-off)
            self._my += wn * row
            self._m1 += w1n * row
        self._sum += y
        self._sumsq += y * y
        self.n = n + 1

    def _add_fast(self, fast, n: int, xs, y: float, index) -> None:
        """:meth:`add` by one numba call (:func:`gcac.gp._kernels.add_point`)."""
        has = self._Cs is not None
        cand = (self._V, self._Cs, self._kc0, self._var, self._my, self._m1) if has else \
            _NO_CANDIDATES
        K = self._K
        jitter, top = fast.add_point(self._Xs, self._L, self._Linv, self._w, self._w1, n,
                                     float(xs[0]), float(xs[1]), y, self.signal_var,
                                     self.noise_var, self._min_pivot, *cand,
                                     -1 if index is None else int(index), has,
                                     *(_NO_K if K is None else K), K is not None)
        if jitter:
            self.n_jitter += 1
        if has:
            self._max_var = top
        self._y[n] = y
        self._sum += y
        self._sumsq += y * y
        self.n = n + 1

    # -- arbitrary points ----------------------------------------------------------
    def predict(self, x, *, return_grad: bool = False):
        """Posterior mean (raw units) and latent variance (standardised) at points.

        Parameters
        ----------
        x : ndarray of shape (k, 2) or (2,)
        return_grad : bool
            Also return the gradients, shapes (k, 2) each (mean in raw units per unit
            square, variance per unit square).

        Returns
        -------
        mean, var : ndarray of shape (k,)
        """
        pts = np.atleast_2d(np.asarray(x, dtype=float))
        if pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"points must be finite with shape (k, 2), got {pts.shape}")
        n = self.n
        k = pts.shape[0]
        if n == 0:
            mean = np.full(k, self.offset)
            var = np.full(k, self.signal_var)
            if return_grad:
                return mean, var, np.zeros((k, 2)), np.zeros((k, 2))
            return mean, var
        ps = pts / self.length_scales
        diff = self._Xs[:n][None, :, :] - ps[:, None, :]           # (k, n, 2)
        kx = self.signal_var * np.exp(-0.5 * (diff * diff).sum(axis=2))   # (k, n)
        Linv = self._Linv[:n, :n]
        a = kx @ Linv.T                                            # (k, n)
        m = self.offset
        beta = Linv.T @ (self._w[:n] - m * self._w1[:n])           # K^-1 (y - m)
        mean = m + kx @ beta
        var = np.maximum(self.signal_var - (a * a).sum(axis=1), 0.0)
        if not return_grad:
            return mean, var
        dk = kx[:, :, None] * diff / self.length_scales            # d k / d x, (k, n, 2)
        gmean = np.einsum("kn,knd->kd", beta[None, :].repeat(k, 0), dk)
        da = np.einsum("ij,kjd->kid", Linv, dk)                    # (k, n, 2)
        gvar = -2.0 * np.einsum("kn,knd->kd", a, da)
        return mean, var, gmean, gvar
