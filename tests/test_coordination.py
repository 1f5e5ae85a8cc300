"""Phase angles (the original's eq. 4.3), relative phase and the PCA of phase angles.

Checked against hand computations and independent numpy routines, not against the code's
own output."""

import numpy as np
import pytest

from mmh_drake.analysis.coordination import coordination
from mmh_drake.analysis.pca import pca
from mmh_drake.analysis.phase import (COORDINATION_JOINTS, coordination_angles, normalise_angle, normalise_velocity,
                                      phase_angle, phase_portrait, relative_phase)
from mmh_drake.analysis.validation import SAGITTAL_ANGLES
from mmh_drake.errors import InputError


def test_phase_angle_of_a_cosine_by_hand():
    # theta = 3 + 2 cos t over one cycle: min 1, max 5 -> theta_n = cos t; omega = -2 sin t,
    # max |omega| = 2 -> omega_n = -sin t; phi = atan2(-sin t, cos t) = -t (wrapped).
    t = np.linspace(0.0, 2 * np.pi, 721)
    theta, omega = 3 + 2 * np.cos(t), -2 * np.sin(t)
    assert np.allclose(normalise_angle(theta), np.cos(t), atol=1e-12)
    assert np.allclose(normalise_velocity(omega), -np.sin(t), atol=1e-5)
    phi = phase_angle(theta, omega)
    expected = np.angle(np.exp(-1j * t))  # -t in (-pi, pi]
    inside = (t > 1e-6) & (t < 2 * np.pi - 1e-6) & (np.abs(np.abs(expected) - np.pi) > 1e-6)
    assert np.allclose(phi[inside], expected[inside], atol=1e-5)
    # Quarter points by hand: t = pi/2 -> theta_n 0, omega_n -1 -> -pi/2 (extending); t = 3pi/2 -> +pi/2.
    k = [180, 540]
    assert np.allclose(phi[k], [-np.pi / 2, np.pi / 2], atol=1e-5)


def test_phase_sign_says_flexing_or_extending():
    # A joint that flexes then extends (angle up then down): phase > 0 while the velocity is positive.
    t = np.linspace(0, 1, 201)
    theta = np.sin(np.pi * t)
    omega = np.pi * np.cos(np.pi * t)
    phi = phase_angle(theta, omega)
    assert np.all(phi[1:100] > 0) and np.all(phi[101:-1] < 0)


def test_relative_phase_is_wrapped_difference():
    a = np.array([3.0, -3.0, 0.5])
    b = np.array([-3.0, 3.0, 0.2])
    # 3 - (-3) = 6 rad = 6 - 2 pi; -6 + 2 pi; 0.3.
    assert np.allclose(relative_phase(a, b), [6 - 2 * np.pi, -6 + 2 * np.pi, 0.3])


def test_a_joint_that_does_not_move_is_refused():
    with pytest.raises(InputError, match="does not move"):
        normalise_angle(np.ones(10))


def test_coordination_angles_take_the_mean_trunk_thigh_angle():
    s = np.arange(20.0).reshape(2, 10)
    c = coordination_angles(s)
    col = {n: k for k, n in enumerate(SAGITTAL_ANGLES)}
    assert np.allclose(c[:, 0], 0.5 * (s[:, col["hip_r"]] + s[:, col["hip_l"]]))
    assert np.allclose(c[:, 1:], s[:, [col[n] for n in COORDINATION_JOINTS[1:]]])


def test_pca_properties_on_random_data():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((200, 9)) @ rng.standard_normal((9, 9))
    names = [f"v{k}" for k in range(9)]
    r = pca(x, names)
    # Against numpy's own correlation matrix and eigenvalues (independent routines).
    assert np.allclose(r.correlation, np.corrcoef(x, rowvar=False), atol=1e-12)
    assert np.allclose(r.eigenvalues, np.sort(np.linalg.eigvalsh(np.corrcoef(x, rowvar=False)))[::-1], atol=1e-10)
    assert r.eigenvalues.sum() == pytest.approx(9.0, abs=1e-10)  # trace of a correlation matrix
    assert np.all(np.diff(r.eigenvalues) <= 1e-12)
    assert np.allclose(r.eigenvectors.T @ r.eigenvectors, np.eye(9), atol=1e-10)  # orthonormal
    assert np.allclose(r.correlation @ r.eigenvectors, r.eigenvectors * r.eigenvalues, atol=1e-10)
    table = r.eigenvalue_table()
    assert table["cumulative"].iloc[-1] == pytest.approx(1.0)
    assert np.allclose(table["difference"].iloc[:-1], -np.diff(r.eigenvalues))


