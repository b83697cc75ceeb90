"""Vendor readers, each on a small file written here in the vendor's documented layout, exact values."""

import numpy as np
import pytest

import strapdown as sd
from strapdown.cli import main
from strapdown.io.detect import detect

G0 = 9.80665
D2R = np.pi / 180


def write(tmp_path, name, text, encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding))
    return p


XSENS = """// General information:
//  MT Manager version: 2022.2.0
// Device information:
//  DeviceId: 00B42D4F
//  ProductCode: MTW2-3A7G6
// Device settings:
//  Update Rate: 100.0Hz
//  Filter Profile: human(46.1)
// Coordinate system: ENU
PacketCounter{d}SampleTimeFine{d}Acc_X{d}Acc_Y{d}Acc_Z{d}Gyr_X{d}Gyr_Y{d}Gyr_Z{d}Mag_X{d}Mag_Y{d}Mag_Z{d}Quat_q0{d}Quat_q1{d}Quat_q2{d}Quat_q3
65534{d}4294947296{d}0.1{d}0.2{d}9.8{d}0.01{d}0.02{d}0.03{d}0.5{d}0{d}-0.8{d}1{d}0{d}0{d}0
65535{d}4294957296{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN{d}NaN
0{d}4294967196{d}0.1{d}0.2{d}9.7{d}0.01{d}0.02{d}0.04{d}0.5{d}0{d}-0.8{d}0.7071067811865476{d}0{d}0{d}0.7071067811865476
2{d}3904{d}0.1{d}0.2{d}9.6{d}0.01{d}0.02{d}0.05{d}0.5{d}0{d}-0.8{d}0{d}0{d}0{d}1
"""


@pytest.mark.parametrize("delim", ["\t", ",", ";", " "])
def test_xsens_export_any_separator_wraps_and_drops_empty_rows(tmp_path, delim):
    p = write(tmp_path, "MT_01.txt", XSENS.format(d=delim))
    assert detect(p) == "xsens"
    lo = sd.read(p)
    tr = lo.trial
    # SampleTimeFine 4294947296 → 4294967196 (+19900 ticks) → wrap → 3904 (+4004 ticks), 10 kHz
    np.testing.assert_array_equal(tr.time, [0.0, 19900 / 1e4, 23904 / 1e4])
    np.testing.assert_array_equal(tr.accel[:, 2], [9.8, 9.7, 9.6])
    np.testing.assert_array_equal(tr.gyro[:, 2], [0.03, 0.04, 0.05])  # rad/s: the MT Manager unit
    assert any("dropped 1 row(s) without a sample" in r and "line 12" in r for r in lo.meta["report"])
    ref = lo.meta["reference"]
    assert ref.kind == "filter" and ref.frame == "ENU"
    np.testing.assert_array_equal(ref.quaternion[2], [0, 0, 0, 1])
    assert "Mag_X" in lo.meta["extra_columns"]


def test_xsens_packet_counter_needs_the_rate_and_keeps_lost_packets_as_gaps(tmp_path):
    text = "// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n" + "".join(
        f"{c}\t0\t0\t9.81\t0\t0\t0.1\n" for c in (65533, 65535, 0, 3))
    p = write(tmp_path, "pc.txt", text)
    tr = sd.read(p).trial
    np.testing.assert_array_equal(tr.time, np.array([0, 2, 3, 6]) / 100.0)  # 16-bit wrap, two gaps
    p2 = write(tmp_path, "pc2.txt", text.replace("// Update Rate: 100.0Hz", "// Filter Profile: human"))
    with pytest.raises(sd.InputError, match=r"pc2.txt: no time column, only the sample counter 'PacketCounter'.*--rate HZ"):
        sd.read(p2)
    np.testing.assert_array_equal(sd.read(p2, rate=50.0).trial.time, np.array([0, 2, 3, 6]) / 50.0)


MOVELLA = """Movella DOT Data Exporter v2023.6
Device Tag:,DOT 1
Firmware Version:,2.6.0
Sample rate:,60Hz
PacketCounter,SampleTimeFine,Quat_W,Quat_X,Quat_Y,Quat_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z
1,4294960000,1,0,0,0,0,0,9.81,0,0,90
2,4294976666,1,0,0,0,0,0,9.81,0,0,180
3,16666,1,0,0,0,0,0,9.81,0,0,-45
"""


