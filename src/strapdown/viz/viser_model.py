"""The trial and its reconstructions as the viser app shares them between tabs.

No viser import here: this is the engine-facing half of the app.  One
:class:`Model` per server holds the loaded trial; each browser tab asks it for
the :class:`Result` of its own :class:`Settings`.  Results are cached (a few,
least recently used) so tabs with the same settings share one reconstruction,
and the slow Euler-angle integration (a per-sample loop in the engine) runs in a
background thread so a long trial is on screen before it finishes.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from .. import quaternion as quat
from ..trial import InputError
from . import scene

__all__ = ["Settings", "Result", "Model", "CHANNELS", "METHODS", "SEQUENCES", "DEFAULT_GRAVITY"]

METHODS = ("magnus4", "rk4", "becker")
SEQUENCES = ("ZYX", "XYZ", "ZXY", "YXZ", "XZY", "YZX", "ZXZ", "ZYZ", "XYX", "zyx", "xyz")
DEFAULT_GRAVITY = (0.0, 0.0, -9.80665)


@dataclass(frozen=True)
class Settings:
    """What a tab chose for its reconstruction (hashable: it is the cache key).

    Attributes
    ----------
    method : str
        Attitude integrator: ``"magnus4"``, ``"rk4"`` or ``"becker"``.
    seq : str
        Euler sequence (scipy string) for angles, gimbal and Euler integration.
    accel_kind : str or None
        Override of the trial's accel kind; None keeps what was recorded.
    gravity_on : bool
        Use the trial's gravity (True) or zero gravity (False).
    bias : str
        ``"off"`` or ``"rest"`` (subtract the mean gyro over the rest window).
    rest_s : float
        Length of the rest window at the start (s); 0 lets the engine detect it.
    """

    method: str = "magnus4"
    seq: str = "ZYX"
    accel_kind: str | None = None
    gravity_on: bool = True
    bias: str = "off"
    rest_s: float = 0.0


@dataclass(eq=False)
class Result:
    """One reconstruction, prepared once for every tab that shows it.

    Attributes
    ----------
    settings : Settings
    rec : strapdown.Reconstruction
        Full resolution.
    angles : (N, 3) rad
        Euler angles of ``rec`` in ``settings.seq``.
    lock : (N,) rad
        Distance to gimbal lock of ``angles``.
    path : scene.DisplayPath
        Trajectory decimated for drawing.
    truth_q : (N, 4) wxyz or None
        True orientation (scenario or synthetic file).
    err_quat : (N,) rad or None
        Attitude error of the quaternion path against the truth.
    euler : EulerIntegration or None
        Filled in by a background thread (``euler_error`` is set with it).
    euler_error : (N,) rad or None
        Attitude error of the Euler-integrated path against the truth, or
        against the quaternion path when the trial has no truth.
    """

    settings: Settings
    rec: Any
    angles: np.ndarray
    lock: np.ndarray
    path: scene.DisplayPath
    truth_q: np.ndarray | None = None
    err_quat: np.ndarray | None = None
    euler: Any = None
    euler_error: np.ndarray | None = None
    euler_failed: str | None = None
    _waiters: list | None = None  # callbacks waiting for the Euler thread (None: not started)

    @property
    def time(self) -> np.ndarray:
        """Sample instants (s), (N,)."""
        return self.rec.time


def _angle_error(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between orientations (N, 4), unit-normalised first."""
    return quat.angle_between(quat.normalize(q), quat.normalize(ref))


# name -> (labels, getter(result) -> (N, k) array or None, unit)
def _deg(a):
    return None if a is None else np.degrees(a)


