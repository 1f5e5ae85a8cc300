"""3D kinetics of a joint-angle trajectory: joint moments, joint reaction wrenches, L5/S1 loads.

Pipeline (:func:`analyze_motion`)
---------------------------------
1. **Smoothing differentiator** (:func:`smooth_derivatives`): every column is fitted by a
   cubic smoothing spline (``scipy.interpolate.make_smoothing_spline``) minimising
   ``sum_i w_i (y_i - f(t_i))^2 + lam * integral f''(t)^2 dt`` with quadrature weights
   ``w_i`` (trapezoid, s) and ``lam = (2 pi f_c)^-4``. Its frequency response is
   ``1 / (1 + (f / f_c)^4)``, the same as a zero-lag (forward-backward) second-order
   Butterworth filter with cut-off ``f_c``, independent of the sampling rate. Positions,
   velocities and accelerations all come from the same spline; the natural end
   conditions put the acceleration to zero at the first and last sample (motions that
   start and end at rest). The same choice is used for simulated and measured data.
2. The pelvis roll-pitch-yaw rates are turned into the angular velocity and acceleration
   the ``RpyFloatingJoint`` uses as generalized velocities (:func:`rpy_rates_to_angular`).
3. **Inverse dynamics** with Drake (``CalcInverseDynamics``; gravity is put in with
   ``CalcForceElementsContribution``, Drake leaves it out otherwise). The load is a point
   mass at ``p_WLoad``: the hands receive ``m (g - a_Load)`` plus whatever a plate under the
   box pushes on it, half per hand at the grip points, plus a couple for the offset of
   ``p_WLoad`` from the grip midpoint (so the wrench is exact for any load point).
4. **Ground reaction**: measured plates if given, else the total ground wrench the motion
   needs (the six pelvis generalized forces of a first ID pass without ground forces) is
   split between the feet (:mod:`mmh_drake.ground_reaction`). The pelvis generalized forces
   of the final pass are the residual: ~0 for the split, a consistency measure for data.
   The needed CoP is not confined to the feet; ``cop_support_margin_m`` tells how far
   inside (or, for a motion the floor cannot support, outside) the support polygon it is.
5. **Joint reaction wrenches** at L5/S1, hips, knees, ankles, shoulders and elbows: the
   wrench the inboard body exerts on the outboard subtree at the joint centre, i.e. the
   sum over the subtree's bodies of ``m (a_cm - g)`` and ``dH/dt``, minus the external
   forces on it (load, ground). Equivalent to Drake's reaction-forces output but free of
   the massless intermediate links. Its projections on the joint axes equal the ID torques.
6. **Low back** (:mod:`mmh_drake.low_back`): compression and shear at L5/S1, dynamic and
   static (same postures, zero velocities, accelerations and load acceleration).

Units SI; W is the world frame (x forward, y left, z up). Joint moments are the ID
generalized forces, positive in the joint's positive direction (a flexion moment is
positive; an extensor moment at L5/S1 or the hips is negative).
"""

from __future__ import annotations
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import MultibodyForces

from ..body.joints import CSV_POSITION_COLUMNS, FLOATING_JOINT, JOINT_NAMES, PELVIS_ANGLES, SEGMENT_BODIES, SIDES
from ..body.model import BodyModel
from ..body.strength import joint_strengths
from ..errors import InputError
from ..scene.builder import SceneDescription, build_scene
from ..scene.support import SOLE_POINTS, sole_corners, support_margin
from .contact_cone import foot_contacts, generalized_force_map
from .ground_reaction import LIFTED_FOOT_HEIGHT_M, split_between_feet, wrench_to_cop
from .ground_split import GroundSplit, LeastEffortSplit
from .smoothing import rpy_rates_to_angular