def test_movella_dot_gyro_is_deg_per_s_and_sample_time_fine_wraps(tmp_path):
    p = write(tmp_path, "dot.csv", MOVELLA)
    assert detect(p) == "movella"
    lo = sd.read(p)
    # µs: 4294960000 → 4294976666 (wraps at 2^32 = 4294967296) → 16666 + 2^32
    np.testing.assert_array_equal(lo.trial.time, [0.0, 16666e-6, (16666 + 4294967296 - 4294960000) * 1e-6])
    np.testing.assert_array_equal(lo.trial.gyro[:, 2], np.array([90, 180, -45]) * D2R)
    assert lo.meta["units"]["gyro"] == "deg/s" and lo.meta["reference"].kind == "filter"


SHIMMER = ('"sep=,"\n'
           "Shimmer_8A3E_Timestamp_Unix_CAL,Shimmer_8A3E_Accel_LN_X_CAL,Shimmer_8A3E_Accel_LN_Y_CAL,"
           "Shimmer_8A3E_Accel_LN_Z_CAL,Shimmer_8A3E_Gyro_X_CAL,Shimmer_8A3E_Gyro_Y_CAL,Shimmer_8A3E_Gyro_Z_CAL,"
           "Shimmer_9B01_Timestamp_Unix_CAL,Shimmer_9B01_Accel_LN_X_CAL,Shimmer_9B01_Accel_LN_Y_CAL,"
           "Shimmer_9B01_Accel_LN_Z_CAL,Shimmer_9B01_Gyro_X_CAL,Shimmer_9B01_Gyro_Y_CAL,Shimmer_9B01_Gyro_Z_CAL\n"
           "CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL,CAL\n"
           "ms,m/(s^2),m/(s^2),m/(s^2),deg/s,deg/s,deg/s,ms,m/(s^2),m/(s^2),m/(s^2),deg/s,deg/s,deg/s\n"
           "1700000000123.25,0,0,9.81,0,0,10,1700000000124,0,0,9.8,1,0,0\n"
           "1700000000133.25,0,0,9.81,0,0,20,1700000000134,0,0,9.8,2,0,0\n"
           "1700000000143.5,0,0,9.81,0,0,30,1700000000144,0,0,9.8,3,0,0\n")


def test_shimmer_consensys_several_devices_exact_unix_origin(tmp_path, capsys):
    p = write(tmp_path, "shimmer.csv", SHIMMER)
    assert detect(p) == "shimmer"
    with pytest.raises(sd.InputError, match=r"2 sensors in the file \(Shimmer_8A3E, Shimmer_9B01\).*--sensor NAME"):
        sd.read(p)
    lo = sd.read(p, sensor="Shimmer_8A3E")
    assert lo.trial.meta["time_origin_ns"] == 1_700_000_000_123_250_000
    np.testing.assert_array_equal(lo.trial.time, [0.0, 0.01, 0.02025])
    np.testing.assert_array_equal(lo.trial.gyro[:, 2], np.array([10, 20, 30]) * D2R)
    with pytest.raises(sd.InputError, match=r"no sensor 'Shimmer_0000' in the file \(sensors: Shimmer_8A3E, Shimmer_9B01\)"):
        sd.read(p, sensor="Shimmer_0000")
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "sensors    Shimmer_8A3E (accel, gyro; 3 rows), Shimmer_9B01 (accel, gyro; 3 rows)" in out


APDM = """Format=8
Sample Rate,128.0
Time,Lumbar/Accelerometer/X,Lumbar/Accelerometer/Y,Lumbar/Accelerometer/Z,Lumbar/Gyroscope/X,Lumbar/Gyroscope/Y,Lumbar/Gyroscope/Z,Foot/Accelerometer/X,Foot/Accelerometer/Y,Foot/Accelerometer/Z,Foot/Gyroscope/X,Foot/Gyroscope/Y,Foot/Gyroscope/Z
s,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s
0,0,0,9.8,0,0,0.5,0,9.8,0,1,0,0
0.0078125,0,0,9.8,0,0,0.25,0,9.8,0,2,0,0
"""


def test_apdm_csv_with_unit_row_and_two_sensors(tmp_path):
    p = write(tmp_path, "apdm.csv", APDM)
    assert detect(p) == "apdm"
    lo = sd.read(p, sensor="Foot")
    np.testing.assert_array_equal(lo.trial.time, [0.0, 0.0078125])
    np.testing.assert_array_equal(lo.trial.gyro[:, 0], [1.0, 2.0])
    assert sd.read(p, sensor="lumbar").trial.gyro[1, 2] == 0.25  # names match case-insensitively


