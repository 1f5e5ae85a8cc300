"""How the ground wrench a motion needs is shared between two feet on the floor.

In double support the inverse dynamics of the whole body gives one ground wrench (six
numbers); each foot's share is not determined by the motion (twelve unknowns). Two rules:

* :attr:`GroundSplit.LEVER_RULE` (:func:`mmh_drake.dynamics.ground_reaction.split_between_feet`):
  the force goes to the feet by the lever rule along the line joining them, both feet's
  centres of pressure shifted alike. It needs nothing but the wrench and the feet, and it
  applies the wrench in full even when no feet could supply it (a needed centre of pressure
  outside the soles), which is what the per-frame IK's statically balanced motions need.
* :attr:`GroundSplit.LEAST_EFFORT` (:class:`LeastEffortSplit`): of the splits the two soles
  can supply (each foot's wrench inside its contact wrench cone,
  :mod:`mmh_drake.dynamics.contact_cone`: non-negative corner forces inside friction
  pyramids, mu = 0.6), the one with the least sum of squared joint torques, each divided by
  the joint's strength in its direction (:mod:`mmh_drake.body.strength`). This is the
  criterion by which the trajectory optimization chooses the feet's wrenches at its points
  (its cost), so the kinetics of its motion share the load as the motion was planned; and
  it is the usual answer of optimization-based inverse dynamics to the indeterminate
  double support (the central nervous system taken to spare the weaker joints). Only the
  legs' torques depend on the split (the trunk and arms see the total), so it is a convex
  quadratic program in twelve wrench values per frame. The split keeps every leg torque
  within its strength where some split can (a person who can perform the motion within
  strength would share the load so), else it is the least-effort split without that bound,
  so torques beyond strength still show. Where the soles cannot supply the needed wrench at
  all (the needed CoP outside the feet, or more friction than mu), the frame falls back on
  the lever rule and is counted (``KineticsResult.lever_rule_frames``).

:func:`default_ground_split` chooses by how the motion was made: least effort for motions
of the trajectory optimization (their ground wrench is realizable by construction), the
lever rule for everything else (the original method's motions need CoPs outside the feet;
measured motions come with force plates).
"""

from __future__ import annotations

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from ..body.joints import JOINT_NAMES
from ..body.strength import JointStrength
from ..choices import Choice
from ..errors import SolverError
from ..motion.motion import MotionSource
from .contact_cone import WRENCH_SIZE, FootContact

#: Weight of |w|^2 (w per body weight) beside the effort (order 1): it only picks one split
#: where the legs' torques do not determine it (a straight knee), 1e-6 of the effort's scale.
REGULARIZATION = 1e-6
#: A row of a foot's generalized-force map smaller than this (N m per N) is taken as zero:
#: that joint's torque does not depend on the feet (trunk, arms).
COUPLING_EPS = 1e-9


class GroundSplit(Choice, field="--ground-split", noun="double-support rule"):
    """The double-support rule (see the module docstring)."""

    LEVER_RULE = "lever-rule"
    LEAST_EFFORT = "least-effort"


def default_ground_split(source: MotionSource) -> GroundSplit:
    """Least effort for the trajectory optimization's motions, the lever rule otherwise."""
    return GroundSplit.LEAST_EFFORT if source is MotionSource.TRAJOPT else GroundSplit.LEVER_RULE


