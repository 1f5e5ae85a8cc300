"""The whole-lift optimal control problem of a symmetric lift, as one Drake ``MathematicalProgram``.

Decision variables: the free B-spline values Z (free x 6) of the reduced coordinates
(:mod:`mmh_drake.trajopt.parametrization`) and, with ``free_stance``, the stance offset
(one scalar, m: both feet shifted along W's x from the task's stance, constant over the
lift; :data:`STANCE_RANGE_M`). The box pose is an outcome: its
centre is the grip midpoint plus the handle offset (yaw 0), so its path follows from the
posture, and its start and end poses are constraints at the first and last knot (at rest
there, as the spline is).

Per knot k (times ``t_k`` uniform on [0, T]) one constraint and one cost, each bound only
to the decision variables whose basis functions are non-zero at t_k (4 of the 6-12 values
per coordinate: the sparsity SNOPT and IPOPT see):

* constraint ``knot_<k>``, rows in this order: the joint torques of
  :data:`~mmh_drake.trajopt.dynamics.TORQUE_JOINTS` within [-negative, positive]
  strength (:mod:`mmh_drake.body.strength`), divided by the joint's larger strength;
  the ground rows (CoP ``cop_margin_m`` inside the heel and toe edges, friction mu = 0.6;
  >= 0); at the first and last knot the grip's x and z at the box's start and end handle
  (its y, the grip width, and the feet hold at every instant by construction); the box's
  signed distance from the pelvis, trunk, thigh and shank (>= task clearance +
  ``clearance_margin_m``) and from the platform (>= 0; not at the last knot, where the box
  is set down on it); the pelvis, trunk, arm, thigh and shank from the platform (>= task
  clearance); with a free stance the right foot from the box and the platform (>= 0). At a
  first knot fixed by a given posture, which the program cannot move, each clearance bound
  less the per-frame IK's tolerance instead (:func:`~mmh_drake.trajopt.clearance.clearance_lower_bounds`).
* cost ``torque_<k>``: ``w_k sum_j n_j (tau_j / S_j(tau_j))^2`` with trapezoid weights
  w_k (summing to 1: the time mean), n_j = 2 for the paired joints (both sides), S_j the
  strength in the torque's direction. Weight 1 by definition: the other term is relative.

Cost weights, and how chosen (no weight was fitted to a measured lift): the torque term
has weight 1; ``ACCELERATION_WEIGHT`` (see there) by order of magnitude. No posture or
comfort term yet; the prototype's torque-only cost reached joint limits, here the
strength limits at the knots (lumbar extension binds first) and the platform clearance
keep the default task's optimum a semi-squat.

Joint ranges: bounds on the spline values (the convex-hull property holds them between
knots). A quadratic cost ``ACCELERATION_WEIGHT * mean_t |rddot|^2`` smooths the motion.

One more cost, ``knot_prefetch``, is zero with a zero gradient: bound to all the spline
values and added first, it is where the knots of a new point are handed to worker
processes (:mod:`mmh_drake.trajopt.knot_workers`), if any.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import MathematicalProgram

from ..body.joints import joint_limits_rad
from ..errors import InputError
from ..ik.constraints import foot_targets
from ..scene.builder import SceneDescription, build_scene
from ..scene.support import polygon_halfplanes, support_polygon
from ..tasks.schema import ShoulderLawForm, Task, Technique
from .clearance import BoxClearance, clearance_lower_bounds
from .dynamics import GROUND_ROWS, TORQUE_JOINTS, SagittalKnotDynamics
from .parametrization import (COORDINATE_NAMES, LEG_CHAIN, SAGITTAL_COORDINATES, FootAnchoredPelvis,
                              GripWidthAbduction, RestSplineBasis, SagittalCoordinates)
from ..body.strength import joint_strengths

#: Weight (s^4) of the mean squared reduced joint acceleration (rad/s^2) against the mean
#: squared strength-normalised torque (dimensionless). Chosen by order of magnitude, not fitted
#: to any measured lift: small against the torque term (at the default task's optimum it is
#: 0.13 of a cost of 1.33, 10 %), enough to keep the splines from wiggling between knots.
ACCELERATION_WEIGHT = 1e-3


#: The grip width is held by shoulder abduction up to this much (rad; model choice): the
#: elbow is bounded so that it suffices (a stoop search had folded the elbow until no
#: abduction reached the handle and the knot evaluation got NaN).
MAX_GRIP_ABDUCTION_RAD = math.radians(45.0)
#: Pickup-posture region of each technique (deg; reduced coordinates at t = 0). Model choice
#: after the usual definitions in lifting studies (squat: knees well flexed, trunk fairly
#: upright; stoop: knees nearly straight, the reach taken by hips and trunk): squat knee
#: flexion >= 90 and lumbar flexion <= 30, stoop knee flexion <= 30. Free: no bounds.
TECHNIQUE_PICKUP_BOUNDS_DEG: dict[Technique, dict[str, tuple[float, float]]] = {
    Technique.FREE: {},
    Technique.SQUAT: {"knee_flexion": (90.0, 135.0), "lumbar_flexion": (-25.0, 30.0)},
    Technique.STOOP: {"knee_flexion": (0.0, 30.0)},
}


#: Range of the free stance offset (m) around the task's stance (model choice: about a
#: step's length either way). Forward, the toes' distance from the box on the floor (>= 0)
#: binds first on the original tasks (39 mm on ``default``).
STANCE_RANGE_M = 0.3


@dataclass(frozen=True)
class TrajoptOptions:
    """``knots`` where dynamics, strength, balance, feet, grips and clearance are imposed;
    ``control_points`` per coordinate; ``cop_margin_m`` how far inside the feet the CoP
    must stay at the knots (the acceptance measure is 0.01 m at every frame, so the knots
    keep more); ``technique`` bounds the pickup posture (:data:`TECHNIQUE_PICKUP_BOUNDS_DEG`);
    ``clearance_margin_m`` added to the task clearance of the box-body pairs at
    the knots (between 20 knots the box came 1.8 mm closer to the thigh than at them);
    ``strength_fraction`` the share of strength the knots may use (between
    knots the torque rises above the knots' value: 1.017 x strength at 20 knots on the
    default task when the knots held 1.0); ``acceleration_weight`` see
    :data:`ACCELERATION_WEIGHT`; ``free_stance`` lets the optimizer choose where the feet
    stand (forward offset within +-``stance_range_m`` of the task's stance; off by
    default: the task's stance is an input of the original conditions, whose box
    positions, like NIOSH's horizontal distance, are measured from the feet);
    ``whole_body_knots`` the knots of the whole-body problem (any lift that is not
    symmetric, :mod:`mmh_drake.trajopt.whole_body`), whose dynamics are imposed at the
    knots and the midpoints between them; ``end_pelvis_pitch_max_rad`` bounds the pelvis
    pitch of the end posture of a symmetric lift (|pitch| <= it, rad, W's y; None: free),
    which the lift of a walking task sets (:data:`~mmh_drake.trajopt.walking.HOLD_PELVIS_PITCH_MAX_RAD`)."""

    knots: int = 25
    control_points: int = 10
    cop_margin_m: float = 0.02
    clearance_margin_m: float = 0.003
    strength_fraction: float = 0.97
    acceleration_weight: float = ACCELERATION_WEIGHT
    technique: Technique = Technique.FREE
    free_stance: bool = False
    stance_range_m: float = STANCE_RANGE_M
    whole_body_knots: int = 12
    end_pelvis_pitch_max_rad: float | None = None

    @property
    def whole_body_control_points(self) -> int:
        """Control points per coordinate of the whole-body spline: two more than knots, so
        that its breakpoints are the knots (a clamped cubic on m control points has m - 3
        pieces). A cubic's acceleration is linear between breakpoints and peaks at them;
        with the breakpoints at the knots the dynamics are imposed where the acceleration
        peaks and midway between (the program's points), not beside the peaks."""
        return self.whole_body_knots + 2


@dataclass(frozen=True)
class RowBlock:
    """Names and bounds of one knot constraint's rows (for reports)."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray


class SagittalLiftProblem:
    """The program of one symmetric lift task. ``prog``, its variables ``Z`` (free, 6) and
    ``stance`` (1,) (the stance offset, m; None at the task's stance),
    the ``basis``, ``coordinates``, knot times ``t_knots``, per-knot ``rows`` (RowBlock)
    and ``evaluate_knot(k, z)`` (rows, cost) for reports."""

    def __init__(self, task: Task, options: TrajoptOptions = TrajoptOptions(), body=None, initial_columns=None):
        check_symmetric_lift(task)
        self.task, self.options = task, options
        self.initial_columns = None if initial_columns is None else np.asarray(initial_columns, float)
        description = SceneDescription.of_task(task, body)
        self.scene = build_scene(description)
        self.worker_scene = build_scene(description.worker_only())
        self.basis = RestSplineBasis(task.duration_s, options.control_points)
        self.t_knots = np.linspace(0.0, task.duration_s, options.knots)
        nr, nf = len(COORDINATE_NAMES), self.basis.free
        ws = self.worker_scene
        plant, ctx = ws.plant, ws.plant_context
        plant.SetPositions(ctx, ws.q_standing)
        handles = np.array([task.load.p_BoxHandleR, task.load.p_BoxHandleL], float)
        law = task.listing_law
        linear = law.enabled and law.form is ShoulderLawForm.LINEAR
        arms = GripWidthAbduction.of_plant(plant, ctx, float(handles[0, 1]), law.intercept_rad if linear else 0.0)
        self.coordinates = co = SagittalCoordinates.of_shoulder_law(law, FootAnchoredPelvis.of_plant(plant, ctx), arms)
        polygon = support_polygon(plant, ctx)
        feet = foot_targets(plant, ctx, ("r",))["r"]
        x_heel, x_toe = _edges_at_y0(polygon)
        floor_z = float(feet["heel"][2])
        self.p_MidBox = -handles.mean(axis=0)  # box centre from the grip midpoint (box frame = W axes)
        self.dynamics = SagittalKnotDynamics(ws, co, task.load.mass_kg, self.p_MidBox, x_heel, x_toe, floor_z,
                                             options.cop_margin_m,
                                             [feet["heel"][0], feet["heel"][2], feet["toe"][2]])
        self.clearance = BoxClearance(self.scene, self.p_MidBox, feet=options.free_stance)
        self.strengths = joint_strengths(task.subject, TORQUE_JOINTS)
        # Torque rows are divided by the larger strength of each joint, so all rows are O(1).
        self.torque_scale_Nm = np.array([max(s.positive_Nm, s.negative_Nm) for s in self.strengths])
        self.side_factor = np.array([1.0 if j.startswith("lumbar") else 2.0 for j in TORQUE_JOINTS])
        self.grip_y_m = float(handles[0, 1])
        self.grip_start = np.asarray(task.start_box_position_m) + handles[0]
        self.grip_end = np.asarray(task.end_box_position_m) + handles[0]
        self.polygon, self.x_heel_m, self.x_toe_m = polygon, x_heel, x_toe
        # Knots whose grip x, z are equalities at the box's handle: first and last, but not the
        # first when a given initial posture fixes it (the box starts where those hands are).
        last = options.knots - 1
        self.grip_knots = (last,) if self.initial_columns is not None else (0, last)

        self.prog = prog = MathematicalProgram()
        self.Z = prog.NewContinuousVariables(nf, nr, "z")
        z = self.Z.reshape(-1)  # index f * nr + j
        self.rows, self.bindings, self._maps, self._cache = [], {}, [], {}
        self.stance = None
        if options.free_stance:
            self.stance = prog.NewContinuousVariables(1, "stance_offset_m")
            r = options.stance_range_m
            self.bindings["stance"] = prog.AddBoundingBoxConstraint(-r, r, self.stance)
            prog.SetInitialGuess(self.stance, [0.0])
        extra = 0 if self.stance is None else 1
        w = np.full(options.knots, 1.0 / (options.knots - 1))
        w[[0, -1]] *= 0.5
        self.knot_weights = w
        self.evaluations = 0  # knot evaluations that were not cache hits
        #: Where the knots of a new point are computed beside this process
        #: (:class:`~mmh_drake.trajopt.knot_workers.KnotWorkers`), or None (all here).
        self.workers = None
        # Drake evaluates a program's costs in the order they were added, before its
        # constraints, at each point the solver asks for. This first cost sees all the
        # spline values, so it hands the point's knots to the workers before the knots' own
        # costs and rows ask for them. Its value and gradient are 0, so the program is the
        # same with it: 0 + x is x.
        self.bindings["knot_prefetch"] = prog.AddCost(self._prefetch, self._local_variables(np.arange(nf * nr)),
                                                      description="knot_prefetch")
        for k, t in enumerate(self.t_knots):
            B = [b[0] for b in self.basis.matrices(t)]
            M = np.vstack([np.kron(b, np.eye(nr)) for b in B])  # x_k = M z, (18, nf * nr)
            cols = np.flatnonzero(np.any(M != 0, axis=0))
            M = M[:, cols]
            if extra:  # the stance offset is the state's last value and the binding's last variable
                M = np.block([[M, np.zeros((len(M), 1))], [np.zeros((1, M.shape[1])), np.ones((1, 1))]])
            self._maps.append((M, cols))
            block = self._row_block(k)
            self.rows.append(block)
            self.bindings[f"knot_{k}"] = prog.AddConstraint(self._constraint_function(k), block.lower, block.upper,
                                                            self._local_variables(cols), description=f"knot_{k}")
            self.bindings[f"torque_{k}"] = prog.AddCost(self._cost_function(k), self._local_variables(cols),
                                                        description=f"torque_{k}")
        # Acceleration regulariser: sum_j z_j^T G z_j = z^T kron(G, I) z.
        G = np.kron(self.basis.acceleration_gram(), np.eye(nr))
        self.bindings["acceleration"] = prog.AddQuadraticCost(2.0 * options.acceleration_weight * G, np.zeros(len(z)),
                                                              z, is_convex=True)
        lo, hi = coordinate_bounds()
        elbow = COORDINATE_NAMES.index("elbow_flexion")
        hi[elbow] = min(hi[elbow], co.arms.max_elbow_rad(MAX_GRIP_ABDUCTION_RAD))
        self.bindings["joint_limits"] = prog.AddBoundingBoxConstraint(np.tile(lo, nf), np.tile(hi, nf), z)
        # The pickup posture is the first spline value (q(0) = Z[0]; at rest there).
        if self.initial_columns is not None:
            r0 = np.clip(co.reduce(self.initial_columns), lo, hi)  # a fitted posture may sit on a range limit
            self.initial_reduced = r0
            self.bindings["initial_posture"] = prog.AddBoundingBoxConstraint(r0, r0, self.Z[0])
        if options.end_pelvis_pitch_max_rad is not None:
            # The pelvis pitch is linear in the leg angles (FootAnchoredPelvis.angles); the end
            # posture is the last spline value (q(T) = Z[-1], at rest there).
            legs = [COORDINATE_NAMES.index(n) for n in LEG_CHAIN[::-1]]  # hip, knee, ankle
            a = -np.asarray(co.pelvis.signs, float)
            m = float(options.end_pelvis_pitch_max_rad)
            self.bindings["end_pelvis_pitch"] = prog.AddLinearConstraint(a[None, :], [-m], [m], self.Z[-1, legs])
        for name, (a, b) in TECHNIQUE_PICKUP_BOUNDS_DEG[options.technique].items():
            j = COORDINATE_NAMES.index(name)
            self.bindings[f"technique:{name}"] = prog.AddBoundingBoxConstraint(np.radians(a), np.radians(b),
                                                                               self.Z[0, j])

    # --- rows --------------------------------------------------------------------------

    def _row_block(self, k: int) -> RowBlock:
        last = k == len(self.t_knots) - 1
        end = k in self.grip_knots
        names = [f"torque:{j}" for j in TORQUE_JOINTS] + [f"ground:{g}" for g in GROUND_ROWS] + (
            ["grip_r:x", "grip_r:z"] if end else [])
        f = self.options.strength_fraction
        lower = [-f * s.negative_Nm / r for s, r in zip(self.strengths, self.torque_scale_Nm)] + [0.0] * 4
        upper = [f * s.positive_Nm / r for s, r in zip(self.strengths, self.torque_scale_Nm)] + [np.inf] * 4
        if end:
            target = self.grip_start if k == 0 and not last else self.grip_end
            lower += [target[0], target[2]]
            upper += [target[0], target[2]]
        names += [f"clearance:{name}" for name in self.clearance.pair_names]
        clear = clearance_lower_bounds(self.clearance.kind, self.task.clearance_m, self.options.clearance_margin_m,
                                       last=last, given=k == 0 and self.initial_columns is not None)
        lower = np.concatenate([lower, clear])
        upper = np.concatenate([upper, np.full(len(clear), np.inf)])
        return RowBlock(tuple(names), lower, upper)

    def state(self, k: int, z_local) -> np.ndarray:
        """Reduced state x = (r, rdot, rddot) (18,), with the stance offset last (19,) when
        free, at knot k from its local variables."""
        return self._maps[k][0] @ np.asarray(z_local, float)

    def evaluate_knot(self, k: int, z_local) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """(rows, d rows / d z_local, cost, d cost / d z_local) at knot k (cached)."""
        z_local = np.asarray(z_local, float)
        key = (k, z_local.tobytes())
        if key not in self._cache:
            self._remember({key: self.compute_knot(k, z_local)})
        return self._cache[key]

    def _remember(self, computed: dict) -> None:
        """Cache knots computed here or by the workers ({(k, z_local bytes): values})."""
        self.evaluations += len(computed)
        if len(self._cache) > 4 * len(self.t_knots):
            self._cache.clear()
        self._cache.update(computed)

    def _prefetch(self, x):
        """A zero cost of all spline values (and the stance) that has the workers compute
        the knots of a new point (see where it is added)."""
        if self.workers is not None and self.workers.ready:
            values = ExtractValue(x).reshape(-1) if x.dtype == object else np.asarray(x, float)
            z, stance = (values, 0.0) if self.stance is None else (values[:-1], float(values[-1]))
            wanted = {}
            for k in range(len(self.t_knots)):
                z_local = self.local(k, z, stance)
                key = (k, z_local.tobytes())
                if key not in self._cache:
                    wanted[key] = (k, z_local)
            if wanted:
                self._remember(self.workers.evaluate(self, wanted))
        return AutoDiffXd(0.0, np.zeros(ExtractGradient(x).shape[1])) if x.dtype == object else 0.0

    def compute_knot(self, k: int, z_local) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """:meth:`evaluate_knot` without the cache: a function of its arguments alone."""
        z_local = np.asarray(z_local, float)
        M = self._maps[k][0]
        x = M @ z_local
        kv = self.dynamics.evaluate(x)
        d, Jd_q = self.clearance.evaluate(kv.q)
        end = k in self.grip_knots
        nt, ng = len(kv.tau_Nm), len(kv.ground)
        keep = np.arange(nt + ng + (3 if end else 0))
        if end:
            keep = np.delete(keep, nt + ng)  # grip x and z at the box's handle; y holds by construction
        scale = np.ones(len(keep))
        scale[:nt] = 1.0 / self.torque_scale_Nm
        rows = np.concatenate([scale * kv.values[keep], d])
        J = np.vstack([scale[:, None] * kv.J[keep], Jd_q @ kv.dq_dx]) @ M
        tau = kv.tau_Nm
        S = np.array([s.limit_for(t) for s, t in zip(self.strengths, tau)])
        wk = self.knot_weights[k]
        cost = float(wk * np.sum(self.side_factor * (tau / S) ** 2))
        grad = (wk * 2.0 * self.side_factor * tau / S ** 2) @ kv.J[:len(tau)] @ M
        return rows, J, cost, grad

    def _constraint_function(self, k: int):
        def rows(z_local):
            if z_local.dtype == object:  # AutoDiffXd from the solver: chain our Jacobian
                y, J, _, _ = self.evaluate_knot(k, ExtractValue(z_local).reshape(-1))
                return InitializeAutoDiff(y, J @ ExtractGradient(z_local)).reshape(-1)
            return self.evaluate_knot(k, z_local)[0]
        return rows

    def _cost_function(self, k: int):
        def cost(z_local):
            if z_local.dtype == object:
                _, _, c, g = self.evaluate_knot(k, ExtractValue(z_local).reshape(-1))
                return AutoDiffXd(c, g @ ExtractGradient(z_local))
            return self.evaluate_knot(k, z_local)[2]
        return cost

    def local(self, k: int, z, stance_m: float = 0.0) -> np.ndarray:
        """Knot k's local variables out of the spline values z (nf * 6,) and, with a free
        stance, the stance offset ``stance_m`` (m)."""
        out = np.asarray(z, float).reshape(-1)[self._maps[k][1]]
        return out if self.stance is None else np.append(out, stance_m)

    def _local_variables(self, cols):
        z = self.Z.reshape(-1)[cols]
        return z if self.stance is None else np.concatenate([z, self.stance])


def is_symmetric_lift(task: Task) -> bool:
    """A lift whose box starts and ends on the midline without a twist: a sagittal motion."""
    return (task.kind == "lift" and task.twist_deg == 0.0 and task.start_box_position_m[1] == 0.0
            and task.end_box_position_m[1] == 0.0)


def check_symmetric_lift(task: Task) -> None:
    """Refuse (InputError) a task that is not a symmetric sagittal lift: what this problem models."""
    if not is_symmetric_lift(task):
        raise InputError("task", f"{task.name} is not a symmetric lift",
                         "the sagittal problem takes symmetric lifts (the whole-body problem the others)")


def coordinate_bounds() -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (7,) of the reduced coordinates: the joint ranges of motion
    (:mod:`mmh_drake.body.joints`)."""
    lo, hi = zip(*(joint_limits_rad(columns[0]) for _, columns in SAGITTAL_COORDINATES))
    return np.array(lo), np.array(hi)


def _edges_at_y0(polygon: np.ndarray) -> tuple[float, float]:
    """Rear and front x (m) of a CCW support polygon along the line y = 0."""
    n, c = polygon_halfplanes(polygon)
    fwd = [ci / ni[0] for ni, ci in zip(n, c) if ni[0] > 1e-9]
    back = [ci / ni[0] for ni, ci in zip(n, c) if ni[0] < -1e-9]
    return float(max(back)), float(min(fwd))