def test_apdm_format7_time_is_microseconds_since_1970(tmp_path):
    text = ("Format=7\nTime,Lumbar/Accelerometer/X,Lumbar/Accelerometer/Y,Lumbar/Accelerometer/Z,"
            "Lumbar/Gyroscope/X,Lumbar/Gyroscope/Y,Lumbar/Gyroscope/Z\n"
            "1600000000000001,0,0,9.8,0,0,0.5\n1600000000007813,0,0,9.8,0,0,0.5\n")
    lo = sd.read(write(tmp_path, "apdm7.csv", text))
    assert lo.trial.meta["time_origin_ns"] == 1_600_000_000_000_001_000
    np.testing.assert_array_equal(lo.trial.time, [0.0, 7812e-6])


def test_apdm_h5(tmp_path):
    import h5py

    p = tmp_path / "walk.h5"
    t_us = np.array([1_600_000_000_000_000, 1_600_000_000_007_812, 1_600_000_000_015_625], dtype=np.uint64)
    with h5py.File(p, "w") as f:
        g = f.create_group("Sensors/1234")
        g["Accelerometer"] = np.tile([0.0, 0.0, 9.8], (3, 1))
        g["Gyroscope"] = np.array([[0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.3]])
        g["Time"] = t_us
        g.create_group("Configuration").attrs["Label 0"] = b"Lumbar"
        f["Processed/1234/Orientation"] = np.tile([1.0, 0, 0, 0], (3, 1))
    assert detect(p) == "apdm-h5"
    lo = sd.read(p)
    assert lo.meta["sensor"] == "Lumbar" and lo.trial.meta["time_origin_ns"] == 1_600_000_000_000_000_000
    np.testing.assert_array_equal(lo.trial.time, [0.0, 0.007812, 0.015625])
    np.testing.assert_array_equal(lo.trial.gyro[:, 2], [0.1, 0.2, 0.3])
    assert lo.meta["reference"].kind == "filter"


def test_xio_ngimu_sensors_csv_with_barometer(tmp_path):
    text = ("Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
            "Accelerometer Y (g),Accelerometer Z (g),Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT),"
            "Barometer (hPa)\n0.000,0,0,180,0,0,1,20,0,-40,1013.2\n0.010,0,0,90,0,0,1,20,0,-40,1013.3\n")
    p = write(tmp_path, "sensors.csv", text)
    assert detect(p) == "x-io"
    lo = sd.read(p)
    np.testing.assert_array_equal(lo.trial.gyro[:, 2], [np.pi, np.pi / 2])
    np.testing.assert_array_equal(lo.trial.accel[:, 2], [G0, G0])
    assert lo.meta["extra_columns"]["Barometer (hPa)"].tolist() == [1013.2, 1013.3]


def test_opensim_sto_attaches_as_reference(tmp_path):
    sto = ("DataRate=100.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.1\nendheader\n"
           "time\tpelvis_imu\ttibia_r_imu\n0\t1,0,0,0\t0,1,0,0\n0.01\t0.7071067811865476,0,0,0.7071067811865476\t0,0,1,0\n")
    ref = write(tmp_path, "orient.sto", sto)
    imu = write(tmp_path, "imu.csv", "time,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n")
    assert detect(ref) == "opensim"
    with pytest.raises(sd.InputError, match="holds no IMU channels; attach it to an IMU file as a reference"):
        sd.read(ref)
    with pytest.raises(sd.InputError, match=r"2 orientation columns \(pelvis_imu, tibia_r_imu\)"):
        sd.read(imu, reference=ref)
    lo = sd.read(imu, reference=ref, reference_sensor="tibia_r_imu", time_offset=0.5)
    r = lo.meta["reference"]
    assert r.kind == "reference" and r.time.tolist() == [0.5, 0.51]
    np.testing.assert_array_equal(r.quaternion, [[0, 1, 0, 0], [0, 0, 1, 0]])


def test_xsens_like_names_without_the_mt_manager_preamble_are_judged(tmp_path):
    text = "PacketCounter,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n" + "".join(f"{c},0,0,9.81,0,0,{60 * c}\n" for c in range(4))
    p = write(tmp_path, "logger.csv", text)
    assert detect(p) == "xsens"
    with pytest.raises(sd.InputError, match="channel gyro .* no declared unit and peaks at 180: .* likely deg/s"):
        sd.read(p, rate=100.0)
    # SampleTimeFine without Movella markers is not taken as a DOT file (whose gyro would be deg/s)
    p2 = write(tmp_path, "stf.csv", text.replace("PacketCounter", "SampleTimeFine"))
    assert detect(p2) == "xsens"
