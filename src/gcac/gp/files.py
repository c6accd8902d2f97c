"""Hyper-parameter files: the shipped defaults, the user's file and where it lives."""
from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

from .._files import read_text
from .model import HyperParams

__all__ = ["PARAMS_ENV", "default_params_path", "default_hyperparams", "load_hyperparams",
           "save_hyperparams"]

#: Environment variable naming the hyper-parameter file ``gcac run`` reads.
PARAMS_ENV = "GCAC_GP_PARAMS"


def default_params_path() -> Path:
    """Where ``gcac tune-gp`` writes and ``gcac run`` reads: ``$GCAC_GP_PARAMS`` if set,
    else ``$XDG_CONFIG_HOME/gcac/gp.json`` (``~/.config/gcac/gp.json``)."""
    env = os.environ.get(PARAMS_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(base) / "gcac" / "gp.json"


def _read(path) -> HyperParams:
    try:
        data = json.loads(read_text(path, what="hyper-parameter file"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    try:
        return HyperParams.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def default_hyperparams() -> HyperParams:
    """The shipped defaults (``gcac/data/gp_defaults.json``, fitted on the authors' grids)."""
    ref = resources.files("gcac") / "data" / "gp_defaults.json"
    with resources.as_file(ref) as path:
        return _read(path)


def load_hyperparams(path=None) -> HyperParams:
    """Hyper-parameters from ``path``; ``None``: :func:`default_params_path` if that file
    exists, else the shipped defaults.

    Raises
    ------
    FileNotFoundError
        If an explicit ``path`` does not exist.
    ValueError
        If the file is not a valid hyper-parameter JSON object.
    """
    if path is not None:
        return _read(Path(path).expanduser())
    user = default_params_path()
    if user.exists():
        return _read(user)
    return default_hyperparams()


def save_hyperparams(hyper: HyperParams, path=None) -> Path:
    """Write ``hyper`` as JSON to ``path`` (default :func:`default_params_path`); returns the path."""
    path = Path(path).expanduser() if path is not None else default_params_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(hyper.to_dict(), fh, indent=2)
        fh.write("\n")
    return path
