"""The `strapdown reconstruct` command line."""

import subprocess
import sys

import numpy as np

from strapdown.cli import main


def test_reconstruct_a_scenario_prints_a_summary_with_truth_errors(capsys):
    assert main(["reconstruct", "sled"]) == 0
    out = capsys.readouterr().out
    assert "sled: 3001 samples, 0.3 s at 10000 Hz" in out
    assert "vs truth   max attitude error" in out


def test_reconstruct_writes_csv(tmp_path, capsys):
    out = tmp_path / "tumble.csv"
    assert main(["reconstruct", "tumble", "-o", str(out), "--euler-seq", "ZXZ", "-q"]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert "euler_ZXZ_1 [rad]" in header
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (301, len(header))


def test_csv_input_with_units_flag(tmp_path, capsys):
    p = tmp_path / "in.csv"
    p.write_text("time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n" + "".join(f"{k / 100},0,0,1,0,0,9\n" for k in range(101)))
    assert main(["reconstruct", str(p), "--units", "accel=g,gyro=deg/s"]) == 0
    out = capsys.readouterr().out
    assert "euler ZYX [9. 0. 0.] deg" in out  # 9 °/s for 1 s about z, resting in gravity


def test_bad_input_exits_2_with_a_message_naming_the_problem(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n0,0,0,1,0,0,1\n")
    assert main(["reconstruct", str(p)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv: column 'time' is duplicate at line 3 (sample 1)" in err


def test_unknown_input_lists_the_scenarios(capsys):
    from strapdown.scenarios import NAMES

    assert main(["reconstruct", "no_such_thing"]) == 2
    assert f"not a scenario name (scenarios: {', '.join(NAMES)})" in capsys.readouterr().err
    assert NAMES[:4] == ("coning", "sculling", "tumble", "sled")  # scenarios are appended, never reordered


def test_console_script_is_installed():
    r = subprocess.run([sys.executable, "-m", "strapdown.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("strapdown ")
