"""A trial and its reconstruction as a rerun recording (rerun-sdk 0.41).

What is logged (entity paths are module constants so tests and users can rely on them)::

    world                       view coordinates: right-handed, z up (static)
    world/trajectory            reconstructed path, line strip (static, decimated for display)
    world/truth_trajectory      exact path when truth is known (static)
    world/body                  Transform3D translation per sample: where the body is
    world/body/frame            Transform3D rotation per sample + TransformAxes3D: the body frame
    world/body/frame/mesh       the body mesh from ``assets/`` (static, display-scaled)
    world/body/velocity         arrow at the body, inertial velocity × a stated display scale
    world/body/acceleration     arrow at the body, inertial acceleration × a stated display scale
    world/body/euler            static offset beside the body (attitude comparison)
    world/body/euler/frame      Transform3D rotation per sample from Euler-angle integration + mesh
    plots/...                   every time series, one entity per quantity, names + units per series

The pose is split into a translation parent and a rotation child so the arrows hang off the
body's position in inertial axes without repeating the position per arrow: at a million samples
every per-sample entity costs ≈ 40 B/row of row-id and timeline columns before its values.

Two timelines: ``time`` (duration; int64 ns, so float seconds are never truncated) and
``sample`` (sequence index).  Every per-sample entity is sent with :func:`rerun.send_columns`
in blocks of :data:`CHUNK_ROWS` rows (the viewer's "live" chunk size), never with per-row
``rr.log`` (≈ 70 µs a call); only static data goes through ``rr.log``.

Quaternions are scalar first inside strapdown and scalar last in rerun: the one conversion is
:func:`strapdown.quaternion.to_xyzw`, here at the edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .. import quaternion as quat
from . import assets, scene

__all__ = [
    "euler_for",
    "APP_ID",
    "CHUNK_ROWS",
    "TIMELINES",
    "SERIES",
    "log_reconstruction",
    "blueprint",
    "new_recording",
    "save_rrd",
    "serve_grpc",
    "time_ns",
]

APP_ID = "strapdown"
CHUNK_ROWS = 8192
"""Rows per ``send_columns`` call: ≈ 0.2–0.5 MB per chunk, near rerun's LIVE profile
(4096 rows / 384 KiB) while halving the per-call overhead at a million samples."""
TIMELINES = ("time", "sample")
MAX_LINE_VERTICES = 20_000
"""The static trajectory line is decimated to at most this many vertices (display only)."""

WORLD = "world"
TRAJECTORY = "world/trajectory"
TRUTH_TRAJECTORY = "world/truth_trajectory"
BODY = "world/body"
BODY_FRAME = "world/body/frame"
BODY_MESH = "world/body/frame/mesh"
VELOCITY_ARROW = "world/body/velocity"
ACCEL_ARROW = "world/body/acceleration"
BODY_LABEL = "world/body/label"
EULER_BODY = "world/body/euler"
EULER_FRAME = "world/body/euler/frame"
EULER_MESH = "world/body/euler/frame/mesh"

_RGB = [(220, 60, 50), (60, 170, 75), (50, 100, 220)]
_W = (140, 140, 140)

Body = Literal["sensor_box", "head"]


@dataclass(frozen=True)
class Series:
    """One plotted quantity: entity path, a label per component (with unit), colours."""

    path: str
    names: tuple[str, ...]
    colors: tuple[tuple[int, int, int], ...]


def _xyz(path: str, what: str, unit: str) -> Series:
    return Series(path, tuple(f"{what} {a} ({unit})" for a in "xyz"), tuple(_RGB))


def _euler_names(seq: str, what: str, unit: str) -> tuple[str, ...]:
    return tuple(f"{what} θ{i + 1} about {seq[i]} ({unit})" for i in range(3))


def series_table(seq: str = "ZYX") -> dict[str, Series]:
    """Every time series of the recording, keyed by a short name.

    Units are SI and part of every series name; body channels are in sensor (body)
    axes, the rest in inertial (world) axes unless the name says otherwise.
    """
    t = {
        "accel": _xyz("plots/body/accelerometer", "accel", "m/s²"),
        "gyro": _xyz("plots/body/gyroscope", "ω body", "rad/s"),
        "angular_accel": _xyz("plots/body/angular_accel", "α body", "rad/s²"),
        "magnetometer": _xyz("plots/body/magnetometer", "B body", "µT"),
        "position": _xyz("plots/inertial/position", "p", "m"),
        "velocity": _xyz("plots/inertial/velocity", "v", "m/s"),
        "acceleration": _xyz("plots/inertial/acceleration", "a", "m/s²"),
        "angular_velocity": _xyz("plots/inertial/angular_velocity", "ω", "rad/s"),
        "angular_acceleration": _xyz("plots/inertial/angular_acceleration", "α", "rad/s²"),
        "quaternion": Series(
            "plots/attitude/quaternion",
            ("q w (1)", "q x (1)", "q y (1)", "q z (1)"),
            (_W, *_RGB),
        ),
        "quaternion_norm": Series("plots/attitude/quaternion_norm", ("|q| carried (1)",), (_W,)),
        "euler": Series(f"plots/euler/{seq}/angles", _euler_names(seq, "angle", "rad"), tuple(_RGB)),
        "euler_rate": Series(f"plots/euler/{seq}/rates", _euler_names(seq, "rate", "rad/s"), tuple(_RGB)),
        "euler_accel": Series(
            f"plots/euler/{seq}/accelerations", _euler_names(seq, "accel", "rad/s²"), tuple(_RGB)
        ),
        "singularity_distance": Series(
            f"plots/compare/{seq}/singularity_distance",
            (
                f"distance to {seq} gimbal lock, quaternion attitude (rad)",
                f"distance to {seq} gimbal lock, Euler-integrated angles (rad)",
            ),
            ((50, 100, 220), (230, 140, 30)),
        ),
        "euler_integrated": Series(
            f"plots/compare/{seq}/euler_integrated_angles",
            _euler_names(seq, "Euler-integrated", "rad"),
            tuple(_RGB),
        ),
        "euler_attitude_gap": Series(
            f"plots/compare/{seq}/attitude_gap",
            ("rotation angle Euler-integrated vs quaternion (rad)",),
            ((230, 140, 30),),
        ),
        "position_error": Series("plots/error/position", ("|p − p_true| (m)",), ((200, 40, 40),)),
        "attitude_error": Series("plots/error/attitude", ("angle(q, q_true) (rad)",), ((200, 40, 40),)),
    }
    return t


SERIES = series_table()
"""The series for the default sequence ``"ZYX"`` (see :func:`series_table`)."""


def time_ns(t: np.ndarray) -> np.ndarray:
    """Seconds (N,) → ``timedelta64[ns]`` (N,), rounded: rerun truncates float seconds."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64).astype("timedelta64[ns]")


