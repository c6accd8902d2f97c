"""numba kernels of the GP's point insertion and of the acquisitions' arg-max.

One call replaces the ~15 NumPy calls of :meth:`gcac.gp.GaussianProcess.add` (new
Cholesky row, ``L^-1`` row, the candidates' row of ``L^-1 K(X, C)`` and the rank-one
updates of their variance and mean) and the scores + mask + arg-max of an acquisition
step: a few us per point at 507 candidates against ~53 us for the NumPy calls, whose
per-call overhead is the cost (``python bench/profile_decision.py``). Same algebra and order of operations as the
NumPy code in :mod:`gcac.gp.model`, in float64; the results differ by round-off only
(NumPy's BLAS sums in another order: ~1e-12 relative, ~1e-9 where a pivot is floored),
tested in tests/test_fast_decision.py. Loaded lazily by
:func:`gcac._accel.kernels`; without numba the NumPy code runs.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["add_point", "gpmi_argmax", "max_variance_argmax", "warmup"]

_JIT = {"cache": True, "nogil": True, "boundscheck": False}


@numba.njit(**_JIT)
def add_point(xs_all, L, Linv, w, w1, n, x0, x1, y, signal_var, noise_var, min_pivot,
              V, Cs, kc0, var, my, m1, index, has_candidates, K, known, has_k):
    """Append point ``(x0, x1)`` (divided by the length scales) with value ``y`` as row
    ``n``; ``index >= 0``: it is candidate ``index`` (its column of ``V`` gives
    ``L^-1 k(X, x)``). With ``has_k``, ``K`` (c, c) keeps the kernel rows of candidates
    already added (``known[i] != 0``): a known row is read instead of computing its ``c``
    exponentials, a new one is computed and kept (the same expression, so the same bits).
    Returns ``(jitter, max var)``: whether the pivot was floored, and the largest candidate
    variance after the update (-inf without candidates)."""
    l = np.empty(n)
    if index >= 0 and n > 0:
        for i in range(n):
            l[i] = V[i, index]
    elif n > 0:
        kx = np.empty(n)
        for i in range(n):
            d0 = xs_all[i, 0] - x0
            d1 = xs_all[i, 1] - x1
            kx[i] = signal_var * math.exp(-0.5 * (d0 * d0 + d1 * d1))
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Linv[i, j] * kx[j]
            l[i] = acc
    ll = 0.0
    for i in range(n):
        ll += l[i] * l[i]
    d2 = signal_var + noise_var - ll
    jitter = False
    if not d2 > min_pivot:
        d2 = min_pivot
        jitter = True
    d = math.sqrt(d2)
    for i in range(n):
        L[n, i] = l[i]
    L[n, n] = d
    for j in range(n):                      # new row of L^-1: [-l^T L^-1, 1] / d
        acc = 0.0
        for i in range(n):
            acc += l[i] * Linv[i, j]
        Linv[n, j] = -acc / d
    Linv[n, n] = 1.0 / d
    lw = 0.0
    lw1 = 0.0
    for i in range(n):
        lw += l[i] * w[i]
        lw1 += l[i] * w1[i]
    wn = (y - lw) / d
    w1n = (1.0 - lw1) / d
    w[n] = wn
    w1[n] = w1n
    xs_all[n, 0] = x0
    xs_all[n, 1] = x1
    top = -np.inf
    if has_candidates:
        half = 0.5 * (x0 * x0 + x1 * x1)
        inv_d = 1.0 / d
        use_k = has_k and index >= 0
        cached = use_k and known[index] != 0
        for j in range(Cs.shape[0]):
            if cached:
                r = K[index, j]
            else:
                r = math.exp((Cs[j, 0] * x0 + Cs[j, 1] * x1) + kc0[j] - half)
                if use_k:
                    K[index, j] = r
            acc = 0.0
            for i in range(n):
                acc += l[i] * V[i, j]
            r = (r - acc) * inv_d
            V[n, j] = r
            var[j] -= r * r
            my[j] += wn * r
            m1[j] += w1n * r
            v = var[j]
            if v != v or v > top:         # NaN propagates, as np.max
                top = v
        if use_k:
            known[index] = 1
    return jitter, top


@numba.njit(**_JIT)
def gpmi_argmax(my, m1, offset, scale, var, gamma, sqrt_alpha, taken):
    """``(i, score)`` of the best untaken candidate under GP-MI (NumPy's arg-max: the
    first maximum; a NaN score wins, as there); ``(-1, -inf)`` when all are taken."""
    best = -1
    best_s = -np.inf
    sg = math.sqrt(gamma)
    for j in range(var.shape[0]):
        if taken[j]:
            continue
        s = (my[j] - offset * m1[j]) / scale + sqrt_alpha * (math.sqrt(var[j] + gamma) - sg)
        if s != s:
            return j, s
        if best < 0 or s > best_s:
            best = j
            best_s = s
    return best, best_s


@numba.njit(**_JIT)
def max_variance_argmax(var, taken):
    """``(i, var[i])`` of the untaken candidate of largest variance (first maximum)."""
    best = -1
    best_s = -np.inf
    for j in range(var.shape[0]):
        if taken[j]:
            continue
        s = var[j]
        if s != s:
            return j, s
        if best < 0 or s > best_s:
            best = j
            best_s = s
    return best, best_s


def warmup() -> None:
    """Compile (or load from the cache) the kernels for the types the model passes."""
    z2, z1, c = np.zeros((2, 2)), np.zeros(2), np.zeros((1, 2))
    add_point(z2, z2.copy(), z2.copy(), z1, z1.copy(), 0, 0.0, 0.0, 1.0, 1.0, 1e-3, 1e-6,
              np.zeros((2, 1)), c, np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1), -1, True,
              np.zeros((1, 1)), np.zeros(1, np.uint8), False)
    taken = np.zeros(1, np.bool_)
    gpmi_argmax(np.zeros(1), np.zeros(1), 0.0, 1.0, np.ones(1), 0.0, 1.0, taken)
    max_variance_argmax(np.ones(1), taken)
