"""Reading and writing trials and reconstructions (CSV, MCAP).

:func:`read` and :func:`write` dispatch on the file extension; the engine never
imports this package.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..trial import InitialState, InputError, Trial

__all__ = ["Loaded", "read", "write"]


@dataclass
class Loaded:
    """What a file holds.

    Attributes
    ----------
    trial : Trial
        Raw body-axis channels.
    initial : InitialState
        Initial state stored with the file (identity/zeros when the file has none).
    derived : dict[str, ndarray] or None
        Derived channels stored in the file (same names as :class:`Reconstruction`
        attributes: ``position``, ``velocity``, ``quaternion``, …), or None.
    truth : Truth or None
        Exact truth, for files made from a scenario (``strapdown synth``).
    meta : dict
        Settings needed to reproduce the reconstruction (method, gravity,
        euler sequence, accel kind, units, source, tool version, …).
    """

    trial: Trial
    initial: InitialState = field(default_factory=InitialState)
    derived: dict[str, np.ndarray] | None = None
    truth: Any = None
    meta: dict[str, Any] = field(default_factory=dict)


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
    if suffix == ".parquet":
        from .parquet import read_parquet

        return read_parquet(path, **options)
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
    if suffix == ".parquet":
        from .parquet import write_parquet

        return write_parquet(path, trial, rec, **options)
    raise InputError(f"{path}: unknown output type '{suffix}' (expected .csv or .mcap)")