class _Sender:
    """Sends per-sample columns in blocks of :data:`CHUNK_ROWS` on both timelines."""

    def __init__(self, t: np.ndarray, recording: rr.RecordingStream | None, chunk_rows: int):
        self.ns = time_ns(t)
        self.seq = np.arange(len(self.ns), dtype=np.int64)
        self.n = len(self.ns)
        self.rec = recording
        self.rows = int(chunk_rows)

        # The index columns are the same for every entity: build them once per block.
        self.blocks = [
            (
                slice(s, min(self.n, s + self.rows)),
                [
                    rr.TimeColumn("time", duration=self.ns[s : s + self.rows]),
                    rr.TimeColumn("sample", sequence=self.seq[s : s + self.rows]),
                ],
            )
            for s in range(0, self.n, self.rows)
        ]

    def send(self, path: str, make: Callable[..., Any], **arrays: np.ndarray) -> None:
        for sl, idx in self.blocks:
            cols = make(**{k: v[sl] for k, v in arrays.items()})
            rr.send_columns(path, indexes=idx, columns=cols, recording=self.rec)

    def scalars(self, s: Series, values: np.ndarray) -> None:
        v = np.asarray(values, dtype=float).reshape(self.n, -1)
        if v.shape[1] != len(s.names):
            raise ValueError(f"{s.path}: {v.shape[1]} components for {len(s.names)} names")
        # Names/colours are static so they cost nothing per row; MinMax keeps spikes visible
        # when a million samples are aggregated into a plot a few thousand pixels wide.
        rr.log(
            s.path,
            rr.SeriesLines(names=list(s.names), colors=list(s.colors), aggregation_policy="MinMax"),
            static=True,
            recording=self.rec,
        )
        self.send(s.path, rr.Scalars.columns, scalars=v)


