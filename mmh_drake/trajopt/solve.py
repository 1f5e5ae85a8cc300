"""Solve a symmetric lift by trajectory optimization, check it independently, and return it typed.

:func:`solve_trajopt` warm starts from the per-frame IK (:func:`mmh_drake.simulation.simulate.simulate_task`
at ``WARM_START_FRAMES`` frames, reduced to the sagittal coordinates and fitted by the
rest-to-rest spline), solves :class:`~mmh_drake.trajopt.problem.SagittalLiftProblem` with
SNOPT or IPOPT, and resamples the spline at the task's frames. The result is checked
twice: the solver's verdict (``is_success``) and every knot's rows against their bounds
(:class:`KnotReport`: which constraint, at which knot, by how much), then the resampled
motion by the project's own inverse dynamics (:func:`mmh_drake.dynamics.analyze.analyze_motion`),
which also covers the frames between knots.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import replace

import numpy as np
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions

from ..body.joints import SIDES
from ..dynamics.analyze import analyze_motion
from ..errors import InputError, SolverError, check_count
from ..ik.solvers import SolverStatus
from ..motion.motion import LoadPath, Motion, MotionSource
from ..tasks.schema import Task
from .dense_check import DENSE_FRAMES, dense_check
from .dynamics import TORQUE_JOINTS
from .knot_workers import KnotWorkers
from .problem import SagittalLiftProblem, TrajoptOptions, check_symmetric_lift, is_symmetric_lift
from .reproducible import one_blas_thread
from .restarts import solve_with_restarts
from .result import STRENGTH_LIFTED_FRACTION, KnotReport, StrengthCheck, TrajoptResult, TrajoptSolver
from ..body.strength import peak_torque_ratios
from .simulation_result import simulation_result  # noqa: F401 (the public entry point, with solve_trajopt)
from .warm_start import warm_start_motion
from .whole_body_solve import WHOLE_BODY_RESTARTS, solve_whole_body

#: Restarts of a symmetric lift's solve while SNOPT fails (its INFO 13/41 at 1e-5-1e-4 m
#: residuals cleared so on the default task); a whole-body solve's are
#: :data:`~mmh_drake.trajopt.whole_body_solve.WHOLE_BODY_RESTARTS`.
SAGITTAL_RESTARTS = 2

#: A knot row counts as violated beyond these (fraction of the joint's larger strength for
#: torques, per body weight for the ground rows, m for feet, grips and clearances).
ROW_TOL = {"torque": 1e-5, "ground": 1e-5, "grip_r": 1e-5, "clearance": 1e-4}


@one_blas_thread
def solve_trajopt(task: Task, options: TrajoptOptions = TrajoptOptions(), solver: TrajoptSolver = TrajoptSolver.SNOPT,
                  frames: int | None = None, max_iterations: int = 500, optimality_tolerance: float = 1e-4,
                  restarts: int | None = None, body=None, initial_posture: dict | None = None,
                  initial_stance_m: float = 0.0, check_strength: bool = True, processes: int = 1) -> TrajoptResult:
    """Trajectory optimization of symmetric lift ``task``; the motion is sampled at
    ``frames`` (default the task's). ``initial_posture`` ({CSV column: value}, missing
    columns 0) fixes the first knot to its sagittal part (both sides' mean; the pelvis
    follows from the fixed feet) instead of the start grip at the box's start handle. A
    solve that fails is restarted from where it stopped up to ``restarts`` times (default
    :data:`SAGITTAL_RESTARTS` for a symmetric lift,
    :data:`~mmh_drake.trajopt.whole_body_solve.WHOLE_BODY_RESTARTS` for the whole-body
    problem, which also restarts a "solution found" that its own check rejects). Never
    raises on a failed solve: the result says what failed
    (``success``, ``describe_failure``); ``attempts`` counts the solves. With
    ``options.free_stance`` the stance offset starts at ``initial_stance_m`` (m; the
    per-frame IK warm start stands at the task's stance, its joint angles are kept).

    A symmetric lift is solved in its sagittal reduced coordinates
    (:class:`~mmh_drake.trajopt.problem.SagittalLiftProblem`); any other lift (a twist, a
    box off the midline) by the whole-body problem
    (:func:`mmh_drake.trajopt.whole_body_solve.solve_whole_body`), which solves a failure
    again at two more knots (the result's ``knot_fallback``) and a solve that fails between
    its points again with points added there (the result's ``refinement``).

    The strength limits are variable bounds, which no violated row can name. So, with
    ``check_strength``, a symmetric lift that fails is solved again from the same warm start
    with them lifted (:class:`~mmh_drake.trajopt.result.StrengthCheck`, in the result's
    ``strength_check``): solved then, the task needs more than this subject's strength. Not
    for the whole-body problem, whose solve takes minutes.

    numpy's BLAS runs on one thread meanwhile
    (:func:`~mmh_drake.trajopt.reproducible.one_blas_thread`), so the outcome does not
    depend on the machine's cores.

    ``processes`` (1 or more) share the symmetric lift's knot evaluations: this one and
    ``processes - 1`` workers (:class:`~mmh_drake.trajopt.knot_workers.KnotWorkers`). The
    result is the same to the bit for any count; only the time changes. The whole-body
    problem runs in this process."""
    check_count("processes", processes, 1, "an integer, 1 or more")
    if restarts is not None:
        check_count("restarts", restarts, 0, "an integer, 0 or more, or None for the formulation's default")
    if task.walks:
        raise InputError("task", f"{task.name} is a {task.kind} task (it walks)",
                         "a lift or twist; mmh_drake.trajopt.walking.solve_walking_trajopt for step and carry tasks")
    if not is_symmetric_lift(task):
        return solve_whole_body(task, options, frames=frames,
                                restarts=WHOLE_BODY_RESTARTS if restarts is None else restarts, body=body,
                                initial_posture=initial_posture)
    check_symmetric_lift(task)
    restarts = SAGITTAL_RESTARTS if restarts is None else restarts
    warm_start = warm_start_motion(task, body, initial_posture)
    result = _solve_sagittal(task, options, solver, frames, max_iterations, optimality_tolerance, restarts,
                             warm_start, initial_stance_m, processes)
    if result.success or not check_strength:
        return result
    lifted = _solve_sagittal(task, replace(options, strength_fraction=STRENGTH_LIFTED_FRACTION), solver, frames,
                             max_iterations, optimality_tolerance, restarts, warm_start, initial_stance_m, processes)
    check = StrengthCheck(lifted.success, lifted.peak_torque_ratio, tuple(lifted.violated[:3]), lifted.solve_s)
    return replace(result, strength_check=check)


def _solve_sagittal(task: Task, options: TrajoptOptions, solver: TrajoptSolver, frames: int | None,
                    max_iterations: int, optimality_tolerance: float, restarts: int, warm_start,
                    initial_stance_m: float, processes: int) -> TrajoptResult:
    """:func:`solve_trajopt` of a symmetric lift from ``warm_start`` (what
    :func:`~mmh_drake.trajopt.warm_start.warm_start_motion` returns), its knots shared by
    ``processes`` processes."""
    warm, warm_s, initial = warm_start
    t0 = time.perf_counter()
    problem = SagittalLiftProblem(task, options, body=warm.motion.body, initial_columns=initial)
    z0 = problem.basis.fit(warm.time_s, problem.coordinates.reduce(warm.q_columns))
    if initial is not None:
        z0[0] = problem.initial_reduced
    problem.prog.SetInitialGuess(problem.Z, z0)
    if problem.stance is not None:
        problem.prog.SetInitialGuess(problem.stance, [initial_stance_m])
    build_s = time.perf_counter() - t0
    engine, settings = _solver(solver, max_iterations, optimality_tolerance)
    workers = KnotWorkers(task, options, warm.motion.body, initial, processes - 1) if processes > 1 else nullcontext()
    with workers as problem.workers:
        result, attempts, solve_s = solve_with_restarts(engine, problem.prog, None, settings, restarts)
    problem.workers = None
    z = result.GetSolution(problem.Z)
    stance = 0.0 if problem.stance is None else float(result.GetSolution(problem.stance)[0])
    knots = tuple(knot_report(problem, k, z, stance) for k in range(options.knots))
    motion = sample_motion(problem, z, task.frames if frames is None else frames, stance)
    kin = analyze_motion(motion)
    tau = kin.table
    peak = peak_torque_ratios(tau, problem.strengths)
    costs = {"torque": float(sum(problem.evaluate_knot(k, problem.local(k, z, stance))[2]
                                 for k in range(options.knots))),
             "acceleration": float(problem.bindings["acceleration"].evaluator().Eval(z.reshape(-1))[0])}
    offset = None
    if initial is not None:
        grip = problem.dynamics.evaluate(problem.state(0, problem.local(0, z, stance))).grip_m  # (y, x, z)
        offset = float(np.linalg.norm(np.array([grip[1], grip[0], grip[2]]) - problem.grip_start))
    t = motion.time_s
    B0, B1, _ = problem.basis.matrices(t)
    Z = z.reshape(problem.basis.free, -1)
    v_columns = problem.coordinates.velocities(B0 @ Z, B1 @ Z)
    dense = dense_check(sample_motion(problem, z, DENSE_FRAMES, stance), problem.strengths)
    return TrajoptResult(task, options, solver, motion, SolverStatus.of(result), knots, costs, solve_s, build_s, warm_s,
                         problem.evaluations, z, float(np.nanmin(tau["cop_support_margin_m"])), peak, warm, attempts,
                         offset, stance, v_columns, kinetics=kin, dense=dense)


def knot_report(problem: SagittalLiftProblem, k: int, z, stance_m: float = 0.0) -> KnotReport:
    """Every row of knot k at solution ``z`` (and stance offset ``stance_m``, m) against its
    bounds, independently of the solver."""
    rows, _, _, _ = problem.evaluate_knot(k, problem.local(k, z, stance_m))
    block = problem.rows[k]
    excess = np.maximum(block.lower - rows, rows - block.upper)
    violated = [(n, float(e)) for n, e in zip(block.names, excess) if e > ROW_TOL[n.split(":")[0]]]
    tau = rows[:len(TORQUE_JOINTS)] * problem.torque_scale_Nm
    ratio = np.array([abs(t) / s.limit_for(t) for t, s in zip(tau, problem.strengths)])
    dyn = problem.dynamics
    x = problem.state(k, problem.local(k, z, stance_m))
    kv = dyn.evaluate(x)
    cop = kv.cop_x_m - stance_m  # relative to the feet
    cop_margin = min(cop - problem.x_heel_m, problem.x_toe_m - cop)
    kinds = dict(zip(problem.clearance.pair_names, problem.clearance.kind))
    clear = [r for n, r in zip(block.names, rows) if kinds.get(n.removeprefix("clearance:")) == "box-body"]
    return KnotReport(k, float(problem.t_knots[k]), tuple(sorted(violated, key=lambda v: -v[1])), ratio,
                      float(cop_margin), float(min(clear)))


def sample_motion(problem: SagittalLiftProblem, z, frames: int, stance_m: float = 0.0) -> Motion:
    """The spline solution at ``frames`` uniform times, the feet ``stance_m`` (m) along x
    from the task's stance, with the box at the grip midpoint plus the handle offset (both
    feet in contact)."""
    task, sc = problem.task, problem.scene
    t = np.linspace(0.0, task.duration_s, frames)
    B0, _, _ = problem.basis.matrices(t)
    columns = problem.coordinates.columns(B0 @ np.asarray(z).reshape(problem.basis.free, -1), stance_m)
    q = sc.columns.to_q(columns, sc.q_standing)
    p_WBox = np.zeros((frames, 3))
    grips = [sc.plant.GetFrameByName(f"grip_{s}") for s in SIDES]
    for i in range(frames):
        sc.plant.SetPositions(sc.plant_context, q[i])
        p_WBox[i] = np.mean([g.CalcPoseInWorld(sc.plant_context).translation() for g in grips], axis=0)
    p_WBox += problem.p_MidBox
    load = LoadPath(task.load.mass_kg, p_WBox, np.zeros(frames), task.load.size_m)
    return Motion(t, sc.columns.to_q(columns), sc.body, load, source=MotionSource.TRAJOPT, label=task.name)


def _solver(which: TrajoptSolver, max_iterations: int, optimality_tolerance: float):
    if which is TrajoptSolver.IPOPT:
        engine = IpoptSolver()
        settings = {"tol": optimality_tolerance, "constr_viol_tol": 1e-6, "max_iter": max_iterations,
                    "print_level": 0}
    else:
        engine = SnoptSolver()
        # Optimality 1e-4, not 1e-6: the prototype's SNOPT did not stop in 16 min at 1e-6.
        # SNOPT's default scaling. "Scale option 2" (nonlinear rows scaled too) was measured:
        # default task 9.4 s instead of 16.5 s at 25 knots, the same optimum, but
        # lift_slow_10lb stopped infeasible (INFO 13, 0.14 m at the end grip) at 25 knots and
        # took 61 s instead of 25 s at 50: not robust, not used.
        settings = {"Major optimality tolerance": optimality_tolerance, "Major feasibility tolerance": 1e-6,
                    "Major iterations limit": max_iterations, "Iterations limit": 100000}
    if not engine.available():
        raise SolverError(f"solver {which.value!r} is not available in this Drake build")
    opts = SolverOptions()
    for key, value in settings.items():
        opts.SetOption(engine.id(), key, value)
    return engine, opts



