"""The whole-lift optimal control problem in 3D (any lift, a twist included), as one Drake ``MathematicalProgram``.

Where :mod:`mmh_drake.trajopt.problem` reduces a symmetric lift to six sagittal
coordinates, this program keeps the worker's joints, so left and right, lateral bending
and axial rotation are free. Three things follow from the splined joints rather than being
splined beside them, so that they hold at every instant:

* the pelvis pose, from the right foot, which stands still
  (:class:`~mmh_drake.trajopt.foot_rooted.FootRootedPositions`);
* the left leg's six joint angles, from the pelvis pose and the left foot, which stands
  still too (:class:`~mmh_drake.trajopt.closed_chain_leg.ClosedChainLeg`, closed form);
* the box pose, from the two hands that hold it
  (:class:`~mmh_drake.trajopt.held_box.HeldBox`: its yaw from the grips' direction, its
  centre from their midpoint); its path is an outcome of the hands'.

Decision variables
------------------
* ``Z`` (free, 17): rest-to-rest cubic B-spline values (:class:`RestSplineBasis`) of the
  joint coordinates (plant order, the left leg's excepted), with its breakpoints at the
  knots (:attr:`~mmh_drake.trajopt.problem.TrajoptOptions.whole_body_control_points`):
  knots - 2 free values per coordinate.
* per point c (the knots, c = 2 k, and the midpoints between them, ``t_points``):
  ``q[c]``, ``qd[c]``, ``qdd[c]`` (17 each), the joint coordinates and rates tied to Z by
  linear equalities (the spline at t_c); ``grf[c]`` (2 x 6) the ground wrench on each foot
  (force and moment about its sole centre, in its contact frame;
  :mod:`mmh_drake.dynamics.contact_cone`) in body weights (N / BW, N m / BW); ``tau[c]`` (23) the
  joint torques in units of each joint's larger strength (all variables of order one:
  SNOPT's tolerances are relative to them).

Constraints per point (the knots and the midpoints between them: with the dynamics at the
knots alone the motion between them is free to need a centre of pressure outside the feet;
the kinematic rows stand wherever the dynamics do, else the solver balances on a foot
moved off its place between the points where it is fixed)
--------------------------------------------------------------------------------------
* ``dynamics_<c>``: inverse dynamics of the worker with gravity, the load in the hands
  (``m (g - a_box)``, a_box the held box's acceleration from the grips'; half per hand at
  the grips plus half the couple of the box centre's
  offset from the grip midpoint, as :class:`mmh_drake.dynamics.inverse_dynamics.KineticsModel`
  applies it) and the feet's ground wrenches: the floating-base rows are 0 (the feet
  supply the whole ground wrench) and the joint rows equal ``tau[c]``. Rows scaled by body
  weight and by each joint's larger strength.
* ``ground_<c>``: each foot's wrench inside the contact wrench cone of its sole shrunk by
  ``cop_margin_m`` (16 linear inequalities per foot): realizable by non-negative corner
  forces inside friction pyramids (mu = 0.6), the centre of pressure inside the feet.
* strength: ``tau[c]`` within ``strength_fraction`` of each joint's strength
  (:mod:`mmh_drake.body.strength`; a bounding box).
* ``clearance_<c>``: box vs both thighs, shanks, the pelvis and trunk (>= clearance +
  margin), box vs platform (>= 0, not at the last knot), body vs platform (>= clearance);
  at a first point fixed by a given posture, each bound less the per-frame IK's tolerance.

* kinematic rows: ``leg_l_<c>`` the closed leg's six angles within their joint ranges and
  its foot within reach (its ``reach_cosine`` at most cos of the least knee flexion,
  :data:`~mmh_drake.trajopt.closed_chain_leg.MIN_KNEE_FLEXION_RAD`; the right knee's
  spline values have the same least flexion), ``grips_<c>`` the grips' distance and height
  difference those of the handles (2 rows), the shoulder law
  (:func:`mmh_drake.ik.shoulder_law.add_listing_constraints`). Both feet hold by
  construction; between the points the grips' spacing drifts by the interpolation error and
  the closed leg's ranges and least knee flexion are unchecked (the sampled motion follows
  the leg to its straight knee there); the per-frame checks of the resampled motion report
  the ranges.

Over the whole motion
---------------------
* ``box_start``, ``box_end``: the held box's pose at t = 0 and t = T the task's start and
  end poses; joint ranges on the spline values (convex hull: they hold between knots too).

Cost
----
``sum_c w_c sum_j (tau_j / S_j(tau_j))^2`` (trapezoid weights w_c, the time mean; S_j the
strength in the torque's direction), weight 1, plus ``acceleration_weight`` times the
mean squared acceleration of all spline coordinates (rad/s^2 and m/s^2): the same terms
and weights as the sagittal problem (see there for how they were chosen).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.tree import MultibodyForces_
from pydrake.solvers import MathematicalProgram
from scipy.linalg import block_diag
from scipy.optimize import minimize

from ..body.joints import FLOATING_JOINT, JOINT_NAMES, SIDES
from ..dynamics.ground_reaction import wrench_to_cop
from ..errors import InputError
from ..ik.shoulder_law import add_listing_constraints
from ..scene.builder import SceneDescription, build_scene
from ..scene.support import polygon_margin, support_polygon
from ..tasks.schema import Task
from .clearance import BoxPoseClearance
from .held_box import HeldBox
from ..dynamics.contact_cone import WRENCH_SIZE, foot_contacts, generalized_force_map
from .floating_base import velocities_and_accelerations
from .foot_rooted import FootRootedPositions
from .parametrization import RestSplineBasis
from .problem import TECHNIQUE_PICKUP_BOUNDS_DEG, TrajoptOptions
from ..body.strength import joint_strengths

#: The foot whose pose places the pelvis and the side whose leg follows the pelvis (both feet
#: exact at every instant).
ANCHOR_FOOT, OTHER_FOOT = "foot_r", "l"


class WholeBodyLiftProblem:
    """The program of one lift task (symmetric or not) with both feet in contact.

    ``prog`` and its variables (``Z`` (free, 17) spline values of the joint coordinates;
    ``q``, ``qd``, ``qdd`` (joint coordinates and rates), ``grf``, ``tau``: lists per
    point), the ``basis``, knot times ``t_knots``, point times ``t_points``, the
    ``bindings`` by name, ``strengths`` (per joint of
    :data:`~mmh_drake.body.joints.JOINT_NAMES`), ``rooted`` (q from the joint coordinates,
    :class:`~mmh_drake.trajopt.foot_rooted.FootRootedPositions`)."""

    def __init__(self, task: Task, options: TrajoptOptions = TrajoptOptions(), body=None, initial_columns=None,
                 extra_points_s=()):
        if task.walks:
            raise InputError("task", f"{task.name} is a {task.kind} task", "trajopt handles lifts (with or without a "
                                                                          "twist) so far")
        self.task, self.options = task, options
        description = SceneDescription.of_task(task, body)
        self.scene = build_scene(description)
        self.worker_scene = ws = build_scene(description.worker_only())
        plant, ctx = ws.plant, ws.plant_context
        plant.SetPositions(ctx, ws.q_standing)
        self.nq = nq = plant.num_positions()
        fj = plant.GetJointByName(FLOATING_JOINT)
        self.q_floating, self.v_floating = fj.position_start(), fj.velocity_start()
        self.joint_v = np.array([plant.GetJointByName(n).velocity_start() for n in JOINT_NAMES])
        if any(plant.GetJointByName(n).position_start() != v for n, v in zip(JOINT_NAMES, self.joint_v)):
            raise InputError("model", "joint positions and velocities in different order", "the mmh-drake model")
        self.t_knots = np.linspace(0.0, task.duration_s, options.whole_body_knots)
        # Points: the knots and the midpoints between them (c = 2 k at knot k), then the extra
        # points (times inside the motion, s, in the order given) with the same rows and no
        # share of the cost (point refinement, :mod:`~mmh_drake.trajopt.whole_body_solve`).
        self.t_regular = np.linspace(0.0, task.duration_s, 2 * options.whole_body_knots - 1)
        self.extra_points_s = tuple(float(t) for t in np.asarray(extra_points_s, float).reshape(-1))
        if any(not 0.0 < t < task.duration_s for t in self.extra_points_s):
            raise ValueError(f"extra points must lie inside (0, {task.duration_s}) s: {self.extra_points_s}")
        self.t_points = np.concatenate([self.t_regular, self.extra_points_s])
        self.basis = RestSplineBasis(task.duration_s, options.whole_body_control_points)
        nf = self.basis.free

        # The AutoDiffXd plant for the points' dynamics and kinematics.
        self.plant_ad = plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()
        self.forces_ad = MultibodyForces_[AutoDiffXd](self.plant_ad)
        self.rooted = rooted = FootRootedPositions(plant, self.plant_ad, ws.q_standing, ANCHOR_FOOT,
                                                   closed_leg=OTHER_FOOT)
        self.nj = nj = rooted.num_joint_coordinates  # q without the floating joint and the left leg
        self.g_W = np.asarray(plant.gravity_field().gravity_vector(), float)
        self.body_weight_N = float(-self.g_W[2] * plant.CalcTotalMass(ctx, [ws.instance]))
        self.mass_kg = float(task.load.mass_kg)
        self.held = HeldBox(task.load.p_BoxHandleR, task.load.p_BoxHandleL)
        self.grip_frames = {s: self.plant_ad.GetFrameByName(f"grip_{s}") for s in SIDES}
        self.contacts = foot_contacts(plant, ctx, SIDES, options.cop_margin_m)
        self.polygon = support_polygon(plant, ctx, SIDES)
        self.evaluations = 0  # dynamics evaluations (SNOPT in Drake reports no iteration count)
        self.foot_bodies = [self.plant_ad.GetBodyByName(c.body) for c in self.contacts]
        self.ngrf = WRENCH_SIZE * len(self.contacts)
        self.cone = cone = _block_diagonal([c.cone() for c in self.contacts])
        self.strengths = joint_strengths(task.subject, JOINT_NAMES)
        self.torque_scale_Nm = np.array([max(s.positive_Nm, s.negative_Nm) for s in self.strengths])
        self.clearance = BoxPoseClearance(self.scene)

        self.prog = prog = MathematicalProgram()
        self.Z = prog.NewContinuousVariables(nf, nj, "z")
        self.bindings = {}
        self.q, self.qd, self.qdd, self.grf, self.tau = ([] for _ in range(5))
        n_regular = len(self.t_regular)
        w = np.zeros(len(self.t_points))
        w[:n_regular] = 1.0 / (n_regular - 1)
        w[[0, n_regular - 1]] *= 0.5
        self.point_weights = w
        f = options.strength_fraction
        lo_tau = np.array([-f * s.negative_Nm for s in self.strengths]) / self.torque_scale_Nm
        hi_tau = np.array([f * s.positive_Nm for s in self.strengths]) / self.torque_scale_Nm
        column = {int(i): c for c, i in enumerate(rooted.joint_coordinates(np.arange(nq)))}  # q index -> Z column
        index = {n: column[plant.GetJointByName(n).position_start()] for n in JOINT_NAMES
                 if plant.GetJointByName(n).position_start() in column}
        lo_q, hi_q = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        leg_lo = np.append(lo_q[rooted.leg_index], -1.0)
        leg_hi = np.append(hi_q[rooted.leg_index], rooted.leg.max_reach_cosine())
        self.last_point = last = n_regular - 1  # the motion's end (t = T)
        for c, t in enumerate(self.t_points):
            B0, B1, B2 = (b[0] for b in self.basis.matrices(t))
            q = prog.NewContinuousVariables(nj, f"q{c}")
            qd = prog.NewContinuousVariables(nj, f"qd{c}")
            qdd = prog.NewContinuousVariables(nj, f"qdd{c}")
            grf = prog.NewContinuousVariables(self.ngrf, f"grf{c}")
            tau = prog.NewContinuousVariables(len(JOINT_NAMES), f"tau{c}")
            # Per-point q, qd, qdd tied to Z (the dynamics on Z's values directly made the
            # solves 2.5 times slower: a denser nonlinear Jacobian for SNOPT).
            for name, var, b in (("spline_q", q, B0), ("spline_qd", qd, B1), ("spline_qdd", qdd, B2)):
                self._tie(f"{name}_{c}", var, b)
            self.q.append(q), self.qd.append(qd), self.qdd.append(qdd), self.grf.append(grf), self.tau.append(tau)
            self.bindings[f"ground_{c}"] = prog.AddLinearConstraint(cone, np.full(len(cone), -np.inf),
                                                                     np.zeros(len(cone)), grf)
            self.bindings[f"strength_{c}"] = prog.AddBoundingBoxConstraint(lo_tau, hi_tau, tau)
            dyn_vars = np.concatenate([q, qd, qdd, grf, tau])
            self.bindings[f"dynamics_{c}"] = prog.AddConstraint(self._dynamics_rows, np.zeros(nq), np.zeros(nq),
                                                                dyn_vars, description=f"dynamics_{c}")
            lower = self.clearance.lower_bounds(task.clearance_m, options.clearance_margin_m, last=c == last,
                                                given=c == 0 and initial_columns is not None)
            self.bindings[f"clearance_{c}"] = prog.AddConstraint(self._clearance_rows, lower,
                                                                 np.full(len(lower), np.inf), q,
                                                                 description=f"clearance_{c}")
            self.bindings[f"torque_{c}"] = prog.AddCost(self._torque_cost(w[c]), tau, description=f"torque_{c}")
            # The kinematic rows wherever the dynamics are imposed: the closed leg within its
            # joint ranges and its foot within reach, the grips on the handles.
            self.bindings[f"leg_{OTHER_FOOT}_{c}"] = prog.AddConstraint(self._closed_leg_rows, leg_lo, leg_hi, q,
                                                                        description=f"leg_{OTHER_FOOT}_{c}")
            self.bindings[f"grips_{c}"] = prog.AddConstraint(self._grip_rows, np.zeros(2), np.zeros(2), q,
                                                             description=f"grips_{c}")
            for name, b in add_listing_constraints(prog, q, index, task.listing_law).items():
                self.bindings[f"{name}_{c}"] = b
        # Acceleration regulariser: sum over coordinates of mean_t (d2/dt2)^2 = z^T kron(G, I) z.
        G = np.kron(self.basis.acceleration_gram(), np.eye(nj))
        z = self.Z.reshape(-1)
        self.bindings["acceleration"] = prog.AddQuadraticCost(2.0 * options.acceleration_weight * G,
                                                              np.zeros(len(z)), z, is_convex=True)
        lo, hi = (rooted.joint_coordinates(b) for b in (lo_q, hi_q))
        # Both knees flexed at least the closed leg's least flexion (its singular point).
        knee_r = column[plant.GetJointByName(f"knee_{ANCHOR_FOOT[-1]}_flexion").position_start()]
        lo[knee_r] = max(lo[knee_r], rooted.leg.min_knee_flexion_rad)
        self.bindings["joint_limits"] = prog.AddBoundingBoxConstraint(np.tile(lo, nf), np.tile(hi, nf), z)
        self.box_start = np.append(task.start_box_position_m, 0.0)
        self.box_end = np.append(task.end_box_position_m, math.radians(task.twist_deg))
        if initial_columns is None:
            self.bindings["box_start"] = prog.AddConstraint(self._box_pose_rows(self.box_start), np.zeros(4),
                                                            np.zeros(4), self.q[0], description="box_start")
        self.bindings["box_end"] = prog.AddConstraint(self._box_pose_rows(self.box_end), np.zeros(4), np.zeros(4),
                                                      self.q[last], description="box_end")
        # A given initial posture (CSV columns, e.g. a fitted measured pickup) fixes the first
        # knot's joint angles (the pelvis follows from the anchor foot); the box then starts
        # where those hands are, so its start pose is left free.
        self.initial_q = None
        if initial_columns is not None:
            q0 = rooted.joint_coordinates(ws.columns.to_q(np.asarray(initial_columns, float)))
            self.initial_q = q0 = np.clip(q0, lo, hi)
            self.bindings["initial_posture"] = prog.AddBoundingBoxConstraint(q0, q0, self.Z[0])
        leg_names = rooted.leg.joint_names()
        for name, (a, b) in TECHNIQUE_PICKUP_BOUNDS_DEG[options.technique].items():
            cols = [index[c] for c in _technique_columns(name) if c in index]
            self.bindings[f"technique:{name}"] = prog.AddBoundingBoxConstraint(np.radians(a), np.radians(b),
                                                                               self.Z[0, cols])
            for joint in (c for c in _technique_columns(name) if c in leg_names):
                k = leg_names.index(joint)
                self.bindings[f"technique:{joint}"] = prog.AddConstraint(
                    lambda q, k=k: self._closed_leg_rows(q)[k:k + 1], [math.radians(a)], [math.radians(b)],
                    self.q[0], description=f"technique:{joint}")

    # --- construction helpers ----------------------------------------------------------

    def _tie(self, name: str, var, b_row: np.ndarray) -> None:
        """var = b_row @ Z as a linear equality on (var, the non-zero spline rows)."""
        rows = np.flatnonzero(b_row != 0)
        Zc = self.Z[rows]  # (r, nj)
        m = Zc.shape[1]
        A = np.hstack([np.eye(m), -np.kron(b_row[rows][None, :], np.eye(m))])
        # Zc flattened row-major is (row 0 all columns, row 1, ...): kron(b, I) matches it.
        self.bindings[name] = self.prog.AddLinearEqualityConstraint(A, np.zeros(m), np.concatenate([var, Zc.reshape(-1)]))

    def _torque_cost(self, weight: float):
        pos = np.array([s.positive_Nm for s in self.strengths])
        neg = np.array([s.negative_Nm for s in self.strengths])

        def cost(tau_scaled):
            tau = tau_scaled * self.torque_scale_Nm
            values = np.array([t.value() for t in tau]) if tau.dtype == object else tau
            S = np.where(values >= 0, pos, neg)
            return weight * np.sum((tau / S) ** 2)
        return cost

    def grf_N(self, grf_scaled: np.ndarray) -> np.ndarray:
        """The feet's wrenches (N, N m) of the ``grf`` variables' values (body weights)."""
        return np.asarray(grf_scaled) * self.body_weight_N

    def tau_Nm(self, tau_scaled: np.ndarray) -> np.ndarray:
        """The joint torques (N m) of the ``tau`` variables' values (strength units)."""
        return np.asarray(tau_scaled) * self.torque_scale_Nm

    def cop_margin(self, grf) -> float:
        """Distance (m) of the centre of pressure of the feet's wrenches ``grf`` (12,; N,
        N m) inside the support polygon of the feet (unshrunk); negative outside."""
        F = np.zeros(3)
        M = np.zeros(3)  # about the W origin
        for i, contact in enumerate(self.contacts):
            f, tau = contact.wrench_W(grf[WRENCH_SIZE * i:WRENCH_SIZE * (i + 1)])
            F += f
            M += tau + np.cross(contact.p_WC, f)
        cop, _ = wrench_to_cop(F, M, float(self.contacts[0].p_WC[2]))
        return polygon_margin(self.polygon, cop[:2])

    def static_split(self, q, qd, qdd) -> tuple[np.ndarray, np.ndarray]:
        """(grf, tau) at a point's joint coordinates and rates: the feet's wrenches in their
        cones closest (least squares) to supplying the ground wrench the state needs, and
        the joint torques with them (the warm start's; in the variables' units)."""
        nj, nl = self.nj, self.ngrf
        values = np.concatenate([q, qd, qdd, np.zeros(nl), np.zeros(len(JOINT_NAMES))])
        rows, J = self.dynamics_jacobian(values)
        A, r0 = J[:6, 3 * nj:3 * nj + nl], rows[:6]
        H = self.cone
        w0 = np.linalg.lstsq(A, -r0, rcond=None)[0]
        fit = minimize(lambda w: np.sum((A @ w + r0) ** 2), w0, jac=lambda w: 2.0 * A.T @ (A @ w + r0),
                       constraints=[{"type": "ineq", "fun": lambda w: -H @ w, "jac": lambda w: -H}], method="SLSQP")
        w = fit.x
        tau = rows[6:] + J[6:, 3 * nj:3 * nj + nl] @ w
        return w, tau

    def box_pose(self, q_full: np.ndarray) -> np.ndarray:
        """The box pose (x, y, z (m, W), yaw (rad)) the hands hold at worker positions
        ``q_full`` (all of q, plant order)."""
        p = self._grips_at(_ad(q_full))
        p_box, yaw = self.held.pose(p["r"], p["l"])
        return ExtractValue(np.append(p_box, yaw)).reshape(-1)

    # --- point functions of the joint coordinates (floats or AutoDiffXd, as Drake passes them)

    def _grips_at(self, q_full):
        """The grip points p_WG (AutoDiffXd, m) at positions q (all of q), by side."""
        self.plant_ad.SetPositions(self.context_ad, _ad(q_full))
        return {s: f.CalcPoseInWorld(self.context_ad).translation() for s, f in self.grip_frames.items()}

    def _held_pose(self, q):
        p = self._grips_at(self.rooted.positions(_ad(q)))
        return self.held.pose(p["r"], p["l"])

    def _dynamics_rows(self, x):
        """The point's dynamics rows for Drake: with AutoDiffXd input the Jacobian of
        :meth:`dynamics_jacobian`, chained through the input's gradient."""
        if x.dtype != object:
            return self.dynamics_reference(x)
        xv = ExtractValue(x).reshape(-1)
        values, J = self.dynamics_jacobian(xv)
        return InitializeAutoDiff(values, J @ ExtractGradient(x)).reshape(-1)

    def dynamics_jacobian(self, xv) -> tuple[np.ndarray, np.ndarray]:
        """(rows, d rows / d x) at x = (q_j, qd_j, qdd_j, grf, tau) (floats; joint
        coordinates and rates).

        One AutoDiffXd pass seeded in the directions of (q_j, qd_j, qdd_j); the rows are
        linear in the contact wrenches and the torques, whose columns are the contact
        points' Jacobians (double plant) and -1 (:meth:`dynamics_reference` with AutoDiffXd
        in all inputs is the reference the tests compare with)."""
        self.evaluations += 1
        nj, nl = self.nj, self.ngrf
        n = len(xv)
        seed = np.zeros((n, 3 * nj))
        seed[:3 * nj] = np.eye(3 * nj)
        rows_ad = self.dynamics_reference(InitializeAutoDiff(xv, seed).reshape(-1))
        values = ExtractValue(rows_ad).reshape(-1)
        J = np.zeros((len(values), n))
        J[:, :3 * nj] = ExtractGradient(rows_ad)
        plant, ctx = self.worker_scene.plant, self.worker_scene.plant_context
        plant.SetPositions(ctx, self.rooted.positions(xv[:nj]))
        # Ground wrenches (in C about the sole centre c): d rows / d w = -(the generalized forces of w).
        G = -np.hstack([generalized_force_map(plant, ctx, contact) for contact in self.contacts])
        P = np.concatenate([np.arange(self.v_floating, self.v_floating + 6), self.joint_v])
        scale = np.concatenate([np.full(6, self.body_weight_N), self.torque_scale_Nm])
        J[:, 3 * nj:3 * nj + nl] = G[P] * (self.body_weight_N / scale[:, None])
        J[6:, 3 * nj + nl:] = -np.eye(len(JOINT_NAMES))
        return values, J

    def dynamics_reference(self, x):
        """The dynamics rows computed through the AutoDiffXd plant alone (floats or
        AutoDiffXd with any seed), x = (q_j, qd_j, qdd_j, grf, tau). The pelvis follows the
        anchor foot (:class:`FootRootedPositions`); the box is where the hands hold it
        (:class:`~mmh_drake.trajopt.held_box.HeldBox`): its acceleration is that of the
        grips' held box, from the grips' spatial accelerations."""
        nj, nl = self.nj, self.ngrf
        q, qd, qdd = self.rooted.rates(_ad(x[:nj]), _ad(x[nj:2 * nj]), _ad(x[2 * nj:3 * nj]))
        grf = x[3 * nj:3 * nj + nl] * self.body_weight_N
        tau = x[3 * nj + nl:]
        plant, ctx, forces = self.plant_ad, self.context_ad, self.forces_ad
        v, vd = velocities_and_accelerations(q, qd, qdd, self.q_floating, self.v_floating)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        forces.SetZero()
        plant.CalcForceElementsContribution(ctx, forces)
        accelerations = plant.CalcSpatialAccelerationsFromVdot(ctx, vd)
        p, vel, a = {}, {}, {}
        for s, frame in self.grip_frames.items():
            body = frame.body()
            X_WB = body.EvalPoseInWorld(ctx)
            r = X_WB.rotation().multiply(frame.CalcPoseInBodyFrame(ctx).translation())
            V = body.EvalSpatialVelocityInWorld(ctx)
            A = accelerations[int(body.index())]
            w = V.rotational()
            p[s] = X_WB.translation() + r
            vel[s] = V.translational() + np.cross(w, r)
            a[s] = A.translational() + np.cross(A.rotational(), r) + np.cross(w, np.cross(w, r))
        a_box, _, _ = self.held.acceleration(p["r"], p["l"], vel["r"], vel["l"], a["r"], a["l"])
        p_box, _ = self.held.pose(p["r"], p["l"])
        p_mid = 0.5 * (p["r"] + p["l"])
        F_hands = self.mass_kg * (self.g_W - a_box)
        couple = 0.5 * np.cross(p_box - p_mid, F_hands)
        for s, frame in self.grip_frames.items():
            b = frame.body()
            F = 0.5 * F_hands
            M = couple + np.cross(p[s] - b.EvalPoseInWorld(ctx).translation(), F)
            b.AddInForceInWorld(ctx, SpatialForce_[AutoDiffXd](M, F), forces)
        for i, (contact, b) in enumerate(zip(self.contacts, self.foot_bodies)):
            F, M_C = contact.wrench_W(_ad(grf[WRENCH_SIZE * i:WRENCH_SIZE * (i + 1)]))
            M = M_C + np.cross(contact.p_WC - b.EvalPoseInWorld(ctx).translation(), F)
            b.AddInForceInWorld(ctx, SpatialForce_[AutoDiffXd](M, F), forces)
        generalized = plant.CalcInverseDynamics(ctx, vd, forces)
        vf = self.v_floating
        residual = generalized[vf:vf + 6] / self.body_weight_N
        joints = generalized[self.joint_v] / self.torque_scale_Nm - _ad(tau)
        out = np.concatenate([residual, joints])
        return out if x.dtype == object else np.array([o.value() for o in out])

    def _grip_rows(self, q):
        """The grips' fit to the handles (:meth:`HeldBox.fit_rows`, m)."""
        p = self._grips_at(self.rooted.positions(_ad(q)))
        out = self.held.fit_rows(p["r"], p["l"])
        return out if q.dtype == object else ExtractValue(out).reshape(-1)

    def _closed_leg_rows(self, q):
        """The closed leg's six joint angles (rad, :data:`LEG_JOINTS` order) and its
        ``reach_cosine`` at joint coordinates q."""
        X_WP = self.rooted.pelvis_pose(_ad(q))
        R_WP, p_WP = X_WP.rotation().matrix(), X_WP.translation()
        leg = self.rooted.leg
        out = np.append(leg.angles(R_WP, p_WP), leg.reach_cosine(R_WP, p_WP))
        return out if q.dtype == object else ExtractValue(out).reshape(-1)

    def _box_pose_rows(self, target: np.ndarray):
        """Rows (box pose held at q) - ``target`` (m, m, m, rad) for the start and end poses."""
        def rows(q):
            p_box, yaw = self._held_pose(q)
            out = np.append(p_box, yaw) - target
            return out if q.dtype == object else ExtractValue(out).reshape(-1)
        return rows

    def _clearance_rows(self, q):
        """The box clearances at joint coordinates q, the box where the hands hold it: the
        distances' gradient in (all of q, box pose) (:class:`BoxPoseClearance`) chained
        through the rooted positions' and the held pose's."""
        if q.dtype != object:
            q_full = self.rooted.positions(np.asarray(q, float))
            return self.clearance.evaluate(q_full, self.box_pose(q_full))[0]
        q_full = self.rooted.positions(InitializeAutoDiff(ExtractValue(q).reshape(-1)).reshape(-1))
        p = self._grips_at(q_full)
        p_box, yaw = self.held.pose(p["r"], p["l"])
        pose = np.append(p_box, yaw)
        d, J = self.clearance.evaluate(ExtractValue(q_full).reshape(-1), ExtractValue(pose).reshape(-1))
        J_q = J[:, :self.nq] @ ExtractGradient(q_full) + J[:, self.nq:] @ ExtractGradient(pose)
        return InitializeAutoDiff(d, J_q @ ExtractGradient(q)).reshape(-1)


def _block_diagonal(blocks) -> np.ndarray:
    return block_diag(*blocks)


def _ad(x):
    """AutoDiffXd array of ``x`` (object arrays pass through; floats get empty gradients)."""
    x = np.asarray(x)
    if x.dtype == object:
        return x
    return np.array([AutoDiffXd(float(v)) for v in x.reshape(-1)], dtype=object).reshape(x.shape)


def _technique_columns(name: str) -> tuple[str, ...]:
    """The plant joints a reduced technique coordinate bounds (both sides)."""
    if name == "lumbar_flexion":
        return ("lumbar_flexion",)
    joint, _, angle = name.partition("_")
    return tuple(f"{joint}_{s}_{angle}" for s in SIDES)
