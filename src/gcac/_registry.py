"""The one registry pattern of the package (after colour-science's ``*_METHODS`` mappings).

Every family of interchangeable methods -- metrics, controllers, scenes, synthesis
methods, acquisitions, Debevec solvers -- is a public mapping ``<FAMILY>_METHODS`` from
name to implementation, and every dispatcher resolves a name through :func:`validate_method`,
so an unknown name is one ValueError naming the family and what is accepted:

>>> from gcac._registry import validate_method
>>> validate_method("GP_MI", ("max_variance", "gp_mi"), "acquisition", ignore_case=True)
'gp_mi'
>>> validate_method("ucb", ("max_variance", "gp_mi"), "acquisition")
Traceback (most recent call last):
...
ValueError: unknown acquisition 'ucb'; accepted: max_variance, gp_mi
"""
from __future__ import annotations

from collections.abc import Iterable

__all__ = ["validate_method"]


def validate_method(name, methods: Iterable[str], what: str, *, ignore_case: bool = False) -> str:
    """The registered key ``name`` stands for, or ValueError.

    Parameters
    ----------
    name : str
        The name asked for.
    methods : iterable of str
        The registered names (a ``*_METHODS`` mapping's keys), in the order to list them.
    what : str
        What the family is called in the error ("metric", "controller", ...).
    ignore_case : bool
        Match case-insensitively (the returned key has the registered spelling).

    Returns
    -------
    str
        The registered key.

    Raises
    ------
    ValueError
        ``name`` is not a string or not registered; the message lists the accepted names.
    """
    keys = tuple(methods)
    if isinstance(name, str):
        if name in keys:
            return name
        if ignore_case:
            for key in keys:
                if key.lower() == name.lower():
                    return key
    raise ValueError(f"unknown {what} {name!r}; accepted: {', '.join(keys)}")
