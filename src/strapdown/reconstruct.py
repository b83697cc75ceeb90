"""Becker's five steps wired together, and the :class:`Reconstruction` they produce.

1. integrate body angular acceleration to body angular velocity (if α is given);
2. integrate angular velocity to the orientation quaternion (norm carried);
3. quaternion → direction cosines → Euler angles (any sequence, on demand);
4. rotate α_b, ω_b and the translational acceleration to inertial axes;
5. integrate inertial acceleration to velocity and position.

E. B. Becker, "Transforming anatomically acquired kinematic parameters to
inertially referenced coordinates".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from . import attitude, euler, translation
from . import quaternion as quat
from .aids import detect_rest, gyro_bias as _gyro_bias, level_orientation
from .sampled import node_derivative
from .trial import InitialState, InputError, Trial, check_finite

__all__ = ["Reconstruction", "reconstruct", "integrate_euler", "STANDARD_GRAVITY", "DEFAULT_GRAVITY"]

STANDARD_GRAVITY = 9.80665
#: Inertial gravity vector (m/s²) for a z-up inertial frame.
DEFAULT_GRAVITY = (0.0, 0.0, -STANDARD_GRAVITY)


def _alpha_estimator(window_s: float | None):
    """How α_b is obtained from sampled ω_b when it was not measured.

    ``None``: the 5-point Lagrange derivative (4th order, no smoothing: for clean
    or synthetic data).  A window (s): a Savitzky–Golay cubic fit over that span
    (scipy), which needs uniform sampling.
    """

    def estimate(t: np.ndarray, w: np.ndarray) -> np.ndarray:
        if window_s is None:
            return node_derivative(t, w)
        from scipy.signal import savgol_filter

        dt = np.diff(t)
        h = float(np.median(dt))
        if np.max(np.abs(dt - h)) > 1e-6 * h:
            raise InputError(
                "alpha_window needs uniform sampling (the smoothing derivative is a Savitzky–Golay "
                "filter); resample the trial or use alpha_window=None"
            )
        n = int(round(window_s / h)) | 1
        if n < 5 or n > t.shape[0]:
            raise InputError(
                f"alpha_window = {window_s} s spans {n} samples; it needs 5 to {t.shape[0]} samples"
            )
        return savgol_filter(w, n, 3, deriv=1, delta=h, axis=0, mode="interp")

    return estimate


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """Inertial kinematics reconstructed from a :class:`Trial`.

    All arrays share the trial's time base (N samples).  Frames: inertial axes
    unless the name ends in ``_body``.  Quaternions are scalar first, body →
    inertial.

    Attributes
    ----------
    time : (N,) s
    position : (N, 3) m
    velocity : (N, 3) m/s
    acceleration : (N, 3) m/s², kinematic (gravity removed)
    quaternion : (N, 4) wxyz, as integrated: its norm is carried, not renormalised
    quaternion_norm : (N,) |q|, the integrator's norm diagnostic (1 for a unit q₀ and exact arithmetic)
    dcm : (N, 3, 3) body → inertial, ``v_i = dcm @ v_b``, orthonormal (rotation of q/|q|)
    angular_velocity, angular_acceleration : (N, 3) rad/s, rad/s², inertial axes
    angular_velocity_body, angular_acceleration_body : (N, 3) rad/s, rad/s², body axes
    method : str
    gravity : (3,) m/s², inertial
    trial : Trial (the input; with gyro bias removed if a bias was applied)
    initial : InitialState (as used, e.g. after levelling)
    settings : dict, everything needed to reproduce this result
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    quaternion: np.ndarray
    quaternion_norm: np.ndarray
    dcm: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray
    angular_velocity_body: np.ndarray
    angular_acceleration_body: np.ndarray
    method: str
    gravity: np.ndarray
    trial: Trial
    initial: InitialState
    settings: dict[str, Any] = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.time.shape[0])

    def euler(self, seq: str = "ZYX") -> np.ndarray:
        """Euler angles (rad), (N, 3), in ``seq`` order (scipy sequence strings).

        Angles are wrapped (first and third in (−π, π]); at exact gimbal lock the
        third is set to zero (see :meth:`singularity_distance`).
        """
        key = ("euler", seq)
        if key not in self._cache:
            self._cache[key] = euler.angles(self.quaternion, seq)
        return self._cache[key]

    def euler_rate(self, seq: str = "ZYX") -> np.ndarray:
        """Euler-angle rates (rad/s), (N, 3): ``J(θ)⁻¹ ω_b``, analytic, not differenced."""
        key = ("rate", seq)
        if key not in self._cache:
            self._cache[key] = euler.rates(self.euler(seq), self.angular_velocity_body, seq)
        return self._cache[key]

    def euler_accel(self, seq: str = "ZYX") -> np.ndarray:
        """Euler-angle accelerations (rad/s²), (N, 3): ``J⁻¹(α_b − J̇ θ̇)``, analytic."""
        key = ("accel", seq)
        if key not in self._cache:
            self._cache[key] = euler.accelerations(
                self.euler(seq), self.angular_velocity_body, self.angular_acceleration_body, seq
            )
        return self._cache[key]

    def singularity_distance(self, seq: str = "ZYX") -> np.ndarray:
        """Distance to gimbal lock of ``seq`` (rad), (N,): 0 at lock, π/2 farthest."""
        return euler.singularity_distance(self.euler(seq), seq)


