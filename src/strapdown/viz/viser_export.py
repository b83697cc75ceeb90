"""``strapdown view IN --export trial.viser``: a scene recording that plays offline.

The scene (not the GUI: viser does not record GUI state) is built on a server
with no clients, then the replay is recorded frame by frame with viser's scene
serializer (``server.get_scene_serializer()``, ``insert_sleep`` between
frames).  To watch it, copy viser's static client next to the file and open it
with ``?playbackPath=``::

    viser-build-client --out-dir site/
    cp trial.viser site/
    python -m http.server -d site 8000 --bind 127.0.0.1
    # open http://127.0.0.1:8000/?playbackPath=/trial.viser

:func:`write_client` does the first two steps (it copies the client build
shipped in the viser wheel; no network).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np

from . import scene
from .viser_model import Model
from .viser_nodes import SceneNodes, add_shared_scene, body_mesh

__all__ = ["export_viser", "write_client"]


def export_viser(loaded: Any, path: str | Path, *, fps: float = 30.0, max_frames: int = 3000,
                 mesh: str = "sensor_box", model_options: dict | None = None) -> Path:
    """Record the default reconstruction's replay to a ``.viser`` file.

    Parameters
    ----------
    loaded : strapdown.io.Loaded
    path : path-like
        Output ``.viser`` file.
    fps : float
        Frames per second of trial time in the recording (real-time playback).
    max_frames : int
        Cap on recorded frames (long trials are replayed faster, not truncated).

    Returns
    -------
    Path
        The written file.
    """
    import viser

    model = Model(loaded, **(model_options or {}))
    res = model.result(model.default_settings)
    # Port 0 asks the OS for any free port: nothing connects, we only record.
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        add_shared_scene(server.scene)
        assert res.layout is not None  # Model._run sets it
        nodes = SceneNodes(server.scene, res.layout, body_mesh(mesh), prefix="/view")
        nodes.set_result(res)
        # The Euler-integrated body in the recording too (synchronously: export is offline).
        done = []
        model.start_euler(res, lambda r: done.append(r))
        import time

        t_wait = time.monotonic()
        while not done and time.monotonic() - t_wait < 600:
            time.sleep(0.05)
        t = res.time
        n_frames = int(min(max_frames, max(2, np.ceil((t[-1] - t[0]) * fps) + 1)))
        times = np.linspace(t[0], t[-1], n_frames)
        dt = float((t[-1] - t[0]) / max(n_frames - 1, 1))
        ser = server.get_scene_serializer()
        # Real time for short trials; long ones capped at max_frames, sleeping 1/fps each.
        sleep = dt if n_frames < max_frames else 1.0 / fps
        for ti in times:
            k = scene.sample_index(t, float(ti))
            with server.atomic():
                nodes.update(k)
            ser.insert_sleep(sleep)
        data = ser.serialize()
    finally:
        server.stop()
    path = Path(path)
    path.write_bytes(data)
    return path


def write_client(out_dir: str | Path) -> Path:
    """Copy viser's prebuilt static web client to ``out_dir`` (what ``viser-build-client`` does)."""
    import viser

    build = Path(viser.__file__).resolve().parent / "client" / "build"
    if not (build / "index.html").exists():
        raise FileNotFoundError(f"viser's client build not found at {build}; run `viser-build-client --out-dir DIR`")
    out = Path(out_dir)
    shutil.copytree(build, out, dirs_exist_ok=True)
    return out
