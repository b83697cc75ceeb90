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
import os
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from . import attitude, euler, translation
from . import quaternion as quat
from .aids import detect_rest, gyro_bias as _gyro_bias, level_orientation
from .sampled import Hermite, node_derivative
from .trial import InitialState, InputError, Trial, check_finite

__all__ = ["Reconstruction", "reconstruct", "integrate_euler", "STANDARD_GRAVITY", "DEFAULT_GRAVITY"]

STANDARD_GRAVITY = 9.80665
#: Inertial gravity vector (m/s²) for a z-up inertial frame.
DEFAULT_GRAVITY = (0.0, 0.0, -STANDARD_GRAVITY)


# --- Running the pipeline on two cores ---------------------------------------------
# Every step is local in time except the chaining of quaternions and the sums
# for velocity and position.  So the trial is cut into spans that share their
# boundary sample; each span runs the whole pipeline on its samples plus a
# margin of _CONTEXT samples (enough for every stencil, so interior values are
# computed exactly as without cutting), starting from identity / zero; the spans
# are then stitched with one quaternion product and one vector sum each.  numpy
# releases the GIL in its loops, so two spans on two threads take ~0.55× the
# time of one (measured at N = 1e6 here).
_CONTEXT = 4  # samples: the widest stencil (6-point polynomial) reaches 2 back, 3 ahead
_PARALLEL_MIN = 200_000
_POOL = None


def _keep_freed_memory() -> None:
    """Ask glibc to keep freed memory for reuse instead of returning it to the OS.

    A 1M-sample reconstruction allocates ~1 GB of short-lived arrays; with
    glibc's defaults each comes from fresh pages, and the page faults cost 0.2 s
    of a 0.43 s run here (measured: 35,000 minor faults per run; with this, 2).
    The price is up to 256 MiB of freed memory kept by the process.  Set
    ``STRAPDOWN_NO_MALLOPT=1`` to leave malloc alone.  No-op off glibc.
    """
    global _MALLOPT_DONE
    if _MALLOPT_DONE or os.environ.get("STRAPDOWN_NO_MALLOPT"):
        return
    _MALLOPT_DONE = True
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_top_pad, m_mmap_threshold = -1, -2, -3
        libc.mallopt(m_mmap_threshold, 32 << 20)  # glibc's maximum: arrays ≤ 32 MiB come from the heap
        libc.mallopt(m_trim_threshold, 256 << 20)  # keep at most 256 MiB free at the heap top
        libc.mallopt(m_top_pad, 16 << 20)
    except (OSError, AttributeError):
        pass


_MALLOPT_DONE = False


def _pool():
    """One long-lived worker thread (creating a pool per call would cost more than it saves)."""
    global _POOL
    if _POOL is None:
        from concurrent.futures import ThreadPoolExecutor

        _POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="strapdown")
    return _POOL


def _spans(n: int) -> list[tuple[int, int]]:
    """Sample ranges [s, e] (inclusive, consecutive spans share e = next s)."""
    if n < _PARALLEL_MIN:
        return [(0, n - 1)]
    mid = int(n * 0.52)  # the later span also stitches its quaternions: give it a little less
    return [(0, mid), (mid, n - 1)]


def _run_serial(spans, fn) -> None:
    for sp in spans:
        fn(sp)


def _run_parallel(spans, fn) -> None:
    jobs = [_pool().submit(fn, sp) for sp in spans[1:]]
    fn(spans[0])
    for j in jobs:
        j.result()


class _Outputs:
    """Preallocated result arrays that the spans fill in place (F order, (N, 3))."""

    def __init__(self, n: int, euler_seq: str | None):
        f3 = lambda: np.empty((n, 3), order="F")  # noqa: E731
        self.omega, self.alpha = f3(), f3()
        self.quaternion = np.empty((n, 4), order="F")
        self.quaternion_norm = np.empty(n)
        self.dcm9 = np.empty((3, 3, n))
        self.acceleration, self.velocity, self.position = f3(), f3(), f3()
        self.angular_velocity, self.angular_acceleration = f3(), f3()
        self.euler_seq = euler_seq
        self.euler = None if euler_seq is None else f3()
        self._stitched: dict[int, int] = {}  # span start → first sample still relative