def _vec(name: str, v: Sequence[float], size: int = 3) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (size,):
        raise InputError(f"{name} must have shape ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} is not finite: {a.tolist()}")
    return a


def _prepare(
    trial: Trial,
    initial: InitialState | None,
    gravity: Sequence[float],
    gyro_bias: Sequence[float] | str | None,
    rest: tuple[float, float] | str | None,
    level: bool,
    start: float | None = None,
) -> tuple[Trial, InitialState, np.ndarray, dict[str, Any]]:
    if not isinstance(trial, Trial):
        raise InputError(f"trial must be a strapdown.Trial, got {type(trial).__name__}")
    initial = InitialState() if initial is None else initial
    if not isinstance(initial, InitialState):
        raise InputError(f"initial must be a strapdown.InitialState, got {type(initial).__name__}")
    g = _vec("gravity", gravity)
    gn = float(np.linalg.norm(g)) or STANDARD_GRAVITY
    info: dict[str, Any] = {}
    window = None
    if isinstance(rest, str):
        if rest != "auto":
            raise InputError(f"rest must be (t_start, t_end) in s, 'auto' or None, got {rest!r}")
        window = detect_rest(trial, gn)
    elif rest is not None:
        window = (float(rest[0]), float(rest[1]))
    if window is not None:
        info["rest_window_s"] = list(window)
    if isinstance(gyro_bias, str):
        if gyro_bias != "rest":
            raise InputError(f"gyro_bias must be a (3,) rad/s vector, 'rest' or None, got {gyro_bias!r}")
        bias = _gyro_bias(trial, window, gn)
    elif gyro_bias is not None:
        bias = _vec("gyro_bias", gyro_bias)
    else:
        bias = None
    if bias is not None:
        if trial.gyro is None:
            raise InputError("gyro_bias given but the trial has no 'gyro' channel")
        trial = trial.with_(gyro=trial.gyro - bias)
        info["gyro_bias_rad_s"] = bias.tolist()
    if level:
        q0 = level_orientation(trial, initial.orientation, g, window)
        initial = initial.with_(orientation=q0)
        info["levelled_orientation"] = q0.tolist()
    if start is not None:
        # Bias and levelling above used the whole trial (the rest may lie before the start).
        k = int(np.searchsorted(trial.time, float(start), side="left"))
        if k >= trial.n - 1:
            raise InputError(
                f"{trial.name or 'trial'}: start = {start} s leaves fewer than 2 samples "
                f"(trial ends at {trial.time[-1]} s)"
            )
        trial = trial.slice(k)
        info["start_sample"] = k
    if trial.gyro is None and initial.angular_velocity is None:
        raise InputError(
            f"{trial.name or 'trial'}: only angular acceleration is given, so the initial body "
            "angular velocity is needed (InitialState(angular_velocity=...))"
        )
    return trial, initial, g, info


