"""``strapdown synth`` and ``strapdown info`` from the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import strapdown as sd
from strapdown.cli import main


def test_synth_writes_raw_reconstruction_and_truth(tmp_path, capsys):
    out = tmp_path / "tumble.mcap"
    assert main(["synth", "tumble", "-o", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out} (")
    got = sd.read(out)
    assert got.derived is not None and got.truth is not None
    assert got.meta["scenario"] == "tumble" and got.meta["method"] == "magnus4"


def test_synth_rate_duration_and_params_reach_the_scenario(tmp_path):
    out = tmp_path / "c.mcap"
    assert main(["synth", "coning", "-o", str(out), "--rate", "200", "--duration", "0.5",
                 "--param", "half_angle_deg=5", "-q"]) == 0
    got = sd.read(out)
    assert got.trial.n == 101 and got.meta["params"]["half_angle_deg"] == 5
    assert got.meta["records"]["scenario"]["command"] == (
        "strapdown synth coning --param duration_s=0.5 --param half_angle_deg=5 --param rate_hz=200.0")


def test_synth_refuses_a_non_mcap_output(tmp_path, capsys):
    assert main(["synth", "sled", "-o", str(tmp_path / "x.csv")]) == 2
    assert "synth writes MCAP" in capsys.readouterr().err


def test_synth_reports_an_unknown_scenario_parameter(tmp_path, capsys):
    assert main(["synth", "sled", "-o", str(tmp_path / "x.mcap"), "--param", "nope=1"]) == 2
    assert "scenario 'sled'" in capsys.readouterr().err


@pytest.fixture
def recording(tmp_path):
    return sd.io.mcap.write_mcap(tmp_path / "s.mcap", *(lambda sc: (sc.trial, sd.reconstruct(sc.trial, sc.initial)))(
        sd.scenarios.get("sled", duration_s=0.01)))


def test_info_lists_topics_types_counts_and_rate(recording, capsys):
    assert main(["info", str(recording)]) == 0
    out = capsys.readouterr().out
    imu = next(line for line in out.splitlines() if line.startswith("/imu "))
    assert imu.split()[:3] == ["/imu", "sensor_msgs/msg/Imu", "101"]
    assert "10000 Hz, 0.01 s" in imu and "0 gap(s)" in imu
    assert "reconstruction" in out and 'method: "magnus4"' in out


def test_info_json_has_every_topic_and_metadata_record(recording, capsys):
    assert main(["info", str(recording), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "mcap" and d["profile"] == "ros2"
    assert d["topics"]["/tf"]["type"] == "tf2_msgs/msg/TFMessage" and d["topics"]["/tf"]["count"] == 101
    assert d["topics"]["/body/path"]["count"] == 1
    assert d["topics"]["/imu"]["timing"]["rate_hz"] == 10000.0
    assert set(d["metadata"]) == {"strapdown", "trial", "initial", "reconstruction"}


def test_info_says_a_file_is_truncated(recording, capsys):
    data = recording.read_bytes()
    recording.write_bytes(data[: len(data) - 200])
    assert main(["info", str(recording)]) == 2  # listed, then one error line
    out, err = capsys.readouterr()
    assert "TRUNCATED:" in out and "/imu " in out
    assert err.count("\n") == 1 and f"{recording}: truncated: file ends at byte" in err


def test_info_describes_a_csv(tmp_path, capsys):
    t = np.arange(6) / 50.0
    trial = sd.Trial(t, np.ones((6, 3)), gyro=np.zeros((6, 3)), magnetometer=np.full((6, 3), 30.0))
    p = sd.write(tmp_path / "t.csv", trial)
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "(CSV)" in out and "50 Hz" in out
    assert [line.split()[0] for line in out.splitlines() if line.startswith("  ") and "samples" in line] == [
        "accel", "gyro", "magnetometer"]


def test_info_on_a_missing_file_is_an_error(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_mcap_benchmark_runs_end_to_end():
    """Smoke run of benchmarks/bench_mcap.py on a small trial (no timing assertions)."""
    import subprocess
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_mcap.py"
    out = subprocess.run([sys.executable, str(bench), "--samples", "20001", "--repeat", "1"],
                         capture_output=True, text=True, timeout=300)
    assert "MCAP benchmark: 20,001 samples, " in out.stdout, out.stderr[-2000:]
    assert "export" in out.stdout and "import" in out.stdout and "peak RSS" in out.stdout
