"""The viser app in a real headless Chromium (Debian's, via Playwright; no `playwright install`).

Each test opens the page of an in-process :class:`ViserApp` and checks the effect
of browser actions on the server side (the tab's :class:`ClientView`).
Non-loopback requests are blocked; screenshots go to the ``artifacts`` folder.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import tempfile
import threading
import time
from urllib.parse import urlparse

import numpy as np
import pytest

pytestmark = pytest.mark.browser


from conftest import CHROMIUM_ARGS as ARGS
from conftest import import_or_require  # noqa: E402
from conftest import wait_until as _wait  # noqa: E402

playwright_sync = import_or_require("playwright.sync_api", "pip install playwright (the test extra)")


@pytest.fixture(scope="module")
def app():
    from strapdown.commands.common import from_scenario
    from strapdown.viz.viser_app import ViserApp

    a = ViserApp(from_scenario("tumble"), host="127.0.0.1", port=8600)
    yield a
    a.stop()


@contextlib.contextmanager
def browser(chromium):
    with playwright_sync.sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=chromium, headless=False, args=ARGS, viewport={"width": 1400, "height": 900}
        )

        def only_loopback(route):
            host = urlparse(route.request.url).hostname
            if host in ("127.0.0.1", "localhost", None):
                route.continue_()
            else:
                route.abort()

        ctx.route("**/*", only_loopback)
        try:
            yield ctx
        finally:
            ctx.close()


def open_tab(ctx, app):
    """Open a tab and return (page, its server-side ClientView)."""
    before = {id(v) for v in app.view_list()}
    page = ctx.new_page()
    page.goto(app.url)
    view = _wait(lambda: next((v for v in app.view_list() if id(v) not in before), None), 30, "the tab to connect")
    page.get_by_role("button", name="Play", exact=True).wait_for(timeout=20_000)
    return page, view


def test_page_loads_with_working_webgl(app, chromium, artifacts):
    with browser(chromium) as ctx:
        page, view = open_tab(ctx, app)  # on_client_connect fires only once the browser has WebGL
        renderer = page.evaluate(
            """() => { const gl = document.createElement('canvas').getContext('webgl2');
                       if (!gl) return null;
                       const ext = gl.getExtension('WEBGL_debug_renderer_info');
                       return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER); }"""
        )
        assert renderer, "no WebGL2 context"
        assert "WebGL unavailable" not in page.inner_text("body")  # visible text (the bundle holds the string)
        assert "SwiftShader" in renderer or "ANGLE" in renderer or renderer
        assert page.locator("canvas").count() >= 1
        time.sleep(3.0)  # software rendering: let a few frames land
        page.screenshot(path=str(artifacts / "viser_scene.png"))


def test_play_flips_label_and_advances(app, chromium):
    with browser(chromium) as ctx:
        page, view = open_tab(ctx, app)
        t_start = view.t
        page.get_by_role("button", name="Play", exact=True).click()
        _wait(lambda: view.play.label == "Pause" and view.playing, what="label to flip to Pause")
        _wait(lambda: view.t > t_start + 0.2, what="playback to advance")
        page.get_by_role("button", name="Pause", exact=True).click()
        _wait(lambda: view.play.label == "Play" and not view.playing, what="label to flip back")


def test_slider_moves_body_pose(app, chromium):
    with browser(chromium) as ctx:
        page, view = open_tab(ctx, app)
        p0 = np.array(view.nodes.body.position)
        q0 = np.array(view.nodes.body.wxyz)
        time_slider = page.get_by_role("slider").first  # "Time (s)" is the first slider in the panel
        time_slider.focus()
        time_slider.press("End")  # keyboard, like a user: one round trip to the server
        _wait(lambda: view.k == len(view.result.time) - 1, what="the slider to move playback")
        p1 = np.array(view.nodes.body.position)
        q1 = np.array(view.nodes.body.wxyz)
        rec = view.result.rec
        assert not np.allclose(p0, p1) or not np.allclose(q0, q1)
        assert np.allclose(p1, rec.position[view.k])  # the pose shown is the full-resolution sample


def test_gimbal_sandbox_and_lock(app, chromium, artifacts):
    with browser(chromium) as ctx:
        page, view = open_tab(ctx, app)
        # Replay at the tumble's gimbal lock (ZYX pitch passes 90° at t = 1.25 s).
        view.seek(1.25)
        _wait(lambda: "Gimbal lock" in view.gimbal_md.content, what="the lock warning")
        page.get_by_text("Gimbal lock near").wait_for(timeout=10_000)
        time.sleep(2.0)
        page.screenshot(path=str(artifacts / "viser_gimbal.png"))
        page.get_by_role("button", name="Sandbox", exact=True).click()
        _wait(lambda: view.mode == "Sandbox", what="sandbox mode")
        page.get_by_role("button", name="Go to gimbal lock").click()
        _wait(lambda: abs(view.sandbox[1] - np.pi / 2) < 1e-6, what="θ2 = 90°")
        page.get_by_role("button", name="+x", exact=True).click()
        _wait(lambda: view.last_delta is not None, what="a body rotation")
        page.get_by_text("one degree of freedom is lost").wait_for(timeout=10_000)
        page.get_by_role("button", name="Other angle triple").click()
        time.sleep(2.0)
        page.screenshot(path=str(artifacts / "viser_sandbox.png"))
        page.get_by_role("button", name="Replay", exact=True).click()
        _wait(lambda: view.mode == "Replay", what="replay mode")


def test_two_tabs_keep_separate_playback(app, chromium):
    with browser(chromium) as ctx:
        page_a, view_a = open_tab(ctx, app)
        page_b, view_b = open_tab(ctx, app)
        assert view_a is not view_b and view_a.model is view_b.model  # the trial is shared
        page_a.get_by_role("button", name="Play", exact=True).click()
        _wait(lambda: view_a.playing and view_a.t > view_a.t0 + 0.2, what="tab A to play")
        assert not view_b.playing and view_b.t == view_b.t0
        assert view_b.play.label == "Play"


def test_bad_setting_shows_error_and_keeps_result(app, chromium):
    with browser(chromium) as ctx:
        page, view = open_tab(ctx, app)
        good = view.result
        page.get_by_role("tab", name="Reconstruction").click()
        view.bias.value = "rest"  # the tumble never rests: the engine refuses this window
        view.rest_s.value = 2.0
        view._settings_changed()
        assert view.result is good and view.error
        page.get_by_text("Kept the last good result").wait_for(timeout=10_000)


def test_export_plays_offline(app, chromium, tmp_path, artifacts):
    from strapdown.commands.common import from_scenario
    from strapdown.viz.viser_export import export_viser, write_client

    site = write_client(tmp_path / "site")
    export_viser(from_scenario("tumble"), site / "tumble.viser", max_frames=90)
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        with browser(chromium) as ctx:
            page = ctx.new_page()
            requested = []
            page.on("request", lambda r: requested.append(r.url))
            page.goto(f"http://127.0.0.1:{httpd.server_port}/?playbackPath=/tumble.viser")
            _wait(lambda: any(u.endswith("/tumble.viser") for u in requested), what="the recording to be fetched")
            page.locator("canvas").first.wait_for(timeout=20_000)
            time.sleep(3.0)
            page.screenshot(path=str(artifacts / "viser_export.png"))
    finally:
        httpd.shutdown()