def _decimate(points: np.ndarray, max_vertices: int = MAX_LINE_VERTICES) -> np.ndarray:
    """Evenly spaced vertices (first and last kept) so the static line stays light in the viewer."""
    return points[scene.decimate_indices(len(points), max_vertices)]


def _nice_scale(max_len: float, target: float) -> float:
    """A 1-2-5 display factor (s or s²) so the longest arrow is at most ``target`` m."""
    if not np.isfinite(max_len) or max_len <= 0:
        return 1.0
    raw = target / max_len
    exp = np.floor(np.log10(raw))
    for m in (5.0, 2.0, 1.0):
        if m * 10**exp <= raw:
            return float(m * 10**exp)
    return float(10**exp)


def _log_mesh(path: str, mesh: assets.Mesh, scale: float, recording: rr.RecordingStream | None) -> None:
    """Static mesh at ``path``, uniformly scaled for display (the file stays in metres)."""
    rr.log(path, rr.Transform3D(scale=[scale] * 3), static=True, recording=recording)
    rr.log(
        path,
        rr.Mesh3D(
            vertex_positions=mesh.vertices,
            triangle_indices=mesh.faces,
            vertex_normals=assets.vertex_normals(mesh),
            vertex_colors=mesh.vertex_colors,
        ),
        static=True,
        recording=recording,
    )


def display_size(position: np.ndarray, mesh: assets.Mesh) -> tuple[float, float]:
    """Drawn body size (m) and the mesh scale factor for a path ``position`` (N, 3) m.

    Real size for trials that stay near a point; about 1/10 of the path for long ones,
    so the body stays visible next to its trajectory.
    """
    extent = float(np.max(np.ptp(np.asarray(position, dtype=float), axis=0)))
    native = float(np.max(np.ptp(mesh.vertices, axis=0)))
    size = max(native, 0.1 * extent)
    return size, size / native


def _display_unit_quaternion(q_wxyz: np.ndarray) -> np.ndarray:
    """Unit xyzw for rerun transforms; the carried (non-unit) norm is plotted separately."""
    return quat.to_xyzw(quat.normalize(q_wxyz))


def euler_for(rec: Any, seq: str = "ZYX") -> Any:
    """Euler-angle integration matching ``rec`` (same corrected trial, initial state, α window).

    ``rec.trial`` already has any gyro bias removed and ``rec.initial`` any levelling
    applied, so the two paths start from the same place and differ only in the method.
    """
    from ..reconstruct import integrate_euler

    return integrate_euler(rec.trial, rec.initial, seq=seq, alpha_window=rec.settings.get("alpha_window_s"))