#: Joint centres with a reaction wrench: name -> (frame at the centre, first joint of its chain).
REACTION_JOINTS: dict[str, tuple[str, str]] = {"l5s1": ("l5s1", "lumbar_flexion")}
for _s in SIDES:
    REACTION_JOINTS.update({
        f"hip_{_s}": (f"hip_{_s}", f"hip_{_s}_flexion"), f"knee_{_s}": (f"knee_{_s}", f"knee_{_s}_flexion"),
        f"ankle_{_s}": (f"ankle_{_s}", f"ankle_{_s}_dorsiflexion"),
        f"shoulder_{_s}": (f"shoulder_{_s}", f"shoulder_{_s}_flexion"),
        f"elbow_{_s}": (f"elbow_{_s}", f"elbow_{_s}_flexion")})
#: Key of ``FrameDynamics.reactions`` for the L5/S1 wrench found from below (pelvis, legs,
#: ground): the same pelvis-on-trunk wrench as ``"l5s1"``, which is found from above (trunk,
#: arms, load); they differ by the whole-body residual.
L5S1_BOTTOM_UP = "l5s1_bottom_up"
#: Joint centre -> the revolute joints (DOF) it holds.
JOINT_DOFS: dict[str, tuple[str, ...]] = {
    c: tuple(j for j in JOINT_NAMES if j.startswith("lumbar" if c == "l5s1" else c + "_")) for c in REACTION_JOINTS}