class LeastEffortSplit:
    """The least-effort split of one frame's ground wrench between two feet.

    ``strengths`` the :class:`~mmh_drake.body.strength.JointStrength` of every joint of
    :data:`~mmh_drake.body.joints.JOINT_NAMES` (in that order); ``v_joint`` (23,) their
    velocity indices in the plant; ``v_pelvis`` the floating joint's first velocity index
    (angular then translational, in W); ``body_weight_N`` scales the wrench variables to
    order one."""

    def __init__(self, strengths: tuple[JointStrength, ...], v_joint: np.ndarray, v_pelvis: int, body_weight_N: float):
        if tuple(s.joint for s in strengths) != JOINT_NAMES:
            raise ValueError("strengths must follow JOINT_NAMES")
        self.positive_Nm = np.array([s.positive_Nm for s in strengths])
        self.negative_Nm = np.array([s.negative_Nm for s in strengths])
        self.v_joint = np.asarray(v_joint, int)
        self.v_pelvis = slice(v_pelvis, v_pelvis + 6)
        self.body_weight_N = float(body_weight_N)
        self._solver = ClarabelSolver()
        if not self._solver.available():
            raise SolverError("solver 'clarabel' is not available in this Drake build")

    def split(self, tau_free: np.ndarray, feet: list[tuple[FootContact, np.ndarray]],
              strength_fraction: float | None = None):
        """The feet's wrenches, or None when the soles cannot supply the needed wrench.

        ``tau_free`` (nv,) the generalized forces of inverse dynamics without ground forces
        (its pelvis rows are the wrench the ground must supply); ``feet`` per foot in
        contact its :class:`~mmh_drake.dynamics.contact_cone.FootContact` (margin 0) and
        ``B`` (nv, 6): the generalized force of a unit wrench (f, tau) in its contact frame
        about its centre, so that the torques with ground forces are ``tau_free - sum B w``.
        With ``strength_fraction`` every torque the split changes is also bounded by that
        fraction of the joint's strength in its direction (None when no split keeps them
        there). Returns ``[(side, F_W, cop_W, free_moment_Nm), ...]`` as
        :meth:`mmh_drake.dynamics.inverse_dynamics.KineticsModel.frame_dynamics` applies
        them: their sum supplies the pelvis rows exactly (to the solver's tolerance).
        """
        bw = self.body_weight_N
        B = np.hstack([b for _, b in feet]) * bw  # per body weight
        tau_j = tau_free[self.v_joint]
        B_j = B[self.v_joint]
        coupled = np.flatnonzero(np.abs(B_j).max(axis=1) > COUPLING_EPS * bw)
        scale = np.maximum(self.positive_Nm, self.negative_Nm)[coupled]
        prog = MathematicalProgram()
        w = prog.NewContinuousVariables(B.shape[1], "w")
        up = prog.NewContinuousVariables(len(coupled), "tau_positive")
        un = prog.NewContinuousVariables(len(coupled), "tau_negative")
        # The feet supply the whole ground wrench: pelvis rows zero (per body weight).
        prog.AddLinearEqualityConstraint(Aeq=B[self.v_pelvis] / bw, beq=tau_free[self.v_pelvis] / bw, vars=w)
        # Joint torques tau_free - B w = scale (up - un), up, un >= 0 (strength units).
        n = len(coupled)
        prog.AddLinearEqualityConstraint(
            Aeq=np.hstack([B_j[coupled] / scale[:, None], np.eye(n), -np.eye(n)]),
            beq=tau_j[coupled] / scale, vars=np.concatenate([w, up, un]))
        if strength_fraction is None:
            prog.AddBoundingBoxConstraint(0.0, np.inf, np.concatenate([up, un]))
        else:
            limits = strength_fraction * np.concatenate([self.positive_Nm[coupled], self.negative_Nm[coupled]])
            prog.AddBoundingBoxConstraint(np.zeros(2 * n), limits / np.concatenate([scale, scale]),
                                          np.concatenate([up, un]))
        for k, (contact, _) in enumerate(feet):
            cone = contact.cone()
            prog.AddLinearConstraint(A=cone, lb=np.full(len(cone), -np.inf), ub=np.zeros(len(cone)),
                                     vars=w[k * WRENCH_SIZE:(k + 1) * WRENCH_SIZE])
        # (up / S+)^2 + (un / S-)^2 in strength units: the optimum has up un = 0, so this is
        # (tau / S(tau))^2 with S the strength in the torque's direction.
        wp = (scale / self.positive_Nm[coupled]) ** 2
        wn = (scale / self.negative_Nm[coupled]) ** 2
        prog.AddQuadraticCost(Q=np.diag(2.0 * np.concatenate([wp, wn])), b=np.zeros(2 * n),
                              vars=np.concatenate([up, un]), is_convex=True)
        prog.AddQuadraticCost(Q=2.0 * REGULARIZATION * np.eye(len(w)), b=np.zeros(len(w)), vars=w, is_convex=True)
        result = self._solver.Solve(prog)
        if not result.is_success():
            return None
        w_opt = result.GetSolution(w) * bw
        out = []
        for k, (contact, _) in enumerate(feet):
            f_W, cop, free = contact.floor_wrench(w_opt[k * WRENCH_SIZE:(k + 1) * WRENCH_SIZE])
            out.append((contact.side, f_W, cop, free))
        return out
