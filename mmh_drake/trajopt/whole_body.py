"""The whole-lift optimal control problem in 3D (any lift, a twist included), as one Drake ``MathematicalProgram``.

Where :mod:`mmh_drake.trajopt.problem` reduces a symmetric lift to six sagittal
coordinates, this program keeps all of the worker's positions q (29, plant order) and the
box pose (x, y, z, yaw), so left and right, lateral bending and axial rotation are free.

Decision variables
------------------
* ``Z`` (free, 33): rest-to-rest cubic B-spline values (:class:`RestSplineBasis`) of q and
  the box pose, ``knots + 4`` control points each: as many free values per coordinate as
  knots, since the feet and grips are equalities at every knot (with fewer spline values
  than knots these over-determine the spline; see :mod:`mmh_drake.trajopt.parametrization`).
* per dynamics point c (the knots, c = 2 k, and the midpoints between them, ``t_points``):
  ``q[c]``, ``qd[c]``, ``qdd[c]`` (29 each), ``box[c]`` (4) and ``box_dd[c]`` (3, the box
  centre's acceleration), tied to Z by linear equalities (the spline at t_c);
  ``grf[c]`` (2 x 6) the ground wrench on each foot (force and moment about its sole
  centre, in its contact frame; :mod:`mmh_drake.trajopt.contact`); ``tau[c]`` (23) the
  joint torques.

Constraints per dynamics point (why midpoints: with as many spline values as knots, the
dynamics at the knots alone left the motion free between them: on lift_slow_20lb at 10
knots the needed centre of pressure went 0.11 m outside the feet midway between knots
while it held 0.047 m inside at them)
--------------------------------------------------------------------------------------
* ``dynamics_<c>``: inverse dynamics of the worker with gravity, the load in the hands
  (``m (g - a_box)``, half per hand at the grips plus half the couple of the box centre's
  offset from the grip midpoint, as :class:`mmh_drake.dynamics.inverse_dynamics.KineticsModel`
  applies it) and the feet's ground wrenches: the floating-base rows are 0 (the feet
  supply the whole ground wrench) and the joint rows equal ``tau[c]``. Rows scaled by body
  weight and by each joint's larger strength.
* ``ground_<c>``: each foot's wrench inside the contact wrench cone of its sole shrunk by
  ``cop_margin_m`` (16 linear inequalities per foot): realizable by non-negative corner
  forces inside friction pyramids (mu = 0.6), the centre of pressure inside the feet.
* strength: ``tau[c]`` within ``strength_fraction`` of each joint's strength
  (:mod:`mmh_drake.trajopt.strength`; a bounding box).
* ``clearance_<c>``: box vs both thighs, shanks, the pelvis and trunk (>= clearance +
  margin), box vs platform (>= 0, not at the last knot), body vs platform (>= clearance).

* at the knots (equalities: as many per coordinate as spline values): feet flat and
  fixed (:func:`mmh_drake.ik.constraints.add_foot_constraints` on q[c]), ``grips_<c>`` each
  grip at its handle of the box at ``box[c]`` (6 rows), the shoulder law
  (:func:`mmh_drake.ik.shoulder_law.add_listing_constraints` on q[c]). Between knots the
  splines of hands, box and feet drift apart, by an amount that falls with the knot
  spacing (on twist_slow_20lb at 12 knots: grips 5 mm, feet 1 mm; the same constraints
  within 0.5 or 1 mm at the midpoints made SNOPT stop on an ill-conditioned basis, INFO 44;
  projecting each frame onto them afterwards undid the drift at the knots' frequency and
  cost 7 cm of CoP margin). The per-frame checks of the resampled motion report it.

Over the whole motion
---------------------
* the box's start pose at t = 0 and end pose at t = T (its first and last spline values);
  joint ranges on the spline values (convex hull: they hold between knots too).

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
from pydrake.math import RotationMatrix_
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces_
from pydrake.solvers import MathematicalProgram
from scipy.linalg import block_diag
from scipy.optimize import minimize

from ..body.joints import FLOATING_JOINT, JOINT_NAMES, SIDES
from ..dynamics.ground_reaction import wrench_to_cop
from ..errors import InputError
from ..ik.constraints import add_foot_constraints, foot_targets
from ..ik.shoulder_law import add_listing_constraints
from ..scene.builder import SceneDescription, build_scene
from ..scene.support import polygon_margin, support_polygon
from ..tasks.schema import Task
from .clearance import BoxPoseClearance
from .contact import WRENCH_SIZE, foot_contacts
from .floating_base import velocities_and_accelerations
from .parametrization import RestSplineBasis
from .problem import TECHNIQUE_PICKUP_BOUNDS_DEG, TrajoptOptions
from .strength import joint_strengths

#: Box pose coordinates appended to q in the spline: centre x, y, z (m, W) and yaw (rad).
BOX_COORDINATES = ("box_x", "box_y", "box_z", "box_yaw")


class WholeBodyLiftProblem:
    """The program of one lift task (symmetric or not) with both feet in contact.

    ``prog`` and its variables (``Z``, ``q``, ``qd``, ``qdd``, ``box``, ``box_dd``, ``grf``,
    ``tau``: lists per knot), the ``basis``, knot times ``t_knots``, the ``bindings`` by
    name, ``strengths`` (per joint of :data:`~mmh_drake.body.joints.JOINT_NAMES`)."""

    def __init__(self, task: Task, options: TrajoptOptions = TrajoptOptions(), body=None, initial_columns=None):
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
        self.basis = RestSplineBasis(task.duration_s, options.whole_body_knots + 4)
        self.t_knots = np.linspace(0.0, task.duration_s, options.whole_body_knots)
        self.nc = nc = nq + len(BOX_COORDINATES)
        nf = self.basis.free

        # The AutoDiffXd plant for the knot dynamics and grips.
        self.plant_ad = plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()
        self.forces_ad = MultibodyForces_[AutoDiffXd](self.plant_ad)
        self.g_W = np.asarray(plant.gravity_field().gravity_vector(), float)
        self.body_weight_N = float(-self.g_W[2] * plant.CalcTotalMass(ctx, [ws.instance]))
        self.mass_kg = float(task.load.mass_kg)
        self.handles = {"r": np.asarray(task.load.p_BoxHandleR, float), "l": np.asarray(task.load.p_BoxHandleL, float)}
        self.grip_frames = {s: self.plant_ad.GetFrameByName(f"grip_{s}") for s in SIDES}
        self.contacts = foot_contacts(plant, ctx, SIDES, options.cop_margin_m)
        self.polygon = support_polygon(plant, ctx, SIDES)
        self.evaluations = 0  # dynamics evaluations (SNOPT in Drake reports no iteration count)
        self.foot_bodies = [self.plant_ad.GetBodyByName(c.body) for c in self.contacts]
        self.ngrf = WRENCH_SIZE * len(self.contacts)
        cone = _block_diagonal([c.cone() for c in self.contacts])
        self.strengths = joint_strengths(task.subject, JOINT_NAMES)
        self.torque_scale_Nm = np.array([max(s.positive_Nm, s.negative_Nm) for s in self.strengths])
        self.clearance = BoxPoseClearance(self.scene)

        self.prog = prog = MathematicalProgram()
        self.Z = prog.NewContinuousVariables(nf, nc, "z")
        self.bindings = {}
        self.q, self.qd, self.qdd, self.box, self.box_dd, self.grf, self.tau = ([] for _ in range(7))
        # Dynamics points: the knots and the midpoints between them (c = 2 k at knot k).
        self.t_points = np.linspace(0.0, task.duration_s, 2 * options.whole_body_knots - 1)
        w = np.full(len(self.t_points), 1.0 / (len(self.t_points) - 1))
        w[[0, -1]] *= 0.5
        self.point_weights = w
        targets = foot_targets(plant, ctx, SIDES)
        f = options.strength_fraction
        lo_tau = np.array([-f * s.negative_Nm for s in self.strengths])
        hi_tau = np.array([f * s.positive_Nm for s in self.strengths])
        index = {n: plant.GetJointByName(n).position_start() for n in JOINT_NAMES}
        last = len(self.t_points) - 1
        for c, t in enumerate(self.t_points):
            B0, B1, B2 = (b[0] for b in self.basis.matrices(t))
            q = prog.NewContinuousVariables(nq, f"q{c}")
            qd = prog.NewContinuousVariables(nq, f"qd{c}")
            qdd = prog.NewContinuousVariables(nq, f"qdd{c}")
            box = prog.NewContinuousVariables(4, f"box{c}")
            box_dd = prog.NewContinuousVariables(3, f"box_dd{c}")
            grf = prog.NewContinuousVariables(self.ngrf, f"grf{c}")
            tau = prog.NewContinuousVariables(len(JOINT_NAMES), f"tau{c}")
            for name, var, b, cols in (("spline_q", q, B0, slice(0, nq)), ("spline_qd", qd, B1, slice(0, nq)),
                                       ("spline_qdd", qdd, B2, slice(0, nq)), ("spline_box", box, B0, slice(nq, nc)),
                                       ("spline_box_dd", box_dd, B2, slice(nq, nq + 3))):
                self._tie(f"{name}_{c}", var, b, cols)
            self.q.append(q), self.qd.append(qd), self.qdd.append(qdd), self.box.append(box)
            self.box_dd.append(box_dd), self.grf.append(grf), self.tau.append(tau)
            self.bindings[f"ground_{c}"] = prog.AddLinearConstraint(cone, np.full(len(cone), -np.inf),
                                                                     np.zeros(len(cone)), grf)
            self.bindings[f"strength_{c}"] = prog.AddBoundingBoxConstraint(lo_tau, hi_tau, tau)
            dyn_vars = np.concatenate([q, qd, qdd, box, box_dd, grf, tau])
            self.bindings[f"dynamics_{c}"] = prog.AddConstraint(self._dynamics_rows, np.zeros(nq), np.zeros(nq),
                                                                dyn_vars, description=f"dynamics_{c}")
            lower = self.clearance.lower_bounds(task.clearance_m, options.clearance_margin_m, last=c == last)
            self.bindings[f"clearance_{c}"] = prog.AddConstraint(self.clearance.rows, lower, np.full(len(lower), np.inf),
                                                                 np.concatenate([q, box]),
                                                                 description=f"clearance_{c}")
            self.bindings[f"torque_{c}"] = prog.AddCost(self._torque_cost(w[c]), tau, description=f"torque_{c}")
            if c % 2:
                continue
            # Knots: the kinematic equalities (as many per coordinate as spline values).
            self.bindings[f"grips_{c}"] = prog.AddConstraint(self._grip_rows, np.zeros(6), np.zeros(6),
                                                             np.concatenate([q, box]), description=f"grips_{c}")
            for name, b in add_foot_constraints(prog, q, plant, ctx, targets).items():
                self.bindings[f"{name}_{c}"] = b
            for name, b in add_listing_constraints(prog, q, index, task.listing_law).items():
                self.bindings[f"{name}_{c}"] = b
        # Acceleration regulariser: sum over coordinates of mean_t (d2/dt2)^2 = z^T kron(G, I) z.
        G = np.kron(self.basis.acceleration_gram(), np.eye(nc))
        z = self.Z.reshape(-1)
        self.bindings["acceleration"] = prog.AddQuadraticCost(2.0 * options.acceleration_weight * G,
                                                              np.zeros(len(z)), z, is_convex=True)
        lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        lo = np.concatenate([np.where(np.isfinite(lo), lo, -1e3), [-1e3] * 3, [-math.pi]])
        hi = np.concatenate([np.where(np.isfinite(hi), hi, 1e3), [1e3] * 3, [math.pi]])
        self.bindings["joint_limits"] = prog.AddBoundingBoxConstraint(np.tile(lo, nf), np.tile(hi, nf), z)
        start = np.append(task.start_box_position_m, 0.0)
        end = np.append(task.end_box_position_m, math.radians(task.twist_deg))
        self.Z_start_box, self.Z_end_box = start, end
        if initial_columns is None:
            self.bindings["box_start"] = prog.AddBoundingBoxConstraint(start, start, self.Z[0, nq:])
        self.bindings["box_end"] = prog.AddBoundingBoxConstraint(end, end, self.Z[-1, nq:])
        # A given initial posture (CSV columns, e.g. a fitted measured pickup) fixes the first
        # knot; the box then starts where those hands are, so its start pose is left free.
        self.initial_q = None
        if initial_columns is not None:
            self.initial_q = q0 = np.clip(ws.columns.to_q(np.asarray(initial_columns, float)), lo[:nq], hi[:nq])
            self.bindings["initial_posture"] = prog.AddBoundingBoxConstraint(q0, q0, self.Z[0, :nq])
        for name, (a, b) in TECHNIQUE_PICKUP_BOUNDS_DEG[options.technique].items():
            cols = [index[c] for c in _technique_columns(name)]
            self.bindings[f"technique:{name}"] = prog.AddBoundingBoxConstraint(np.radians(a), np.radians(b),
                                                                               self.Z[0, cols])

    # --- construction helpers ----------------------------------------------------------

    def _tie(self, name: str, var, b_row: np.ndarray, cols: slice) -> None:
        """var = (b_row @ Z)[cols] as a linear equality on (var, the non-zero spline rows)."""
        rows = np.flatnonzero(b_row != 0)
        Zc = self.Z[rows, cols]  # (r, m)
        m = Zc.shape[1]
        A = np.hstack([np.eye(m), -np.kron(b_row[rows][None, :], np.eye(m))])
        # Zc flattened row-major is (row 0 all columns, row 1, ...): kron(b, I) matches it.
        self.bindings[name] = self.prog.AddLinearEqualityConstraint(A, np.zeros(m), np.concatenate([var, Zc.reshape(-1)]))

    def _torque_cost(self, weight: float):
        pos = np.array([s.positive_Nm for s in self.strengths])
        neg = np.array([s.negative_Nm for s in self.strengths])

        def cost(tau):
            if tau.dtype == object:
                values = np.array([t.value() for t in tau])
            else:
                values = tau
            S = np.where(values >= 0, pos, neg)
            return weight * np.sum((tau / S) ** 2)
        return cost

    def cop_margin(self, grf) -> float:
        """Distance (m) of the centre of pressure of the feet's wrenches ``grf`` (12,) inside
        the support polygon of the feet (unshrunk); negative outside."""
        F = np.zeros(3)
        M = np.zeros(3)  # about the W origin
        for i, contact in enumerate(self.contacts):
            f, tau = contact.wrench_W(grf[WRENCH_SIZE * i:WRENCH_SIZE * (i + 1)])
            F += f
            M += tau + np.cross(contact.p_WC, f)
        cop, _ = wrench_to_cop(F, M, float(self.contacts[0].p_WC[2]))
        return polygon_margin(self.polygon, cop[:2])

    def static_split(self, q, qd, qdd, box, box_dd) -> tuple[np.ndarray, np.ndarray]:
        """(grf, tau) at a knot state: the feet's wrenches in their cones closest (least
        squares) to supplying the ground wrench the state needs, and the joint torques with
        them (the warm start's; N, N m)."""
        nq, nl = self.nq, self.ngrf
        values = np.concatenate([q, qd, qdd, box, box_dd, np.zeros(nl), np.zeros(len(JOINT_NAMES))])
        rows, J = self.dynamics_jacobian(values)
        A, r0 = J[:6, 3 * nq + 7:3 * nq + 7 + nl], rows[:6]
        H = _block_diagonal([c.cone() for c in self.contacts])
        w0 = np.linalg.lstsq(A, -r0, rcond=None)[0]
        fit = minimize(lambda w: np.sum((A @ w + r0) ** 2), w0, jac=lambda w: 2.0 * A.T @ (A @ w + r0),
                       constraints=[{"type": "ineq", "fun": lambda w: -H @ w, "jac": lambda w: -H}], method="SLSQP")
        w = fit.x
        tau = (rows[6:] + J[6:, 3 * nq + 7:3 * nq + 7 + nl] @ w) * self.torque_scale_Nm
        return w, tau

    # --- knot functions (floats or AutoDiffXd, as Drake passes them) --------------------

    def _set_state(self, q, qd, qdd):
        plant, ctx = self.plant_ad, self.context_ad
        v, vd = velocities_and_accelerations(q, qd, qdd, self.q_floating, self.v_floating)
        plant.SetPositions(ctx, _ad(q))
        plant.SetVelocities(ctx, _ad(v))
        return _ad(vd)

    def _dynamics_rows(self, x):
        """The knot's dynamics rows for Drake: with AutoDiffXd input the Jacobian of
        :meth:`dynamics_jacobian`, chained through the input's gradient."""
        if x.dtype != object:
            return self.dynamics_reference(x)
        xv = ExtractValue(x).reshape(-1)
        values, J = self.dynamics_jacobian(xv)
        return InitializeAutoDiff(values, J @ ExtractGradient(x)).reshape(-1)

    def dynamics_jacobian(self, xv) -> tuple[np.ndarray, np.ndarray]:
        """(rows, d rows / d x) at x = (q, qd, qdd, box, box_dd, grf, tau) (floats).

        The rows are nonlinear in q and qd only: one AutoDiffXd pass seeded in those 58
        directions; they are linear in the accelerations, the contact forces, the box
        acceleration and the torques, whose columns are the mass matrix, the contact
        points' and grips' Jacobians (double plant), and -1 (2.5 times faster than seeding
        all 149 directions; :meth:`dynamics_reference` is that full AutoDiff evaluation,
        and the tests compare the two)."""
        self.evaluations += 1
        nq, nl = self.nq, self.ngrf
        n = len(xv)
        seed = np.zeros((n, 2 * nq))
        seed[:2 * nq] = np.eye(2 * nq)
        rows_ad = self.dynamics_reference(InitializeAutoDiff(xv, seed).reshape(-1))
        values = ExtractValue(rows_ad).reshape(-1)
        J = np.zeros((len(values), n))
        J[:, :2 * nq] = ExtractGradient(rows_ad)
        q, qd = xv[:nq], xv[nq:2 * nq]
        box, box_dd = xv[3 * nq:3 * nq + 4], xv[3 * nq + 4:3 * nq + 7]
        plant, ctx = self.worker_scene.plant, self.worker_scene.plant_context
        v, _ = velocities_and_accelerations(q, qd, np.zeros(nq), self.q_floating, self.v_floating)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        W = plant.world_frame()
        # d generalized / d qdd = M dvd/dqdd (identity but the pelvis angular rows: E(rpy)).
        dvd = np.eye(nq)
        rpy = slice(self.q_floating, self.q_floating + 3)
        dvd[self.v_floating:self.v_floating + 3, rpy] = _rpy_rate_matrix(q[rpy])
        G = np.zeros((nq, n))
        G[:, 2 * nq:3 * nq] = plant.CalcMassMatrix(ctx) @ dvd
        # Hands: d/d box_dd = m/2 sum_s (Jv_s^T + Jw_s^T [d]x); d/d p_box = 1/2 sum_s Jw_s^T [F]x.
        grips = [plant.GetFrameByName(f"grip_{s}") for s in SIDES]
        p_mid = np.mean([f.CalcPoseInWorld(ctx).translation() for f in grips], axis=0)
        d = box[:3] - p_mid
        F = self.mass_kg * (self.g_W - box_dd)
        for f in grips:
            Jv = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, f, np.zeros(3), W, W)
            Jw = plant.CalcJacobianAngularVelocity(ctx, JacobianWrtVariable.kV, f.body().body_frame(), W, W)
            G[:, 3 * nq + 4:3 * nq + 7] += 0.5 * self.mass_kg * (Jv.T + Jw.T @ _skew(d))
            G[:, 3 * nq:3 * nq + 3] += 0.5 * Jw.T @ _skew(F)
        # Ground wrenches (in C about the sole centre c): d/d w = -(Jv(c)^T R_WC, Jw^T R_WC).
        start = 3 * nq + 7
        for contact in self.contacts:
            frame = plant.GetBodyByName(contact.body).body_frame()
            p_BC = frame.CalcPoseInWorld(ctx).inverse() @ contact.p_WC
            Jv = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame, p_BC, W, W)
            Jw = plant.CalcJacobianAngularVelocity(ctx, JacobianWrtVariable.kV, frame, W, W)
            G[:, start:start + 3] = -Jv.T @ contact.R_WC
            G[:, start + 3:start + 6] = -Jw.T @ contact.R_WC
            start += WRENCH_SIZE
        P = np.concatenate([np.arange(self.v_floating, self.v_floating + 6), self.joint_v])
        scale = np.concatenate([np.full(6, self.body_weight_N), self.torque_scale_Nm])
        J[:, 2 * nq:] += G[P, 2 * nq:] / scale[:, None]
        J[6:, 3 * nq + 7 + nl:] -= np.diag(1.0 / self.torque_scale_Nm)
        return values, J

    def dynamics_reference(self, x):
        """The dynamics rows computed through the AutoDiffXd plant alone (floats or
        AutoDiffXd with any seed)."""
        nq, nl = self.nq, self.ngrf
        q, qd, qdd = x[:nq], x[nq:2 * nq], x[2 * nq:3 * nq]
        box, box_dd = x[3 * nq:3 * nq + 4], x[3 * nq + 4:3 * nq + 7]
        grf = x[3 * nq + 7:3 * nq + 7 + nl]
        tau = x[3 * nq + 7 + nl:]
        plant, ctx, forces = self.plant_ad, self.context_ad, self.forces_ad
        vd = self._set_state(q, qd, qdd)
        forces.SetZero()
        plant.CalcForceElementsContribution(ctx, forces)
        p_grip = {s: f.CalcPoseInWorld(ctx).translation() for s, f in self.grip_frames.items()}
        p_mid = 0.5 * (p_grip["r"] + p_grip["l"])
        F_hands = self.mass_kg * (self.g_W - _ad(box_dd))
        couple = 0.5 * np.cross(_ad(box[:3]) - p_mid, F_hands)
        for s, frame in self.grip_frames.items():
            b = frame.body()
            F = 0.5 * F_hands
            M = couple + np.cross(p_grip[s] - b.EvalPoseInWorld(ctx).translation(), F)
            b.AddInForceInWorld(ctx, SpatialForce_[AutoDiffXd](M, F), forces)
        for i, (contact, b) in enumerate(zip(self.contacts, self.foot_bodies)):
            F, M_C = contact.wrench_W(_ad(grf[WRENCH_SIZE * i:WRENCH_SIZE * (i + 1)]))
            M = M_C + np.cross(contact.p_WC - b.EvalPoseInWorld(ctx).translation(), F)
            b.AddInForceInWorld(ctx, SpatialForce_[AutoDiffXd](M, F), forces)
        generalized = plant.CalcInverseDynamics(ctx, vd, forces)
        vf = self.v_floating
        residual = generalized[vf:vf + 6] / self.body_weight_N
        joints = (generalized[self.joint_v] - _ad(tau)) / self.torque_scale_Nm
        out = np.concatenate([residual, joints])
        return out if x.dtype == object else np.array([o.value() for o in out])

    def _grip_rows(self, x):
        nq = self.nq
        q, box = x[:nq], x[nq:nq + 4]
        plant, ctx = self.plant_ad, self.context_ad
        plant.SetPositions(ctx, _ad(q))
        R = RotationMatrix_[AutoDiffXd].MakeZRotation(_ad(box[3:4])[0])
        rows = []
        for s, frame in self.grip_frames.items():
            p_handle = _ad(box[:3]) + R.matrix() @ self.handles[s]
            rows.append(frame.CalcPoseInWorld(ctx).translation() - p_handle)
        out = np.concatenate(rows)
        return out if x.dtype == object else np.array([o.value() for o in out])


def _block_diagonal(blocks) -> np.ndarray:
    return block_diag(*blocks)


def _skew(a) -> np.ndarray:
    """[a]x: _skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rpy_rate_matrix(rpy) -> np.ndarray:
    """E with w_WP = E(rpy) d(rpy)/dt (W; R = Rz Ry Rx), hence d alpha / d rpy_ddot = E."""
    _, p, y = rpy
    cy, sy, cp, sp = np.cos(y), np.sin(y), np.cos(p), np.sin(p)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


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
