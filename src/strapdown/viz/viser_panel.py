"""One browser tab: its GUI, its scene nodes and its own playback state.

Each tab gets a :class:`ClientView` built on ``client.gui`` / ``client.scene``,
so tabs replay, re-reconstruct and play in the sandbox independently while
sharing the :class:`~strapdown.viz.viser_model.Model` (the trial, and cached
results for equal settings).  All pose updates of one frame go out inside
``client.atomic()`` (the per-tab form of ``server.atomic()``) so the browser
applies them together.
"""

from __future__ import annotations

import html
import threading
import time
from typing import Any

import numpy as np

from .. import euler as euler_mod
from .. import quaternion as quat
from . import scene
from .viser_model import METHODS, SEQUENCES, Model, Result, Settings
from .viser_nodes import SceneNodes
from .viser_plots import Chart

__all__ = ["ClientView"]

ROTATE_STEP_DEG = 15.0
PANEL_HZ = 10.0  # numeric panel refresh while playing (why: text re-layout is the browser's cost)
PLOT_HZ = 4.0  # chart marker refresh while playing (each refresh re-sends ~1500 points per series)


def _fmt(v: np.ndarray, digits: int = 4) -> str:
    return "[" + ", ".join(f"{x: .{digits}f}" for x in np.atleast_1d(v)) + "]"