def reconstruct(
    trial: Trial,
    initial: InitialState | None = None,
    method: str = "magnus4",
    gravity: Sequence[float] = DEFAULT_GRAVITY,
    *,
    alpha_window: float | None = None,
    gyro_bias: Sequence[float] | str | None = None,
    rest: tuple[float, float] | str | None = None,
    level_from_rest: bool = False,
    start: float | None = None,
) -> Reconstruction:
    """Reconstruct inertial kinematics from body-axis measurements (Becker's method).

    Parameters
    ----------
    trial : Trial
        Time (s), body acceleration (m/s², specific force or kinematic), and
        body angular velocity (rad/s) and/or angular acceleration (rad/s²).
    initial : InitialState, optional
        Position (m), velocity (m/s), orientation (wxyz, body → inertial) at
        ``trial.time[0]``; zeros and identity by default.
    method : {"magnus4", "rk4", "becker"}
        Attitude integrator (see :mod:`strapdown.attitude`).  Translation always
        uses the 4th-order same-instant scheme of :mod:`strapdown.translation`.
    gravity : (3,) m/s², inertial
        Gravity vector; default (0, 0, −9.80665) for z up.  Only used for
        ``accel_kind="specific_force"``.
    alpha_window : float, optional
        When α_b is not measured it is differentiated from ω_b: ``None`` uses a
        4th-order 5-point derivative, a window in seconds a Savitzky–Golay cubic
        smoothing derivative over that span (uniform sampling only).
    gyro_bias : (3,) rad/s, "rest" or None
        Constant gyro bias to subtract; ``"rest"`` estimates it as the mean gyro
        output over the rest window.  Off by default.
    rest : (t_start, t_end) s, "auto" or None
        Rest window for ``gyro_bias="rest"`` and ``level_from_rest``; ``"auto"``
        or None detects the rest at the start of the trial.  A window in which
        the body moves is an error.
    level_from_rest : bool
        Replace the initial roll and pitch by those that align the mean specific
        force at rest with −gravity; yaw is kept from ``initial.orientation``.
    start : float, optional
        Integrate from the first sample at or after this time (s); ``initial``
        is the state there.  Bias and levelling still use the rest window of the
        whole trial, so a trial can be integrated from the start of movement with
        the bias of the rest before it.

    Returns
    -------
    Reconstruction

    Examples
    --------
    >>> import strapdown as sd
    >>> sc = sd.scenarios.get("coning", rate_hz=100.0, duration_s=1.0)
    >>> rec = sd.reconstruct(sc.trial, sc.initial)
    >>> float(sd.quaternion.angle_between(rec.quaternion, sc.truth.quaternion).max()) < 1e-7
    True
    """
    if method not in attitude.METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {attitude.METHODS}")
    trial, initial, g, info = _prepare(trial, initial, gravity, gyro_bias, rest, level_from_rest, start)
    t = trial.time
    # Column-major (N, 3) copies: every step below works column by column, and
    # contiguous columns make the whole pipeline about twice as fast at N = 1e6.
    col = lambda a: None if a is None else np.asfortranarray(a)  # noqa: E731
    rates = attitude.body_rates(
        t, col(trial.gyro), col(trial.angular_accel), initial.angular_velocity, _alpha_estimator(alpha_window)
    )
    check_finite("angular_accel (estimated)", rates.alpha, trial.name)
    # Step 2: orientation quaternion, norm carried.
    q = attitude.integrate(initial.orientation, rates, method)
    qn = quat.norm(q)
    # Step 3: direction cosines (Euler angles on demand).
    c = quat.to_dcm(q)
    # Step 4: to inertial axes.
    a = translation.inertial_acceleration(c, col(trial.accel), trial.accel_kind, g)
    w_i = translation.rotate(c, rates.omega)
    al_i = translation.rotate(c, rates.alpha)
    # Step 5: velocity and position.
    v, p = translation.integrate(t, a, initial.velocity, initial.position)
    settings = {
        "method": method,
        "gravity_m_s2": g.tolist(),
        "accel_kind": trial.accel_kind,
        "alpha_window_s": alpha_window,
        "gyro_bias": gyro_bias if isinstance(gyro_bias, str) or gyro_bias is None else list(map(float, gyro_bias)),
        "rest": rest if isinstance(rest, str) or rest is None else [float(rest[0]), float(rest[1])],
        "level_from_rest": bool(level_from_rest),
        "start_s": None if start is None else float(start),
        **info,
    }
    return Reconstruction(
        time=t,
        position=p,
        velocity=v,
        acceleration=a,
        quaternion=q,
        quaternion_norm=qn,
        dcm=c,
        angular_velocity=w_i,
        angular_acceleration=al_i,
        angular_velocity_body=rates.omega,
        angular_acceleration_body=rates.alpha,
        method=method,
        gravity=g,
        trial=trial,
        initial=initial,
        settings=settings,
    )


def integrate_euler(
    trial: Trial,
    initial: InitialState | None = None,
    seq: str = "ZYX",
    *,
    threshold_rad: float = math.radians(1.0),
    alpha_window: float | None = None,
    gyro_bias: Sequence[float] | str | None = None,
    rest: tuple[float, float] | str | None = None,
) -> euler.EulerIntegration:
    """Integrate Euler-angle rates from body rates — the path quaternions replace.

    Same inputs as :func:`reconstruct`; ``θ̇ = J(θ)⁻¹ ω_b`` is integrated with RK4
    at the sample step from the initial orientation's angles.  Near gimbal lock
    (middle angle ±90° for Tait–Bryan, 0/180° for proper sequences) the
    equations are singular: samples closer than ``threshold_rad`` are flagged in
    ``.singular`` and the angles' error grows by orders of magnitude, while the
    quaternion path of :func:`reconstruct` is unaffected.
    """
    euler.check_sequence(seq)
    trial, initial, _, _ = _prepare(trial, initial, DEFAULT_GRAVITY, gyro_bias, rest, False)
    rates = attitude.body_rates(
        trial.time, trial.gyro, trial.angular_accel, initial.angular_velocity, _alpha_estimator(alpha_window)
    )
    theta0 = euler.angles(np.asarray(initial.orientation)[None], seq)[0]
    return euler.integrate(trial.time, rates.omega, rates.at(0.5), theta0, seq, threshold_rad)