def _cross(a, b):
    """``a x b`` for arrays (..., 3); numpy.cross costs ~15 us a call, this ~3 us."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


@dataclass
class FrameDynamics:
    """Inverse dynamics of one frame. ``tau`` (nv,) generalized forces in plant order;
    ``reactions[name] = (F_W, M_W)``: force (N) and moment about the joint centre (N m) the
    inboard body exerts on the outboard subtree, in W; ``feet``: list of ground wrenches
    applied, ``(side, F_W, cop_W, free_moment_Nm)``; ``residual`` (6,) pelvis generalized
    forces left (moment about the pelvis origin in W, then force in W); ``R_WB`` and
    ``w_WB`` (len(SEGMENT_BODIES), 3[, 3]) segment orientations and angular velocities in W;
    ``hand_force_W`` (3,) total force of the load on the hands; ``cop_support_margin_m``
    the signed distance of the feet's total CoP from the edges of the support polygon of
    the loaded feet (m, negative outside; NaN without a push from the ground);
    ``lever_rule_fallback`` True where the least-effort split was asked for but the soles
    could not supply the needed wrench, so the lever rule shared it."""

    tau: np.ndarray
    reactions: dict[str, tuple[np.ndarray, np.ndarray]]
    feet: list
    residual: np.ndarray
    R_WB: np.ndarray
    w_WB: np.ndarray
    hand_force_W: np.ndarray
    cop_support_margin_m: float = float("nan")  # total CoP to the feet's support polygon
    lever_rule_fallback: bool = False


@dataclass
class _Kin:
    R: np.ndarray  # (nb, 3, 3) segment orientations
    p: np.ndarray  # (nb, 3) segment origins
    w: np.ndarray
    alpha: np.ndarray
    a: np.ndarray  # (nb, 3) origin accelerations
    p_pt: np.ndarray  # (npt, 3) fixed points (joint centres, grips, soles)
    a_pt: np.ndarray


class KineticsModel:
    """The worker's Drake plant (built from the scene description of ``body`` alone) with
    everything per-frame inverse dynamics needs.

    One class of about 230 lines on purpose: the per-frame kinematics, the external wrenches,
    the ground split and the joint reactions share the segment and point index tables built
    in ``__init__``; split apart they would pass those tables around on every frame."""

    _SOLE_POINTS = SOLE_POINTS

    def __init__(self, body: BodyModel | None = None):
        self.body = body if body is not None else BodyModel.from_subject()
        self.scene = build_scene(SceneDescription(self.body))
        self.subject = self.body.subject
        plant, inst = self.scene.plant, self.scene.instance
        self.plant = plant
        self.columns = self.scene.columns
        self.context = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)
        self.g_W = np.asarray(plant.gravity_field().gravity_vector(), float)
        fj = plant.GetJointByName(FLOATING_JOINT, inst)
        self.v_pelvis = fj.velocity_start()  # w_WP (3) then v_WPo (3), both in W
        self.v_joint = np.array([plant.GetJointByName(n, inst).velocity_start() for n in JOINT_NAMES])
        self.bodies = [plant.GetBodyByName(n, inst) for n in SEGMENT_BODIES]
        self.body_index = [int(b.index()) for b in self.bodies]
        self.seg = {n: k for k, n in enumerate(SEGMENT_BODIES)}
        self.mass = np.array([b.default_mass() for b in self.bodies])
        if np.any(self.mass <= 0):
            raise InputError("model", "every segment needs a positive mass for the reaction wrenches")
        self.p_BoBcm_B = np.array([b.default_com() for b in self.bodies])
        self.I_Bcm_B = np.array([b.default_spatial_inertia().Shift(b.default_com()).CalcRotationalInertia()
                                 .CopyToFullMatrix3() for b in self.bodies])
        self.total_mass_kg = float(self.mass.sum())
        # Subtree membership (reaction joint x segment), from Drake's topology.
        self.subtree = np.zeros((len(REACTION_JOINTS), len(SEGMENT_BODIES)))
        for r, (_, joint_name) in enumerate(REACTION_JOINTS.values()):
            joint = plant.GetJointByName(joint_name, inst)
            affected = {int(i) for i in plant.GetBodiesKinematicallyAffectedBy([joint.index()])}
            self.subtree[r] = [b in affected for b in self.body_index]
        self._l5s1_row = list(REACTION_JOINTS).index("l5s1")
        names = ([f for f, _ in REACTION_JOINTS.values()] + [f"grip_{s}" for s in SIDES]
                 + [f"{p}_{s}" for s in SIDES for p in self._SOLE_POINTS])
        frames = [plant.GetFrameByName(n, inst) for n in names]
        self.pt = {n: k for k, n in enumerate(names)}
        self._pt_seg = np.array([self.seg[f.body().name()] for f in frames])
        self._pt_off = np.array([f.GetFixedPoseInBodyFrame().translation() for f in frames])
        self._centres = np.arange(len(REACTION_JOINTS))
        self._least_effort: LeastEffortSplit | None = None  # built on first use (the subject's strengths)

    # --- coordinates -------------------------------------------------------------------

    def state_from_columns(self, pos, vel, acc):
        """Plant q, v, vdot (arrays (N, n)) from position columns (N, 29) in
        ``CSV_POSITION_COLUMNS`` order and their first and second time derivatives."""
        pos, vel, acc = (np.atleast_2d(np.asarray(a, float)) for a in (pos, vel, acc))
        n = len(pos)
        q = self.columns.to_q(pos)
        v = np.zeros((n, self.plant.num_velocities()))
        vd = np.zeros_like(v)
        nj = len(JOINT_NAMES)
        v[:, self.v_joint], vd[:, self.v_joint] = vel[:, :nj], acc[:, :nj]
        xyz, rpy = slice(nj, nj + 3), slice(nj + 3, nj + 6)
        w, alpha = rpy_rates_to_angular(pos[:, rpy], vel[:, rpy], acc[:, rpy])
        v[:, self.v_pelvis:self.v_pelvis + 3], vd[:, self.v_pelvis:self.v_pelvis + 3] = w, alpha
        v[:, self.v_pelvis + 3:self.v_pelvis + 6] = vel[:, xyz]
        vd[:, self.v_pelvis + 3:self.v_pelvis + 6] = acc[:, xyz]
        return q, v, vd

    # --- one frame ---------------------------------------------------------------------

    def kinematics(self, q, v, vdot) -> _Kin:
        """Segment poses, velocities and accelerations, and the fixed points, for one frame."""
        plant, ctx = self.plant, self.context
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        X = plant.get_body_poses_output_port().Eval(ctx)
        V = plant.get_body_spatial_velocities_output_port().Eval(ctx)
        A = plant.CalcSpatialAccelerationsFromVdot(ctx, vdot)
        idx = self.body_index
        R = np.array([X[i].rotation().matrix() for i in idx])
        p = np.array([X[i].translation() for i in idx])
        w = np.array([V[i].rotational() for i in idx])
        alpha = np.array([A[i].rotational() for i in idx])
        a = np.array([A[i].translational() for i in idx])
        k = self._pt_seg
        r = np.einsum("kij,kj->ki", R[k], self._pt_off)
        a_pt = a[k] + _cross(alpha[k], r) + _cross(w[k], _cross(w[k], r))
        return _Kin(R, p, w, alpha, a, p[k] + r, a_pt)

    def frame_dynamics(self, q, v, vdot, load_mass_kg: float = 0.0, p_WLoad=None, a_WLoad=None,
                       load_support_W=None, ground="split", contact=None,
                       split: GroundSplit = GroundSplit.LEVER_RULE) -> FrameDynamics:
        """Inverse dynamics of one frame (plant q, v, vdot).

        The load (point mass ``load_mass_kg`` at ``p_WLoad`` with acceleration ``a_WLoad``;
        default: the grip midpoint and its acceleration) acts through the hands;
        ``load_support_W`` is a floor/plate force on the load (N). ``ground`` is
        ``"split"`` (double-support rule), ``None`` (no ground forces) or a list of measured
        plate wrenches ``(side, F_W, cop_W, free_moment_Nm)`` with side r, l or both (a
        plate under both feet is split by the lever rule). ``contact`` (right, left) says
        which feet are on the ground for the split (default: within
        ``LIFTED_FOOT_HEIGHT_M`` of the lowest sole point); ``split`` the double-support
        rule of ``"split"`` (:mod:`mmh_drake.dynamics.ground_split`).
        """
        plant, ctx, forces = self.plant, self.context, self._forces
        kin = self.kinematics(q, v, vdot)
        # External wrenches: (segment, force, application point, couple), all in W.
        ext: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        F_hands = np.zeros(3)
        if load_mass_kg > 0 or load_support_W is not None:
            ig = [self.pt[f"grip_{s}"] for s in SIDES]
            p_mid = kin.p_pt[ig].mean(axis=0)
            if p_WLoad is None:
                p_WLoad, a_WLoad = p_mid, kin.a_pt[ig].mean(axis=0)
            F_hands = load_mass_kg * (self.g_W - np.asarray(a_WLoad, float))
            if load_support_W is not None:
                F_hands = F_hands + np.asarray(load_support_W, float)
            couple = 0.5 * _cross(np.asarray(p_WLoad, float) - p_mid, F_hands)
            ext += [(self._pt_seg[i], 0.5 * F_hands, kin.p_pt[i], couple) for i in ig]

        def run_id():
            forces.SetZero()
            plant.CalcForceElementsContribution(ctx, forces)
            for k, F, pt, C in ext:
                self.bodies[k].AddInForceInWorld(ctx, SpatialForce(C + _cross(pt - kin.p[k], F), F), forces)
            return plant.CalcInverseDynamics(ctx, vdot, forces)

        tau = run_id()
        fallback = False
        if isinstance(ground, str) and ground == "split":
            feet = None
            if split is GroundSplit.LEAST_EFFORT and all(self._loaded(kin, contact).values()):
                feet = self._least_effort_split(tau)
                fallback = feet is None
            if feet is None:
                M_Po = tau[self.v_pelvis:self.v_pelvis + 3]
                F_need = tau[self.v_pelvis + 3:self.v_pelvis + 6]
                feet = self._split(kin, F_need, M_Po + _cross(kin.p[self.seg["pelvis"]], F_need), None, contact)
        elif ground is None:
            feet = []
        elif isinstance(ground, str):
            raise InputError("ground", f"unknown ground model {ground!r}", "'split', None or plate wrenches")
        else:
            feet = []
            for side, F, c, tz in ground:
                F, c = np.asarray(F, float), np.asarray(c, float)
                if side == "both":
                    feet += self._split(kin, F, _cross(c, F) + np.array([0.0, 0.0, tz]), c[2], contact)
                elif side in SIDES:
                    feet.append((side, F, c, float(tz)))
                else:
                    raise InputError("ground", f"unknown foot {side!r}", "r, l, both")
        if feet:
            ext += [(self.seg[f"foot_{s}"], F, c, np.array([0.0, 0.0, tz])) for s, F, c, tz in feet]
            tau = run_id()
        reactions = self._reactions(kin, ext)
        residual = tau[self.v_pelvis:self.v_pelvis + 6].copy()
        return FrameDynamics(tau, reactions, feet, residual, kin.R, kin.w, F_hands, self._cop_margin(kin, feet),
                             fallback)

    def _cop_margin(self, kin, feet) -> float:
        F = sum((np.asarray(f[1]) for f in feet), np.zeros(3))
        if F[2] <= 0:
            return float("nan")
        M_O = sum(_cross(np.asarray(c), np.asarray(Fi)) + np.array([0.0, 0.0, tz]) for _, Fi, c, tz in feet)
        cop, _ = wrench_to_cop(F, M_O)
        loaded = {s for s, Fi, _, _ in feet if Fi[2] > 0}
        corners = [sole_corners(*kin.p_pt[[self.pt[f"{p}_{s}"] for p in self._SOLE_POINTS]]) for s in loaded]
        return support_margin(np.vstack(corners), cop)

    def _loaded(self, kin, contact=None) -> dict[str, bool]:
        """side -> foot on the ground: ``contact`` (right, left) if given, else within
        ``LIFTED_FOOT_HEIGHT_M`` of the lowest sole point."""
        if contact is not None:
            return dict(zip(SIDES, (bool(c) for c in contact)))
        low = {s: kin.p_pt[[self.pt[f"{p}_{s}"] for p in self._SOLE_POINTS], 2].min() for s in SIDES}
        lowest = min(low.values())
        return {s: low[s] - lowest <= LIFTED_FOOT_HEIGHT_M for s in SIDES}

    def foot_wrench_maps(self, margin_m: float = 0.0):
        """Per foot (right, left) at the posture last set in ``self.context``: its
        :class:`~mmh_drake.dynamics.contact_cone.FootContact` (sole shrunk by ``margin_m``)
        and the (nv, 6) generalized forces of a unit wrench in its contact frame
        (:func:`~mmh_drake.dynamics.contact_cone.generalized_force_map`)."""
        return [(contact, generalized_force_map(self.plant, self.context, contact))
                for contact in foot_contacts(self.plant, self.context, SIDES, margin_m=margin_m)]

    def least_effort(self) -> LeastEffortSplit:
        """The :class:`~mmh_drake.dynamics.ground_split.LeastEffortSplit` of this body's
        subject (its strengths), built on first use."""
        if self._least_effort is None:
            self._least_effort = LeastEffortSplit(joint_strengths(self.subject, JOINT_NAMES), self.v_joint,
                                                  self.v_pelvis, self.total_mass_kg * float(np.linalg.norm(self.g_W)))
        return self._least_effort

    def _least_effort_split(self, tau_free):
        """The least-effort split of the pelvis rows of ``tau_free`` between both soles at
        the posture of ``self.context`` (within strength where possible), or None when the
        soles cannot supply them."""
        feet = self.foot_wrench_maps()
        within = self.least_effort().split(tau_free, feet, strength_fraction=1.0)
        return within if within is not None else self.least_effort().split(tau_free, feet)

    def _split(self, kin, F_W, M_O_W, floor_z, contact=None):
        """Lever-rule split of a ground wrench between the feet in ``contact`` (right, left)
        at this frame's posture."""
        pts = {s: kin.p_pt[[self.pt[f"{p}_{s}"] for p in self._SOLE_POINTS]] for s in SIDES}
        lowest = min(pts[s][:, 2].min() for s in SIDES)
        loaded = self._loaded(kin, contact)
        centre = {s: 0.5 * (pts[s][0] + pts[s][1]) for s in SIDES}  # heel-toe midpoint
        (Fr, cr, tr), (Fl, cl, tl) = split_between_feet(F_W, M_O_W, centre["r"], centre["l"], loaded["r"],
                                                        loaded["l"], lowest if floor_z is None else floor_z)
        return [("r", Fr, cr, tr), ("l", Fl, cl, tl)]

    def _reactions(self, kin, ext):
        """Subtree wrenches at the joint centres; moments are summed about the world origin
        first, then shifted to each centre."""
        R, w = kin.R, kin.w
        r_cm = np.einsum("kij,kj->ki", R, self.p_BoBcm_B)
        p_cm = kin.p + r_cm
        a_cm = kin.a + _cross(kin.alpha, r_cm) + _cross(w, _cross(w, r_cm))
        F_req = self.mass[:, None] * (a_cm - self.g_W)
        I_W = R @ self.I_Bcm_B @ np.transpose(R, (0, 2, 1))
        dH = np.einsum("kij,kj->ki", I_W, kin.alpha) + _cross(w, np.einsum("kij,kj->ki", I_W, w))
        M_req = dH + _cross(p_cm, F_req)
        F = self.subtree @ F_req
        M_O = self.subtree @ M_req
        # Bottom-up L5/S1: the same joint seen from below, -(the bodies outside the trunk's
        # subtree: m (a - g), dH/dt, minus their external forces, i.e. the ground and plates).
        below = 1.0 - self.subtree[self._l5s1_row]
        F_bu, M_bu = -(below @ F_req), -(below @ M_req)
        if ext:
            k = np.array([e[0] for e in ext])
            F_e = np.array([e[1] for e in ext])
            M_e = np.array([e[3] for e in ext]) + _cross(np.array([e[2] for e in ext]), F_e)
            member = self.subtree[:, k]
            F = F - member @ F_e
            M_O = M_O - member @ M_e
            F_bu, M_bu = F_bu + below[k] @ F_e, M_bu + below[k] @ M_e
        p_J = kin.p_pt[self._centres]
        M = M_O - _cross(p_J, F)
        out = {name: (F[r], M[r]) for r, name in enumerate(REACTION_JOINTS)}
        out[L5S1_BOTTOM_UP] = (F_bu, M_bu - _cross(p_J[self._l5s1_row], F_bu))
        return out