def log_reconstruction(
    trial: Any,
    rec: Any,
    *,
    truth: Any | None = None,
    euler: Any | None | Literal[False] = None,
    seq: str = "ZYX",
    body: Body = "sensor_box",
    recording: rr.RecordingStream | None = None,
    chunk_rows: int = CHUNK_ROWS,
) -> None:
    """Log a trial and its reconstruction to a rerun recording.

    Parameters
    ----------
    trial : strapdown.Trial
        Raw body-axis channels (N samples): accel (m/s²), gyro (rad/s) and/or
        angular_accel (rad/s²), magnetometer (µT).
    rec : strapdown.Reconstruction
        Its reconstruction on the same N-sample time base (inertial axes).
    truth : strapdown.scenarios.Truth, optional
        Exact motion on the same time base; adds the true path and error plots.
    euler : strapdown.euler.EulerIntegration, False or None
        Euler-angle integration for the comparison body.  ``None`` computes it with
        :func:`euler_for` (≈ 10 µs/sample); ``False`` leaves it out.
    seq : str
        Euler sequence (scipy notation, e.g. ``"ZYX"``) for angles, rates,
        accelerations and the distance to the singularity.
    body : {"sensor_box", "head"}
        Mesh drawn at the body frame.
    recording : rerun.RecordingStream, optional
        Target stream (default: rerun's current recording).
    chunk_rows : int
        Rows per chunk sent.

    Notes
    -----
    Call :func:`blueprint` for the matching layout (``save_rrd`` / ``serve_grpc`` do).
    """
    n = trial.n
    if rec.position.shape[0] != n:
        raise ValueError(f"reconstruction has {rec.position.shape[0]} samples, trial has {n}")
    if euler is None:
        euler = euler_for(rec, seq)
    if euler is not False and euler.angles.shape[0] != n:
        raise ValueError(f"Euler integration has {euler.angles.shape[0]} samples, trial has {n}")
    r = recording
    tx = _Sender(trial.time, r, chunk_rows)
    S = series_table(seq)
    mesh = assets.load_mesh(body)

    # --- static scene: frames, path ----------------------------------------------------
    rr.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=r)
    # The comparison view is centred on the body: state its axes there too.
    rr.log(BODY, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=r)
    pos = np.asarray(rec.position, dtype=float)
    size, mesh_scale = display_size(pos, mesh)
    rr.log(
        TRAJECTORY,
        rr.LineStrips3D([_decimate(pos)], colors=[(230, 160, 40)], radii=[0.03 * size]),
        static=True,
        recording=r,
    )
    if truth is not None:
        rr.log(
            TRUTH_TRAJECTORY,
            rr.LineStrips3D([_decimate(np.asarray(truth.position))], colors=[(120, 120, 120)], radii=[0.015 * size]),
            static=True,
            recording=r,
        )

    # --- moving body: translation parent, rotation child, arrows at the position -------
    q_disp = _display_unit_quaternion(rec.quaternion)
    tx.send(BODY, rr.Transform3D.columns, translation=pos)
    rr.log(BODY_FRAME, rr.TransformAxes3D(1.5 * size), static=True, recording=r)
    tx.send(BODY_FRAME, rr.Transform3D.columns, quaternion=q_disp)
    _log_mesh(BODY_MESH, mesh, mesh_scale, r)
    vel = np.asarray(rec.velocity, dtype=float)
    acc = np.asarray(rec.acceleration, dtype=float)
    # Display factors are capped so that a body at rest does not magnify round-off into
    # big arrows: 1 s for velocity, 0.1 s² for acceleration (1 g → 1 m).
    for path, symbol, vec, unit, color, cap in (
        (VELOCITY_ARROW, "v", vel, "s", (40, 180, 220), 1.0),
        (ACCEL_ARROW, "a", acc, "s²", (220, 60, 200), 0.1),
    ):
        k = min(cap, _nice_scale(float(np.max(np.linalg.norm(vec, axis=1))), 2.0 * size))
        rr.log(
            path,
            rr.Arrows3D.from_fields(
                colors=[color], labels=[f"{symbol} × {k:g} {unit}"], radii=[0.04 * size]
            ),
            static=True,
            recording=r,
        )
        tx.send(path, rr.Arrows3D.columns, vectors=vec * k)

    # --- raw body channels -------------------------------------------------------------
    tx.scalars(S["accel"], trial.accel)
    for ch in ("gyro", "angular_accel", "magnetometer"):
        v = getattr(trial, ch, None)
        if v is not None:
            tx.scalars(S[ch], v)

    # --- inertial results --------------------------------------------------------------
    tx.scalars(S["position"], pos)
    tx.scalars(S["velocity"], vel)
    tx.scalars(S["acceleration"], acc)
    tx.scalars(S["angular_velocity"], rec.angular_velocity)
    tx.scalars(S["angular_acceleration"], rec.angular_acceleration)
    tx.scalars(S["quaternion"], rec.quaternion)
    tx.scalars(S["quaternion_norm"], rec.quaternion_norm)
    tx.scalars(S["euler"], rec.euler(seq))
    tx.scalars(S["euler_rate"], rec.euler_rate(seq))
    tx.scalars(S["euler_accel"], rec.euler_accel(seq))

    # --- Euler integration beside the quaternion body: attitude only ----------------------
    # The Euler body hangs off the same translation parent, offset sideways, so the two frames
    # move together and only their rotations differ; no position is repeated per sample.
    rr.log(
        BODY_LABEL,
        rr.Points3D([[0, 0, 1.4 * size]], labels=[f"quaternion ({rec.method})"], radii=[0.0]),
        static=True,
        recording=r,
    )
    if euler is not False:
        rr.log(EULER_BODY, rr.Transform3D(translation=[0.0, 2.0 * size, 0.0]), static=True, recording=r)
        rr.log(
            EULER_BODY + "/label",
            # Below the body, so the two labels never overlap whatever the camera.
            rr.Points3D([[0, 0, -1.4 * size]], labels=[f"Euler-angle integration ({seq})"], radii=[0.0]),
            static=True,
            recording=r,
        )
        rr.log(EULER_FRAME, rr.TransformAxes3D(1.5 * size), static=True, recording=r)
        tx.send(EULER_FRAME, rr.Transform3D.columns, quaternion=_display_unit_quaternion(euler.quaternion))
        _log_mesh(EULER_MESH, mesh, mesh_scale, r)
    sd_q = np.asarray(rec.singularity_distance(seq), dtype=float)
    sing = S["singularity_distance"]
    if euler is False:
        tx.scalars(Series(sing.path, sing.names[:1], sing.colors[:1]), sd_q)
    else:
        tx.scalars(sing, np.column_stack([sd_q, euler.singularity_distance]))
        tx.scalars(S["euler_integrated"], euler.angles)
        tx.scalars(S["euler_attitude_gap"], quat.angle_between(rec.quaternion, euler.quaternion))

    # --- exact truth, when the trial is synthetic --------------------------------------
    if truth is not None:
        tx.scalars(S["position_error"], np.linalg.norm(pos - np.asarray(truth.position), axis=1))
        tx.scalars(S["attitude_error"], quat.angle_between(rec.quaternion, truth.quaternion))


