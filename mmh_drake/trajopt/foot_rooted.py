"""The worker's positions from its joint angles alone, the pelvis placed by a foot that stands still.

With a foot flat and fixed on the floor, the pelvis pose is not free: it follows from that
leg's joint angles by forward kinematics from the foot, X_WPelvis = X_WFoot X_FootPelvis(q).
The whole-body trajectory optimization therefore splines the joint angles only and
computes the floating joint's roll, pitch, yaw and x, y, z from them, so the anchor foot
holds exactly at every instant, not only where a constraint is imposed. With the other foot
fixed too, the other leg follows the pelvis in closed form
(:class:`~mmh_drake.trajopt.closed_chain_leg.ClosedChainLeg`) and is left out of the joint
coordinates.

The derived positions' rates (the floating joint's, the closed leg's) follow from the joints' along the path q_j(t + s) = q_j + s
qd_j + s^2/2 qdd_j: central differences in s (``RATE_STEP_S``) of the pelvis pose, exact
to O(s^2) (at s = 1e-4 s truncation ~1e-6 rad/s at rates of a few rad/s; rounding
~1e-8 in the accelerations) and differentiable through
AutoDiffXd as they are.

Everything accepts floats or AutoDiffXd arrays; positions in rad and m, rates per s.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RigidTransform_, RollPitchYaw_

from ..body.joints import FLOATING_JOINT
from .closed_chain_leg import ClosedChainLeg

#: Positions of the floating joint, first in q (roll, pitch, yaw, x, y, z).
FLOATING_POSITIONS = 6
#: Step s (s) of the central differences along the path for the floating joint's rates.
RATE_STEP_S = 1e-4


class FootRootedPositions:
    """q (plant order) from the joint coordinates q_j with the body ``anchor_body`` held at
    its pose in ``q_standing``, and, if ``closed_leg`` names a side, that side's leg
    following the pelvis with its foot held too
    (:class:`~mmh_drake.trajopt.closed_chain_leg.ClosedChainLeg`).

    q_j are the positions that are neither the floating joint's nor the closed leg's
    (:attr:`joint_index`, plant order). ``plant`` (double) and ``plant_ad`` (its AutoDiffXd
    copy); the floating joint must be the first six positions (roll, pitch, yaw, x, y, z of
    an ``RpyFloatingJoint`` whose frames are the world and the pelvis body frames)."""

    def __init__(self, plant, plant_ad, q_standing: np.ndarray, anchor_body: str, closed_leg: str | None = None):
        joint = plant.GetJointByName(FLOATING_JOINT)
        if joint.position_start() != 0 or joint.num_positions() != FLOATING_POSITIONS:
            raise ValueError("the floating joint must be the plant's first six positions")
        self.nq = plant.num_positions()
        self.plant, self.plant_ad = plant, plant_ad
        self.context = plant.CreateDefaultContext()
        self.context_ad = plant_ad.CreateDefaultContext()
        pelvis = joint.child_body().name()
        self.frames = (plant.GetBodyByName(pelvis).body_frame(), plant.GetBodyByName(anchor_body).body_frame())
        self.frames_ad = (plant_ad.GetBodyByName(pelvis).body_frame(), plant_ad.GetBodyByName(anchor_body).body_frame())
        plant.SetPositions(self.context, q_standing)
        self.X_WAnchor = self.frames[1].CalcPoseInWorld(self.context)
        self.X_WAnchor_ad = RigidTransform_[AutoDiffXd](self.X_WAnchor.GetAsMatrix4())
        self.leg = None if closed_leg is None else ClosedChainLeg.of_plant(plant, self.context, closed_leg)
        #: Plant position indices of the closed leg's joints (order of its angles), if any.
        self.leg_index = np.array([] if self.leg is None else
                                  [plant.GetJointByName(n).position_start() for n in self.leg.joint_names()], int)
        #: Plant position indices that follow from the others: the floating joint's, the leg's.
        self.derived_index = np.concatenate([np.arange(FLOATING_POSITIONS), self.leg_index]).astype(int)
        #: Plant position indices of the joint coordinates q_j.
        self.joint_index = np.setdiff1d(np.arange(self.nq), self.derived_index)
        self.num_joint_coordinates = len(self.joint_index)

    def joint_coordinates(self, q):
        """The joint coordinates q_j of positions ``q`` (..., nq)."""
        return np.asarray(q)[..., self.joint_index]

    def pelvis_pose(self, q_joints):
        """X_WPelvis (RigidTransform, float or AutoDiffXd as ``q_joints``) of joint
        coordinates q_j: forward kinematics from the anchor foot."""
        q_joints = np.asarray(q_joints)
        ad = q_joints.dtype == object
        plant, ctx, (P, A), X_WA = ((self.plant_ad, self.context_ad, self.frames_ad, self.X_WAnchor_ad) if ad else
                                    (self.plant, self.context, self.frames, self.X_WAnchor))
        q = np.array([AutoDiffXd(0.0)] * self.nq, dtype=object) if ad else np.zeros(self.nq)
        q[self.joint_index] = q_joints
        plant.SetPositions(ctx, q)
        return X_WA @ plant.CalcRelativeTransform(ctx, A, P)

    def positions(self, q_joints, leg_to_straight_knee: bool = False):
        """q (nq,) from the joint coordinates q_j. Where the foot is beyond the closed leg's
        least knee flexion, the knee is held there, or with ``leg_to_straight_knee`` only
        beyond the straight knee (:meth:`ClosedChainLeg.angles`)."""
        q_joints = np.asarray(q_joints)
        ad = q_joints.dtype == object
        X_WP = self.pelvis_pose(q_joints)
        rpy = (RollPitchYaw_[AutoDiffXd] if ad else RollPitchYaw_[float])(X_WP.rotation()).vector()
        q = np.empty(self.nq, dtype=object) if ad else np.zeros(self.nq)
        q[:FLOATING_POSITIONS] = np.concatenate([rpy, X_WP.translation()])
        q[self.joint_index] = q_joints
        if self.leg is not None:
            q[self.leg_index] = self.leg.angles(X_WP.rotation().matrix(), X_WP.translation(), leg_to_straight_knee)
        return q

    def rates(self, q_joints, qd_joints, qdd_joints, leg_to_straight_knee: bool = False):
        """(q, qdot, qddot) (nq,) each, from the joint coordinates and their rates
        (``leg_to_straight_knee`` as in :meth:`positions`)."""
        h = RATE_STEP_S
        d = self.derived_index
        at = [self.positions(q_joints + s * qd_joints + 0.5 * s * s * qdd_joints, leg_to_straight_knee)[d]
              for s in (-h, h)]
        q = self.positions(q_joints, leg_to_straight_knee)
        back, ahead, here = at[0], at[1], q[d]
        # Roll, pitch and yaw wrap at +-pi: difference them on the circle.
        d_ahead, d_back = _unwrap(ahead - here), _unwrap(here - back)
        ad = q.dtype == object
        qd = np.empty(self.nq, dtype=object) if ad else np.zeros(self.nq)
        qdd = np.empty(self.nq, dtype=object) if ad else np.zeros(self.nq)
        qd[d] = (d_ahead + d_back) / (2.0 * h)
        qdd[d] = (d_ahead - d_back) / (h * h)
        qd[self.joint_index] = qd_joints
        qdd[self.joint_index] = qdd_joints
        return q, qd, qdd


def _unwrap(d):
    """Differences of (roll, pitch, yaw, x, y, z) with the angles' brought into (-pi, pi]."""
    out = np.array(d, copy=True)
    for i in range(3):
        value = out[i].value() if out.dtype == object else out[i]
        out[i] = out[i] - 2.0 * np.pi * np.round(value / (2.0 * np.pi))
    return out
