"""Image-quality metrics (SPEC 1), one module per published method, and a registry.

Each metric takes ``(image, *, bits=None, max_side=320, ...)`` and returns a float:

===================  ==========================================  ================
name                 what                                        higher is better
===================  ==========================================  ================
``newg``             Kim 2020 noise-aware EWG (this paper)        yes
``ewg``              Kim 2018 entropy-weighted gradient           yes
``shim2014``         Shim 2014 log-mapped gradient sum            yes
``zhang2017``        Zhang 2017 soft-percentile gradient          yes
``mean_intensity``   ``|mean - 0.5|`` (firmware AE)               no (a distance)
``entropy``          Lu 2010 global histogram entropy             yes
===================  ==========================================  ================

Dispatch by name with :func:`get` (the registry is :data:`METRIC_METHODS`); :func:`objective` wraps any metric so that larger is
better (a distance is negated), which is what controllers and sweeps maximise.

Fast paths for images that are already prepared (2-D float32 in [0, 1], small):
:func:`newg_prepared`, :func:`ewg_prepared` (also reachable as
``from gcac.metrics.newg import newg_prepared``).
"""
from __future__ import annotations

from collections.abc import Callable

from .._registry import validate_method

from .entropy import entropy
from .ewg import ewg, ewg_details, ewg_prepared
from .intensity import mean_intensity
from .newg import newg, newg_details, newg_prepared
from .shim2014 import shim2014, shim2014_map
from .zhang2017 import zhang2017, zhang2017_details

__all__ = ["ewg", "ewg_details", "ewg_prepared", "newg", "newg_details", "newg_prepared",
           "shim2014", "shim2014_map", "zhang2017", "zhang2017_details", "mean_intensity",
           "entropy", "get", "names", "higher_is_better", "objective", "METRIC_METHODS",
           "PREPARED_METRIC_METHODS", "DISTANCES"]

# The package attributes ``ewg``/``newg`` are the functions (they shadow the submodules);
# hang the fast paths on them so ``gcac.metrics.newg.newg_prepared`` also resolves.
newg.newg_prepared = newg_prepared
ewg.ewg_prepared = ewg_prepared

#: name -> metric function ``fn(image, *, bits=None, max_side=320, ...) -> float``.
METRIC_METHODS: dict[str, Callable[..., float]] = {
    "newg": newg,
    "ewg": ewg,
    "shim2014": shim2014,
    "zhang2017": zhang2017,
    "mean_intensity": mean_intensity,
    "entropy": entropy,
}
#: The registered metrics that are distances (smaller is better).
DISTANCES = frozenset({"mean_intensity"})
#: Fast paths on prepared images (2-D float32 in [0, 1], ``saturated`` mask) that an
#: optimizer scores renders with: name -> (function, noise-aware). A noise-aware one takes
#: the SNR in dB as its second argument and NEWG's ``kappa`` / ``snr_ref``.
PREPARED_METRIC_METHODS: dict[str, tuple[Callable[..., float], bool]] = {
    "newg": (newg_prepared, True),
    "ewg": (ewg_prepared, False),
}


def names() -> tuple[str, ...]:
    """Names of the registered metrics, in a fixed order."""
    return tuple(METRIC_METHODS)


def get(name: str) -> Callable[..., float]:
    """The metric function registered under ``name`` (ValueError listing the known ones)."""
    return METRIC_METHODS[validate_method(name, METRIC_METHODS, "metric")]


def higher_is_better(name: str) -> bool:
    """Whether a larger value of metric ``name`` means a better image."""
    return validate_method(name, METRIC_METHODS, "metric") not in DISTANCES


def objective(name: str) -> Callable[..., float]:
    """``fn(image, **kwargs) -> float`` to *maximise*: the metric, negated if a distance."""
    fn = get(name)
    if higher_is_better(name):
        return fn

    def negated(image, *args, **kwargs) -> float:
        return -fn(image, *args, **kwargs)

    negated.__name__ = f"neg_{name}"
    negated.__doc__ = f"Negated {name} (larger is better)."
    return negated