CHANNELS: dict[str, tuple[tuple[str, ...], Callable[[Result], np.ndarray | None], str]] = {
    "raw: accel (body)": (("x", "y", "z"), lambda r: r.rec.trial.accel, "m/s²"),
    "raw: gyro (body)": (("x", "y", "z"), lambda r: r.rec.trial.gyro, "rad/s"),
    "raw: angular accel (body)": (("x", "y", "z"), lambda r: r.rec.angular_acceleration_body, "rad/s²"),
    "position": (("x", "y", "z"), lambda r: r.rec.position, "m"),
    "velocity": (("x", "y", "z"), lambda r: r.rec.velocity, "m/s"),
    "acceleration (inertial)": (("x", "y", "z"), lambda r: r.rec.acceleration, "m/s²"),
    "angular velocity (inertial)": (("x", "y", "z"), lambda r: r.rec.angular_velocity, "rad/s"),
    "quaternion": (("w", "x", "y", "z"), lambda r: r.rec.quaternion, ""),
    "quaternion norm − 1": (("|q|−1",), lambda r: (r.rec.quaternion_norm - 1.0)[:, None], ""),
    "Euler angles": (("θ1", "θ2", "θ3"), lambda r: np.degrees(r.angles), "deg"),
    "Euler rates": (("θ̇1", "θ̇2", "θ̇3"), lambda r: np.degrees(r.rec.euler_rate(r.settings.seq)), "deg/s"),
    "distance to gimbal lock": (("distance",), lambda r: np.degrees(r.lock)[:, None], "deg"),
    "attitude error (quaternion vs Euler path)": (
        ("quaternion", "Euler"),
        lambda r: None if r.euler_error is None else np.degrees(np.stack(
            [r.err_quat if r.err_quat is not None else np.zeros(len(r.time)), r.euler_error], axis=1)),
        "deg",
    ),
}


def _lower_priority() -> None:
    """Worker-process initializer: be nice to the interactive parts (POSIX only)."""
    import os

    if hasattr(os, "nice"):
        os.nice(19)


