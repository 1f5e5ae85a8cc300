"""Generalized velocities and accelerations of the worker from position-space rates.

The whole-body trajectory optimization splines the plant's positions q (the pelvis as
roll, pitch, yaw and x, y, z of its ``RpyFloatingJoint``), so a knot gives q, qdot and
qddot. Drake's velocities v differ from qdot only at the floating joint, whose
velocities are the pelvis angular velocity w_WP and translational velocity v_WP, both in
W: w and its derivative from the roll-pitch-yaw rates
(:func:`mmh_drake.dynamics.smoothing.rpy_rates_to_angular`), v_WP and its derivative the
translation's rates. Floats and AutoDiffXd alike (checked against
``MultibodyPlant.MapQDotToVelocity`` in the tests).
"""

from __future__ import annotations

import numpy as np

from ..dynamics.smoothing import rpy_rates_to_angular


def velocities_and_accelerations(q, qdot, qddot, q_floating: int, v_floating: int):
    """(v, vdot) (nv,) from q, qdot, qddot (nq = nv,): ``q_floating`` and ``v_floating`` are
    the floating joint's position and velocity starts (rpy then xyz; w then v); the other
    joints' positions and velocities share their indices."""
    v, vd = np.array(qdot, copy=True), np.array(qddot, copy=True)
    r, t = slice(q_floating, q_floating + 3), slice(q_floating + 3, q_floating + 6)
    w, alpha = rpy_rates_to_angular(q[r], qdot[r], qddot[r])
    v[v_floating:v_floating + 3], vd[v_floating:v_floating + 3] = w, alpha
    v[v_floating + 3:v_floating + 6], vd[v_floating + 3:v_floating + 6] = qdot[t], qddot[t]
    return v, vd