def _context(sp: tuple[int, int], n: int) -> tuple[int, int]:
    s, e = sp
    return max(s - _CONTEXT, 0), min(e + 1 + _CONTEXT, n)


def _attitude_span(sp, t, omega, alpha_meas, from_alpha, method, q0, out: _Outputs) -> None:
    """Steps 1–2 on samples [s, e]: ω, α at the samples, increments, quaternions relative to q_s."""
    s, e = sp
    a, b = _context(sp, t.shape[0])
    tt = t[a:b]
    w = np.asfortranarray(omega[a:b])  # column-major: see reconstruct()
    al = np.asfortranarray(alpha_meas[a:b]) if alpha_meas is not None else node_derivative(tt, w)
    rates = attitude.BodyRates(tt, w, al, from_alpha)
    dq = attitude.increments(rates, method)[s - a : e - a]
    # A later span starts from identity and leaves its shared first sample to the span before.
    k = 0 if s == 0 else 1
    start = np.asarray(q0, dtype=float) if s == 0 else np.array([1.0, 0.0, 0.0, 0.0])
    quat.cumulative_product(start, dq, out=out.quaternion[s + k : e + 1], include_first=(k == 0))
    out.omega[s + k : e + 1] = w[s - a + k : e - a + 1]
    out.alpha[s + k : e + 1] = al[s - a + k : e - a + 1]


def _stitch_attitude(spans, out: _Outputs, upto: int | None = None) -> None:
    """q on a later span = q at its first sample (from the span before) ⊗ its relative q.

    With ``upto``, only the first ``upto`` samples after each boundary (the context
    the span before needs); :func:`_kinematics_span` does the rest in parallel.
    """
    for s, e in spans[1:]:
        hi = e + 1 if upto is None else min(s + 1 + upto, e + 1)
        out.quaternion[s + 1 : hi] = quat.multiply(out.quaternion[s], out.quaternion[s + 1 : hi])
        out._stitched[s] = hi


def _kinematics_span(sp, t, acc_b, accel_kind, g, out: _Outputs) -> None:
    """Steps 3–5 on [s, e]: DCM, Euler angles, inertial axes, v and p relative to sample s."""
    s, e = sp
    n = t.shape[0]
    a, b = _context(sp, n)
    q = out.quaternion
    done = out._stitched.get(s)
    if done is not None and done < e + 1:
        q[done : e + 1] = quat.multiply(q[s], q[done : e + 1])
    hi = e + 1 if e == n - 1 else e  # the shared boundary sample is written by the later span
    # DCM straight into the result for [s, hi); the few context samples on each side
    # (needed only for the slopes of a(t)) get their own small DCMs.
    quat.to_dcm(q[s:hi], out=out.dcm9[:, :, s:hi], norm_out=out.quaternion_norm[s:hi])
    c = np.moveaxis(out.dcm9[:, :, s:hi], -1, 0)
    translation.rotate(c, out.omega[s:hi], out=out.angular_velocity[s:hi])
    translation.rotate(c, out.alpha[s:hi], out=out.angular_acceleration[s:hi])
    if out.euler is not None:
        euler.angles_from_dcm(c, q[s:hi], out.euler_seq, out=out.euler[s:hi])
    f = np.asfortranarray(acc_b[a:b])
    acc_i = np.empty((b - a, 3), order="F")
    for lo, up, dcm in ((a, s, None), (s, hi, c), (hi, b, None)):
        if up > lo:
            dcm = quat.to_dcm(q[lo:up]) if dcm is None else dcm
            translation.inertial_acceleration(dcm, f[lo - a : up - a], accel_kind, g, out=acc_i[lo - a : up - a])
    out.acceleration[s:hi] = acc_i[s - a : hi - a]
    # Velocity and position relative to sample s, with v(t_s) = 0; the span's true
    # v(t_s), p(t_s) and v(t_s)(t − t_s) are added when stitching.  Sample s itself
    # belongs to the span before (it is 0 relative to this span).
    interp = Hermite(t[a:b], acc_i)
    dv = interp.increments(s - a, e - a)
    v_rel = np.empty((e - s + 1, 3), order="F")
    v_rel[0] = 0.0
    np.cumsum(dv, axis=0, out=v_rel[1:])
    dp = interp.double_increments(v_rel[:-1], s - a, e - a)
    np.cumsum(dp, axis=0, out=out.position[s + 1 : e + 1])
    out.velocity[s + 1 : e + 1] = v_rel[1:]
    if s == 0:
        out.velocity[0] = 0.0
        out.position[0] = 0.0


