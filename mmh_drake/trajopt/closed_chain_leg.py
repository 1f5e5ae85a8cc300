"""A leg whose foot stands still: its six joint angles in closed form from the pelvis pose.

With the foot flat and fixed on the floor and the pelvis placed, a leg of the mmh-drake
model (a spherical hip, a hinge knee, a two-axis ankle: six joints, the foot's six degrees
of freedom) has no freedom left: its angles follow from the pelvis pose. The whole-body
trajectory optimization computes the left leg this way, so the left foot holds exactly at
every instant, as the right foot does by placing the pelvis
(:class:`~mmh_drake.trajopt.foot_rooted.FootRootedPositions`), instead of by equalities at
its points (which, on the legs' splines, are nearly dependent; see the README).

The model's leg (:func:`mmh_drake.body.urdf.urdf_from_geometry`), frames P (pelvis), T
(thigh), S (shank), F (foot, origin at the ankle):

* R_PT = R_a1(flexion) R_a2(adduction) R_a3(rotation), hip centre p_PH;
* R_TS = R_y(knee), the knee at (0, 0, -l_thigh) in T;
* R_SF = R_b1(dorsiflexion) R_b2(inversion), the ankle at (0, 0, -l_shank) in S;

with a1 = -y, a2 = m x, a3 = m z, b1 = -y, b2 = m x (m = +1 or -1 by side, read from the
plant's joint axes). The solution:

1. knee from the hip-ankle distance (law of cosines; ``reach_cosine`` is its cosine);
2. inversion, then dorsiflexion, so that the foot frame's hip direction is the shank's;
3. the hip's three angles from the remaining rotation R_PT (a y-x-z decomposition).

The knee flexed (>= 0) is the branch taken. At a straight knee the leg is singular (the
pelvis cannot move away from the ankle): the knee's derivative in the hip-ankle distance is
infinite there. The program therefore keeps ``reach_cosine`` at most cos(minimum flexion)
as a row at its points; beyond it (the foot out of reach, between iterations) the knee is
held at that flexion and the foot is off its place by the excess. The motion the program's
spline makes between its points is followed to the straight knee instead
(``to_straight_knee``): the least flexion is the program's margin, not the leg's limit, and
holding the knee there would put a corner in the motion wherever the spline's reach crosses it
between two points.

Every function accepts floats or AutoDiffXd; angles in rad, lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pydrake.math as drake_math
from pydrake.autodiffutils import AutoDiffXd

#: The leg's joints from the hip down, in the order of their plant positions.
LEG_JOINTS = ("hip_{}_flexion", "hip_{}_adduction", "hip_{}_rotation", "knee_{}_flexion",
              "ankle_{}_dorsiflexion", "ankle_{}_inversion")

#: Least knee flexion (rad) of a closed-chain leg: 5 degrees keeps the knee's derivative in
#: the hip-ankle distance within about 11 times its value at a right angle (its second
#: derivative, which the accelerations see, within about 1300 times), and people stand with
#: the knees flexed a few degrees rather than locked.
MIN_KNEE_FLEXION_RAD = float(np.radians(5.0))


def _is_ad(*xs) -> bool:
    return any(isinstance(x, AutoDiffXd) for x in xs)


def _atan2(y, x):
    return drake_math.atan2(y, x) if _is_ad(y, x) else float(np.arctan2(y, x))


def _asin(x):
    return drake_math.asin(x) if _is_ad(x) else float(np.arcsin(x))


def _acos(x):
    return drake_math.acos(x) if _is_ad(x) else float(np.arccos(x))


def _value(x) -> float:
    return x.value() if isinstance(x, AutoDiffXd) else float(x)


def _rot_x(angle):
    c, s = drake_math.cos(angle), drake_math.sin(angle)
    return np.array([[1.0 + 0.0 * c, 0.0 * c, 0.0 * c], [0.0 * c, c, -s], [0.0 * c, s, c]])


def _rot_y(angle):
    c, s = drake_math.cos(angle), drake_math.sin(angle)
    return np.array([[c, 0.0 * c, s], [0.0 * c, 1.0 + 0.0 * c, 0.0 * c], [-s, 0.0 * c, c]])


@dataclass(frozen=True)
class ClosedChainLeg:
    """One side's leg geometry: hip centre ``p_PHip`` (m, pelvis frame), ``thigh_m``,
    ``shank_m`` (hip to knee, knee to ankle), the side's axis sign ``m``, and the foot pose
    it stands at, ``R_WFoot`` (3, 3) and ``p_WAnkle`` (3,) (the foot frame's origin)."""

    side: str
    p_PHip: np.ndarray
    thigh_m: float
    shank_m: float
    m: float
    R_WFoot: np.ndarray
    p_WAnkle: np.ndarray
    min_knee_flexion_rad: float = MIN_KNEE_FLEXION_RAD

    @classmethod
    def of_plant(cls, plant, plant_context, side: str, min_knee_flexion_rad: float | None = None) -> "ClosedChainLeg":
        """The leg of ``side`` standing where it is at ``plant_context``'s positions (the
        least knee flexion :data:`MIN_KNEE_FLEXION_RAD` unless given)."""
        frame = plant.GetFrameByName
        pelvis = frame("pelvis")
        p_PHip = frame(f"hip_{side}").CalcPose(plant_context, pelvis).translation()
        thigh = float(np.linalg.norm(frame(f"knee_{side}").GetFixedPoseInBodyFrame().translation()))
        shank = float(np.linalg.norm(frame(f"ankle_{side}").GetFixedPoseInBodyFrame().translation()))
        axes = [np.asarray(plant.GetJointByName(j.format(side)).revolute_axis()) for j in LEG_JOINTS]
        m = float(axes[1][0])
        expected = [(0, -1, 0), (m, 0, 0), (0, 0, m), (0, 1, 0), (0, -1, 0), (m, 0, 0)]
        if abs(m) != 1.0 or any(not np.allclose(a, e) for a, e in zip(axes, expected)):
            raise ValueError(f"the {side} leg's joint axes are not those of the mmh-drake model")
        X_WF = frame(f"foot_{side}").CalcPoseInWorld(plant_context)
        least = MIN_KNEE_FLEXION_RAD if min_knee_flexion_rad is None else float(min_knee_flexion_rad)
        return cls(side, np.asarray(p_PHip, float), thigh, shank, m, X_WF.rotation().matrix(), X_WF.translation(),
                   least)

    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.format(self.side) for j in LEG_JOINTS)

    def max_reach_cosine(self) -> float:
        """The largest ``reach_cosine``: the knee flexed ``min_knee_flexion_rad``."""
        return float(np.cos(self.min_knee_flexion_rad))

    def reach_cosine(self, R_WP, p_WP):
        """cos(knee) that the hip-ankle distance at pelvis pose (R_WP, p_WP) needs (above
        1: the foot out of reach)."""
        e = self._hip_from_ankle_F(R_WP, p_WP)
        l1, l2 = self.thigh_m, self.shank_m
        return (e.dot(e) - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)

    def _hip_from_ankle_F(self, R_WP, p_WP):
        p_WH = p_WP + R_WP.dot(self.p_PHip)
        return self.R_WFoot.T.dot(p_WH - self.p_WAnkle)

    def angles(self, R_WP, p_WP, to_straight_knee: bool = False) -> np.ndarray:
        """The leg's six joint angles (order :data:`LEG_JOINTS`) that put the foot at its
        pose with the pelvis at (R_WP (3, 3), p_WP (3,)), W. Beyond the least flexion the
        knee is held there, or with ``to_straight_knee`` only beyond the straight knee."""
        l1, l2, m = self.thigh_m, self.shank_m, self.m
        e = self._hip_from_ankle_F(R_WP, p_WP)
        c = self.reach_cosine(R_WP, p_WP)
        c_max = 1.0 if to_straight_knee else self.max_reach_cosine()
        if _value(c) > c_max:
            c = c_max + 0.0 * c
        elif _value(c) < -1.0:
            c = -1.0 + 0.0 * c
        knee = _acos(c)
        # Inversion about m x: the hip direction's y component in the shank frame is 0; of
        # the two such angles the one within a quarter turn (the ankle's range is within it).
        theta = _atan2(e[1], e[2]) if _value(e[2]) >= 0.0 else _atan2(-e[1], -e[2])
        inversion = m * theta
        w_z = e[1] * drake_math.sin(theta) + e[2] * drake_math.cos(theta)
        # e_S = (0, 0, l2) + R_y(-knee) (0, 0, l1), hip from ankle in the shank frame.
        e_sx, e_sz = -l1 * drake_math.sin(knee), l2 + l1 * drake_math.cos(knee)
        # Dorsiflexion about -y turns (e_x, w_z) onto (e_sx, e_sz) in the x-z plane.
        dorsiflexion = _atan2(e[0], w_z) - _atan2(e_sx, e_sz)
        R_SF = _rot_y(-dorsiflexion).dot(_rot_x(m * inversion))
        R_TS = _rot_y(knee)
        R_PF = np.asarray(R_WP).T.dot(self.R_WFoot)
        R_PT = R_PF.dot(R_SF.T).dot(R_TS.T)
        # R_PT = R_y(alpha) R_x(beta) R_z(gamma) with alpha = -flexion, beta = m adduction,
        # gamma = m rotation.
        beta = _asin(-R_PT[1, 2])
        alpha = _atan2(R_PT[0, 2], R_PT[2, 2])
        gamma = _atan2(R_PT[1, 0], R_PT[1, 1])
        return np.array([-alpha, m * beta, m * gamma, knee, dorsiflexion, inversion])
