"""Inertial acceleration → velocity and position (Becker's steps 4 and 5, translation).

The accelerometer sample f_k is rotated with the attitude *of the same instant*,
``a_k = C_k f_k + g`` (specific force) or ``a_k = C_k a_b,k`` (kinematic), so
no half-step attitude lag leaks gravity into the velocity — the error
rectangle-rule integrators make.  ``a(t)`` is rebuilt between samples with the
4th-order Hermite interpolant (:class:`strapdown.sampled.Hermite`) and
integrated exactly, once for velocity and twice for position, so translation
has the same order as attitude; :mod:`strapdown.reconstruct` sums those
per-interval increments span by span.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rotate", "inertial_acceleration"]


def rotate(dcm: np.ndarray, v_body: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``C v`` for (N, 3, 3) and (N, 3): body-axis vectors in inertial axes.

    Column-wise multiply-adds into an F-ordered result: several times faster than
    ``einsum("nij,nj->ni")`` at N = 1e6 here.
    """
    if out is None:
        out = np.empty(v_body.shape, order="F")
    vx, vy, vz = v_body[:, 0], v_body[:, 1], v_body[:, 2]
    for i in range(3):
        out[:, i] = dcm[:, i, 0] * vx + dcm[:, i, 1] * vy + dcm[:, i, 2] * vz
    return out


def inertial_acceleration(
    dcm: np.ndarray, accel_body: np.ndarray, accel_kind: str, gravity: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Inertial acceleration a = C f + g (specific force) or C a_b (kinematic), (N, 3) m/s².

    Parameters
    ----------
    dcm : (N, 3, 3) body → inertial
    accel_body : (N, 3) m/s², body axes
    accel_kind : {"specific_force", "kinematic"}
    gravity : (3,) m/s², inertial gravity vector (e.g. (0, 0, −9.80665) for z up)
    out : (N, 3), optional
        Array to write into (F order keeps the columns contiguous).
    """
    a = rotate(dcm, accel_body, out=out)
    if accel_kind == "specific_force":
        g = np.asarray(gravity, dtype=float)
        for i in range(3):
            if g[i] != 0.0:
                a[:, i] += g[i]
    return a