def posture_on_floor(model: KineticsModel, joint_angles_rad: dict, pelvis_yaw_rad: float = 0.0) -> np.ndarray:
    """Position columns (29,) of a posture standing on the floor: the given joint angles
    (rad; others zero), the pelvis rotated so the right foot is level (heading
    ``pelvis_yaw_rad``) and translated so the heels' midpoint is at the origin with the
    lowest sole point on the floor (z = 0). For static analyses and tests."""
    unknown = sorted(set(joint_angles_rad) - set(JOINT_NAMES))
    if unknown:
        raise InputError("joint_angles_rad", f"unknown joint(s) {unknown}", ", ".join(JOINT_NAMES))
    cols = np.zeros(len(CSV_POSITION_COLUMNS))
    for name, val in joint_angles_rad.items():
        cols[CSV_POSITION_COLUMNS.index(name)] = float(val)
    nv = model.plant.num_velocities()

    def kinematics(c):
        q, _, _ = model.state_from_columns(c[None], np.zeros((1, len(c))), np.zeros((1, len(c))))
        return model.kinematics(q[0], np.zeros(nv), np.zeros(nv))

    R_WFoot = kinematics(cols).R[model.seg["foot_r"]]
    Rz = RotationMatrix.MakeZRotation(pelvis_yaw_rad).matrix()
    rpy = RollPitchYaw(RotationMatrix(Rz @ R_WFoot.T)).vector()
    cols[[CSV_POSITION_COLUMNS.index(c) for c in PELVIS_ANGLES]] = rpy
    kin = kinematics(cols)
    soles = kin.p_pt[[model.pt[f"{p}_{s}"] for s in SIDES for p in model._SOLE_POINTS]]
    heels = kin.p_pt[[model.pt["heel_r"], model.pt["heel_l"]]].mean(axis=0)
    xyz = [CSV_POSITION_COLUMNS.index(c) for c in ("pelvis_x", "pelvis_y", "pelvis_z")]
    cols[xyz] = -np.array([heels[0], heels[1], soles[:, 2].min()])
    return cols

