"""Reading and writing trials and reconstructions (CSV, MCAP).

:func:`read` and :func:`write` dispatch on the file extension; the engine never
imports this package.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..datatypes import Loaded
from ..trial import InputError, Trial

__all__ = ["Loaded", "read", "write"]


def read(path: str | Path, **options: Any) -> Loaded:
    """Read a trial from ``.csv`` or ``.mcap`` (options go to the format's reader)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        from .csv import read_csv

        return read_csv(path, **options)
    if suffix == ".mcap":
        from .mcap import read_mcap

        return read_mcap(path, **options)
    raise InputError(f"{path}: unknown file type '{suffix}' (expected .csv or .mcap)")


def write(path: str | Path, trial: Trial, rec: Any = None, **options: Any) -> Path:
    """Write a trial (and its reconstruction ``rec`` if given) to ``.csv`` or ``.mcap``."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        from .csv import write_csv

        return write_csv(path, trial, rec, **options)
    if suffix == ".mcap":
        from .mcap import write_mcap

        return write_mcap(path, trial, rec, **options)
    raise InputError(f"{path}: unknown output type '{suffix}' (expected .csv or .mcap)")
