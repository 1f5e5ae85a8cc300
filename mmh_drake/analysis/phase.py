"""Phase angles of joint motion (the original's eq. 4.3) and the relative phase of two joints.

Phase plane (Burgess-Limerick, Abernethy & Neal 1993, "Relative phase quantifies interjoint
coordination", J. Biomech. 26:91-94; the dissertation's section 4.3.1): the angle on one
axis, the angular velocity on the other, each normalised to [-1, 1] by its extremes over
the trial:

    theta_n = 2 (theta - min theta) / (max theta - min theta) - 1
    omega_n = omega / max |omega|          (zero velocity stays zero)
    phi     = atan2(omega_n, theta_n)      (rad, in (-pi, pi])

The angle is centred on its range; the velocity is scaled by its largest magnitude rather
than shifted, so that the sign of phi still says whether the joint flexes (phi > 0, angles
flexion-positive) or extends (phi < 0), as the original reads its Figure 4.9.

Relative phase hip minus knee, phi_hip - phi_knee wrapped to (-pi, pi]: positive when the
hip has covered a larger part of its cycle of motion than the knee at that instant (the hip
"leads" the knee), zero for perfectly synchronised hip-knee coordination, negative when
the knee leads (the original's interpretation of its Figure 4.10).

The nine sagittal joint angles of the original's coordination analysis (Tables 4.6-4.8):
the trunk-thigh angle (one, the mean of the right and left trunk-thigh angles: the trunk
is one segment), knees, ankles, shoulders and elbows, right and left
(:data:`COORDINATION_JOINTS`, from :func:`mmh_drake.analysis.validation.sagittal_angles`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.smoothing import smooth_derivatives
from ..errors import InputError
from .validation import SAGITTAL_ANGLES

#: The original's nine sagittal joints, in its Table 4.6 order.
COORDINATION_JOINTS = ("hip", "knee_r", "knee_l", "ankle_r", "ankle_l", "shoulder_r", "shoulder_l", "elbow_r",
                       "elbow_l")


def normalise_angle(theta) -> np.ndarray:
    """theta (N, ...) mapped linearly to [-1, 1] by its minimum and maximum over axis 0."""
    x = np.asarray(theta, float)
    low, high = x.min(axis=0), x.max(axis=0)
    span = high - low
    if np.any(span <= 0):
        raise InputError("angle", "does not move (its maximum equals its minimum)", "a joint that moves")
    return 2.0 * (x - low) / span - 1.0


def normalise_velocity(omega) -> np.ndarray:
    """omega (N, ...) divided by its largest magnitude over axis 0 (in [-1, 1], zero kept)."""
    w = np.asarray(omega, float)
    peak = np.abs(w).max(axis=0)
    if np.any(peak <= 0):
        raise InputError("angular velocity", "is zero throughout", "a joint that moves")
    return w / peak


def phase_angle(theta, omega) -> np.ndarray:
    """phi = atan2(omega_n, theta_n) (rad, (-pi, pi]) per sample and column (eq. 4.3)."""
    return np.arctan2(normalise_velocity(omega), normalise_angle(theta))


def wrap(angle) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    a = np.asarray(angle, float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def relative_phase(phi_a, phi_b) -> np.ndarray:
    """phi_a - phi_b wrapped to (-pi, pi] (rad)."""
    return wrap(np.asarray(phi_a, float) - np.asarray(phi_b, float))


def coordination_angles(sagittal) -> np.ndarray:
    """(N, 9) angles of :data:`COORDINATION_JOINTS` from (N, 10) sagittal angles in
    :data:`~mmh_drake.analysis.validation.SAGITTAL_ANGLES` order (rad)."""
    s = np.asarray(sagittal, float)
    col = {n: k for k, n in enumerate(SAGITTAL_ANGLES)}
    hip = 0.5 * (s[:, col["hip_r"]] + s[:, col["hip_l"]])
    return np.column_stack([hip] + [s[:, col[n]] for n in COORDINATION_JOINTS[1:]])


@dataclass(frozen=True)
class PhasePortrait:
    """Phase-plane data of one trial: ``time_s`` (N,), ``joints`` names, ``angle_rad`` and
    ``velocity_rad_s`` (N, J), their normalised forms, ``phase_rad`` (N, J) in (-pi, pi]
    and ``phase_unwrapped_rad`` (continuous in time, for correlations), and
    ``relative_phase_hip_knee_rad`` (N, 2): hip minus right knee, hip minus left knee."""

    time_s: np.ndarray
    joints: tuple[str, ...]
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    angle_normalised: np.ndarray
    velocity_normalised: np.ndarray
    phase_rad: np.ndarray
    phase_unwrapped_rad: np.ndarray
    relative_phase_hip_knee_rad: np.ndarray

    @property
    def relative_time(self) -> np.ndarray:
        t = self.time_s
        return (t - t[0]) / (t[-1] - t[0])


def phase_portrait(time_s, angles, joints=COORDINATION_JOINTS) -> PhasePortrait:
    """Phase angles of ``angles`` (N, J) sampled at ``time_s`` (N,); the velocities by the
    kinetics' smoothing differentiator (:func:`mmh_drake.dynamics.smoothing.smooth_derivatives`)."""
    t = np.asarray(time_s, float)
    theta = np.asarray(angles, float)
    _, omega, _ = smooth_derivatives(t, theta)
    phase = phase_angle(theta, omega)
    unwrapped = np.unwrap(phase, axis=0)
    idx = {n: k for k, n in enumerate(joints)}
    rel = np.column_stack([relative_phase(phase[:, idx["hip"]], phase[:, idx[k]]) for k in ("knee_r", "knee_l")]) \
        if {"hip", "knee_r", "knee_l"} <= set(idx) else np.empty((len(t), 0))
    return PhasePortrait(t, tuple(joints), theta, omega, normalise_angle(theta), normalise_velocity(omega), phase,
                         unwrapped, rel)
