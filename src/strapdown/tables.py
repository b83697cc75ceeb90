"""Trials and reconstructions as tables (pyarrow, pandas), and named channels for plots.

:func:`trial_table` and :func:`reconstruction_table` give one column per scalar channel,
named as the CSV writer names them (:func:`strapdown.io.csv.output_columns`) without the
bracketed unit, which goes into the field metadata instead::

    time, acc_x..z, gyr_x..z, angacc_x..z, mag_x..z,                  (raw, body axes)
    pos_x..z, vel_x..z, acc_i_x..z, omega_i_x..z, alpha_i_x..z,       (inertial axes)
    omega_b_x..z, alpha_b_x..z, q_w..q_z, q_norm, dcm_11..dcm_33,
    euler_<SEQ>_1..3, euler_rate_<SEQ>_1..3, euler_accel_<SEQ>_1..3, gimbal_distance_<SEQ>

Field metadata: ``unit`` (``"m/s^2"``), ``csv_name`` (``"acc_x [m/s^2]"``), ``frame``
(``body``, ``inertial`` or ``-``).  Schema metadata: ``strapdown`` (version), ``trial``
(name), ``euler_seq``.  Every column is float64; contiguous 1-D arrays (``time``,
``q_norm``, ``gimbal_distance``) are wrapped without a copy, vector components are one
strided copy each.

:data:`CHANNELS` names the quantities ``strapdown plot``, ``strapdown compare`` and the
report draw — the same short names as the rerun view's series (``accel``, ``gyro``,
``position``, ``euler``, …), with an optional component: ``position.z``, ``euler.2``,
``quaternion.w``, ``acceleration.norm`` (the magnitude).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .trial import InputError

__all__ = ["trial_table", "reconstruction_table", "to_pandas", "CHANNELS", "Channel", "channel"]


def _frame(csv_name: str) -> str:
    base = csv_name.split(" [")[0]
    if base.startswith(("acc_i_", "omega_i_", "alpha_i_", "pos_", "vel_", "q_", "dcm_")):
        return "inertial" if not base.startswith(("q_", "dcm_")) else "body->inertial"
    if base.startswith(("acc_", "gyr_", "angacc_", "mag_", "omega_b_", "alpha_b_")):
        return "body"
    return "-"


def _table(cols: list[tuple[str, np.ndarray]], meta: dict[str, str]):
    import pyarrow as pa

    from . import __version__

    fields, arrays = [], []
    for csv_name, values in cols:
        name, _, unit = csv_name.partition(" [")
        unit = unit.rstrip("]")
        a = np.asarray(values, dtype=np.float64)
        # pyarrow wraps a contiguous buffer as is; a strided column (one axis of an (N, 3)
        # array) needs one copy.
        arr = pa.array(a if a.flags.c_contiguous else np.ascontiguousarray(a))
        fields.append(pa.field(name, pa.float64(), nullable=False,
                               metadata={"unit": unit, "csv_name": csv_name, "frame": _frame(csv_name)}))
        arrays.append(arr)
    schema = pa.schema(fields, metadata={"strapdown": __version__, **meta})
    return pa.Table.from_arrays(arrays, schema=schema)


def trial_table(trial: Any):
    """The raw channels of a :class:`~strapdown.Trial` as a :class:`pyarrow.Table`.

    Columns ``time`` (s), ``acc_x..z`` (m/s², body), ``gyr_x..z`` (rad/s), and when present
    ``angacc_x..z`` (rad/s²) and ``mag_x..z`` (µT); units in the field metadata.

    Examples
    --------
    >>> import strapdown as sd
    >>> t = trial_table(sd.scenarios.get("sled").trial)
    >>> t.column_names[:4], t.schema.field("acc_x").metadata[b"unit"]
    (['time', 'acc_x', 'acc_y', 'acc_z'], b'm/s^2')
    """
    from .io.csv import output_columns

    return _table(output_columns(trial, None), {"trial": str(trial.name or "")})


def reconstruction_table(rec: Any, euler_seq: str = "ZYX"):
    """Every channel of a reconstruction (raw inputs first) as a :class:`pyarrow.Table`.

    Parameters
    ----------
    rec : Reconstruction
    euler_seq : str
        Euler sequence of the ``euler_*`` and ``gimbal_distance_*`` columns (scipy style).

    Returns
    -------
    pyarrow.Table
        N rows; columns as in the module docstring (the CSV writer's, units in metadata).

    Examples
    --------
    >>> import strapdown as sd
    >>> sc = sd.scenarios.get("sled")
    >>> t = sd.reconstruct(sc.trial, sc.initial).to_arrow()
    >>> t.num_rows == sc.trial.n, t.schema.field("pos_x").metadata[b"csv_name"]
    (True, b'pos_x [m]')
    """
    from .io.csv import output_columns

    return _table(output_columns(rec.trial, rec, euler_seq),
                  {"trial": str(rec.trial.name or ""), "euler_seq": euler_seq, "method": rec.method})


def to_pandas(table):
    """A table as a pandas DataFrame (needs the optional ``pandas`` extra)."""
    try:
        import pandas  # noqa: F401
    except ImportError:
        raise ImportError("to_pandas() needs pandas: pip install 'strapdown[pandas]'") from None
    return table.to_pandas()


# --------------------------------------------------------------------------- named channels


@dataclass(frozen=True)
class Channel:
    """A plotted quantity: short name, what it is, unit, component labels, and how to get it."""

    name: str
    label: str
    unit: str
    components: tuple[str, ...]
    get: Callable[[Any, Any, str], np.ndarray | None]  # (trial, rec, seq) -> (N, k) or None


def _raw(attr: str):
    return lambda tr, rec, seq: getattr(tr, attr)


def _rec(attr: str):
    return lambda tr, rec, seq: None if rec is None else getattr(rec, attr)


def _method(attr: str):
    return lambda tr, rec, seq: None if rec is None else getattr(rec, attr)(seq)


XYZ = ("x", "y", "z")
CHANNELS: dict[str, Channel] = {c.name: c for c in (
    Channel("accel", "accelerometer, body", "m/s²", XYZ, _raw("accel")),
    Channel("gyro", "gyroscope ω, body", "rad/s", XYZ, _raw("gyro")),
    Channel("angular_accel", "angular acceleration α, body (measured)", "rad/s²", XYZ, _raw("angular_accel")),
    Channel("magnetometer", "magnetometer, body", "µT", XYZ, _raw("magnetometer")),
    Channel("position", "position, inertial", "m", XYZ, _rec("position")),
    Channel("velocity", "velocity, inertial", "m/s", XYZ, _rec("velocity")),
    Channel("acceleration", "acceleration (gravity removed), inertial", "m/s²", XYZ, _rec("acceleration")),
    Channel("angular_velocity", "angular velocity ω, inertial", "rad/s", XYZ, _rec("angular_velocity")),
    Channel("angular_acceleration", "angular acceleration α, inertial", "rad/s²", XYZ, _rec("angular_acceleration")),
    Channel("angular_velocity_body", "angular velocity ω, body", "rad/s", XYZ, _rec("angular_velocity_body")),
    Channel("angular_acceleration_body", "angular acceleration α, body", "rad/s²", XYZ,
            _rec("angular_acceleration_body")),
    Channel("quaternion", "quaternion body→inertial", "1", ("w", "x", "y", "z"), _rec("quaternion")),
    Channel("quaternion_norm", "|q| carried", "1", ("",), _rec("quaternion_norm")),
    Channel("euler", "Euler angles", "rad", ("1", "2", "3"), _method("euler")),
    Channel("euler_rate", "Euler angle rates", "rad/s", ("1", "2", "3"), _method("euler_rate")),
    Channel("euler_accel", "Euler angle accelerations", "rad/s²", ("1", "2", "3"), _method("euler_accel")),
    Channel("singularity_distance", "distance to gimbal lock", "rad", ("",), _method("singularity_distance")),
)}


def channel(spec: str, trial: Any, rec: Any = None, seq: str = "ZYX") -> tuple[list[str], np.ndarray, str]:
    """Values of a named channel: ``(labels, values (N, k), unit)``.

    ``spec`` is a name of :data:`CHANNELS`, optionally with a component (``position.z``,
    ``euler.2``, ``quaternion.w``) or ``.norm`` for the Euclidean norm over components
    (``acceleration.norm`` = |a|).  Labels carry the unit: ``"position z (m)"``.

    Raises
    ------
    InputError
        Unknown name or component, or a channel the trial does not have.

    Examples
    --------
    >>> import strapdown as sd
    >>> tr = sd.scenarios.get("sled").trial
    >>> labels, v, unit = channel("accel.norm", tr)
    >>> labels, v.shape == (tr.n, 1), unit
    (['|accel| (m/s²)'], True, 'm/s²')
    """
    name, _, comp = spec.partition(".")
    ch = CHANNELS.get(name)
    if ch is None:
        raise InputError(f"unknown channel {spec!r} (channels: {', '.join(CHANNELS)}; add .x/.y/.z, .1/.2/.3, .w or .norm)")
    v = ch.get(trial, rec, seq)
    if v is None:
        what = "a reconstruction" if rec is None and name not in ("accel", "gyro", "angular_accel", "magnetometer") else "this channel"
        raise InputError(f"channel {spec!r}: {trial.name or 'the trial'} has no {what}")
    v = np.asarray(v, dtype=float).reshape(len(v), -1)
    sub = f" {seq}" if name.startswith("euler") or name == "singularity_distance" else ""
    if not comp:
        labels = [f"{name}{sub} {c} ({ch.unit})".replace("  ", " ") if c else f"{name}{sub} ({ch.unit})"
                  for c in ch.components]
        return labels, v, ch.unit
    if comp == "norm":
        return [f"|{name}{sub}| ({ch.unit})"], np.linalg.norm(v, axis=1)[:, None], ch.unit
    if comp not in ch.components:
        raise InputError(f"channel {spec!r}: no component {comp!r} (components: {', '.join(ch.components)}, norm)")
    k = ch.components.index(comp)
    return [f"{name}{sub} {comp} ({ch.unit})"], v[:, k : k + 1], ch.unit