def _plot(s: Series, name: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=s.path, name=name, plot_legend=rrb.PlotLegend(visible=True))


def _eye(eye: tuple[Sequence[float], Sequence[float]] | None) -> rrb.EyeControls3D | None:
    if eye is None:
        return None
    return rrb.EyeControls3D(kind="Orbital", position=eye[0], look_target=eye[1], eye_up=[0.0, 0.0, 1.0])


def blueprint(
    *,
    seq: str = "ZYX",
    has_gyro: bool = True,
    has_angular_accel: bool = False,
    has_magnetometer: bool = False,
    has_truth: bool = False,
    has_euler: bool = True,
    world_eye: tuple[Sequence[float], Sequence[float]] | None = None,
    compare_eye: tuple[Sequence[float], Sequence[float]] | None = None,
) -> rrb.Blueprint:
    """The default layout.

    Left: the 3-D world view on top; below it the Euler/quaternion comparison in its
    own body-centred 3-D view beside the distance-to-lock plots.  Right: grouped
    plots in tabs (translation, sensors, rotation, Euler angles, error vs truth).
    The ``has_*`` flags drop views whose entities are not logged (an empty view
    only confuses).  ``world_eye`` / ``compare_eye`` are ``(camera position, look
    target)`` in the view's space (m); default: rerun frames the scene itself.
    """
    S = series_table(seq)
    sensors = [_plot(S["accel"], "accelerometer (m/s², body)")]
    if has_gyro:
        sensors.append(_plot(S["gyro"], "gyroscope (rad/s, body)"))
    if has_angular_accel:
        sensors.append(_plot(S["angular_accel"], "angular acceleration (rad/s², body)"))
    if has_magnetometer:
        sensors.append(_plot(S["magnetometer"], "magnetometer (µT, body)"))
    translation = [
        _plot(S["position"], "position (m, inertial)"),
        _plot(S["velocity"], "velocity (m/s, inertial)"),
        _plot(S["acceleration"], "acceleration (m/s², inertial)"),
    ]
    rotation = [
        _plot(S["angular_velocity"], "angular velocity (rad/s, inertial)"),
        _plot(S["angular_acceleration"], "angular acceleration (rad/s², inertial)"),
        _plot(S["quaternion"], "quaternion w x y z (body → inertial)"),
        _plot(S["quaternion_norm"], "carried quaternion norm"),
    ]
    eul = [
        _plot(S["euler"], f"{seq} angles (rad)"),
        _plot(S["euler_rate"], f"{seq} angle rates (rad/s)"),
        _plot(S["euler_accel"], f"{seq} angle accelerations (rad/s²)"),
    ]
    if has_euler:
        eul.append(
            rrb.TimeSeriesView(
                name=f"{seq} angles: from quaternion vs Euler-integrated (rad)",
                contents=[S["euler"].path, S["euler_integrated"].path],
                plot_legend=rrb.PlotLegend(visible=True),
            )
        )
    plots = [
        rrb.Vertical(*translation, name="translation"),
        rrb.Vertical(*sensors, name="sensors"),
        rrb.Vertical(*rotation, name="rotation"),
        rrb.Vertical(*eul, name=f"Euler {seq}"),
    ]
    if has_truth:
        plots.append(
            rrb.Vertical(
                _plot(S["position_error"], "position error (m)"),
                _plot(S["attitude_error"], "attitude error (rad)"),
                name="error vs truth",
            )
        )
    world_view = rrb.Spatial3DView(
        origin=WORLD,
        name="body in world (right-handed, z up)",
        # The Euler body and the labels belong to the comparison view; keep this one clean.
        contents=["+ $origin/**", f"- {EULER_BODY}/**", f"- {BODY_LABEL}"],
        eye_controls=_eye(world_eye),
    )
    compare_view = rrb.Spatial3DView(
        origin=BODY,
        name="quaternion body (left) vs Euler-integrated body (right)",
        contents=["+ $origin/**", f"- {VELOCITY_ARROW}", f"- {ACCEL_ARROW}"],
        eye_controls=_eye(compare_eye),
    )
    cmp_plots = [_plot(S["singularity_distance"], f"distance to {seq} gimbal lock (rad)")]
    if has_euler:
        cmp_plots.append(_plot(S["euler_attitude_gap"], "Euler-integrated vs quaternion attitude (rad)"))
    left = rrb.Vertical(
        world_view,
        rrb.Horizontal(compare_view, rrb.Vertical(*cmp_plots), name="Euler vs quaternion"),
        row_shares=[3, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Tabs(*plots, name="plots"), column_shares=[3, 2]),
        rrb.TimePanel(timeline="time", state="collapsed"),
        collapse_panels=True,
    )


