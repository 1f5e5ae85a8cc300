"""Solve the whole-body (3D) trajectory optimization of a lift: warm start, solve, sample.

The warm start is the per-frame IK's motion (its q and box pose fitted by the splines);
the feet's wrenches of each knot start as the least-squares split, inside their contact
wrench cones, of the ground wrench the warm start's inverse dynamics needs (the closest
realizable one when it is not), the torques as that inverse dynamics' joint rows.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from pydrake.solvers import SnoptSolver, SolverOptions

from ..body.joints import JOINT_NAMES
from ..dynamics.analyze import analyze_motion
from ..errors import InputError, SolverError
from ..ik.solvers import SolverStatus
from ..motion.motion import LoadPath, Motion, MotionSource
from ..tasks.schema import Task
from .dense_check import DENSE_FRAMES, dense_check
from .problem import TrajoptOptions
from .restarts import solve_with_restarts
from ..body.strength import peak_torque_ratios
from .result import KnotFallback, KnotReport, PointRefinement, TrajoptResult, TrajoptSolver
from .warm_start import warm_start_motion
from .whole_body import WholeBodyLiftProblem

#: A row counts as violated beyond these, by the binding's name before the point index:
#: dynamics rows per body weight / per strength (1e-4: 0.07 N for a 70 kg worker, 0.02 N m
#: at a 200 N m joint), grips in m, the shoulder law in rad, the closed leg's joint ranges in
#: rad and its reach cosine (1e-5 of it: 2 um at the hip-ankle distance), clearances in m, the
#: ground cone in body weights, the points' ties to the spline (rad, rad/s, rad/s^2) and the
#: box's start and end poses (m; the yaw row as the handles' displacement it makes, m).
ROW_TOL = {"dynamics": 1e-4, "grips": 1e-5, "leg": 1e-5, "donders": 1e-5, "listing": 1e-5, "clearance": 1e-4,
           "ground": 1e-5, "spline": 1e-5, "box": 1e-5}

#: Knots added when a whole-body solve fails (:func:`solve_whole_body`): the same lift on a
#: spline with two more pieces is another problem for SNOPT, not a restart of the same one.
#: Two: few enough that the L5/S1 peaks stay those of the requested count (README, "knot
#: counts"), and the default twist that fails at 12 knots (twist_slow_20lb) solves at 14.
FALLBACK_KNOTS_ADDED = 2

#: The rows of a point's dynamics binding, as reports name them: the floating base's
#: generalized forces first (the part of the ground wrench the feet do not supply: torque
#: about the pelvis origin, then force, in W; per body weight), then the joints'
#: (:data:`~mmh_drake.body.joints.JOINT_NAMES` order; per the joint's larger strength).
DYNAMICS_ROWS = tuple(f"base_{kind}_{axis}" for kind in ("torque", "force") for axis in "xyz") + tuple(JOINT_NAMES)

#: Restarts of a whole-body solve (solves after the first, each from where SNOPT stopped, with a
#: fresh quasi-Newton Hessian) while :func:`accepted` says no, before the knot fallback: the
#: twists often stop a hair infeasible, or on a "solution found" short of SNOPT's own accuracy
#: (INFO 3), and a restart takes SNOPT on (README, "Other subjects"). A failure costs this many
#: more solves at each knot count.
WHOLE_BODY_RESTARTS = 5

#: SNOPT settings (see :func:`mmh_drake.trajopt.solve._solver` for the tolerances' reasons).
SNOPT_SETTINGS = {"Major optimality tolerance": 1e-4, "Major feasibility tolerance": 1e-6,
                  "Major iterations limit": 500, "Iterations limit": 200000}


#: Rounds of point refinement (:func:`solve_whole_body`): a solve accepted at its points whose
#: motion fails the acceptance between them (the dense check) is solved again from its
#: solution with program points added at the failing instants, the worst sample of each
#: failing run. Refinement adds rows only: the added points have no share of the cost. Two
#: rounds: a round's new rows can move the motion's worst instant elsewhere once.
REFINEMENT_ROUNDS = 2
#: A failing instant this close (s) to a point already in the program adds no point: the
#: dense check and the program differ there by the differentiation's rounding alone.
REFINEMENT_MIN_SPACING_S = 1e-3


def warm_start(problem: WholeBodyLiftProblem, motion: Motion) -> np.ndarray:
    """The initial guess (all variables of ``problem.prog``) from a per-frame IK motion of
    the same task and body."""
    prog, basis = problem.prog, problem.basis
    Z = basis.fit(motion.time_s, problem.rooted.joint_coordinates(motion.q))  # the pelvis follows from them
    if problem.initial_q is not None:
        Z[0] = problem.initial_q
    guess = np.zeros(prog.num_vars())
    prog.SetDecisionVariableValueInVector(problem.Z, Z, guess)
    rows = basis.matrices(problem.t_points)
    for c in range(len(problem.t_points)):
        _point_guess(problem, c, [b[c] for b in rows], Z, guess)
    return guess


def carry_over(solved: WholeBodyLiftProblem, x: np.ndarray, refined: WholeBodyLiftProblem) -> np.ndarray:
    """The initial guess of ``refined`` (the same lift with points added after ``solved``'s)
    from ``solved``'s solution ``x``: the spline and the points ``solved`` has as solved; each
    added point from the spline, its wrenches and torques as in :func:`warm_start`."""
    prog = refined.prog
    guess = np.zeros(prog.num_vars())
    Z = x[solved.prog.FindDecisionVariableIndices(solved.Z.reshape(-1))].reshape(solved.Z.shape)
    prog.SetDecisionVariableValueInVector(refined.Z, Z, guess)
    n = len(solved.t_points)
    rows = refined.basis.matrices(refined.t_points)
    for c in range(len(refined.t_points)):
        if c < n:
            for mine, theirs in zip((refined.q, refined.qd, refined.qdd, refined.grf, refined.tau),
                                    (solved.q, solved.qd, solved.qdd, solved.grf, solved.tau)):
                prog.SetDecisionVariableValueInVector(mine[c], x[solved.prog.FindDecisionVariableIndices(theirs[c])],
                                                      guess)
        else:
            _point_guess(refined, c, [b[c] for b in rows], Z, guess)
    return guess


def _point_guess(problem: WholeBodyLiftProblem, c: int, rows, Z: np.ndarray, guess: np.ndarray) -> None:
    """Point c's variables in ``guess`` from the spline values ``Z`` and the point's rows
    (B0, B1, B2) of the basis matrices: its joint coordinates and rates, the least-squares
    split of the ground wrench they need (:meth:`WholeBodyLiftProblem.static_split`) and the
    torques with it. (The rows come from one evaluation at all the points: a matrix product
    of one row rounds otherwise, and SNOPT's path follows the guess's last bits.)"""
    prog = problem.prog
    B0, B1, B2 = rows
    q, qd, qdd = B0 @ Z, B1 @ Z, B2 @ Z
    prog.SetDecisionVariableValueInVector(problem.q[c], q, guess)
    prog.SetDecisionVariableValueInVector(problem.qd[c], qd, guess)
    prog.SetDecisionVariableValueInVector(problem.qdd[c], qdd, guess)
    grf, tau = problem.static_split(q, qd, qdd)
    prog.SetDecisionVariableValueInVector(problem.grf[c], grf, guess)
    prog.SetDecisionVariableValueInVector(problem.tau[c], tau, guess)


def solve(problem: WholeBodyLiftProblem, guess: np.ndarray, restarts: int = WHOLE_BODY_RESTARTS):
    """SNOPT from ``guess``, restarted from where it stopped up to ``restarts`` times while its
    result is not :func:`accepted`; returns (MathematicalProgramResult, attempts, seconds)."""
    engine = SnoptSolver()
    if not engine.available():
        raise SolverError("solver 'snopt' is not available in this Drake build")
    opts = SolverOptions()
    for key, value in SNOPT_SETTINGS.items():
        opts.SetOption(engine.id(), key, value)
    return solve_with_restarts(engine, problem.prog, guess, opts, restarts,
                               accept=lambda result: accepted(problem, result))


def accepted(problem: WholeBodyLiftProblem, result) -> bool:
    """Whether a whole-body solve ends its restarts: SNOPT's own success (INFO 1, or 3) and
    every point's rows holding by :func:`point_report` once the torques are recomputed
    (:func:`recompute_torques`). A stop SNOPT could not certify is restarted, as before, even
    when its rows hold; if the restarts run out there, the result still accepts it as
    feasible (:attr:`~mmh_drake.trajopt.result.TrajoptResult.success`)."""
    if not result.is_success():
        return False
    x, _ = recompute_torques(problem, result.GetSolution())
    return all(point_report(problem, c, x).success for c in range(len(problem.t_points)))


def recompute_torques(problem: WholeBodyLiftProblem, x: np.ndarray) -> tuple[np.ndarray, float]:
    """``x`` with each point's ``tau`` set to the joint torques its motion and ground wrenches
    need (the inverse dynamics' joint rows, exactly), clipped to the point's strength bounds;
    returns (x, the largest change in strength units).

    The joint rows are linear in ``tau`` (``ID(q, qd, qdd, grf) / scale - tau``): ``tau``
    only names the torques of the motion, and SNOPT leaves them off by its feasibility
    tolerance, which is relative to the size of x (a joint row 1.03e-4 off beside ROW_TOL's
    1e-4 on a "solution found"). The motion, the ground wrenches and every other row are
    not touched. Where the motion needs more than a strength bound, the row keeps what it
    needs beyond it, never more than SNOPT left (``tau`` was within the bound)."""
    prog = problem.prog
    x = np.array(x, float)
    largest = 0.0
    for c in range(len(problem.t_points)):
        dynamics = problem.bindings[f"dynamics_{c}"]
        rows = dynamics.evaluator().Eval(x[prog.FindDecisionVariableIndices(dynamics.variables())])
        strength = problem.bindings[f"strength_{c}"].evaluator()
        i_tau = prog.FindDecisionVariableIndices(problem.tau[c])
        # The floating-base rows come first; the joint rows are ID / scale - tau.
        tau = np.clip(x[i_tau] + rows[6:], strength.lower_bound(), strength.upper_bound())
        largest = max(largest, float(np.max(np.abs(tau - x[i_tau]))))
        x[i_tau] = tau
    return x, largest


def sample_motion(problem: WholeBodyLiftProblem, Z: np.ndarray, frames: int) -> tuple[Motion, np.ndarray]:
    """The spline solution at ``frames`` uniform times: the worker's q (the pelvis placed by
    the anchor foot, the other leg following it to the straight knee) and the pose of the box
    the hands hold; and qdot (frames, nq).

    The program holds the closed leg's knee at its least flexion at its points only; between
    them the spline may ask for a straighter knee, and holding it at the least flexion there
    would lift the foot and put a corner in the knee's motion (a spike in the accelerations)."""
    task = problem.task
    t = np.linspace(0.0, task.duration_s, frames)
    B0, B1, B2 = problem.basis.matrices(t)
    states = [problem.rooted.rates(a, b, c, leg_to_straight_knee=True) for a, b, c in zip(B0 @ Z, B1 @ Z, B2 @ Z)]
    q = np.array([s[0] for s in states])
    qd = np.array([s[1] for s in states])
    pose = np.array([problem.box_pose(row) for row in q])
    load = LoadPath(task.load.mass_kg, pose[:, :3], pose[:, 3], task.load.size_m)
    return Motion(t, q, problem.scene.body, load, source=MotionSource.TRAJOPT, label=task.name), qd


def solve_whole_body(task: Task, options: TrajoptOptions = TrajoptOptions(), frames: int | None = None,
                     restarts: int = WHOLE_BODY_RESTARTS, body=None, initial_posture: dict | None = None,
                     fallback: bool = True, refinements: int = REFINEMENT_ROUNDS) -> TrajoptResult:
    """Trajectory optimization of lift ``task`` (a twist included) by
    :class:`~mmh_drake.trajopt.whole_body.WholeBodyLiftProblem`, warm started from the
    per-frame IK; the motion is sampled at ``frames`` (default the task's).
    ``initial_posture`` ({CSV column: value}) fixes the first knot's posture. Never raises
    on a failed solve: the result says what failed.

    With ``fallback``, a solve that fails at ``options.whole_body_knots`` is solved again at
    :data:`FALLBACK_KNOTS_ADDED` more knots from the same warm start; the result is then
    that solve's, with the failed one in its ``knot_fallback``. A solved lift whose motion
    fails the acceptance between its points is refined up to ``refinements`` times
    (:data:`REFINEMENT_ROUNDS`; the result's ``refinement``)."""
    if options.free_stance:
        raise InputError("--free-stance", f"given for {task.name}", "a free stance for symmetric lifts only")
    warm = warm_start_motion(task, body, initial_posture)
    result, problem, x = _solve_at(task, options, frames, restarts, warm)
    if not result.success and fallback:
        finer = replace(options, whole_body_knots=options.whole_body_knots + FALLBACK_KNOTS_ADDED)
        failed = result
        result, problem, x = _solve_at(task, finer, frames, restarts, warm)
        result = replace(result, knot_fallback=KnotFallback.of(failed))
    return _refine(result, problem, x, frames, restarts, warm, refinements)


def _refine(result: TrajoptResult, problem: WholeBodyLiftProblem, x: np.ndarray, frames: int | None, restarts: int,
            start, rounds: int) -> TrajoptResult:
    """``result`` refined (:data:`REFINEMENT_ROUNDS`): while it is solved and its dense check
    fails, solved again from its solution ``x`` with a point added at each failing instant.
    A refined solve that is not solved ends the rounds, and the last solved result is kept."""
    if rounds <= 0 or not result.success or result.dense.passes:
        return result
    unrefined, fallback, solves, other_s = result.dense, result.knot_fallback, [], 0.0
    for _ in range(rounds):
        new = tuple(t for t in result.dense.failing_s
                    if np.min(np.abs(problem.t_points - t)) > REFINEMENT_MIN_SPACING_S)
        if not new:
            break
        refined = _solve_at(problem.task, problem.options, frames, restarts, start,
                            extra_points_s=problem.extra_points_s + new, previous=(problem, x))
        solves.append(refined[0].status.describe())
        if not refined[0].success:
            other_s += refined[0].solve_s
            break
        other_s += result.solve_s
        result, problem, x = refined
        if result.dense.passes:
            break
    return replace(result, knot_fallback=fallback,
                   refinement=PointRefinement(problem.extra_points_s, tuple(solves), unrefined, other_s))


def _solve_at(task: Task, options: TrajoptOptions, frames: int | None, restarts: int, start,
              extra_points_s: tuple[float, ...] = (), previous=None):
    """:func:`solve_whole_body` at ``options.whole_body_knots`` from ``start`` (what
    :func:`~mmh_drake.trajopt.warm_start.warm_start_motion` returns), or, given
    ``previous`` (a problem and its solution), from that solution with the points
    ``extra_points_s`` (s) added; returns (TrajoptResult, the problem, its solution with the
    torques recomputed)."""
    warm, warm_s, initial = start
    t0 = time.perf_counter()
    problem = WholeBodyLiftProblem(task, options, body=warm.motion.body, initial_columns=initial,
                                   extra_points_s=extra_points_s)
    guess = warm_start(problem, warm.motion) if previous is None else carry_over(*previous, problem)
    build_s = time.perf_counter() - t0
    result, attempts, solve_s = solve(problem, guess, restarts)
    x, torque_change = recompute_torques(problem, result.GetSolution())
    Z = result.GetSolution(problem.Z)
    reports = tuple(point_report(problem, c, x) for c in range(len(problem.t_points)))
    n = task.frames if frames is None else frames
    motion, qd = sample_motion(problem, Z, n)
    kin = analyze_motion(motion)
    peak = peak_torque_ratios(kin.table, problem.strengths)
    torque = [problem.bindings[f"torque_{c}"].evaluator().Eval(x[problem.prog.FindDecisionVariableIndices(tau)])[0]
              for c, tau in enumerate(problem.tau)]
    costs = {"torque": float(sum(torque)),
             "acceleration": float(problem.bindings["acceleration"].evaluator().Eval(Z.reshape(-1))[0])}
    v_columns = problem.scene.columns.to_columns(qd)
    dense = dense_check(sample_motion(problem, Z, DENSE_FRAMES)[0], problem.strengths)
    return TrajoptResult(task, options, TrajoptSolver.SNOPT, motion, SolverStatus.of(result), reports, costs,
                         solve_s, build_s, warm_s, problem.evaluations, Z,
                         float(np.nanmin(kin.table["cop_support_margin_m"])), peak, warm, attempts, None, 0.0,
                         v_columns, "whole-body", kin, torque_recompute_change=torque_change, dense=dense), problem, x


def _handle_radius_m(task) -> float:
    """The handles' largest horizontal distance from the box's vertical axis (m)."""
    return float(max(np.hypot(*np.asarray(p, float)[:2]) for p in (task.load.p_BoxHandleR, task.load.p_BoxHandleL)))


def _dynamics_row(problem: WholeBodyLiftProblem, c: int, x: np.ndarray, row: int, value: float) -> str:
    """The name of dynamics row ``row`` of point c at ``x`` (:data:`DYNAMICS_ROWS`), as
    ``strength:<joint>`` when it is a joint's row whose torque sits on its strength bound on
    the side the row's residual ``value`` (needed - torque) points past: the motion needs
    more than the strength the program allows (the torques are clipped there by
    :func:`recompute_torques`)."""
    name = DYNAMICS_ROWS[row]
    if row < 6:
        return f"dynamics:{name}"
    j = row - 6
    strength = problem.bindings[f"strength_{c}"].evaluator()
    tau = x[problem.prog.FindDecisionVariableIndices(problem.tau[c])][j]
    bound = strength.upper_bound()[j] if value > 0 else strength.lower_bound()[j]
    return f"strength:{name}" if tau == bound else f"dynamics:{name}"


#: Row names of the box pose rows (``box_start``, ``box_end``) and the grips' (``grips``).
BOX_POSE_ROWS, GRIP_ROWS = ("x", "y", "z", "yaw"), ("span", "rise")


def _row_name(problem: WholeBodyLiftProblem, binding: str, row: int) -> str:
    """``<binding>:<row>`` for the rows with names (the clearance pairs, the closed leg's
    joints and its ``reach_cosine``, the grips' ``span`` and ``rise``, the box pose's x, y,
    z, yaw); else ``<binding>[<row>]`` (the shoulder law's rows)."""
    leg = problem.rooted.leg
    labels = {"clearance": problem.clearance.pair_names, "grips": GRIP_ROWS, "box_start": BOX_POSE_ROWS,
              "box_end": BOX_POSE_ROWS, f"leg_{leg.side}": tuple(leg.joint_names()) + ("reach_cosine",)}.get(binding)
    return f"{binding}:{labels[row]}" if labels is not None and row < len(labels) else f"{binding}[{row}]"


def point_report(problem: WholeBodyLiftProblem, c: int, x: np.ndarray) -> KnotReport:
    """Every constraint of dynamics point c (a knot when c is even, an added point from
    ``len(problem.t_regular)`` on) at the solution ``x``
    (all variables) against its bounds, by evaluating the bindings again."""
    prog = problem.prog
    violated = []
    suffix = f"_{c}"
    own = {"box_start": c == 0, "box_end": c == problem.last_point}  # the whole motion's end rows, at its end points
    for name, binding in problem.bindings.items():
        if not (name.endswith(suffix) or own.get(name, False)) or name.startswith(("torque_", "strength_")):
            continue
        ev = binding.evaluator()
        values = ev.Eval(x[prog.FindDecisionVariableIndices(binding.variables())])
        excess = np.maximum(ev.lower_bound() - values, values - ev.upper_bound())
        kind = name.split("_")[0].split(".")[0]
        if name in own:
            # The box's yaw row as the handles' displacement (m), held to the same 1e-5 m as
            # the box's position: yaw times the handles' largest distance from its vertical axis.
            excess = excess * np.array([1.0, 1.0, 1.0, _handle_radius_m(problem.task)])
        tol = ROW_TOL.get(kind, 1e-5)
        worst = int(np.argmax(excess))
        if excess[worst] > tol:
            row = (_dynamics_row(problem, c, x, worst, values[worst]) if kind == "dynamics" else
                   _row_name(problem, name if name in own else name.removesuffix(suffix), worst))
            violated.append((row, float(excess[worst])))
    tau = problem.tau_Nm(x[prog.FindDecisionVariableIndices(problem.tau[c])])
    ratio = np.array([abs(t) / s.limit_for(t) for t, s in zip(tau, problem.strengths)])
    grf = problem.grf_N(x[prog.FindDecisionVariableIndices(problem.grf[c])])
    cop_margin = problem.cop_margin(grf)
    clearance = problem.bindings[f"clearance_{c}"]
    d = clearance.evaluator().Eval(x[prog.FindDecisionVariableIndices(clearance.variables())])
    box_body = [v for v, k in zip(d, problem.clearance.kind) if k == "box-body"]
    return KnotReport(c, float(problem.t_points[c]), tuple(sorted(violated, key=lambda v: -v[1])), ratio,
                      float(cop_margin), float(min(box_body)), tau, grf.reshape(len(problem.contacts), -1))