def test_one_shared_waveform_is_one_component():
    # The original: when all responses have the same shape up to scale, one component.
    t = np.linspace(0, 1, 100)
    wave = np.sin(2 * np.pi * t) + 0.3 * t
    scales = np.array([1.0, 2.0, 0.5, 3.0, 1.5, 0.7, 2.5, 1.2, -0.8])  # a negative scale: correlation -1
    x = wave[:, None] * scales + np.arange(9.0)
    r = pca(x, [f"v{k}" for k in range(9)])
    assert r.proportion[0] == pytest.approx(1.0, abs=1e-9)
    assert r.eigenvalues[0] == pytest.approx(9.0, abs=1e-8)
    # Its eigenvector weighs every joint equally (|1/3| each), signs following the scales.
    assert np.allclose(np.abs(r.eigenvectors[:, 0]), 1 / 3, atol=1e-8)
    assert np.allclose(np.sign(r.eigenvectors[:, 0]), np.sign(scales) * np.sign(r.eigenvectors[0, 0]))


def test_pca_refuses_a_constant_variable():
    x = np.column_stack([np.arange(10.0), np.ones(10)])
    with pytest.raises(InputError, match="v1 constant"):
        pca(x, ["v0", "v1"])


def test_portrait_of_a_synthetic_squat():
    # Nine angles, each a scaled copy of one rest-to-rest flex-extend waveform: the hip-knee
    # relative phase is zero (synchronised) and the PCA has one component.
    t = np.linspace(0.0, 2.0, 101)
    wave = np.sin(np.pi * t / 2.0) ** 2 * (1 - 0.2 * t)
    angles = wave[:, None] * np.linspace(0.5, 1.5, 9)
    pp = phase_portrait(t, angles)
    assert np.allclose(pp.relative_phase_hip_knee_rad, 0.0, atol=1e-9)
    assert pca(pp.phase_unwrapped_rad, COORDINATION_JOINTS).proportion[0] == pytest.approx(1.0, abs=1e-9)


def test_coordination_from_positions_of_a_hip_hinge():
    # Joint centres of a body bending only at the hip (trunk tilting forward): the trunk-thigh
    # angle equals the trunk tilt, by construction of the positions.
    t = np.linspace(0, 1.5, 80)
    tilt = 0.8 * np.sin(np.pi * t / 1.5) ** 2
    n = len(t)
    up = np.column_stack([np.sin(tilt), np.zeros(n), np.cos(tilt)])
    p = {}
    for s, y in (("r", -0.1), ("l", 0.1)):
        p[f"hip_{s}"] = np.tile([0.0, y, 0.9], (n, 1))
        p[f"knee_{s}"] = np.tile([0.0, y, 0.5], (n, 1)) + 0.02 * np.sin(3 * t)[:, None] * [1, 0, 0]
        p[f"ankle_{s}"] = np.tile([0.0, y, 0.08], (n, 1))
        p[f"heel_{s}"] = np.tile([-0.05, y, 0.0], (n, 1))
        p[f"toe_{s}"] = np.tile([0.2, y, 0.0], (n, 1))
        p[f"shoulder_{s}"] = np.array([0.0, y, 0.95]) + 0.5 * up
        p[f"elbow_{s}"] = p[f"shoulder_{s}"] + 0.3 * np.column_stack([0.3 * t, np.zeros(n), -np.ones(n)])
        p[f"grip_{s}"] = p[f"elbow_{s}"] + 0.3 * np.column_stack([0.5 + t, np.zeros(n), -np.ones(n)])
    p["l5s1"] = np.tile([0.0, 0.0, 0.95], (n, 1))
    c = coordination(t, p)
    hip = c.portrait.angle_rad[:, 0]
    # The knee moving forward by dx tilts the thigh's upward line back by atan(dx / 0.4 m):
    # the trunk-thigh angle grows by as much.
    thigh = np.arctan2(0.02 * np.sin(3 * t), 0.4)
    assert np.allclose(hip, tilt + thigh, atol=1e-9)
    assert c.pca.eigenvalues.sum() == pytest.approx(9.0, abs=1e-9)