def _stitch_translation(spans, t, out: _Outputs, v0, p0) -> None:
    """Absolute v and p: add each span's starting v, p and v (t − t_s), in order."""
    vs = np.asarray(v0, dtype=float)
    ps = np.asarray(p0, dtype=float)
    for s, e in spans:
        k = 0 if s == 0 else 1
        if s > 0:
            vs, ps = out.velocity[s].copy(), out.position[s].copy()  # absolute: stitched already
        v = out.velocity[s + k : e + 1]
        p = out.position[s + k : e + 1]
        p += ps
        for i in range(3):
            if vs[i] != 0.0:
                p[:, i] += vs[i] * (t[s + k : e + 1] - t[s])
        v += vs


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

    def to_arrow(self, seq: str = "ZYX"):
        """Every channel as a pyarrow Table (CSV column names, units in field metadata): :func:`strapdown.tables.reconstruction_table`."""
        from .tables import reconstruction_table
        return reconstruction_table(self, seq)

    def to_pandas(self, seq: str = "ZYX"):
        """:meth:`to_arrow` as a pandas DataFrame (optional extra ``pandas``)."""
        from .tables import to_pandas
        return to_pandas(self.to_arrow(seq))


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
    euler_seq: str | None = "ZYX",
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
    euler_seq : str or None
        Euler sequence whose angles are computed with the reconstruction
        (Becker's step 3); any other sequence is computed on first request by
        :meth:`Reconstruction.euler`.  None skips it.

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
    if euler_seq is not None:
        euler.check_sequence(euler_seq)
    trial, initial, g, info = _prepare(trial, initial, gravity, gyro_bias, rest, level_from_rest, start)
    t = trial.time
    n = t.shape[0]
    # Every step works column by column; the spans copy their slices to column-major
    # (N, 3) arrays, in parallel, which makes the pipeline about twice as fast at N = 1e6.
    acc_b = trial.accel
    alpha_meas = trial.angular_accel
    # Step 1: body angular velocity (integrated from α if that is all we have).
    if trial.gyro is not None:
        omega, from_alpha = trial.gyro, False
    else:
        omega = attitude.omega_from_alpha(t, np.asfortranarray(alpha_meas), initial.angular_velocity)
        from_alpha = True
    if alpha_meas is None and alpha_window is not None:
        alpha_meas = _alpha_estimator(alpha_window)(t, omega)  # global: its window may be long
    spans = _spans(n)
    if len(spans) > 1:
        _keep_freed_memory()
    out = _Outputs(n, euler_seq)
    run = _run_parallel if len(spans) > 1 else _run_serial
    # Steps 1–2 per span: rates between samples, increments, chained quaternions.
    run(spans, lambda sp: _attitude_span(sp, t, omega, alpha_meas, from_alpha, method, initial.orientation, out))
    _stitch_attitude(spans, out, upto=_CONTEXT)
    check_finite("angular_accel (estimated)", out.alpha, trial.name)
    # Steps 3–5 per span: DCM, Euler angles, inertial axes, velocity and position.
    run(spans, lambda sp: _kinematics_span(sp, t, acc_b, trial.accel_kind, g, out))
    _stitch_translation(spans, t, out, initial.velocity, initial.position)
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
    cache = {} if euler_seq is None else {("euler", euler_seq): out.euler}
    return Reconstruction(
        time=t,
        position=out.position,
        velocity=out.velocity,
        acceleration=out.acceleration,
        quaternion=out.quaternion,
        quaternion_norm=out.quaternion_norm,
        dcm=np.moveaxis(out.dcm9, -1, 0),
        angular_velocity=out.angular_velocity,
        angular_acceleration=out.angular_acceleration,
        angular_velocity_body=out.omega,
        angular_acceleration_body=out.alpha,
        method=method,
        gravity=g,
        trial=trial,
        initial=initial,
        settings=settings,
        _cache=cache,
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
