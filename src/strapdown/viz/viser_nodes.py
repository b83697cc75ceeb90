"""The 3D nodes of one view: trajectory, body, arrows and the gimbal classroom.

:class:`SceneNodes` draws on any viser ``SceneApi``: a tab's own ``client.scene``
(each tab replays independently) or the shared ``server.scene`` (for the
``--export`` recording).  Geometry comes from :mod:`strapdown.viz.scene`; this
module only creates nodes once and then sets poses.  Quaternions handed to viser
are wxyz, as strapdown's; :func:`scene.unit_wxyz` normalises them for display.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import scene
from .viser_model import Result

__all__ = ["SceneNodes", "body_mesh", "add_shared_scene"]

FAINT = (185, 190, 200)
BRIGHT = (255, 140, 0)
VEL = (40, 160, 230)
ACC = (220, 50, 120)
RING = ((235, 150, 40), (150, 90, 210), (40, 170, 160))
QUAT_COLOR = (90, 200, 255)
EULER_COLOR = (240, 120, 90)


def body_mesh(name: str = "sensor_box") -> list[tuple[np.ndarray, np.ndarray, tuple[int, int, int]]]:
    """Body mesh split by colour, scaled to unit length: ``[(vertices, faces, rgb), …]``.

    Uses :func:`strapdown.viz.assets.load_mesh` (body axes: x forward, y left,
    z up) and falls back to a plain box when the assets are unavailable.  Split
    by vertex colour because ``add_mesh_simple`` takes one colour per mesh.
    """
    try:
        from .assets import load_mesh

        m = load_mesh(name)
        v = np.asarray(m.vertices, dtype=np.float32)
        f = np.asarray(m.faces, dtype=np.uint32)
        colors = m.vertex_colors
    except Exception:  # noqa: BLE001 - any asset trouble: draw the fallback box
        v, f = scene.box_mesh()
        v = v.astype(np.float32)
        colors = None
    size = float(np.max(v.max(axis=0) - v.min(axis=0))) or 1.0
    v = v / size
    if colors is None:
        return [(v, f, QUAT_COLOR)]
    face_rgb = np.asarray(colors)[f[:, 0], :3]
    parts = []
    for rgb in np.unique(face_rgb, axis=0):
        sel = np.all(face_rgb == rgb, axis=1)
        parts.append((v, f[sel], tuple(int(c) for c in rgb)))
    return parts


def add_shared_scene(scene_api: Any, layout: scene.Layout) -> None:
    """Ground grid and world axes, the same for every tab (on ``server.scene``)."""
    scene_api.set_up_direction("+z")
    c = layout.center
    scene_api.add_grid(
        "/ground", width=layout.grid, height=layout.grid, plane="xy",
        cell_size=_nice(layout.extent / 10), section_size=_nice(layout.extent / 2),
        position=(float(c[0]) + layout.spacing, float(c[1]), 0.0),
    )
    scene_api.add_frame("/world", axes_length=0.15 * layout.extent, axes_radius=0.004 * layout.extent)


def _nice(x: float) -> float:
    """Round a grid spacing to 1, 2 or 5 × 10^k (m) so the grid reads as a ruler."""
    if x <= 0:
        return 1.0
    e = np.floor(np.log10(x))
    m = x / 10**e
    return float((1 if m < 1.5 else 2 if m < 3.5 else 5) * 10**e)


class SceneNodes:
    """Nodes of one view and the per-frame pose updates.

    Parameters
    ----------
    scene_api : viser SceneApi
        ``client.scene`` (per tab) or ``server.scene`` (shared, for export).
    layout : scene.Layout
        Sizes and places (m).
    mesh : list
        Output of :func:`body_mesh`.
    prefix : str
        Scene-tree root of this view's nodes.
    """

    def __init__(self, scene_api: Any, layout: scene.Layout, mesh: list, prefix: str = "/view") -> None:
        self.api = scene_api
        self.layout = layout
        self.mesh = mesh
        self.prefix = prefix
        self.result: Result | None = None
        self._chunks: list[Any] = []
        self._shown = 0
        L = layout
        b = L.body
        axes = dict(axes_length=0.9 * b, axes_radius=0.03 * b)
        self.body = scene_api.add_frame(f"{prefix}/body", **axes)
        self._add_mesh(f"{prefix}/body/mesh", b, QUAT_COLOR)
        self.vel = scene_api.add_arrows(f"{prefix}/velocity", np.zeros((1, 2, 3)) + [[[0, 0, 0], [0, 0, 1e-6]]],
                                        VEL, shaft_radius=0.04 * b, head_radius=0.1 * b, head_length=0.25 * b)
        self.acc = scene_api.add_arrows(f"{prefix}/acceleration", np.zeros((1, 2, 3)) + [[[0, 0, 0], [0, 0, 1e-6]]],
                                        ACC, shaft_radius=0.04 * b, head_radius=0.1 * b, head_length=0.25 * b)
        # Classroom: gimbal, quaternion body, Euler-integrated body, side by side along +y.
        o = L.classroom
        e = L.exhibit
        R = 1.2 * e  # outer ring radius
        self.gimbal_radius = R
        self.gimbal_root = scene_api.add_frame(f"{prefix}/gimbal", show_axes=False, position=tuple(o))
        scene_api.add_label(f"{prefix}/gimbal/label", "gimbal (Euler angles)", position=(0, 0, 1.35 * R))
        self._rings: list[Any] = []
        self._seq: str | None = None
        s = L.spacing
        ax = dict(axes_length=0.8 * e, axes_radius=0.025 * e)
        self.quat_body = scene_api.add_frame(f"{prefix}/quat", position=tuple(o + [0, s, 0]), **ax)
        self._add_mesh(f"{prefix}/quat/mesh", e, QUAT_COLOR)
        scene_api.add_label(f"{prefix}/quat_label", "quaternion-integrated", position=tuple(o + [0, s, 1.2 * e]))
        self.euler_body = scene_api.add_frame(f"{prefix}/euler", position=tuple(o + [0, 2 * s, 0]), **ax)
        self._add_mesh(f"{prefix}/euler/mesh", e, EULER_COLOR, single=True)
        self.euler_label = scene_api.add_label(f"{prefix}/euler_label", "Euler-integrated",
                                               position=tuple(o + [0, 2 * s, 1.2 * e]))
        # Truth ghosts: wireframe boxes at both side-by-side bodies.
        v, f = scene.box_mesh()
        self.truth_nodes = [
            scene_api.add_mesh_simple(f"{prefix}/truth_{i}", v.astype(np.float32), f, color=(30, 30, 30),
                                      wireframe=True, scale=(1.1 * e, 0.66 * e, 0.3 * e),
                                      position=tuple(o + [0, k * s, 0]), visible=False)
            for i, k in enumerate((1, 2))
        ]

    def _add_mesh(self, name: str, size: float, color: tuple, single: bool = False) -> None:
        for i, (v, f, rgb) in enumerate(self.mesh):
            self.api.add_mesh_simple(f"{name}{i}", v, f, color=color if single else rgb, scale=size,
                                     side="double", flat_shading=True, cast_shadow=False,
                                     receive_shadow=False)  # shadows cost software WebGL frames

    # ------------------------------------------------------------------ result-level geometry
    def set_result(self, res: Result) -> None:
        """(Re)draw what depends on the whole result: the paths and the gimbal rings."""
        self.result = res
        p = self.prefix
        path = res.path
        self.api.add_line_segments(f"{p}/path_all", path.segments.astype(np.float32), FAINT,
                                   thickness=1.5, thickness_units="screen")
        for h in self._chunks:
            h.remove()
        self._chunks = [
            self.api.add_line_segments(f"{p}/travelled/{c}", path.chunk(c).astype(np.float32), BRIGHT,
                                       thickness=3.5, thickness_units="screen", visible=False)
            for c in range(path.n_chunks)
            if len(path.chunk(c))
        ]
        self._shown = 0
        self.partial = self.api.add_line_segments(f"{p}/travelled/partial", path.segments[:1].astype(np.float32),
                                                  BRIGHT, thickness=3.5, thickness_units="screen")
        self.set_seq(res.settings.seq)
        has_truth = res.truth_q is not None
        for n in self.truth_nodes:
            n.visible = has_truth

    def set_seq(self, seq: str) -> None:
        """Rebuild the gimbal rings for Euler sequence ``seq`` (nested frames outer → inner)."""
        if seq == self._seq:
            return
        self._seq = seq
        p = f"{self.prefix}/gimbal"
        R = self.gimbal_radius
        for h in self._rings:
            h.remove()
        rings = scene.gimbal_rings(seq, R)
        pivots = scene.gimbal_pivots(seq, R)
        colors = scene.pivot_colors(seq)
        self._rings = []
        parent = p
        for k in range(3):
            node = f"{parent}/ring{k}"
            self._rings.append(self.api.add_frame(node, show_axes=False))
            self.api.add_line_segments(f"{node}/circle", rings[k].astype(np.float32), RING[k],
                                       thickness=0.05 * R, thickness_units="world")
            self.api.add_line_segments(f"{node}/pivot", pivots[k].astype(np.float32), colors[k],
                                       thickness=0.03 * R, thickness_units="world")
            parent = node
        # The body sits in the inner ring (its frame is the body orientation).
        self.api.add_frame(f"{parent}/body", axes_length=0.55 * R, axes_radius=0.02 * R)
        for i, (v, f, rgb) in enumerate(self.mesh):
            self.api.add_mesh_simple(f"{parent}/body/mesh{i}", v, f, color=rgb, scale=0.7 * R, side="double",
                                     flat_shading=True, cast_shadow=False, receive_shadow=False)

    # ------------------------------------------------------------------ per-frame
    def set_gimbal(self, angles: np.ndarray) -> None:
        """Turn the rings to Euler angles (3,) rad of the current sequence.

        Each ring node is a child of the previous, so each gets only its own
        single-axis turn (θ₁ about A, θ₂ about B, θ₃ about C).
        """
        (a, b, c), rev = scene.intrinsic_axes(self._seq or "ZYX")
        th = np.asarray(angles, float)[::-1] if rev else np.asarray(angles, float)
        for ring, axis, ang in zip(self._rings, (a, b, c), th):
            e = np.zeros(3)
            e[axis] = 1.0
            ring.wxyz = scene.unit_wxyz(scene.quat.axis_angle(e, ang))

    def update(self, k: int, *, gimbal: bool = True) -> None:
        """Show sample ``k`` (full-resolution index) of the current result.

        Call inside ``atomic()`` so the tab applies all poses of a frame at once.
        """
        res = self.result
        if res is None:
            return
        rec = res.rec
        L = self.layout
        pos = rec.position[k]
        q = scene.unit_wxyz(rec.quaternion[k])
        self.body.position = pos
        self.body.wxyz = q
        self.vel.points = scene.arrow(pos, rec.velocity[k], L.arrow_v).astype(np.float32)
        self.acc.points = scene.arrow(pos, rec.acceleration[k], L.arrow_a).astype(np.float32)
        n_full, partial = res.path.travelled(k, pos)
        n_full = min(n_full, len(self._chunks))
        if n_full != self._shown:
            lo, hi = sorted((n_full, self._shown))
            for c in range(lo, hi):
                self._chunks[c].visible = n_full > c
            self._shown = n_full
        self.partial.points = partial.astype(np.float32)
        self.quat_body.wxyz = q
        if res.euler is not None:
            self.euler_body.wxyz = scene.unit_wxyz(res.euler.quaternion[k])
        if res.truth_q is not None:
            tq = scene.unit_wxyz(res.truth_q[k])
            for n in self.truth_nodes:
                n.wxyz = tq
        if gimbal:
            self.set_gimbal(res.angles[k])
