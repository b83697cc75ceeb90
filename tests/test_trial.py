"""Bad input gets a clear error naming the channel and sample — never a wrong answer."""

import numpy as np
import pytest

import strapdown as sd

T = np.arange(10) * 0.01
ACC = np.tile([0.0, 0.0, 9.80665], (10, 1))
GYR = np.zeros((10, 3))


def test_nan_names_channel_sample_and_component():
    g = GYR.copy()
    g[4, 2] = np.nan
    with pytest.raises(sd.InputError, match=r"channel 'gyro' has NaN at sample 4, component 2"):
        sd.Trial(T, ACC, gyro=g)


def test_inf_in_time_is_named():
    t = T.copy()
    t[7] = np.inf
    with pytest.raises(sd.InputError, match=r"channel 'time' has inf at sample 7"):
        sd.Trial(t, ACC, gyro=GYR)


def test_duplicate_time_names_the_sample():
    t = T.copy()
    t[5] = t[4]
    with pytest.raises(sd.InputError, match=r"'time' is duplicate at sample 5"):
        sd.Trial(t, ACC, gyro=GYR)


def test_time_going_backwards_names_the_sample():
    t = T.copy()
    t[6] = 0.0
    with pytest.raises(sd.InputError, match=r"'time' is non-monotonic .* at sample 6"):
        sd.Trial(t, ACC, gyro=GYR)


def test_mismatched_lengths_are_named():
    with pytest.raises(sd.InputError, match=r"channel 'gyro' has 9 samples but 'time' has 10"):
        sd.Trial(T, ACC, gyro=GYR[:9])


def test_wrong_shape_is_named():
    with pytest.raises(sd.InputError, match=r"channel 'accel' must have shape \(N, 3\), got \(10, 2\)"):
        sd.Trial(T, ACC[:, :2], gyro=GYR)


def test_missing_rate_channel_is_an_error():
    with pytest.raises(sd.InputError, match="give 'gyro' .* or 'angular_accel'"):
        sd.Trial(T, ACC)


def test_unknown_accel_kind_is_an_error():
    with pytest.raises(sd.InputError, match="accel_kind must be one of"):
        sd.Trial(T, ACC, gyro=GYR, accel_kind="g-force")


def test_zero_norm_initial_quaternion_is_an_error():
    with pytest.raises(sd.InputError, match="zero-norm quaternion"):
        sd.InitialState(orientation=(0, 0, 0, 0))


def test_angular_acceleration_path_needs_the_initial_angular_velocity():
    trial = sd.Trial(T, ACC, angular_accel=GYR, name="lab.csv")
    with pytest.raises(sd.InputError, match="lab.csv: only angular acceleration .* initial body angular velocity"):
        sd.reconstruct(trial, sd.InitialState())


def test_unknown_method_is_an_error():
    with pytest.raises(sd.InputError, match="unknown method 'euler'"):
        sd.reconstruct(sd.Trial(T, ACC, gyro=GYR), method="euler")


def test_trial_arrays_are_read_only_copies():
    g = GYR.copy()
    tr = sd.Trial(T, ACC, gyro=g)
    g[0, 0] = 5.0
    assert tr.gyro[0, 0] == 0.0
    with pytest.raises(ValueError):
        tr.gyro[0, 0] = 1.0


def test_slice_keeps_absolute_time():
    tr = sd.Trial(T, ACC, gyro=GYR).slice(3, 8)
    assert tr.n == 5 and tr.time[0] == T[3]