def blueprint_for(
    trial: Any,
    rec: Any | None = None,
    *,
    truth: Any | None = None,
    euler: Any = None,
    seq: str = "ZYX",
    body: Body = "sensor_box",
) -> rrb.Blueprint:
    """:func:`blueprint` with the flags read off a trial and cameras aimed from ``rec``'s path."""
    world_eye = compare_eye = None
    if rec is not None:
        pos = np.asarray(rec.position, dtype=float)
        size, _ = display_size(pos, assets.load_mesh(body))
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        centre = (lo + hi) / 2
        reach = max(0.6 * float(np.max(hi - lo)), 4.0 * size)
        world_eye = ((centre + reach * np.array([1.3, -1.6, 0.9])).tolist(), centre.tolist())
        # Looking from +x (so +y is to the right): quaternion body left, Euler body (+y) right.
        mid = [0.0, 1.0 * size, 0.0]
        compare_eye = ([6.0 * size, 1.0 * size, 2.5 * size], mid)
    return blueprint(
        seq=seq,
        has_gyro=trial.gyro is not None,
        has_angular_accel=trial.angular_accel is not None,
        has_magnetometer=trial.magnetometer is not None,
        has_truth=truth is not None,
        has_euler=euler is not False,
        world_eye=world_eye,
        compare_eye=compare_eye,
    )


def new_recording(name: str | None = None, recording_id: str | None = None) -> rr.RecordingStream:
    """A fresh recording stream (application ``"strapdown"``), not the global one."""
    stream = rr.RecordingStream(APP_ID, recording_id=recording_id)
    if name:
        stream.send_recording_name(name)
    return stream


