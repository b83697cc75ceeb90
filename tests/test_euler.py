"""Euler angles, analytic rates and accelerations, and singularity distance, all 24 sequences."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import strapdown as sd
from strapdown import euler as E
from strapdown import quaternion as Q

SEQS = E.SEQUENCES


def test_there_are_twelve_sequences_each_intrinsic_and_extrinsic():
    assert len(SEQS) == 24 and len({s.lower() for s in SEQS}) == 12


@pytest.mark.parametrize("seq", SEQS)
def test_angles_agree_with_scipy_and_reproduce_the_dcm(seq):
    sc = sd.scenarios.get("tumble", rate_hz=50.0)
    q = sc.truth.quaternion
    ang = E.angles(1.7 * q, seq)  # the carried norm does not matter
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy's gimbal-lock notice
        ref = Rotation.from_quat(Q.to_xyzw(q)).as_euler(seq)
    diff = np.abs(ang - ref)
    assert np.minimum(diff, 2 * np.pi - diff).max() <= 1e-13  # same algorithm as scipy, wrap-aware
    dist = E.singularity_distance(ang, seq)
    ok = dist > 1e-3
    np.testing.assert_allclose(Q.to_dcm(E.to_quaternion(ang[ok], seq)), Q.to_dcm(q[ok]), atol=1e-12)


@pytest.mark.parametrize("seq", SEQS)
def test_rates_and_accelerations_match_finite_differences_of_the_exact_angles(seq):
    # A smooth motion away from every sequence's lock most of the time.
    sc = sd.scenarios.get("sled", rate_hz=10000.0)
    t = sc.truth.time
    q = Q.multiply(Q.axis_angle(np.array([0.6, 0.0, 0.8]), 0.7), sc.truth.quaternion)  # tilt it off the axes
    w = sc.truth.angular_velocity_body
    a = sc.truth.angular_acceleration_body
    ang = np.unwrap(E.angles(q, seq), axis=0)
    rate = E.rates(ang, w, seq)
    acc = E.accelerations(ang, w, a, seq)
    h = t[1] - t[0]
    fd_rate = (ang[2:] - ang[:-2]) / (2 * h)
    fd_acc = (ang[2:] - 2 * ang[1:-1] + ang[:-2]) / h**2
    ok = E.singularity_distance(ang, seq)[1:-1] > 0.2
    assert ok.mean() > 0.5
    # Central differences are O(h²): |θ'''| h²/6 ≈ 1e-5 rad/s here, |θ''''| h²/12 ≈ 1e-3 rad/s².
    np.testing.assert_allclose(rate[1:-1][ok], fd_rate[ok], atol=2e-4)
    np.testing.assert_allclose(acc[1:-1][ok], fd_acc[ok], atol=5e-2, rtol=1e-3)


def test_reconstruction_euler_outputs_use_the_analytic_formulas():
    sc = sd.scenarios.get("sled")
    rec = sd.reconstruct(sc.trial, sc.initial)
    e = rec.euler("ZYX")
    np.testing.assert_allclose(rec.euler_rate("ZYX"), E.rates(e, rec.angular_velocity_body, "ZYX"))
    # Pure pitch: θ̇ is ω_y, θ̈ is α_y.
    np.testing.assert_allclose(rec.euler_rate("ZYX")[:, 1], sc.truth.angular_velocity_body[:, 1], atol=1e-9)
    np.testing.assert_allclose(rec.euler_accel("ZYX")[:, 1], sc.truth.angular_acceleration_body[:, 1], atol=1e-4)


def test_singularity_distance_is_the_gap_of_the_middle_angle_to_lock():
    th = np.array([[0.1, 0.3, -0.2], [0.0, np.pi / 2, 0.0], [0.5, -1.2, 0.4]])
    np.testing.assert_allclose(E.singularity_distance(th, "ZYX"), np.pi / 2 - np.abs(th[:, 1]), atol=1e-7)
    pe = np.array([[0.1, 0.3, 0.2], [0.0, 3.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(E.singularity_distance(pe, "ZXZ"), [0.3, np.pi - 3.0, 0.0], atol=1e-7)


def test_unknown_sequence_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown Euler sequence 'ZZX'"):
        E.angles(np.array([[1.0, 0, 0, 0]]), "ZZX")
    with pytest.raises(ValueError, match="unknown Euler sequence 'ZyX'"):
        E.angles(np.array([[1.0, 0, 0, 0]]), "ZyX")