class Model:
    """The loaded trial and its cached reconstructions (thread-safe).

    Parameters
    ----------
    loaded : strapdown.io.Loaded
        Trial, initial state, optional truth and meta.
    reconstruct, integrate_euler : callables, optional
        The engine's ``sd.reconstruct`` / ``sd.integrate_euler`` (injected so tests
        can count calls; default: the engine's).
    max_points : int
        Points drawn for a trajectory (display only).
    cache_size : int
        Reconstructions kept (each is ≈ 300 bytes × N).
    """

    def __init__(self, loaded: Any, *, reconstruct: Callable | None = None,
                 integrate_euler: Callable | None = None, max_points: int = 4000,
                 cache_size: int = 3) -> None:
        from ..reconstruct import integrate_euler as _ie, reconstruct as _rc

        # The engine's Euler integration is a per-sample Python loop (≈ 10 µs/sample):
        # in a thread it would hold the GIL for seconds and starve playback, so the
        # engine's own function runs in a worker process instead.
        self._euler_in_process = integrate_euler is None or integrate_euler is _ie
        self._pool: Any = None
        reconstruct = reconstruct or _rc
        integrate_euler = integrate_euler or _ie
        self.loaded = loaded
        self.trial = loaded.trial
        self.initial = loaded.initial
        self.truth = loaded.truth
        self._reconstruct = reconstruct
        self._integrate_euler = integrate_euler
        self.max_points = max_points
        self._cache: OrderedDict[Settings, Result] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()
        self._euler_threads: dict[Settings, threading.Thread] = {}
        meta = dict(getattr(loaded, "meta", {}) or {})
        g = meta.get("gravity_m_s2", meta.get("gravity"))
        self.gravity = tuple(float(x) for x in g) if g is not None else DEFAULT_GRAVITY
        seq = meta.get("euler_seq", meta.get("seq", "ZYX"))
        method = meta.get("method", "magnus4")
        self.default_settings = Settings(
            method=method if method in METHODS else "magnus4",
            seq=seq if isinstance(seq, str) and len(seq) == 3 else "ZYX",
        )
        self.layout: scene.Layout | None = None

    @property
    def name(self) -> str:
        """Label of the trial (file or scenario name)."""
        return self.trial.name or "trial"

    def _run(self, s: Settings) -> Result:
        trial = self.trial
        if s.accel_kind is not None and s.accel_kind != trial.accel_kind:
            trial = trial.with_(accel_kind=s.accel_kind)
        gravity = self.gravity if s.gravity_on else (0.0, 0.0, 0.0)
        kw: dict[str, Any] = {}
        if s.bias == "rest":
            kw["gyro_bias"] = "rest"
            kw["rest"] = (float(trial.time[0]), float(trial.time[0]) + s.rest_s) if s.rest_s > 0 else "auto"
        elif s.bias != "off":
            raise InputError(f"unknown bias removal {s.bias!r} (off or rest)")
        rec = self._reconstruct(trial, self.initial, method=s.method, gravity=gravity, **kw)
        angles = rec.euler(s.seq)
        lock = scene.lock_distance(angles, s.seq)
        path = scene.display_path(rec.position, self.max_points)
        truth_q = err = None
        if self.truth is not None and getattr(self.truth, "quaternion", None) is not None:
            truth_q = np.asarray(self.truth.quaternion, float)
            if truth_q.shape == rec.quaternion.shape:
                err = _angle_error(rec.quaternion, truth_q)
            else:
                truth_q = None
        return Result(s, rec, angles, lock, path, truth_q, err)

    def result(self, settings: Settings) -> Result:
        """The result of ``settings`` (computed once, then cached).

        Raises
        ------
        strapdown.InputError, ValueError
            When the engine rejects the settings; nothing is cached then, so the
            caller keeps showing its last good result.
        """
        with self._lock:
            if settings in self._cache:
                self._cache.move_to_end(settings)
                return self._cache[settings]
        res = self._run(settings)  # outside the lock: other tabs keep playing meanwhile
        with self._lock:
            self._cache[settings] = res
            self._cache.move_to_end(settings)
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
            if self.layout is None:
                p = res.path.points
                idx = res.path.index
                self.layout = scene.layout_for(p, res.rec.velocity[idx], res.rec.acceleration[idx])
        return res

    def start_euler(self, res: Result, done: Callable[[Result], None] | None = None) -> None:
        """Integrate Euler angles for ``res`` in a background thread, then call ``done(res)``."""
        with self._lock:
            finished = res.euler is not None or res.euler_failed is not None
            if not finished:
                started = res._waiters is not None
                if res._waiters is None:
                    res._waiters = []
                if done is not None:
                    res._waiters.append(done)
                if started:
                    return
        if finished:
            if done is not None:
                done(res)
            return

        def work() -> None:
            s = res.settings
            try:
                kw: dict[str, Any] = {}
                if s.bias == "rest":
                    kw = {"gyro_bias": "rest", "rest": res.rec.settings.get("rest_window_s", "auto")}
                    if isinstance(kw["rest"], list):
                        kw["rest"] = tuple(kw["rest"])
                if self._euler_in_process and self.trial.n > 20_000:
                    eul = self._process_pool().submit(
                        self._integrate_euler, self.trial, self.initial, seq=s.seq, **kw).result()
                else:
                    eul = self._integrate_euler(self.trial, self.initial, seq=s.seq, **kw)
                ref = res.truth_q if res.truth_q is not None else res.rec.quaternion
                res.euler_error = _angle_error(eul.quaternion, ref)
                res.euler = eul
            except Exception as exc:  # noqa: BLE001 - shown in the GUI, not fatal for the scene
                res.euler_failed = f"{type(exc).__name__}: {exc}"
            with self._lock:
                waiters, res._waiters = list(res._waiters or ()), []
            for cb in waiters:
                cb(res)

        threading.Thread(target=work, name="euler-integration", daemon=True).start()

    def _process_pool(self) -> Any:
        with self._lock:
            if self._pool is None:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                # spawn, not fork: forking a process with viser's threads running is unsafe.
                # Lowest priority: the browser and the playback thread come first on a small machine.
                self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_lower_priority)
            return self._pool

    def close(self) -> None:
        """Stop background work (the Euler worker process, if any)."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()  # our own worker, by handle: a running task is not cancellable otherwise

    def with_default(self, **changes: Any) -> Settings:
        """The default settings with fields replaced."""
        return replace(self.default_settings, **changes)
