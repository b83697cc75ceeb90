"""The viser app without a browser: model, bad input, export, server start/stop."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import strapdown as sd
from strapdown.commands import view as view_cmd
from strapdown.commands.common import from_scenario
from strapdown.viz.viser_model import CHANNELS, Model, Settings
from strapdown.viz.viser_plots import chart_data


def _loaded(name="tumble"):
    return from_scenario(name)


def test_model_caches_and_shares_results():
    calls = []

    def counting(*a, **k):
        calls.append(1)
        return sd.reconstruct(*a, **k)

    m = Model(_loaded(), reconstruct=counting, integrate_euler=sd.integrate_euler)
    s = m.default_settings
    r1 = m.result(s)
    r2 = m.result(Settings(**vars(s)))
    assert r1 is r2 and len(calls) == 1
    assert r1.truth_q is not None and r1.err_quat.max() < 1e-6
    assert m.layout is not None
    r3 = m.result(Settings(method="becker", seq="ZXZ"))
    assert r3.rec.method == "becker" and len(calls) == 2


def test_bad_setting_raises_and_caches_nothing():
    m = Model(_loaded())
    good = m.result(m.default_settings)
    bad = Settings(bias="rest", rest_s=2.0)  # the tumble moves in its first 2 s: not a rest
    with pytest.raises(ValueError):
        m.result(bad)
    assert bad not in m._cache and m.result(m.default_settings) is good


def test_euler_integration_runs_in_background_and_reports():
    m = Model(_loaded())
    res = m.result(m.default_settings)
    got = []
    m.start_euler(res, got.append)
    m.start_euler(res, got.append)  # a second tab waiting on the same thread
    t = time.monotonic()
    while len(got) < 2 and time.monotonic() - t < 30:
        time.sleep(0.01)
    assert got == [res, res] and res.euler is not None
    assert res.euler_error.shape == res.time.shape


@pytest.mark.parametrize("channel", list(CHANNELS))
def test_chart_data_has_marker_at_now(channel):
    m = Model(_loaded())
    res = m.result(m.default_settings)
    m.start_euler(res)
    t = time.monotonic()
    while res.euler is None and time.monotonic() - t < 30:
        time.sleep(0.01)
    out = chart_data(res, channel, 1.0)
    assert out is not None
    data, labels, _unit = out
    assert len(data) == len(labels) + 2 and len({len(d) for d in data}) == 1
    tt, marker = data[0], data[-1]
    assert np.all(np.diff(tt) >= 0)
    j = np.flatnonzero(np.isfinite(marker))
    assert len(j) == 2 and np.allclose(tt[j], 1.0)


def test_view_bad_file_exits_nonzero(tmp_path, capsys):
    bad = tmp_path / "broken.csv"
    bad.write_text("time,acc_x\n0,1\n0,2\n")
    rc = view_cmd.main(["view", str(bad)])
    assert rc != 0
    err = capsys.readouterr().err
    assert "broken.csv" in err and "error" in err


def test_view_unknown_input_exits_nonzero(capsys):
    assert view_cmd.main(["view", "no-such-scenario-or-file"]) != 0
    assert "no-such-scenario-or-file" in capsys.readouterr().err


def test_export_writes_viser_recording(tmp_path):
    from strapdown.viz.viser_export import export_viser, write_client

    out = export_viser(_loaded("coning"), tmp_path / "coning.viser", max_frames=60)
    assert out.stat().st_size > 1000
    site = write_client(tmp_path / "site")
    assert (site / "index.html").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_server_starts_prints_url_and_stops_cleanly(sig):
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "strapdown.commands.view", "view", "tumble", "--port", str(port)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        url = None
        t = time.monotonic()
        lines = []
        while time.monotonic() - t < 60:
            line = proc.stdout.readline()
            lines.append(line)
            m = re.search(r"at (http://127\.0\.0\.1:(\d+)/)", line)
            if m:
                url, got = m.group(1), int(m.group(2))
                break
        assert url, "".join(lines)
        assert got == port
        assert not _port_free(port)
        proc.send_signal(sig)
        assert proc.wait(timeout=20) == 0
        assert _port_free(port)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_busy_port_moves_and_url_says_so():
    from strapdown.viz.viser_app import ViserApp

    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        busy = blocker.getsockname()[1]
        app = ViserApp(_loaded(), port=busy)
        try:
            assert app.port != busy and f":{app.port}/" in app.url
            assert app.server.get_host() == "127.0.0.1"
        finally:
            app.stop()
