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
def test_chart_data_is_finite_with_marker_at_now(channel):
    """uPlot draws nothing when a series holds NaN: every array is finite, the marker crosses at t_now."""
    m = Model(_loaded("near_lock"), integrate_euler=sd.integrate_euler)
    res = m.result(m.default_settings)
    m.start_euler(res)
    t = time.monotonic()
    while res.euler is None and time.monotonic() - t < 30:
        time.sleep(0.01)
    out = chart_data(res, channel, 1.0)
    assert out is not None
    data, labels, _unit = out
    # t, the curves, two clip-mark series, the marker; all of one length and finite.
    assert len(data) == len(labels) + 4 and len({len(d) for d in data}) == 1
    assert all(np.all(np.isfinite(d)) for d in data)
    tt, marker = data[0], data[-1]
    assert np.all(np.diff(tt) >= 0)
    j = int(np.flatnonzero(marker > 1)[0])  # first sample above the "now" scale [0, 1]
    assert tt[j] == 1.0 and tt[j - 1] == 1.0 and np.all(marker[:j] == -1.0) and np.all(marker[j:] == 2.0)
    sc = out.scale
    for col in data[1 : 1 + len(labels)]:
        assert np.all((col >= sc.lo) & (col <= sc.hi))


def test_chart_of_euler_rates_at_lock_is_clipped_not_flattened():
    """At the tumble's exact lock the Euler rates reach ~1e12 deg/s; the scale must follow the bulk."""
    m = Model(_loaded("tumble"))
    res = m.result(m.default_settings)
    rates = np.degrees(res.rec.euler_rate("ZYX"))
    out = chart_data(res, "Euler rates", 0.5)
    sc = out.scale
    bulk = np.percentile(np.abs(rates[np.isfinite(rates)]), 99)
    assert sc.clipped and sc.hi < 2 * bulk and sc.n_above + sc.n_below >= 1
    assert np.nanmax(np.abs(rates)) > 1e6 * sc.hi  # the spike is real and would flatten an auto range


def test_chart_values_at_now_are_interpolated():
    m = Model(_loaded("coning"))
    res = m.result(m.default_settings)
    out = chart_data(res, "raw: gyro (body)", 0.005)  # between samples 0 and 1 (100 Hz)
    tt, gx = out.data[0], out.data[1]
    j = int(np.flatnonzero(tt == 0.005)[0])
    g = res.rec.trial.gyro[:, 0]
    assert gx[j] == pytest.approx(0.5 * (g[0] + g[1]), abs=1e-15)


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
