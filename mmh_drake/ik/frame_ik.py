"""Per-frame whole-body inverse kinematics of a task: one Drake program, solved by SQP.

Scene (:mod:`mmh_drake.scene.builder`): the worker, the box welded to a world frame whose
pose is a context parameter (moved per frame: no decision variable, yet in the CoM and in
SceneGraph) and the platform as anchored geometry. The program of :class:`FrameIK` is built
once per task from the constraint builders of :mod:`mmh_drake.ik.constraints`; per frame
only the box pose and the nominal posture change, and SNOPT is warm started.

Decision variables: the worker's q (29) and the CoM of body + load ``com`` (m, W). Objective::

    sum_hands |p_WGrip - p_WHandle|^2            the original's end-point residual (x - phi)^T (x - phi)
    + sum_j w_j (q_j - q_nom,j(t))^2              posture regularization (:mod:`mmh_drake.ik.postures`)
    + COM_WEIGHT |com_xy - polygon centre|^2      soft balance preference

The residual vanishes at a solution (the grips are also equalities) and steers SQP from
infeasible guesses. The CoM term keeps the balance constraint from switching on abruptly.

Named constraints (``FrameReport`` uses the names): ``grip_r``/``grip_l``; ``foot_r``/
``foot_l`` for the feet in contact (flat and fixed where they stand); ``joint_limits`` and
``pelvis_orientation`` (within +-90 deg of upright); ``listing_r``/``listing_l`` or
``donders_r``/``donders_l`` (:mod:`mmh_drake.ik.shoulder_law`); ``clearance``: signed
distance >= the task clearance between the box and the shanks, thighs, pelvis and trunk,
and between every body geometry and the platform (the box-platform distance is fixed by
the planned path, so it is reported as ``box_platform_m``, not constrained); ``com``/
``balance``: the CoM of body + load, horizontally inside the support polygon of the feet
in contact shrunk by the balance margin.

Walking (step and carry tasks, :mod:`mmh_drake.simulation.walking`) moves things per frame:
:meth:`FrameIK.set_feet` puts the feet where the walk plan has them (stance foot flat or
rolling about its fixed heel or toe; the swing foot's ankle on its path, heel and toe clear
of the floor), :meth:`FrameIK.set_pelvis_position`
holds the pelvis on the gait plan's path (``pelvis_path``), and :meth:`FrameIK.set_support`
applies the static balance constraint only while both feet stand still (lift, set-down):
while walking the pelvis path carries the balance (see :mod:`mmh_drake.planning.walk_path`)
and the CoM margin over the feet in contact is reported, not constrained.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from pydrake.solvers import MathematicalProgram

from ..body.joints import PELVIS_ANGLES, PELVIS_POSITION_NAMES, SIDES
from ..errors import InputError
from ..scene.builder import Scene, SceneDescription, build_scene
from ..scene.support import polygon_halfplanes, polygon_margin, support_polygon
from .constraints import (add_angle_bounds, add_balance_constraint, add_clearance_constraint, add_com_constraint,
                          add_foot_constraints, add_grip_constraints, add_grip_costs, add_joint_limits,
                          add_point_constraints, add_position_bounds, foot_targets, named, release_point,
                          set_foot_targets, set_swing_foot)
from .postures import KEY_POSTURES, PICKUP_POSTURE, UPRIGHT_POSTURE, posture_weights, symmetric_posture
from .report import FrameOutcome, FrameReport
from .shoulder_law import add_listing_constraints, listing_residuals
from .solvers import SNOPT_CANNOT_IMPROVE, SolverStatus, make_solver

#: Weight of the hand residual (per m^2): the original's (x - phi)^T (x - phi).
HAND_WEIGHT = 1.0
#: Weight (per m^2) of the horizontal CoM's squared distance from the support polygon's
#: centre: a soft preference that keeps the balance constraint from switching on abruptly
#: (a kink in the motion) when the load moves forward. 30-100 steady the CoM further but
#: lean the trunk (L5/S1 compression up) and make the balance constraint do no work.
COM_WEIGHT = 10.0
#: Acceptance tolerances of a solved frame (m, rad) and the band that counts as active.
HAND_TOL_M = CLEARANCE_TOL_M = ACTIVE_TOL = 1e-3
LIMIT_TOL_RAD, LISTING_TOL_RAD, COM_TOL_M = 1e-6, 1e-5, 1e-6
#: How far (m) the CoM may be from the path it is held on (:meth:`FrameIK.set_com_position`).
COM_PATH_TOL_M = 1e-4
PELVIS_TILT_LIMIT_RAD = math.pi / 2
#: Width (m) of the band above the clearance in which the minimum-distance constraint
#: smoothly penalizes a pair. 1 cm made SNOPT wander when the thighs reached the box;
#: 10 cm is smooth and costs at most a few tenths of a mm of extra clearance when several
#: pairs are close at once (the sum of penalties is bounded).
INFLUENCE_OFFSET_M = 0.1
PELVIS_TRANSLATION = PELVIS_POSITION_NAMES[3:]
#: Least toe (and heel) clearance of a swing foot (m) where the walk plan lifts it that high:
#: about the minimum toe clearance of normal walking, 1-2 cm (Winter 1992).
SWING_CLEARANCE_M = 0.015


class FrameIK:
    """The per-frame program of one task (subject, load, workstation, limits, solver).

    ``solve(index, p_WBox, yaw_rad, q_guess, blend)`` returns (q, FrameReport); q is the
    worker's q in plant order (``names``). ``feet_in_contact`` are the feet held flat and
    fixed where they stand in the standing posture, and whose support polygon carries the
    balance constraint. Kept as one class of about 200 lines: the program, its named
    bindings and the independent check of a solution share the scene and the tolerances."""

    def __init__(self, task, scene: Scene | None = None, feet_in_contact: tuple[str, ...] = SIDES):
        self.task = task
        self.scene = sc = scene if scene is not None else build_scene(SceneDescription.of_task(task))
        plant, ctx = sc.plant, sc.plant_context
        self.prog = prog = MathematicalProgram()
        self.q = q = prog.NewContinuousVariables(plant.num_positions(), "q")
        self.names = list(sc.columns.position_names)
        self.bindings: dict[str, object] = {}
        self.bindings.update(add_joint_limits(prog, q, plant))
        plant.SetPositions(ctx, sc.q_standing)
        self.bindings.update(add_foot_constraints(prog, q, plant, ctx, foot_targets(plant, ctx, feet_in_contact)))
        self.corners = support_polygon(plant, ctx, feet_in_contact)
        self.handles = {"r": np.asarray(task.load.p_BoxHandleR, float), "l": np.asarray(task.load.p_BoxHandleL, float)}
        box_frame = sc.box.body_frame()
        self.bindings.update(add_grip_constraints(prog, q, plant, ctx, box_frame, self.handles))
        add_grip_costs(prog, q, plant, ctx, box_frame, self.handles, HAND_WEIGHT)
        self.bindings.update(add_angle_bounds(prog, [q[sc.index[n]] for n in PELVIS_ANGLES], PELVIS_TILT_LIMIT_RAD,
                                              "pelvis_orientation"))
        self.bindings.update(add_listing_constraints(prog, q, sc.index, task.listing_law))
        self.bindings.update(add_clearance_constraint(prog, q, plant, ctx, task.clearance_m, INFLUENCE_OFFSET_M))
        self.com = prog.NewContinuousVariables(3, "com")
        self.bindings.update(add_com_constraint(prog, q, self.com, plant, ctx))
        self.bindings.update(add_balance_constraint(prog, self.com[:2], self.corners, task.balance_margin_m))
        self.balance_enforced = True
        self.bindings.update(add_position_bounds(prog, [q[sc.index[n]] for n in PELVIS_TRANSLATION], "pelvis_path"))
        # Unbounded until a dynamically balanced walk holds the CoM on its planned path.
        self.bindings.update(add_position_bounds(prog, self.com[:2], "com_path"))
        self.com_target_xy = None
        # Unbounded until a walk swings a foot (set_feet): the swing foot is held by its ankle.
        ankles = {f"foot_{s}.ankle": f"ankle_{s}" for s in feet_in_contact}
        self.bindings.update(add_point_constraints(prog, q, plant, ctx, ankles))
        self.weights = np.diag(posture_weights(self.names))
        self.posture_cost = named("posture", prog.AddQuadraticErrorCost(self.weights, sc.q_standing, q))
        self.com_cost = named("com_centring", prog.AddQuadraticErrorCost(COM_WEIGHT * np.eye(2),
                                                                         self.corners.mean(axis=0), self.com[:2]))
        self.solver, self.options = make_solver(task.solver)
        if task.solver.name == "snopt":
            # Scale the variables so the cost Hessian is the identity, SNOPT's initial
            # quasi-Newton Hessian: fewer evaluations per frame, and more accurate.
            scale = [(v, w) for v, w in zip(q, np.diag(self.weights)) if w > 0] + [(v, COM_WEIGHT) for v in self.com]
            for v, w in scale:
                prog.SetVariableScaling(v, 1.0 / math.sqrt(2.0 * w))
        self.q_upright = self.key_posture(UPRIGHT_POSTURE)
        self.q_pickup = self.key_posture(PICKUP_POSTURE)
        self.set_nominal(0.0)
        self.lower = plant.GetPositionLowerLimits()
        self.upper = plant.GetPositionUpperLimits()

    def key_posture(self, name: str) -> np.ndarray:
        """q of one of :data:`~mmh_drake.ik.postures.KEY_POSTURES` (right foot where it stands)."""
        sc = self.scene
        return symmetric_posture(sc.plant, sc.plant_context, sc.index, sc.q_standing, KEY_POSTURES[name])

    def set_feet(self, targets, swing: dict | None = None) -> None:
        """Hold the feet in contact at ``targets`` ({side: {point: p_W}} for the points of
        :data:`~mmh_drake.ik.constraints.FOOT_POINT_MASKS`, m) from the next solve on, and
        put a swinging foot's ankle at ``swing[side]`` (m, W) with its heel and toe at least
        :data:`SWING_CLEARANCE_M` above the floor, or as high as ``targets[side]``'s lowest
        of heel and toe where the plan has them lower (near toe off and heel strike;
        :func:`~mmh_drake.ik.constraints.set_swing_foot`)."""
        swing = swing or {}
        set_foot_targets(self.bindings, {s: p for s, p in targets.items() if s not in swing})
        for s in targets:
            if s not in swing:
                release_point(self.bindings, f"foot_{s}.ankle")
        for s, p_ankle in swing.items():
            set_swing_foot(self.bindings, s, p_ankle, float(targets[s]["heel"][1]),
                           self.task.workstation.floor_height_m,
                           min(float(targets[s]["heel"][2]), float(targets[s]["toe"][2]), SWING_CLEARANCE_M))

    def set_pelvis_position(self, p_WPelvis=None, lower_by_m: float = 0.0) -> None:
        """Hold the pelvis origin at ``p_WPelvis`` (m, W; NaN leaves a coordinate free), or
        free it (None); ``lower_by_m`` lets its height go that much (m) below the given one."""
        p = np.full(3, np.nan) if p_WPelvis is None else np.asarray(p_WPelvis, float).reshape(3)
        if np.any(np.isinf(p)) or not np.isfinite(lower_by_m) or lower_by_m < 0.0:
            raise InputError("p_WPelvis", f"{p} (lower_by_m {lower_by_m})",
                             "finite coordinates or NaN (free), lower_by_m >= 0")
        lo, hi = np.where(np.isnan(p), -np.inf, p), np.where(np.isnan(p), np.inf, p)
        lo[2] -= lower_by_m
        b = self.bindings.get("pelvis_path")
        if b is not None:
            b.evaluator().set_bounds(lo, hi)

    def set_com_position(self, p_xy=None) -> None:
        """Hold the horizontal CoM of body + load at ``p_xy`` (m, W; within
        :data:`COM_PATH_TOL_M`, which :meth:`check` measures), or free it (None)."""
        self.com_target_xy = None if p_xy is None else np.asarray(p_xy, float).reshape(2)
        if self.com_target_xy is not None and not np.all(np.isfinite(self.com_target_xy)):
            # A NaN bound aborts Drake's solver process; say so here instead.
            raise InputError("p_xy", f"{self.com_target_xy}", "a finite horizontal CoM position (m, W)")
        lo = np.full(2, -np.inf) if p_xy is None else self.com_target_xy
        hi = np.full(2, np.inf) if p_xy is None else self.com_target_xy
        self.bindings["com_path"].evaluator().set_bounds(lo, hi)

    def set_support(self, corners, enforce: bool = True, com_target_xy=None) -> None:
        """The support polygon (CCW corners (k, 2), m, W) of the feet in contact: the static
        balance constraint keeps the CoM inside it shrunk by the margin when ``enforce``;
        otherwise it is only measured (walking). ``com_target_xy`` (default its centre) is
        where the soft CoM preference pulls."""
        self.corners = np.asarray(corners, float)
        self.balance_enforced = bool(enforce)
        A, c = polygon_halfplanes(self.corners)
        b = self.bindings.get("balance")
        if b is not None:
            upper = c - self.task.balance_margin_m if enforce else np.full(len(c), np.inf)
            b.evaluator().UpdateCoefficients(A, np.full(len(c), -np.inf), upper)
        x = self.corners.mean(axis=0) if com_target_xy is None else np.asarray(com_target_xy, float)
        self.com_cost.evaluator().UpdateCoefficients(2.0 * COM_WEIGHT * np.eye(2), -2.0 * COM_WEIGHT * x,
                                                     float(COM_WEIGHT * x @ x))

    def disable(self, *names: str) -> None:
        """Remove named constraints from the program (to show what they do; the report
        still measures them). E.g. ``disable("clearance", "balance")``."""
        for name in names:
            keys = [k for k in self.bindings if k == name or k.startswith(name + ".")]
            if not keys:
                raise InputError("constraint", f"unknown constraint {name!r}", ", ".join(sorted(self.bindings)))
            for k in keys:
                self.prog.RemoveConstraint(self.bindings.pop(k))

    def use_pickup_posture(self, q) -> None:
        """Replace the pickup key posture (first guess and nominal at the start) by ``q``."""
        self.q_pickup = _checked_q(q, len(self.names), "initial_posture")

    def set_nominal(self, blend: float) -> None:
        """Nominal posture = (1 - blend) pickup posture + blend relaxed standing (blend in
        [0, 1]); written into the cost as q^T W q - 2 q_nom^T W q + q_nom^T W q_nom."""
        b = float(np.clip(blend, 0.0, 1.0))
        q_nom = (1.0 - b) * self.q_pickup + b * self.q_upright
        Wq = self.weights @ q_nom
        self.posture_cost.evaluator().UpdateCoefficients(2.0 * self.weights, -2.0 * Wq, float(q_nom @ Wq))

    def guesses(self, q_warm=None, fallbacks=None):
        """Initial guesses in the order tried: the warm start (if any), then the key
        postures (the pickup posture first), or ``fallbacks`` instead of the key postures
        when given, each as (label, q)."""
        if q_warm is not None:
            yield "warm start", _checked_q(q_warm, len(self.names), "q_guess")
        if fallbacks is not None:
            for label, q in fallbacks:
                yield label, _checked_q(q, len(self.names), label)
            return
        yield "pickup posture", self.q_pickup
        yield from self.key_posture_guesses()

    def key_posture_guesses(self):
        """The key postures other than the pickup and upright ones, as (label, q) guesses."""
        return [(name, self.key_posture(name)) for name in KEY_POSTURES
                if name not in (PICKUP_POSTURE, UPRIGHT_POSTURE)]

    def solve(self, index: int, p_WBox, yaw_rad: float, q_guess=None, blend: float = 1.0, fallbacks=None):
        """Solve frame ``index`` for the box centre ``p_WBox`` (m, W) and yaw (rad), with the
        nominal posture at ``blend`` (see :func:`~mmh_drake.ik.postures.nominal_blend`).

        Tries ``q_guess`` (warm start) and then the key postures, or the (label, q) pairs of
        ``fallbacks`` instead of them, up to ``1 + task.solver.max_retries`` attempts; every
        attempt is checked by :meth:`check`. Returns (q, FrameReport) of the first accepted
        attempt, else of the least violating one with ``success=False``."""
        sc = self.scene
        sc.set_box_pose(p_WBox, yaw_rad)
        self.set_nominal(blend)
        best = None
        total_ms = 0.0
        guesses = self.guesses(q_guess, fallbacks)
        label, guess = next(guesses)
        for k in range(1, 2 + self.task.solver.max_retries):
            sc.plant.SetPositions(sc.plant_context, guess)  # start the CoM variables consistent
            x0 = np.concatenate([guess, sc.plant.CalcCenterOfMassPositionInWorld(sc.plant_context)])
            t0 = time.perf_counter()
            result = self.solver.Solve(self.prog, x0, self.options)
            total_ms += 1e3 * (time.perf_counter() - t0)
            q = result.GetSolution(self.q)
            report = self.check(index, q, SolverStatus.of(result), solve_ms=total_ms, attempts=k, guess=label)
            if report.success:
                return q, report
            if best is None or report.worst_violation < best[1].worst_violation:
                best = (q, report)
            if report.only_solver_failed and not label.startswith("restart"):
                # Feasible but SNOPT stopped (e.g. "current point cannot be improved" at the
                # precision of the distances): restart there with a fresh Hessian.
                label, guess = f"restart after {label}", q
            else:
                label, guess = next(guesses, (None, None))
                if guess is None:
                    break
        q, report = best  # the least violating attempt, with the totals of all attempts
        report = replace(report, attempts=k, solve_ms=total_ms)
        if report.only_solver_failed and report.solver_info == SNOPT_CANNOT_IMPROVE:
            # Every constraint holds by the independent check; SNOPT only could not certify
            # optimality at the precision of the distances, even after a restart.
            return q, replace(report, success=True, violated=(), outcome=FrameOutcome.FEASIBLE_UNCERTIFIED,
                              guess=f"{report.guess}; {FrameOutcome.FEASIBLE_UNCERTIFIED.value}")
        return q, report

    def check(self, index: int, q, status: SolverStatus = SolverStatus(True, "kSolutionFound"),
              solve_ms: float = 0.0, attempts: int = 1, guess: str = "") -> FrameReport:
        """Measure a solution independently of the solver's own verdict: hand error (FK),
        clearance (signed distances), CoM margin, joint limits, feet and Listing's law."""
        sc, plant, ctx = self.scene, self.scene.plant, self.scene.plant_context
        plant.SetPositions(ctx, q)
        X_WB = sc.box.EvalPoseInWorld(ctx)
        violated, active = [], []
        errors = {s: np.linalg.norm(plant.GetFrameByName(f"grip_{s}").CalcPoseInWorld(ctx).translation() - X_WB @ p)
                  for s, p in self.handles.items()}
        violated += [(f"grip_{s}", e) for s, e in errors.items() if e > HAND_TOL_M]
        for name, b in self.bindings.items():
            if name.startswith("foot"):
                y, ev = b.evaluator().Eval(q), b.evaluator()
                err = float(np.max(np.maximum(ev.lower_bound() - y, y - ev.upper_bound())))
                violated += [(name.split(".")[0], err)] if err > HAND_TOL_M else []
        below, above = self.lower - q, q - self.upper
        violated += [(f"joint_limits:{self.names[i]}", float(max(below[i], above[i])))
                     for i in np.flatnonzero(np.maximum(below, above) > LIMIT_TOL_RAD)]
        active += [f"limit:{self.names[i]}" for i in np.flatnonzero(np.minimum(abs(below), abs(above)) < ACTIVE_TOL)]
        residuals = listing_residuals({n: q[i] for n, i in sc.index.items()}, self.task.listing_law)
        violated += [(name, abs(r)) for name, r in residuals.items() if abs(r) > LISTING_TOL_RAD]
        pairs, box_platform = sc.signed_distances(q)
        d_min, pair = pairs[0] if pairs else (math.inf, "")
        c, m = self.task.clearance_m, self.task.balance_margin_m
        violated += [(f"clearance:{pair}", c - d_min)] if d_min < c - CLEARANCE_TOL_M else []
        active += [f"clearance:{p}" for d, p in pairs if d < c + ACTIVE_TOL]
        margin = polygon_margin(self.corners, plant.CalcCenterOfMassPositionInWorld(ctx)) - m
        violated += [("balance", -margin)] if margin < -COM_TOL_M and self.balance_enforced else []
        if self.com_target_xy is not None:
            off = float(np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(ctx)[:2] - self.com_target_xy))
            violated += [("com_path", off)] if off > COM_PATH_TOL_M else []
        active += ["balance"] if margin < ACTIVE_TOL and self.balance_enforced else []
        success = status.success and not violated
        if not status.success and not violated:
            violated.append(("solver", float("nan")))
        violated.sort(key=lambda v: -v[1] if np.isfinite(v[1]) else 0.0)
        return FrameReport(index, success, status.describe(), max(errors.values()), d_min, pair, margin, box_platform,
                           tuple(active), tuple(violated), solve_ms, attempts, guess,
                           FrameOutcome.SOLVED if success else FrameOutcome.FAILED, status.snopt_info)


def _checked_q(q, n: int, field_name: str) -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise InputError(field_name, f"expected {n} finite positions, got shape {q.shape}",
                         f"{n} values in plant order (see FrameIK.names)")
    return q
