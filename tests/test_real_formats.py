"""The readers on the shared real recordings (never copied into the repository)."""

import numpy as np
import pytest

import strapdown as sd
from strapdown.cli import main

G0 = 9.80665


def test_gaitmap_two_header_rows_two_sensors(shared_data, capsys):
    p = shared_data / "gaitmap" / "imu_sample.csv"
    with pytest.raises(sd.InputError, match=r"2 sensors in the file \(left_sensor, right_sensor\)"):
        sd.read(p)
    with pytest.raises(sd.InputError, match=r"only the sample counter 'axis', and the file states no rate"):
        sd.read(p, sensor="left_sensor")
    with pytest.raises(sd.InputError, match=r"channel gyro \(gyr_x, gyr_y, gyr_z\) has no declared unit and peaks at "
                                            r"720.3: implausible in rad/s .* likely deg/s"):
        sd.read(p, sensor="right_sensor", rate=204.8)
    lo = sd.read(p, sensor="left_sensor", rate=204.8, units={"gyro": "deg/s"})
    raw = np.genfromtxt(p, delimiter=",", skip_header=2)
    np.testing.assert_array_equal(lo.trial.time, raw[:, 0] / 204.8)
    np.testing.assert_array_equal(lo.trial.accel[:, 0], raw[:, 1])
    np.testing.assert_array_equal(lo.trial.gyro[:, 2], raw[:, 11] * (np.pi / 180))
    assert main(["info", str(p)]) == 0
    assert "sensors    left_sensor (accel, gyro; 7928 rows), right_sensor (accel, gyro; 7928 rows)" in capsys.readouterr().out


def test_stanford_impacts_declared_g_without_gravity_load_only_as_kinematic(shared_data):
    p = shared_data / "stanford_impacts" / "impact_1.csv"
    with pytest.raises(sd.InputError, match=r"far below gravity .* --accel-kind kinematic"):
        sd.read(p)
    lo = sd.read(p, accel_kind="kinematic")
    raw = np.genfromtxt(p, delimiter=",", skip_header=1)
    np.testing.assert_array_equal(lo.trial.accel, raw[:, 7:10] * G0)
    np.testing.assert_array_equal(lo.trial.angular_accel, raw[:, 4:7])


def test_fusion_log_loads_as_is(shared_data):
    p = shared_data / "fusion" / "sensor_data.csv"
    lo = sd.read(p)
    raw = np.genfromtxt(p, delimiter=",", skip_header=1)
    assert lo.meta["format"] == "x-io"
    np.testing.assert_array_equal(lo.trial.time, raw[:, 0])
    np.testing.assert_array_equal(lo.trial.accel, raw[:, 4:7] * G0)


def test_broad_optical_columns_are_the_reference(shared_data):
    p = shared_data / "broad" / "16_undisturbed_fast_translation_B.csv"
    lo = sd.read(p)
    d = np.genfromtxt(p, delimiter=",", names=True)
    ref = lo.meta["reference"]
    assert ref.kind == "reference"
    np.testing.assert_array_equal(ref.quaternion, np.column_stack([d[f"opt_q{c}"] for c in "wxyz"]))
    np.testing.assert_array_equal(ref.position, np.column_stack([d[f"opt_p{c}"] for c in "xyz"]))
    np.testing.assert_array_equal(lo.trial.gyro, np.column_stack([d[f"gyr_{c}"] for c in "xyz"]))