def _check_writable(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OSError(f"cannot write {path}: folder {parent} does not exist")
    if path.is_dir():
        raise OSError(f"cannot write {path}: it is a folder")
    try:
        # Open for append so an existing file is not clobbered if logging then fails.
        with open(path, "ab"):
            pass
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None


def save_rrd(
    path: str | Path,
    trial: Any,
    rec: Any,
    *,
    truth: Any | None = None,
    euler: Any = None,
    seq: str = "ZYX",
    body: Body = "sensor_box",
    recording_id: str | None = None,
    chunk_rows: int = CHUNK_ROWS,
) -> Path:
    """Log everything to a new ``.rrd`` file with the default blueprint; return its path.

    Raises
    ------
    OSError
        When ``path`` cannot be written (checked before any logging).
    """
    path = Path(path)
    _check_writable(path)
    if euler is None:
        euler = euler_for(rec, seq)
    stream = new_recording(trial.name, recording_id)
    stream.save(path, default_blueprint=blueprint_for(trial, rec, truth=truth, euler=euler, seq=seq, body=body))
    try:
        log_reconstruction(
            trial, rec, truth=truth, euler=euler, seq=seq, body=body, recording=stream, chunk_rows=chunk_rows
        )
    finally:
        stream.flush()
        stream.disconnect()
    return path


def serve_grpc(
    trial: Any,
    rec: Any,
    *,
    port: int = 9876,
    truth: Any | None = None,
    euler: Any = None,
    seq: str = "ZYX",
    body: Body = "sensor_box",
    save: str | Path | None = None,
) -> tuple[rr.RecordingStream, str]:
    """Host a gRPC server on 127.0.0.1 holding the recording; return ``(stream, uri)``.

    A viewer connects with ``rerun --connect <uri>``.  The server lives as long as the
    returned stream; ``stream.disconnect()`` shuts it down.  ``save`` also tees to an .rrd.
    """
    if euler is None:
        euler = euler_for(rec, seq)
    stream = new_recording(trial.name)
    sink = rr.GrpcServerSink(bind_ip="127.0.0.1", port=port)
    sinks: list[Any] = [sink]
    if save is not None:
        _check_writable(Path(save))
        sinks.append(rr.FileSink(str(save)))
    stream.set_sinks(*sinks, default_blueprint=blueprint_for(trial, rec, truth=truth, euler=euler, seq=seq, body=body))
    log_reconstruction(trial, rec, truth=truth, euler=euler, seq=seq, body=body, recording=stream)
    stream.flush()
    return stream, sink.uri


def entity_paths(seq: str = "ZYX", names: Sequence[str] | None = None) -> list[str]:
    """Entity paths of the series ``names`` (default: all) for ``seq``."""
    t = series_table(seq)
    return [t[k].path for k in (names or t)]


def read_rrd(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read a recording back: ``{entity: {column: array}}`` with temporal rows in sample order.

    Index columns come back as ``time`` (int64 ns) and ``sample`` (int64); a component
    column ``"Archetype:field"`` comes back as an (rows, k) array when every row holds
    one instance of k values (transforms, arrows, scalars), else as a list per row.
    Static data is under the key ``"<entity> (static)"``.  Used by the tests and handy
    for checking a file without a viewer.
    """
    import pyarrow as pa

    parts: dict[str, list[pa.RecordBatch]] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        key = chunk.entity_path + (" (static)" if chunk.is_static else "")
        parts.setdefault(key, []).append(chunk.to_record_batch())
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, batches in parts.items():
        cols: dict[str, list] = {}
        for b in batches:
            for name in b.schema.names:
                if name.startswith("rerun.controls"):
                    continue
                cols.setdefault(name, []).append(b.column(name))
        ent: dict[str, Any] = {}
        for name, arrs in cols.items():
            a = pa.chunked_array(arrs).combine_chunks()
            if pa.types.is_duration(a.type):
                ent[name] = a.cast(pa.int64()).to_numpy()
            elif pa.types.is_integer(a.type) or pa.types.is_floating(a.type):
                ent[name] = a.to_numpy()
            else:
                ent[name] = _rows(a)
        if "sample" in ent:
            order = np.argsort(ent["sample"], kind="stable")
            ent = {k: (v[order] if isinstance(v, np.ndarray) else [v[i] for i in order]) for k, v in ent.items()}
        out[key] = ent
    return out


def _rows(a: Any) -> Any:
    """A list<…> arrow column as (rows, k) when each row has one k-vector (or k scalars)."""
    import pyarrow as pa

    if pa.types.is_list(a.type) or pa.types.is_large_list(a.type):
        lengths = a.value_lengths().to_numpy(zero_copy_only=False)
        inner = a.flatten()
        if pa.types.is_fixed_size_list(inner.type) and np.all(lengths == 1):
            k = inner.type.list_size
            return inner.flatten().to_numpy(zero_copy_only=False).reshape(-1, k)
        if (pa.types.is_floating(inner.type) or pa.types.is_integer(inner.type)) and len(lengths) and np.all(
            lengths == lengths[0]
        ):
            return inner.to_numpy(zero_copy_only=False).reshape(len(lengths), int(lengths[0]))
    return a.to_pylist()
