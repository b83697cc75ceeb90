"""CSV import with units from the header, and the documented output columns."""

import numpy as np
import pytest

import strapdown as sd
from strapdown.io.csv import output_columns, read_csv, write_csv


def write(tmp_path, text, name="in.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_si_columns_read_as_is(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,9.8,0,0,0.1\n0.01,0,0,9.8,0,0,0.2\n")
    tr = read_csv(p).trial
    assert tr.time.tolist() == [0.0, 0.01]
    assert tr.gyro[:, 2].tolist() == [0.1, 0.2]


def test_units_in_brackets_convert_to_si(tmp_path):
    p = write(tmp_path, "time [ms],acc_x [g],acc_y [g],acc_z [g],gyr_x [deg/s],gyr_y [deg/s],gyr_z [deg/s]\n"
                        "0,0,0,1,0,0,180\n10,0,0,1,0,0,90\n")
    tr = read_csv(p).trial
    np.testing.assert_array_equal(tr.time, [0.0, 0.01])
    np.testing.assert_array_equal(tr.accel[:, 2], [9.80665, 9.80665])
    np.testing.assert_allclose(tr.gyro[:, 2], [np.pi, np.pi / 2], rtol=1e-15)


def test_xio_vendor_headers_are_recognised(tmp_path):
    p = write(tmp_path, "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
                        "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g),"
                        "Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)\n"
                        "0,0,0,57.29577951308232,0,0,1,15,0,-40\n0.0101,0,0,0,0,0,1,15,0,-40\n")
    lo = read_csv(p)
    assert lo.trial.gyro[0, 2] == pytest.approx(1.0, rel=1e-15)
    assert lo.trial.magnetometer[0].tolist() == [15.0, 0.0, -40.0]
    assert lo.meta["units"]["gyro"] == "deg/s"


def test_units_flag_applies_to_columns_without_units(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n1,0,0,1,0,0,1\n")
    tr = read_csv(p, units={"accel": "g", "gyro": "deg/s"}).trial
    assert tr.accel[0, 2] == 9.80665 and tr.gyro[0, 2] == pytest.approx(np.pi / 180)


def test_unknown_unit_names_file_and_column(tmp_path):
    p = write(tmp_path, "time,acc_x [furlong],acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n")
    with pytest.raises(sd.InputError, match=r"in.csv: column 2 'acc_x \[furlong\]': unknown unit 'furlong' for accel"):
        read_csv(p)


def test_unit_of_the_wrong_quantity_is_an_error(tmp_path):
    p = write(tmp_path, "time,acc_x [deg/s],acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n")
    with pytest.raises(sd.InputError, match="unit 'deg/s' is a gyro unit, not a accel unit"):
        read_csv(p)


def test_incomplete_channel_names_the_missing_column(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y\n0,0,0,1,0,0\n")
    with pytest.raises(sd.InputError, match=r"channel 'gyr' is incomplete: missing column\(s\) \['gyr_z'\]"):
        read_csv(p)


def test_missing_rate_channels_is_an_error(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z\n0,0,0,9.8\n1,0,0,9.8\n")
    with pytest.raises(sd.InputError, match="need gyr_x..z .* or angacc_x..z"):
        read_csv(p)


def test_nan_cell_names_column_and_line(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n1,0,nan,1,0,0,1\n")
    with pytest.raises(sd.InputError, match=r"column 'acc_y' has NaN at line 3 \(sample 1\)"):
        read_csv(p)


def test_text_cell_names_column_and_line(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n1,0,0,1,oops,0,1\n")
    with pytest.raises(sd.InputError, match=r"line 3, column 'gyr_x': not a number"):
        read_csv(p)


def test_time_going_backwards_names_the_line(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,1,0,0,1\n2,0,0,1,0,0,1\n1,0,0,1,0,0,1\n")
    with pytest.raises(sd.InputError, match=r"column 'time' is non-monotonic at line 4 \(sample 2\)"):
        read_csv(p)


def test_extra_columns_are_kept_not_dropped(tmp_path):
    p = write(tmp_path, "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,opt_qw\n0,0,0,9.8,0,0,1,0.5\n1,0,0,9.8,0,0,1,nan\n")
    extra = read_csv(p).meta["extra_columns"]
    assert extra["opt_qw"][0] == 0.5 and np.isnan(extra["opt_qw"][1])


def test_written_csv_reads_back_bit_identical_raw_channels(tmp_path):
    sc = sd.scenarios.get("tumble", inputs="both")
    rec = sd.reconstruct(sc.trial, sc.initial)
    out = write_csv(tmp_path / "out.csv", sc.trial, rec)
    back = read_csv(out).trial
    for name in ("time", "accel", "gyro", "angular_accel"):
        assert np.array_equal(getattr(back, name), getattr(sc.trial, name)), name
    extra = read_csv(out).meta["extra_columns"]
    assert np.array_equal(extra["q_w [1]"], rec.quaternion[:, 0])
    assert np.array_equal(extra["pos_z [m]"], rec.position[:, 2])


def test_output_columns_are_documented_names_with_units():
    sc = sd.scenarios.get("sled", rate_hz=1000.0)
    rec = sd.reconstruct(sc.trial, sc.initial)
    names = [n for n, _ in output_columns(sc.trial, rec, "ZYX")]
    for expected in ("time [s]", "pos_x [m]", "vel_y [m/s]", "acc_i_z [m/s^2]", "q_w [1]", "q_norm [1]",
                     "dcm_23 [1]", "euler_ZYX_2 [rad]", "euler_rate_ZYX_1 [rad/s]", "euler_accel_ZYX_3 [rad/s^2]",
                     "omega_i_x [rad/s]", "alpha_b_y [rad/s^2]", "gimbal_distance_ZYX [rad]"):
        assert expected in names
    assert len(names) == len(set(names))


def test_missing_output_folder_is_named_before_any_work(tmp_path):
    sc = sd.scenarios.get("sled", rate_hz=1000.0)
    target = tmp_path / "missing_dir" / "out.csv"
    with pytest.raises(sd.InputError, match=r"out.csv: output folder '.*missing_dir' does not exist$"):
        write_csv(target, sc.trial)
    assert not target.parent.exists()
