"""Real-data aids: rest detection, gyro bias, levelling — off by default."""

import numpy as np
import pytest

import strapdown as sd
from strapdown import aids
from strapdown import quaternion as Q


def rest_then_coning(bias=(0.003, -0.002, 0.004), tilt_deg=(4.0, -3.0)):
    """2 s at rest (tilted, yaw 30°), then a smooth turn about a fixed body axis; biased gyro."""
    rate = 200.0
    t = np.arange(int(5.0 * rate) + 1) / rate
    n_rest = int(2.0 * rate)
    q_tilt = sd.euler.to_quaternion(np.radians([[30.0, tilt_deg[0], tilt_deg[1]]]), "ZYX")[0]
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    tau = np.clip(t - 2.0, 0.0, None)
    # θ̇ = 1 − cos 2πτ: starts from rest with zero rate and zero angular acceleration.
    theta = tau - np.sin(2 * np.pi * tau) / (2 * np.pi)
    dtheta = 1 - np.cos(2 * np.pi * tau)
    q = Q.multiply(q_tilt, Q.axis_angle(axis, theta))
    w = dtheta[:, None] * axis + np.asarray(bias)
    f = np.einsum("nji,nj->ni", Q.to_dcm(q), np.broadcast_to([0.0, 0.0, 9.80665], (t.size, 3)))
    return sd.Trial(t, f, gyro=w, name="rest+coning"), q, n_rest


def test_rest_is_detected_at_the_start():
    trial, _, n_rest = rest_then_coning()
    t0, t1 = aids.detect_rest(trial)
    assert t0 == 0.0
    # The turn starts with zero rate and α, so it stays below the 0.1 rad/s threshold for a few samples.
    assert 1.9 <= t1 <= 2.1


def test_gyro_bias_is_the_mean_rate_at_rest():
    trial, _, _ = rest_then_coning()
    np.testing.assert_allclose(aids.gyro_bias(trial, (0.0, 1.5)), [0.003, -0.002, 0.004], atol=1e-15)


def test_rest_window_with_motion_is_an_error_naming_the_sample():
    trial, _, n_rest = rest_then_coning()
    with pytest.raises(sd.InputError, match=r"rest\+coning: rest window \(1.0, 3.0\) s is not at rest: motion at sample"):
        aids.gyro_bias(trial, (1.0, 3.0))


def test_no_rest_at_the_start_is_an_error():
    sc = sd.scenarios.get("tumble")
    with pytest.raises(sd.InputError, match="no rest at the start"):
        aids.detect_rest(sc.trial)


def test_levelling_recovers_roll_and_pitch_and_keeps_yaw():
    trial, q, _ = rest_then_coning()
    q0 = aids.level_orientation(trial, yaw_from=sd.euler.to_quaternion(np.radians([[30.0, 0, 0]]))[0],
                                gravity=sd.DEFAULT_GRAVITY, window=(0.0, 1.5))
    assert Q.angle_between(q0, q[0]) <= 1e-12


def test_bias_removal_and_levelling_in_reconstruct_restore_exact_attitude():
    trial, q, _ = rest_then_coning()
    yaw_only = sd.euler.to_quaternion(np.radians([[30.0, 0, 0]]))[0]
    rec = sd.reconstruct(trial, sd.InitialState(orientation=yaw_only), gyro_bias="rest", rest=(0.0, 1.5), level_from_rest=True)
    assert Q.angle_between(rec.quaternion, q).max() <= 1e-7
    assert rec.settings["gyro_bias_rad_s"] == pytest.approx([0.003, -0.002, 0.004], abs=1e-15)
    raw = sd.reconstruct(trial, sd.InitialState(orientation=yaw_only))
    assert Q.angle_between(raw.quaternion, q).max() > 1e-2  # off by default: the bias is integrated


def test_levelling_needs_gravity_on_the_z_axis():
    trial, _, _ = rest_then_coning()
    with pytest.raises(sd.InputError, match="gravity along the z axis"):
        aids.level_orientation(trial, (1, 0, 0, 0), (9.8, 0.0, 0.0), (0.0, 1.5))


def test_start_integrates_from_movement_with_the_bias_of_the_rest_before_it():
    trial, q, n_rest = rest_then_coning()
    t_start = trial.time[n_rest]
    rec = sd.reconstruct(trial, sd.InitialState(orientation=q[n_rest]), gyro_bias="rest", rest=(0.0, 1.5),
                         start=t_start)
    assert rec.time[0] == t_start and rec.n == trial.n - n_rest
    assert Q.angle_between(rec.quaternion, q[n_rest:]).max() <= 1e-7
    assert rec.settings["start_sample"] == n_rest
