"""Reading small text files with errors that name the file (shared by the loaders)."""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["read_text", "data_dir"]


def data_dir() -> Path:
    """The shared real-data folder (radiance maps, bracketed stacks, the authors' grids).

    ``$GCAC_DATA`` when set (an installed package, a cluster node); otherwise
    ``../shared/data`` beside the source checkout this module was imported from. The folder
    may not exist: the loaders that read from it say which file is missing.
    """
    env = os.environ.get("GCAC_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2].parent / "shared" / "data"


def read_text(path, *, what: str = "file") -> str:
    """The UTF-8 text of ``path`` (a byte-order mark is dropped).

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for the messages ("config file", "metric grid", ...).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist (the message names it).
    IsADirectoryError
        If ``path`` is a folder.
    ValueError
        If the bytes are not UTF-8 text (e.g. a binary or Latin-1 file).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{what} not found: {path}")
    if path.is_dir():
        raise IsADirectoryError(f"{what} {path} is a folder, not a file")
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                         f"a {what} is plain text") from None
