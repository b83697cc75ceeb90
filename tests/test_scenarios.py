"""The closed-form scenarios are self-consistent: their channels are exact derivatives of each other."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import strapdown as sd
from strapdown import quaternion as Q


def d5(y, t):
    """Five-point central derivative at samples 2 … N−3 (uniform t): error O(h⁴)."""
    h = t[1] - t[0]
    return (y[:-4] - 8 * y[1:-3] + 8 * y[3:-1] - y[4:]) / (12 * h)


@pytest.mark.parametrize("name,rate", [("coning", 2000.0), ("sculling", 2000.0), ("tumble", 2000.0), ("sled", 10000.0)])
def test_truth_channels_are_derivatives_of_each_other(name, rate):
    kw = {"duration_s": 1.0} if name != "sled" else {}
    tr = sd.scenarios.get(name, rate_hz=rate, **kw).truth
    t = tr.time

    def close(derivative, exact):
        err = np.abs(derivative - exact[2:-2]).max()
        assert err <= 1e-7 * max(1.0, np.abs(exact).max()), err

    close(2 * Q.multiply(Q.conjugate(tr.quaternion[2:-2]), d5(tr.quaternion, t))[:, 1:], tr.angular_velocity_body)
    close(d5(tr.angular_velocity_body, t), tr.angular_acceleration_body)
    close(d5(tr.position, t), tr.velocity)
    close(d5(tr.velocity, t), tr.acceleration)
    np.testing.assert_allclose(Q.norm(tr.quaternion), 1.0, atol=1e-15)


@pytest.mark.parametrize("name", ["coning", "sculling", "tumble", "sled"])
def test_specific_force_is_the_kinematic_acceleration_minus_gravity_in_body_axes(name):
    sc = sd.scenarios.get(name)
    f = sc.trial.accel
    a = Q.rotate(sc.truth.quaternion, f) + sc.gravity
    np.testing.assert_allclose(a, sc.truth.acceleration, atol=1e-12 * max(1.0, np.abs(a).max()))


def test_sculling_bessel_series_matches_an_ode_solution_at_1e_13():
    sc = sd.scenarios.get("sculling", rate_hz=100.0, duration_s=4.0)
    A, B, om = np.radians(5.0), 1.0, 4 * np.pi

    def rhs(t, y):
        phi = A * np.sin(om * t)
        a = B * np.sin(om * t) * np.array([0.0, np.cos(phi), np.sin(phi)])
        return np.concatenate([y[3:], a])

    sol = solve_ivp(rhs, (0.0, 4.0), np.zeros(6), t_eval=sc.truth.time, rtol=1e-13, atol=1e-15, method="DOP853")
    np.testing.assert_allclose(sol.y[3:].T, sc.truth.velocity, atol=1e-12)
    np.testing.assert_allclose(sol.y[:3].T, sc.truth.position, atol=1e-12)


def test_sculling_rectifies_into_a_steady_drift_of_b_j1_a():
    # sin Ωt · sin(A sin Ωt) averages J₁(A): the classic sculling rectification, here ≈ 0.0436 m/s².
    from scipy.special import jv

    sc = sd.scenarios.get("sculling", rate_hz=100.0, duration_s=4.0)
    assert sc.truth.velocity[-1, 2] / 4.0 == pytest.approx(jv(1, np.radians(5.0)), rel=1e-9)


def test_tumble_passes_exactly_through_zyx_gimbal_lock_at_a_sample():
    sc = sd.scenarios.get("tumble")
    k = int(round(sc.params["lock_time_s"] * sc.params["rate_hz"]))
    assert sd.euler.singularity_distance(sd.euler.angles(sc.truth.quaternion, "ZYX"), "ZYX")[k] <= 1e-7


def test_sled_ends_at_rest_after_a_25_g_pulse():
    sc = sd.scenarios.get("sled")
    # The sled pulse peaks at 25 g; the head, pitching forward 40° on its neck, sees 23.2 g along x.
    assert np.abs(sc.truth.acceleration[:, 0]).max() / 9.80665 == pytest.approx(23.19, abs=0.01)
    assert abs(sc.truth.velocity[-1, 0]) <= 1e-3  # head nearly back in place, sled stopped


def test_noise_changes_the_trial_but_not_the_truth():
    clean = sd.scenarios.get("tumble")
    noisy = sd.scenarios.get("tumble", gyro_noise_rad_s=0.01, seed=3)
    assert np.array_equal(clean.truth.quaternion, noisy.truth.quaternion)
    d = noisy.trial.gyro - clean.trial.gyro
    assert 0.009 <= d.std() <= 0.011
