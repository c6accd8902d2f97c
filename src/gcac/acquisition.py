"""Acquisition functions of the optimizer: small objects, posterior in, scores out.

As BoTorch keeps the model, the acquisition and the optimisation loop apart
(``botorch/acquisition/analytic.py``, ``botorch/optim/optimize.py``), an acquisition
here only scores candidates from a posterior and keeps the state its rule needs;
:func:`gcac.optimize.maximize` owns the loop. The posterior is anything with

- ``var`` : ndarray of shape (c,), the latent variance at the candidates, standardised
  units (``sigma^2 / s`` with ``s`` the standardisation scale);
- ``mean_std`` : ndarray of shape (c,), the posterior mean, standardised units,

which :class:`gcac.gp.GaussianProcess` built with a candidate set is.

One decision calls :meth:`reset`, then per step ``argmax(posterior, taken)`` (the first
maximum of ``scores(posterior)`` over the candidates not taken; GP-MI and max-variance do it
in one numba kernel, a subclass overriding ``scores`` gets the generic one) and, for the
chosen candidate ``i``, ``chosen(posterior, i)`` (before its evaluation, which may fail).

Registry: :data:`ACQUISITION_METHODS` (name -> class), :func:`get`.

>>> import numpy as np
>>> from types import SimpleNamespace
>>> posterior = SimpleNamespace(var=np.array([0.2, 0.9, 0.5]), mean_std=np.array([1.0, -1.0, 0.5]))
>>> int(np.argmax(MaxVariance().scores(posterior)))     # the most uncertain candidate
1
>>> int(np.argmax(GPMI().scores(posterior)))            # GP-MI trades some variance for mean
2
"""
from __future__ import annotations

import math

import numpy as np

from ._registry import validate_method

__all__ = ["Acquisition", "MaxVariance", "GPMI", "ACQUISITION_METHODS", "get"]


class Acquisition:
    """Base of the acquisitions: stateless unless a subclass keeps state."""

    name = "acquisition"

    def reset(self) -> None:
        """Forget the state of the previous decision."""

    def scores(self, posterior) -> np.ndarray:
        """Score of every candidate, shape (c,); the loop evaluates the arg-max (a new
        array: the caller may overwrite entries)."""
        raise NotImplementedError

    def chosen(self, posterior, index: int) -> None:
        """Candidate ``index`` was chosen (called before its evaluation)."""

    def argmax(self, posterior, taken: np.ndarray) -> tuple[int, float]:
        """``(index, score)`` of the best candidate not ``taken`` (bool, shape (c,)): the
        first maximum of :meth:`scores` (a NaN wins, as in ``np.argmax``); ``score`` is
        ``-inf`` when every candidate is taken."""
        score = self.scores(posterior)
        score[taken] = -np.inf
        i = int(np.argmax(score))
        return i, float(score[i])

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _fast(acquisition, base, posterior):
    """The numba kernels when ``posterior`` is a GaussianProcess with candidates (the
    model looked them up once) and ``acquisition`` scores as ``base`` does (a subclass
    with its own :meth:`scores` takes the generic arg-max of those scores)."""
    if type(acquisition).scores is not base.scores or getattr(posterior, "_Cs", None) is None:
        return None
    return getattr(posterior, "_fast", None)


class MaxVariance(Acquisition):
    """``a(x) = sigma^2(x)``: pure exploration, the paper's rule (Kim et al. III-B)."""

    name = "max_variance"

    def scores(self, posterior) -> np.ndarray:
        return posterior.var.copy()

    def argmax(self, posterior, taken: np.ndarray) -> tuple[int, float]:
        fast = _fast(self, MaxVariance, posterior)
        if fast is None:
            return super().argmax(posterior, taken)
        i, score = fast.max_variance_argmax(posterior.var, taken)
        return (0, -math.inf) if i < 0 else (int(i), float(score))


class GPMI(Acquisition):
    """GP-MI (Contal et al. 2014; the authors' T-RO code)::

        a(x) = mu(x) + sqrt(alpha) (sqrt(sigma^2(x) + gamma) - sqrt(gamma))

    on the standardised mean, ``gamma`` the sum of ``sigma^2`` at the points chosen so far
    in this decision.

    Parameters
    ----------
    alpha : float
        Exploration weight (> 0, finite); default ``log(2 / 1e-6)`` (``delta = 1e-6``).

    Raises
    ------
    ValueError
        ``alpha`` not a finite number > 0.
    """

    name = "gp_mi"

    def __init__(self, alpha: float = math.log(2 / 1e-6)):
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.floating, np.integer)) \
                or not (math.isfinite(alpha) and alpha > 0):
            raise ValueError(f"gp_mi_alpha (GP-MI's alpha) must be a finite number > 0, "
                             f"got {alpha!r}")
        self.alpha = float(alpha)
        self._alpha_sqrt = math.sqrt(self.alpha)
        self.reset()

    def reset(self) -> None:
        self.gamma = 0.0

    def scores(self, posterior) -> np.ndarray:
        return posterior.mean_std + self._alpha_sqrt * (np.sqrt(posterior.var + self.gamma)
                                                        - math.sqrt(self.gamma))

    def chosen(self, posterior, index: int) -> None:
        self.gamma += float(posterior.var[index])

    def argmax(self, posterior, taken: np.ndarray) -> tuple[int, float]:
        fast = _fast(self, GPMI, posterior)
        if fast is None:
            return super().argmax(posterior, taken)
        i, score = fast.gpmi_argmax(posterior._my, posterior._m1, posterior.offset,
                                    posterior.scale, posterior.var, self.gamma,
                                    self._alpha_sqrt, taken)
        return (0, -math.inf) if i < 0 else (int(i), float(score))

    def __repr__(self) -> str:
        return f"GPMI(alpha={self.alpha!r})"


#: name -> acquisition class (built with no arguments, or GP-MI's ``alpha``).
ACQUISITION_METHODS = {"max_variance": MaxVariance, "gp_mi": GPMI}


def get(acquisition="max_variance", **options) -> Acquisition:
    """An acquisition object: ``acquisition`` itself if it is one (options must then be
    empty), else a new one of the registered name built with ``options``.

    Raises
    ------
    ValueError
        Unknown name (listing the accepted ones), or options the acquisition rejects.
    """
    if isinstance(acquisition, Acquisition):
        return acquisition
    key = validate_method(acquisition, ACQUISITION_METHODS, "acquisition")
    try:
        return ACQUISITION_METHODS[key](**options)
    except TypeError as exc:
        raise ValueError(f"acquisition {key!r}: {exc}") from None