class ClientView:
    """GUI, scene and playback of one tab.

    Parameters
    ----------
    client : viser.ClientHandle
    model : Model
        Shared trial and result cache.
    mesh : list
        Body mesh parts (:func:`strapdown.viz.viser_nodes.body_mesh`).
    result : Result
        Initial (default-settings) result, already computed.
    """

    def __init__(self, client: Any, model: Model, mesh: list, result: Result) -> None:
        self.client = client
        self.model = model
        self.lock = threading.RLock()
        self.result = result
        self.settings = result.settings
        t = result.time
        self.t0, self.t1 = float(t[0]), float(t[-1])
        self.t = self.t0
        self.k = 0
        self.playing = False
        self.mode = "Replay"
        self.sandbox = np.zeros(3)  # rad, in the current sequence
        self.last_delta: np.ndarray | None = None
        self.frames = 0  # scene updates sent (benchmark counter)
        self._last_panel = 0.0
        self._last_plot = 0.0
        self.error: str | None = None
        gui = client.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        L = model.layout
        self.nodes = SceneNodes(client.scene, L, mesh, prefix="/view")
        self._build_gui(gui)
        self.nodes.set_result(result)
        self._camera(L)
        self.render(force=True)
        model.start_euler(result, self._euler_ready)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self, gui: Any) -> None:
        m = self.model
        tr = m.trial
        gui.add_markdown(
            f"**strapdown** · `{html.escape(m.name)}` · {tr.n:,} samples · {tr.duration:.3f} s · "
            f"{tr.rate_hz:.1f} Hz"
        )
        with gui.add_folder("Playback"):
            dt = float(np.median(np.diff(self.result.time)))
            self.slider = gui.add_slider("Time (s)", min=self.t0, max=self.t1, step=dt, initial_value=self.t0)
            self.play = gui.add_button("Play", icon=None)
            self.step = gui.add_button_group("Step", ("◀ sample", "sample ▶", "start", "end"))
            self.speed = gui.add_slider("Speed ×", min=0.1, max=10.0, step=0.1, initial_value=1.0)
            self.loop = gui.add_checkbox("Loop", initial_value=True)
            self.readout = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Gimbal"):
            self.mode_group = gui.add_button_group("Mode", ("Replay", "Sandbox"))
            self.mode_md = gui.add_markdown("Mode: **Replay** (the gimbal follows the trial)")
            self.gimbal_md = gui.add_markdown("")
            with gui.add_folder("Sandbox", expand_by_default=True):
                self.sb = [gui.add_slider(f"θ{i + 1} (deg)", min=-180.0, max=180.0, step=0.5, initial_value=0.0)
                           for i in range(3)]
                self.rotate = gui.add_button_group("Rotate body", ("+x", "−x", "+y", "−y", "+z", "−z"))
                self.other = gui.add_button("Other angle triple")
                self.to_lock = gui.add_button("Go to gimbal lock")
                self.sandbox_md = gui.add_markdown("")
        with tabs.add_tab("Reconstruction"):
            s = self.settings
            self.method = gui.add_dropdown("Method", METHODS, initial_value=s.method)
            seqs = SEQUENCES if s.seq in SEQUENCES else (s.seq, *SEQUENCES)
            self.seq = gui.add_dropdown("Euler sequence", seqs, initial_value=s.seq)
            self.accel_kind = gui.add_dropdown("Accel kind", ("as recorded", "specific_force", "kinematic"),
                                               initial_value="as recorded")
            self.gravity = gui.add_checkbox("Gravity", initial_value=s.gravity_on)
            self.bias = gui.add_dropdown("Gyro bias removal", ("off", "rest"), initial_value=s.bias)
            self.rest_s = gui.add_number("Rest window (s, 0 = auto)", initial_value=0.0, min=0.0, step=0.1)
            self.status = gui.add_markdown(f"Reconstructed with **{s.method}**.")
        plots = tabs.add_tab("Plots")
        with plots:
            self.charts = [Chart(gui, "Euler angles", plots), Chart(gui, "velocity", plots)]
        with tabs.add_tab("Numbers"):
            self.numbers = gui.add_html("")
        self._wire()

    def _wire(self) -> None:
        @self.play.on_click
        def _(_event: Any) -> None:
            with self.lock:
                self.set_playing(not self.playing)

        @self.slider.on_update
        def _(event: Any) -> None:
            if event.client is None:  # our own playback moving the slider: already rendered
                return
            with self.lock:
                self.seek(float(self.slider.value))

        @self.step.on_click
        def _(event: Any) -> None:
            with self.lock:
                v = event.target.value
                self.set_playing(False)
                n = len(self.result.time)
                k = {"◀ sample": self.k - 1, "sample ▶": self.k + 1, "start": 0, "end": n - 1}[v]
                self.seek_index(int(np.clip(k, 0, n - 1)))

        for widget in (self.method, self.seq, self.accel_kind, self.gravity, self.bias, self.rest_s):
            widget.on_update(lambda event: self._settings_changed() if event.client is not None else None)

        @self.mode_group.on_click
        def _(event: Any) -> None:
            self.set_mode(event.target.value)

        for sl in self.sb:
            @sl.on_update
            def _(event: Any) -> None:
                if event.client is None:
                    return
                with self.lock:
                    self.sandbox = np.radians([s.value for s in self.sb])
                    self.last_delta = None
                    self._mode_sandbox_if_needed()
                    self.render(force=True)

        @self.rotate.on_click
        def _(event: Any) -> None:
            v = event.target.value
            axis = {"x": 0, "y": 1, "z": 2}[v[-1]]
            sign = 1.0 if v[0] == "+" else -1.0
            self.rotate_body(axis, sign * np.radians(ROTATE_STEP_DEG))

        @self.other.on_click
        def _(_event: Any) -> None:
            with self.lock:
                self._mode_sandbox_if_needed()
                self.set_sandbox(scene.equivalent_angles(self.sandbox, self.settings.seq))

        @self.to_lock.on_click
        def _(_event: Any) -> None:
            with self.lock:
                self._mode_sandbox_if_needed()
                th = self.sandbox.copy()
                th[1] = 0.0 if scene.is_proper(self.settings.seq) else np.pi / 2
                self.set_sandbox(th)

        for ch in self.charts:
            ch.dropdown.on_update(lambda _e, ch=ch: self._show_chart(ch))

    def _camera(self, L: scene.Layout) -> None:
        target = (L.center + L.classroom + [0, L.spacing, 0]) / 2.0
        # Aim right of centre: the control panel covers the right of the canvas.
        target = target + [0.3 * float(np.linalg.norm(L.classroom - L.center)), 0, 0]
        span = float(np.linalg.norm(L.classroom - L.center)) + 0.5 * L.extent
        # Position first: viser shifts look_at along with a position change.
        self.client.camera.position = target + span * np.array([-0.25, -1.0, 0.45])
        self.client.camera.look_at = target

    # ------------------------------------------------------------------ playback
    def set_playing(self, playing: bool) -> None:
        """Start or pause playback; the button label says what a click will do."""
        if playing and self.mode == "Sandbox":
            self.set_mode("Replay")
        if playing and self.t >= self.t1:
            self.t = self.t0
        self.playing = playing
        self.play.label = "Pause" if playing else "Play"
        self.render(force=True)

    def seek(self, t: float) -> None:
        """Show the sample at or before time ``t`` (s)."""
        self.t = float(np.clip(t, self.t0, self.t1))
        self.render(force=True)

    def seek_index(self, k: int) -> None:
        """Show sample ``k`` exactly (step by sample)."""
        self.t = float(self.result.time[k])
        self.render(force=True)

    def tick(self, dt_wall: float) -> bool:
        """Advance playback by ``dt_wall`` seconds of wall time × speed; return True if a frame went out."""
        with self.lock:
            if not self.playing:
                return False
            t = self.t + dt_wall * float(self.speed.value)
            if t > self.t1:
                if self.loop.value:
                    t = self.t0 + (t - self.t1) % max(self.t1 - self.t0, 1e-12)
                else:
                    t = self.t1
                    self.playing = False
                    self.play.label = "Play"
            self.t = t
            self.render()
            return True

    # ------------------------------------------------------------------ rendering
    def render(self, force: bool = False) -> None:
        """Send the current frame: poses, readout and (throttled) panels, in one atomic batch."""
        res = self.result
        self.k = k = scene.sample_index(res.time, self.t)
        now = time.monotonic()
        sandbox = self.mode == "Sandbox"
        with self.client.atomic():
            self.nodes.update(k, gimbal=not sandbox)
            if sandbox:
                self.nodes.set_gimbal(self.sandbox)
            # Programmatic slider moves fire on_update with client=None: ignored there.
            self.slider.value = float(res.time[k])
            self.readout.content = (
                f"t = **{res.time[k] - self.t0:.4f} s** of {self.t1 - self.t0:.3f} s · sample {k + 1:,}/{len(res.time):,}"
                + (" · ▶ playing" if self.playing else "")
            )
            if force or now - self._last_panel >= 1.0 / PANEL_HZ:
                self._last_panel = now
                self.numbers.content = self._numbers_html(k)
                self.gimbal_md.content = self._gimbal_text(k)
                if sandbox:
                    self.sandbox_md.content = self._sandbox_text()
            if force or now - self._last_plot >= 1.0 / PLOT_HZ:
                self._last_plot = now
                for ch in self.charts:
                    ch.show(res, float(res.time[k]))
        self.frames += 1

    def _show_chart(self, ch: Chart) -> None:
        with self.lock:
            ch.show(self.result, float(self.result.time[self.k]))

    def _numbers_html(self, k: int) -> str:
        r = self.result
        rec = r.rec
        seq = r.settings.seq
        rows = [
            ("time", f"{rec.time[k]:.6f} s (sample {k})"),
            ("quaternion wxyz", _fmt(rec.quaternion[k], 6)),
            ("|q|", f"{rec.quaternion_norm[k]:.12f}"),
            ("DCM body→inertial", "<br>".join(_fmt(row, 5) for row in rec.dcm[k])),
            (f"Euler {seq} (deg)", _fmt(np.degrees(r.angles[k]), 3)),
            # At this one sample only (exact, not decimated): the whole history costs ≈ 1 s per 1M samples.
            ("Euler rates (deg/s)", _fmt(np.degrees(
                euler_mod.rates(r.angles[k : k + 1], rec.angular_velocity_body[k : k + 1], seq)[0]), 3)),
            ("distance to lock", f"{np.degrees(r.lock[k]):.3f}°"),
            ("ω body (rad/s)", _fmt(rec.angular_velocity_body[k])),
            ("α body (rad/s²)", _fmt(rec.angular_acceleration_body[k])),
            ("accel body, raw (m/s²)", _fmt(rec.trial.accel[k])),
            ("a inertial (m/s²)", _fmt(rec.acceleration[k])),
            ("v inertial (m/s)", _fmt(rec.velocity[k])),
            ("p inertial (m)", _fmt(rec.position[k])),
        ]
        body = "".join(
            f"<tr><td style='padding-right:8px;vertical-align:top'>{html.escape(a)}</td><td>{b}</td></tr>"
            for a, b in rows
        )
        return f"<table style='font-family:monospace;font-size:11px;white-space:pre'>{body}</table>"

    def _lock_sentence(self, dist: float, seq: str) -> str:
        where = "0°/180°" if scene.is_proper(seq) else "±90°"
        if dist < scene.lock_threshold_hint():
            return (f"⚠ **Gimbal lock near**: middle angle θ2 is {np.degrees(dist):.2f}° from {where}. "
                    "The outer and middle rings are (almost) aligned: θ1 and θ3 turn about the same axis.")
        return f"Distance to gimbal lock: **{np.degrees(dist):.1f}°** (lock at θ2 = {where})."

    def _gimbal_text(self, k: int) -> str:
        r = self.result
        seq = r.settings.seq
        if self.mode == "Sandbox":
            return self._lock_sentence(float(scene.lock_distance(self.sandbox, seq)), seq)
        lines = [f"{seq}: θ = {_fmt(np.degrees(r.angles[k]), 2)}°", self._lock_sentence(float(r.lock[k]), seq)]
        ref = "truth" if r.truth_q is not None else "the quaternion path"
        if r.euler is not None:
            lines.append(f"Euler-integrated body vs {ref}: **{np.degrees(r.euler_error[k]):.3g}°** "
                         f"(max so far {np.degrees(r.euler_error[: k + 1].max()):.3g}°)")
            if r.euler.singular[: k + 1].any():
                lines.append("The Euler integration passed through lock (flagged singular).")
        elif r.euler_failed:
            lines.append(f"Euler integration failed: `{html.escape(r.euler_failed)}`")
        else:
            lines.append("Euler integration running…")
        if r.err_quat is not None:
            lines.append(f"Quaternion body vs truth: **{np.degrees(r.err_quat[k]):.3g}°** "
                         f"(max so far {np.degrees(r.err_quat[: k + 1].max()):.3g}°)")
        return "  \n".join(lines)

    def _sandbox_text(self) -> str:
        seq = self.settings.seq
        th = self.sandbox
        alt = scene.equivalent_angles(th, seq)
        lines = [
            f"Angles {seq}: {_fmt(np.degrees(th), 1)}°",
            f"Same orientation, other triple: {_fmt(np.degrees(alt), 1)}°",
        ]
        if self.last_delta is not None:
            lines.append(f"Last body turn ({ROTATE_STEP_DEG:.0f}°) changed the angles by {_fmt(self.last_delta, 1)}°")
        dist = float(scene.lock_distance(th, seq))
        if dist < scene.lock_threshold_hint():
            j1, j2, j3, _ = euler_mod.jacobian(th[None], seq)
            lost = np.cross(j2[0], j3[0])
            lost /= np.linalg.norm(lost)
            lines.append(
                "At lock one degree of freedom is lost: no small change of the three angles turns the "
                f"body about body axis {_fmt(lost, 2)}; turning it there makes θ1 and θ3 jump."
            )
        return "  \n".join(lines)

    # ------------------------------------------------------------------ sandbox
    def _mode_sandbox_if_needed(self) -> None:
        if self.mode != "Sandbox":
            self.set_mode("Sandbox")

    def set_mode(self, mode: str) -> None:
        """``"Replay"`` (the gimbal follows the trial) or ``"Sandbox"`` (the angle sliders drive it)."""
        with self.lock:
            self.mode = mode
            if mode == "Sandbox":
                self.playing = False
                self.play.label = "Play"
                self.mode_md.content = "Mode: **Sandbox** (the sliders and buttons drive the gimbal)"
                self.set_sandbox(self.result.angles[self.k])
            else:
                self.mode_md.content = "Mode: **Replay** (the gimbal follows the trial)"
                self.sandbox_md.content = ""
                self.render(force=True)

    def set_sandbox(self, angles: np.ndarray) -> None:
        """Set the sandbox Euler angles (3,) rad and show them on the sliders and the gimbal."""
        with self.lock:
            self.sandbox = np.asarray(angles, float).copy()
            for sl, a in zip(self.sb, np.degrees(self.sandbox)):
                sl.value = float(np.round(a, 1))
            self.render(force=True)

    def sandbox_quaternion(self) -> np.ndarray:
        """Body orientation (4,) wxyz of the sandbox angles."""
        return euler_mod.to_quaternion(self.sandbox[None], self.settings.seq)[0]

    def rotate_body(self, axis: int, angle: float) -> None:
        """Turn the sandbox body by ``angle`` rad about its own axis ``axis`` (0, 1, 2).

        The new angles are the triple nearest the old one (so small turns read as
        small angle changes, except near lock, where that is impossible).
        """
        with self.lock:
            self._mode_sandbox_if_needed()
            seq = self.settings.seq
            e = np.zeros(3)
            e[axis] = 1.0
            q = quat.multiply(self.sandbox_quaternion(), quat.axis_angle(e, angle))
            a = euler_mod.angles(q[None], seq)[0]
            b = scene.equivalent_angles(a, seq)

            def dist(x):
                d = np.arctan2(np.sin(x - self.sandbox), np.cos(x - self.sandbox))
                return float(np.abs(d).sum()), d

            (da, dd_a), (db, ddb) = dist(a), dist(b)
            new, delta = (a, dd_a) if da <= db else (b, ddb)
            self.last_delta = np.degrees(delta)
            self.set_sandbox(new)

    # ------------------------------------------------------------------ settings
    def _read_settings(self) -> Settings:
        kind = self.accel_kind.value
        return Settings(
            method=self.method.value,
            seq=self.seq.value,
            accel_kind=None if kind == "as recorded" else kind,
            gravity_on=bool(self.gravity.value),
            bias=self.bias.value,
            rest_s=float(self.rest_s.value or 0.0),
        )

    def _settings_changed(self) -> None:
        s = self._read_settings()
        self.status.content = "Reconstructing…"
        try:
            res = self.model.result(s)
        except Exception as exc:  # noqa: BLE001 - any engine rejection is shown, the last result kept
            self.error = f"{type(exc).__name__}: {exc}"
            self.status.content = (
                f"<span style='color:#c00'>⚠ {html.escape(self.error)}</span>  \n"
                f"Kept the last good result (**{self.settings.method}**, {self.settings.seq})."
            )
            return
        with self.lock:
            self.error = None
            self.settings = s
            self.result = res
            self.nodes.set_result(res)
            if self.mode == "Sandbox":
                self.set_sandbox(self.sandbox)
            self.status.content = (
                f"Reconstructed with **{s.method}**, {s.seq}, gravity {'on' if s.gravity_on else 'off'}, "
                f"bias {s.bias}."
            )
            self.render(force=True)
        self.model.start_euler(res, self._euler_ready)

    def _euler_ready(self, res: Result) -> None:
        with self.lock:
            if res is self.result:
                self.render(force=True)
