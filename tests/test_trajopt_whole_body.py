"""The whole-body (3D) trajectory optimization: its pieces against independent computations."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from scipy.spatial.transform import Rotation
from threadpoolctl import threadpool_limits

from mmh_drake.body.joints import JOINT_NAMES
from mmh_drake.body.strength import joint_strengths
from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.dynamics.inverse_dynamics import KineticsModel
from mmh_drake.scene.builder import SceneDescription, build_scene
from mmh_drake.simulation.simulate import simulate_task
from mmh_drake.tasks.loader import load_task
from mmh_drake.dynamics.contact_cone import FootContact
from mmh_drake.errors import InputError
from mmh_drake.trajopt.floating_base import velocities_and_accelerations
from mmh_drake.trajopt.foot_rooted import FootRootedPositions
from mmh_drake.trajopt.dense_check import DENSE_CUTOFF_HZ, failing_instants
from mmh_drake.trajopt.held_box import HeldBox
from mmh_drake.trajopt.problem import TrajoptOptions
from mmh_drake.trajopt.restarts import solve_with_restarts
from mmh_drake.trajopt.simulation_result import simulation_result
from mmh_drake.trajopt.solve import solve_trajopt
from mmh_drake.trajopt.whole_body import WholeBodyLiftProblem
from mmh_drake.trajopt import whole_body_solve
from mmh_drake.trajopt.whole_body_solve import (FALLBACK_KNOTS_ADDED, ROW_TOL, carry_over, point_report,
                                              recompute_torques, sample_motion, solve_whole_body, warm_start)

from helpers.contact_checks import realizable_by_corners


def test_pelvis_rates_map_to_drake_velocities():
    """v from qdot equals MultibodyPlant.MapQDotToVelocity; vdot is the time derivative of
    v along a path (central differences of v over t)."""
    sc = build_scene(SceneDescription.of_task(load_task("default")).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    rng = np.random.default_rng(3)
    q0, qd, qdd = sc.q_standing.copy(), rng.normal(0, 0.7, plant.num_positions()), rng.normal(0, 2.0,
                                                                                            plant.num_positions())
    q0[:3] = [0.3, -0.5, 0.8]  # the pelvis roll, pitch, yaw

    def q_at(t):
        return q0 + qd * t + 0.5 * qdd * t * t

    v, vd = velocities_and_accelerations(q0, qd, qdd, 0, 0)
    plant.SetPositions(ctx, q0)
    np.testing.assert_allclose(v, plant.MapQDotToVelocity(ctx, qd), atol=1e-12)
    h = 1e-5
    v_p, _ = velocities_and_accelerations(q_at(h), qd + qdd * h, qdd, 0, 0)
    v_m, _ = velocities_and_accelerations(q_at(-h), qd - qdd * h, qdd, 0, 0)
    np.testing.assert_allclose(vd, (v_p - v_m) / (2 * h), atol=1e-6)


def test_held_box_recovers_a_rigid_box_pose_and_its_acceleration():
    """Handles of a box moved along a known path (position and yaw polynomials in t, a
    rigid transform per instant): the pose recovered from the two handle points is the
    path's, and its acceleration the path's second derivative (analytic), for handles off
    the box's centre line in x and z."""
    h_r, h_l = np.array([0.03, -0.2, 0.09]), np.array([-0.01, 0.25, 0.11])
    held = HeldBox(h_r, h_l)
    c0, c1, c2 = np.array([0.5, 0.1, 0.3]), np.array([0.2, -0.4, 0.6]), np.array([-0.7, 0.3, -0.2])
    y0, y1, y2 = 0.2, 0.9, -1.3

    def handles(t):
        R = Rotation.from_euler("z", y0 + y1 * t + y2 * t * t).as_matrix()
        return [c0 + c1 * t + c2 * t * t + R @ h for h in (h_r, h_l)]

    for t in (0.0, 0.4, 1.1):
        p, yaw = held.pose(*handles(t))
        np.testing.assert_allclose(p, c0 + c1 * t + c2 * t * t, atol=1e-12)
        assert yaw == pytest.approx(y0 + y1 * t + y2 * t * t, abs=1e-12)
        np.testing.assert_allclose(held.fit_rows(*handles(t)), 0.0, atol=1e-12)
        # Handle velocities and accelerations of the rigid motion, analytic.
        yaw_t, w, alpha = y0 + y1 * t + y2 * t * t, y1 + 2 * y2 * t, 2 * y2
        R = Rotation.from_euler("z", yaw_t).as_matrix()
        ez = np.array([0.0, 0.0, 1.0])
        v = [c1 + 2 * c2 * t + w * np.cross(ez, R @ h) for h in (h_r, h_l)]
        a = [2 * c2 + alpha * np.cross(ez, R @ h) + w * w * np.cross(ez, np.cross(ez, R @ h)) for h in (h_r, h_l)]
        a_box, yaw_rate, yaw_acc = held.acceleration(*handles(t), *v, *a)
        np.testing.assert_allclose(a_box, 2 * c2, atol=1e-10)
        assert (yaw_rate, yaw_acc) == pytest.approx((w, alpha), abs=1e-10)


def test_foot_rooted_positions_keep_the_right_foot_still():
    """For random joint angles and rates, the pelvis placed by FootRootedPositions leaves the
    right foot's pose where it stands, and (by Drake's own kinematics of the resulting q, v,
    vdot) its spatial velocity and acceleration zero to the central differences' accuracy."""
    sc = build_scene(SceneDescription.of_task(load_task("twist_slow_20lb")).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    rooted = FootRootedPositions(plant, plant.ToAutoDiffXd(), sc.q_standing, "foot_r")
    foot = plant.GetBodyByName("foot_r")
    plant.SetPositions(ctx, sc.q_standing)
    X0 = foot.EvalPoseInWorld(ctx).GetAsMatrix4()
    np.testing.assert_allclose(rooted.positions(sc.q_standing[6:]), sc.q_standing, atol=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(5):
        qj = sc.q_standing[6:] + rng.normal(0, 0.3, 23)
        q, qd, qdd = rooted.rates(qj, rng.normal(0, 1.5, 23), rng.normal(0, 4.0, 23))
        v, vd = velocities_and_accelerations(q, qd, qdd, 0, 0)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        np.testing.assert_allclose(foot.EvalPoseInWorld(ctx).GetAsMatrix4(), X0, atol=1e-12)
        assert np.abs(foot.EvalSpatialVelocityInWorld(ctx).get_coeffs()).max() < 1e-4  # m/s, rad/s
        a = plant.CalcSpatialAccelerationsFromVdot(ctx, vd)[int(foot.index())]
        assert np.abs(a.get_coeffs()).max() < 1e-3  # m/s^2, rad/s^2


def test_contact_wrench_cone_is_the_set_of_corner_force_sums():
    """The 16 closed-form inequalities (Caron et al. 2015) accept exactly the wrenches that
    four corner forces inside friction pyramids can produce: decided by a linear program
    for 1500 random wrenches, about a fifth of them inside."""
    c = FootContact("r", "foot_r", np.zeros(3), np.eye(3), 0.1, 0.04, 0.6 / np.sqrt(2.0))
    H = c.cone()
    rng = np.random.default_rng(1)
    inside = 0
    for _ in range(1500):
        w = np.array([rng.normal(0, 60), rng.normal(0, 60), 300.0, rng.normal(0, 15), rng.normal(0, 30),
                      rng.normal(0, 15)])
        in_cone = bool(np.all(H @ w <= 1e-9))
        assert in_cone == realizable_by_corners(c, w), w
        inside += in_cone
    assert 150 < inside < 1350


@pytest.fixture(scope="module")
def twist_problem():
    task = load_task("twist_slow_20lb")
    warm = simulate_task(task, frames=15, keep_going=True)
    problem = WholeBodyLiftProblem(task, TrajoptOptions(whole_body_knots=6), body=warm.motion.body)
    return problem, warm_start(problem, warm.motion)


def test_an_added_point_has_a_points_rows_and_no_share_of_the_cost(twist_problem):
    """A program with a point added at the time of one of its own points (5): at the warm
    start carried over from the program without it, the added point's rows are that point's
    to rounding, its torque cost has weight 0 and the whole cost is the same."""
    problem, guess = twist_problem
    c = 5
    refined = WholeBodyLiftProblem(problem.task, problem.options, body=problem.scene.body,
                                   extra_points_s=(float(problem.t_points[c]),))
    x = carry_over(problem, guess, refined)
    n = len(problem.t_points)
    assert len(refined.t_points) == n + 1 and refined.point_weights[n] == 0.0
    np.testing.assert_array_equal(refined.point_weights[:n], problem.point_weights)
    for kind in ("dynamics", "clearance", f"leg_l", "grips", "ground"):
        rows = []
        for name in (f"{kind}_{c}", f"{kind}_{n}"):
            b = refined.bindings[name]
            rows.append(b.evaluator().Eval(x[refined.prog.FindDecisionVariableIndices(b.variables())]))
        np.testing.assert_allclose(rows[1], rows[0], atol=1e-9, err_msg=kind)

    def cost(p, values):
        return sum(b.evaluator().Eval(values[p.prog.FindDecisionVariableIndices(b.variables())])[0]
                   for name, b in p.bindings.items() if name.startswith("torque_"))
    assert cost(refined, x) == pytest.approx(cost(problem, guess), rel=1e-12)
    with pytest.raises(ValueError):
        WholeBodyLiftProblem(problem.task, problem.options, body=problem.scene.body, extra_points_s=(0.0,))


def test_dynamics_jacobian_equals_full_autodiff(twist_problem):
    """The dynamics rows' Jacobian (AutoDiff in the joint coordinates and rates; contact
    Jacobians for the linear parts) equals the AutoDiff of all 104 inputs, at a perturbed
    warm-start point of a twist."""
    problem, guess = twist_problem
    b = problem.bindings["dynamics_3"]
    x = guess[problem.prog.FindDecisionVariableIndices(b.variables())].copy()
    rng = np.random.default_rng(0)
    x[:3 * problem.nj] += 0.05 * rng.standard_normal(3 * problem.nj)
    x[-(problem.ngrf + 23):] += 10.0 * rng.random(problem.ngrf + 23)
    ref = problem.dynamics_reference(InitializeAutoDiff(x).reshape(-1))
    values, J = problem.dynamics_jacobian(x)
    np.testing.assert_allclose(values, ExtractValue(ref).reshape(-1), atol=1e-12)
    np.testing.assert_allclose(J, ExtractGradient(ref), atol=1e-9 * np.abs(J).max())


def equality_rows_on_the_spline(problem, guess, names):
    """The point equalities ``names`` (binding name prefixes, e.g. "grips") at every point as
    a linear map of the spline values Z (rows x Z.size): each binding's AutoDiff Jacobian in
    the point's q at the warm start times the point's basis row."""
    Z = guess[problem.prog.FindDecisionVariableIndices(problem.Z.reshape(-1))].reshape(problem.Z.shape)
    B0 = problem.basis.matrices(problem.t_points)[0]
    rows = []
    for c in range(len(problem.t_points)):
        q = InitializeAutoDiff(B0[c] @ Z).reshape(-1)
        where = {v.get_id(): i for i, v in enumerate(problem.q[c])}
        for name in names:
            binding = problem.bindings[f"{name}_{c}"]
            x = q[[where[v.get_id()] for v in binding.variables()]]
            J = ExtractGradient(binding.evaluator().Eval(x))
            rows.append(np.einsum("k,ij->ikj", B0[c], J).reshape(len(J), -1))  # d row / d Z[k, j]
    return np.vstack(rows)


def test_the_kinematic_equalities_are_independent_on_the_spline():
    """The structural reason the left leg is closed in form: the equalities left at the points
    (the grips' fit, Listing's plane for both arms) on the spline values of the default 12
    knots have full row rank. (The left foot's six rows
    at every point, as equalities on the legs' splines, had 138 rows of which 6 were exactly
    dependent.) The closed leg's rows are inequalities: its joint ranges and its reach."""
    task = load_task("twist_slow_20lb")
    warm = simulate_task(task, frames=15, keep_going=True)
    problem = WholeBodyLiftProblem(task, TrajoptOptions(), body=warm.motion.body)
    guess = warm_start(problem, warm.motion)
    names = ["grips", "donders_r", "donders_l"]
    A = equality_rows_on_the_spline(problem, guess, names)
    sv = np.linalg.svd(A, compute_uv=False)
    assert len(sv) == 4 * len(problem.t_points) < A.shape[1]  # 2 grip rows, 2 shoulder rows per point
    assert sv[-1] > 1e-8 * sv[0]  # full row rank: exactly dependent rows would be at rounding, ~1e-16
    assert not any(name.startswith("foot_") for name in problem.bindings)
    leg = problem.bindings["leg_l_3"].evaluator()
    assert np.all(leg.lower_bound() < leg.upper_bound())


def test_the_splines_acceleration_peaks_at_the_programs_points(twist_problem):
    """Why the whole-body spline's breakpoints are its knots: a cubic's acceleration is linear
    between breakpoints, so on any spline values the largest |acceleration| of each joint,
    sampled every 1 ms, is at a knot (to the sampling's rounding); the dynamics hold there.
    Independently of the basis's own knot vector: from its sampled second derivative."""
    problem, _ = twist_problem
    T = problem.task.duration_s
    t = np.linspace(0.0, T, int(round(T / 1e-3)) + 1)
    _, _, B2 = problem.basis.matrices(t)
    _, _, B2_knots = problem.basis.matrices(problem.t_knots)
    rng = np.random.default_rng(5)
    Z = rng.normal(0.0, 1.0, (problem.basis.free, 40))
    dense, at_knots = np.abs(B2 @ Z).max(axis=0), np.abs(B2_knots @ Z).max(axis=0)
    np.testing.assert_allclose(at_knots, dense, rtol=1e-9)
    # And linear between them: the second difference of the sampled acceleration vanishes
    # except at the samples next to a knot.
    kink = np.abs(np.diff(B2 @ Z, 2, axis=0)).max(axis=1) > 1e-9 * np.abs(B2 @ Z).max()
    kinks_s = t[1:-1][kink]
    assert np.all(np.min(np.abs(kinks_s[:, None] - problem.t_knots[None, 1:-1]), axis=1) < 1.5e-3)
    assert len(problem.t_knots) == problem.basis.free + 2


def test_warm_start_split_is_inside_the_cones(twist_problem):
    """The warm start's ground wrenches lie in their cones (what the solver starts from)."""
    problem, guess = twist_problem
    for c in range(len(problem.t_points)):
        b = problem.bindings[f"ground_{c}"]
        values = b.evaluator().Eval(guess[problem.prog.FindDecisionVariableIndices(b.variables())])
        assert values.max() <= 1e-6


def test_recomputed_torques_are_the_ones_the_motion_needs_within_strength(twist_problem):
    """recompute_torques sets each point's tau to the torques its joint rows need, clipped to
    the strength bounds, touching no other variable: the joint rows then hold exactly where
    the need is within strength and keep only the need beyond it elsewhere, never more than
    before. At the warm start of a twist (a per-frame IK motion, which needs more than
    strength at some points), with tau 1e-3 off at point 2 and the ground wrench at point 4
    five body weights off, which the joints cannot take."""
    problem, guess = twist_problem
    prog = problem.prog
    x = guess.copy()
    x[prog.FindDecisionVariableIndices(problem.tau[2])] += 1e-3
    x[prog.FindDecisionVariableIndices(problem.grf[4])] += 5.0

    def rows(xv, c):
        b = problem.bindings[f"dynamics_{c}"]
        return b.evaluator().Eval(xv[prog.FindDecisionVariableIndices(b.variables())])

    n = len(problem.t_points)
    before = [rows(x, c) for c in range(n)]
    assert np.abs(before[2][6:]).max() == pytest.approx(1e-3, rel=1e-6)
    out, largest = recompute_torques(problem, x)
    assert largest >= 1e-3
    moved = np.zeros(len(x), bool)
    for c in range(n):
        moved[prog.FindDecisionVariableIndices(problem.tau[c])] = True
    np.testing.assert_array_equal(out[~moved], x[~moved])  # the motion and the wrenches untouched
    for c in range(n):
        b = problem.bindings[f"strength_{c}"].evaluator()
        tau_before = x[prog.FindDecisionVariableIndices(problem.tau[c])]
        needed = tau_before + before[c][6:]
        tau = out[prog.FindDecisionVariableIndices(problem.tau[c])]
        assert np.all(b.lower_bound() <= tau) and np.all(tau <= b.upper_bound())
        after = rows(out, c)
        np.testing.assert_array_equal(after[:6], before[c][:6])  # the floating base's rows are the wrenches'
        beyond = needed - np.clip(needed, b.lower_bound(), b.upper_bound())
        np.testing.assert_allclose(after[6:], beyond, atol=1e-12)
        if np.all(tau_before >= b.lower_bound()) and np.all(tau_before <= b.upper_bound()):
            assert np.all(np.abs(after[6:]) <= np.abs(before[c][6:]) + 1e-12)
    assert np.abs(rows(out, 2)[6:]).max() < 1e-12 and np.abs(rows(out, 4)[6:]).max() > 0.1


def test_a_dynamics_row_is_named_by_what_it_balances_and_strength_by_its_joint(twist_problem):
    """A point's violated dynamics row is reported by name: the floating base's rows as the
    part of the ground wrench the feet do not supply (0.5 body weights more normal force on
    the right sole shows as base_force_z, by that much); a joint's row as dynamics:<joint>
    when its torque is off its need, and as strength:<joint> when its torque sits on the
    strength bound the need goes past (all bounds of point 3 set to +-1e-3 strength units:
    the joint that needs the most is named, by its need less the bound)."""
    problem, guess = twist_problem
    prog = problem.prog
    x, _ = recompute_torques(problem, guess)
    i_grf = prog.FindDecisionVariableIndices(problem.grf[4])
    base = x.copy()
    base[i_grf[2]] += 0.5  # the right foot's normal force (its contact frame's z), body weights
    rows = dict(point_report(problem, 4, base).violated)
    assert "dynamics:base_force_z" in rows, rows
    assert rows["dynamics:base_force_z"] == pytest.approx(0.5, abs=0.05)
    # A joint's torque off its need but not on a bound: a dynamics row of that joint.
    def dynamics_rows(xv, c):
        d = problem.bindings[f"dynamics_{c}"]
        return d.evaluator().Eval(xv[prog.FindDecisionVariableIndices(d.variables())])
    held = [c for c in range(len(problem.t_points)) if np.abs(dynamics_rows(x, c)).max() < 1e-9]
    assert held, "no point of the warm start holds its dynamics rows once its torques are recomputed"
    off = x.copy()
    off[prog.FindDecisionVariableIndices(problem.tau[held[0]])[0]] += 1e-3
    rows = {k: v for k, v in point_report(problem, held[0], off).violated if k.startswith(("dynamics", "strength"))}
    assert rows == pytest.approx({"dynamics:lumbar_flexion": 1e-3})

    strength = problem.bindings["strength_3"].evaluator()
    lower, upper = strength.lower_bound().copy(), strength.upper_bound().copy()
    b = problem.bindings["dynamics_3"]
    needed = b.evaluator().Eval(x[prog.FindDecisionVariableIndices(b.variables())])[6:] + \
        x[prog.FindDecisionVariableIndices(problem.tau[3])]
    try:
        strength.UpdateLowerBound(np.full(len(lower), -1e-3))
        strength.UpdateUpperBound(np.full(len(upper), 1e-3))
        clipped, _ = recompute_torques(problem, x)
        rows = dict(point_report(problem, 3, clipped).violated)
    finally:
        strength.UpdateLowerBound(lower)
        strength.UpdateUpperBound(upper)
    j = int(np.argmax(np.abs(needed)))
    assert f"strength:{JOINT_NAMES[j]}" in rows, rows
    assert rows[f"strength:{JOINT_NAMES[j]}"] == pytest.approx(abs(needed[j]) - 1e-3, rel=1e-9)


def test_a_clearance_row_is_named_by_its_pair(twist_problem):
    """With every clearance of point 3 asked to be 1 m, the nearest pair (the distances
    evaluated here) is the worst row, reported by its pair's name."""
    problem, guess = twist_problem
    b = problem.bindings["clearance_3"]
    ev = b.evaluator()
    d = ev.Eval(guess[problem.prog.FindDecisionVariableIndices(b.variables())])
    lower = ev.lower_bound().copy()
    try:
        ev.UpdateLowerBound(np.full(len(lower), 1.0))
        rows = dict(point_report(problem, 3, guess).violated)
    finally:
        ev.UpdateLowerBound(lower)
    name = f"clearance:{problem.clearance.pair_names[int(np.argmin(d))]}"
    assert rows.get(name) == pytest.approx(1.0 - d.min(), rel=1e-12), rows


def test_the_box_yaw_row_is_checked_as_the_handles_displacement(twist_problem):
    """The start pose's yaw row counts as the displacement it gives the handles (yaw times
    their horizontal distance from the box's vertical axis, by a rigid rotation of the handle
    points), held to the box position's 1e-5 m: 2e-5 rad passes, 1e-4 rad does not."""
    problem, guess = twist_problem
    load = problem.task.load
    handles = [np.asarray(p, float) for p in (load.p_BoxHandleR, load.p_BoxHandleL)]
    small = 1e-6
    R = Rotation.from_euler("z", small).as_matrix()
    radius = max(np.linalg.norm(R @ p - p) for p in handles) / small
    binding = problem.bindings["box_start"]
    ev = binding.evaluator()
    values = ev.Eval(guess[problem.prog.FindDecisionVariableIndices(binding.variables())])
    lower, upper = ev.lower_bound().copy(), ev.upper_bound().copy()
    try:
        for yaw_off, violated in ((2e-5, False), (1e-4, True)):
            target = values - [0.0, 0.0, 0.0, yaw_off]  # the rows exactly held but the yaw's
            ev.UpdateLowerBound(target)
            ev.UpdateUpperBound(target)
            rows = dict(point_report(problem, 0, guess).violated)
            assert ("box_start:yaw" in rows) is violated
            if violated:
                assert rows["box_start:yaw"] == pytest.approx(yaw_off * radius, rel=1e-5)
                assert yaw_off * radius > ROW_TOL["box"] > 2e-5 * radius
    finally:
        ev.UpdateLowerBound(lower)
        ev.UpdateUpperBound(upper)


#: Knots of the suite's whole-body solve: the default's. The suite's twist is the one of the
#: four default twists that solves quickest at them (2 to 3 minutes on a core); at fewer knots
#: the spline with its breakpoints at the knots solved slower (twist_slow_20lb: 13 min at 8
#: knots, 8 at 10), or not (twist_fast_20lb at 8 and 10). The motion is sampled at every point
#: (knots and midpoints) and halfway between them.
SUITE_KNOTS = TrajoptOptions().whole_body_knots
SUITE_FRAMES = 2 * (2 * SUITE_KNOTS - 1) - 1

#: The tests of the suite's solved twist share one xdist worker, so it is solved once.
solved_twist_group = pytest.mark.xdist_group("solved_twist")


@pytest.fixture(scope="module")
def solved_twist():
    """The fast 20 lb lift with a 45 degree twist, whole-body trajopt at SUITE_KNOTS knots,
    sampled at SUITE_FRAMES frames: the even frames are the program's points."""
    task = load_task("twist_fast_20lb")
    with threadpool_limits(limits=2, user_api="blas"):  # the caller's threads (see the bits' test)
        result = solve_trajopt(task, TrajoptOptions(whole_body_knots=SUITE_KNOTS), frames=SUITE_FRAMES)
    return task, result, simulation_result(result)


#: The bits' test's knots and SNOPT major iterations: a guess moved by rounding moves every
#: iterate from the first on, so a few iterations of a small problem show it (20 s, where a
#: full solve of the suite's twist takes minutes).
BITS_KNOTS, BITS_MAJOR_ITERATIONS = 6, 3


@pytest.mark.slow
def test_a_twist_solves_to_the_same_bits_whatever_the_callers_blas_threads(monkeypatch):
    """The suite's twist, at BITS_KNOTS knots, solved with the caller's BLAS on two threads and on one: the same
    spline, to the last bit, after the same number of evaluations. Unpinned, OpenBLAS splits
    the warm start's least-squares fit by its thread count, which moves the initial guess by
    rounding and SNOPT to another path (twist_fast_10lb at 6 knots: 924 evaluations on two
    threads, 506 on one). SNOPT stops after BITS_MAJOR_ITERATIONS major iterations, so each
    solve fails and its fallback solves again at more knots for as many: another start or
    path shows in SNOPT's first iterates, and the evaluations are the same code however far
    it goes."""
    monkeypatch.setitem(whole_body_solve.SNOPT_SETTINGS, "Major iterations limit", BITS_MAJOR_ITERATIONS)
    task = load_task("twist_fast_20lb")
    runs = []
    for threads in (2, 1):
        with threadpool_limits(limits=threads, user_api="blas"):
            runs.append(solve_trajopt(task, TrajoptOptions(whole_body_knots=BITS_KNOTS), restarts=0))
    two, one = runs
    assert one.formulation == "whole-body"
    assert two.knot_fallback is not None  # both knot counts were solved, each for its iterations
    assert two.evaluations > BITS_MAJOR_ITERATIONS
    assert one.evaluations == two.evaluations
    assert np.array_equal(one.z, two.z)
    assert replace(one.knot_fallback, solve_s=0.0) == replace(two.knot_fallback, solve_s=0.0)


@pytest.mark.slow
@solved_twist_group
def test_the_dense_check_meets_the_programs_own_ground_wrenches_at_its_points(solved_twist):
    """Two computations of the needed centre of pressure at the program's midpoints: the
    program's, from its ground-wrench variables, and the dense check's, from inverse
    dynamics of the sampled spline (differentiated numerically at the dense check's cut-off,
    the ground wrench split by the kinetics): within 0.1 mm, as on the sagittal knots. The
    spline is sampled 24 frames per point interval, so every point is a frame (on the old
    spline the differentiation's error fell with the step: 6e-4, 9e-5 and 1e-5 m at 6, 12 and
    24). Not at the knots: they are the spline's breakpoints, where its acceleration has a
    corner that the smoothing at the cut-off rounds (there the program's value is the exact
    one; the rounding is the dense check's, README)."""
    task, result, _ = solved_twist
    problem = WholeBodyLiftProblem(task, result.options, body=result.motion.body)
    per = 24
    motion, _ = sample_motion(problem, result.z, per * (len(problem.t_points) - 1) + 1)
    cop = analyze_motion(motion, cutoff_hz=DENSE_CUTOFF_HZ).table["cop_support_margin_m"].to_numpy()
    program = np.array([k.cop_margin_m for k in result.knots])
    np.testing.assert_allclose(cop[::per][1::2], program[1::2], atol=1e-4)


@pytest.mark.slow
@solved_twist_group
def test_twist_trajopt_is_balanced_within_strength_at_its_points(solved_twist):
    """Solved; by the project's own inverse dynamics of the sampled motion (independent of the
    program's ground wrenches): the needed centre of pressure at least 1 cm inside the feet
    at every frame, zero floating-base residual; the program's torques within the strength
    fraction at every point (re-evaluated from the solution)."""
    task, result, sim = solved_twist
    assert result.formulation == "whole-body"
    assert result.success, result.describe_failure()
    kin = analyze_motion(sim.motion).table
    assert kin["cop_support_margin_m"].min() >= 0.01
    assert kin["residual_moment_Nm"].abs().max() < 1e-6
    for report in result.knots:
        assert report.torque_ratio.max() <= result.options.strength_fraction + 1e-6


@pytest.mark.slow
@solved_twist_group
def test_twist_trajopt_meets_the_acceptance_at_every_frame_by_its_own_accelerations(solved_twist):
    """The issue's acceptance between the points too, by the dense check (the spline's own
    accelerations at 400 samples, inverse dynamics independent of the program): the needed
    centre of pressure at least 1 cm inside the feet and no joint above its strength. Why it
    can hold between the points: the acceleration is linear between the spline's breakpoints,
    which are the knots, so it peaks at the points; the program keeps the CoP 2 cm inside and
    the torques at 0.97 of strength there. Also by the 6 Hz kinetics written with the motion."""
    _, result, _ = solved_twist
    assert result.dense.min_cop_support_margin_m >= 0.01
    for joint, ratio in result.dense.peak_torque_ratio.items():
        assert ratio <= 1.0, joint
    for joint, ratio in result.peak_torque_ratio.items():
        assert ratio <= 1.0, joint


@pytest.mark.slow
@solved_twist_group
def test_twist_trajopt_carries_the_box_from_start_to_end_pose(solved_twist):
    """The box starts at its start pose and ends at its end pose turned 45 degrees (to the
    acceptance check's 1e-5 m and rad), at rest.
    By a separate plant at every frame: the right foot where it stood (to 1e-9 m: the pelvis
    is placed by it) and the left heel and toe where they stood (to 1e-9 m: the left leg
    follows the pelvis in closed form, between the program's points too); at the points
    (even frames) the grips at the handles of the written box pose, to 1e-5 m, and everywhere
    within the per-frame checks' 1 mm."""
    task, result, sim = solved_twist
    load = sim.motion.load
    tol = ROW_TOL["box"]  # the acceptance check's, m and rad (SNOPT's own 1e-6 when it certifies)
    np.testing.assert_allclose(load.p_WLoad[0], task.start_box_position_m, atol=tol)
    np.testing.assert_allclose(load.p_WLoad[-1], task.end_box_position_m, atol=tol)
    assert load.yaw_rad[0] == pytest.approx(0.0, abs=tol)
    assert load.yaw_rad[-1] == pytest.approx(np.radians(task.twist_deg), abs=tol)
    v = sim.v_columns
    assert np.abs(v[0]).max() < 1e-9 and np.abs(v[-1]).max() < 1e-9
    sc = build_scene(SceneDescription.of_task(task, sim.motion.body).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    plant.SetPositions(ctx, sc.q_standing)
    points = {s: [f"{p}_{s}" for p in ("heel", "toe")] for s in ("r", "l")}
    standing = {s: np.array([plant.GetFrameByName(n).CalcPoseInWorld(ctx).translation() for n in names])
                for s, names in points.items()}
    handles = {"r": np.asarray(task.load.p_BoxHandleR), "l": np.asarray(task.load.p_BoxHandleL)}
    errors = []
    for q, p_box, yaw in zip(sim.motion.q, load.p_WLoad, load.yaw_rad):
        plant.SetPositions(ctx, q)
        feet = {s: np.abs(np.array([plant.GetFrameByName(n).CalcPoseInWorld(ctx).translation() for n in names])
                          - standing[s]).max() for s, names in points.items()}
        R = Rotation.from_euler("z", yaw).as_matrix()
        grips = max(np.linalg.norm(plant.GetFrameByName(f"grip_{side}").CalcPoseInWorld(ctx).translation()
                                   - p_box - R @ h) for side, h in handles.items())
        errors.append((feet["r"], feet["l"], grips))
    errors = np.array(errors)
    assert errors[:, 0].max() < 1e-9
    assert errors[:, 1].max() < 1e-9  # the left foot at every frame (its leg in closed form)
    assert errors[::2, 2].max() < 1e-5  # the grips at every point
    assert errors[:, 2].max() < 1e-3


@pytest.mark.slow
@solved_twist_group
def test_a_failed_whole_body_solve_is_solved_again_at_more_knots(solved_twist, monkeypatch):
    """The fallback's bookkeeping, with the solve at given knots stubbed by the suite's solved
    twist (failed by one violated row at the requested knots): the lift is solved again at
    FALLBACK_KNOTS_ADDED more knots from the one warm start; the result is that solve's, and
    the failure (knots, worst row, seconds) is in it, in summary.json's numbers (its solve
    time counts both solves) and in the console line. A solve that succeeds, or a call without
    ``fallback``, is not retried."""
    task, solved, _ = solved_twist
    report = replace(solved.knots[3], violated=(("dynamics[7]", 0.02),))
    failed = replace(solved, options=TrajoptOptions(whole_body_knots=10),
                     knots=solved.knots[:3] + (report,) + solved.knots[4:], solve_s=40.0)
    assert not failed.success
    calls = []

    def solve_at(task, options, frames, restarts, start):
        calls.append((options.whole_body_knots, start))
        return (failed if len(calls) == 1 else replace(solved, options=options, solve_s=60.0)), None, None

    monkeypatch.setattr(whole_body_solve, "warm_start_motion", lambda task, body, posture: object())
    monkeypatch.setattr(whole_body_solve, "_solve_at", solve_at)
    result = solve_whole_body(task, TrajoptOptions(whole_body_knots=10))
    assert [k for k, _ in calls] == [10, 10 + FALLBACK_KNOTS_ADDED]
    assert calls[0][1] is calls[1][1]
    assert result.success and result.knots_used == 10 + FALLBACK_KNOTS_ADDED
    assert result.knot_fallback.knots == 10 and result.knot_fallback.violated == ((3, "dynamics[7]", 0.02),)
    summary = result.summary()
    assert summary["knots"] == 12 and summary["control_points"] == 14
    assert summary["solve_s"] == pytest.approx(100.0) and summary["knot_fallback"]["solve_s"] == 40.0
    assert "at 10 knots it failed in 40.0 s" in result.describe()

    calls.clear()
    assert solve_whole_body(task, TrajoptOptions(whole_body_knots=10), fallback=False) is failed
    calls.clear()
    monkeypatch.setattr(whole_body_solve, "_solve_at", lambda *a: calls.append(a) or (solved, None, None))
    assert solve_whole_body(task, TrajoptOptions(whole_body_knots=10)) is solved and len(calls) == 1


class _PointsStub:
    """What the refinement reads of a problem: its task, options, point times and extra points."""

    def __init__(self, task, options, extra=()):
        self.task, self.options, self.extra_points_s = task, options, tuple(extra)
        regular = np.linspace(0.0, task.duration_s, 2 * options.whole_body_knots - 1)
        self.t_points = np.concatenate([regular, self.extra_points_s])


@pytest.mark.slow
@solved_twist_group
def test_a_solve_that_fails_between_its_points_is_refined_there(solved_twist, monkeypatch):
    """The refinement's bookkeeping, with the solves stubbed by the suite's solved twist: a
    solved lift whose dense check fails at two instants is solved again from its own solution
    with a point at each (one within 1 ms of a point already there adds none); the refined
    result is returned with the unrefined dense check and both solves' seconds; a refined
    solve that fails leaves the unrefined result, with the failure said; a lift whose dense
    check passes, or refinements=0, runs no refinement."""
    task, solved, _ = solved_twist
    options = solved.options
    regular = np.linspace(0.0, task.duration_s, 2 * options.whole_body_knots - 1)
    failing = replace(solved.dense, min_cop_support_margin_m=-0.05, failing_s=(0.4137, float(regular[5]) + 5e-4))
    first = replace(solved, dense=failing, solve_s=100.0)
    assert first.success and not first.dense.passes
    calls = []

    def solve_at(task, options, frames, restarts, start, extra_points_s=(), previous=None):
        calls.append((tuple(extra_points_s), previous))
        if previous is None:
            return first, _PointsStub(task, options), "x0"
        return refined_result, _PointsStub(task, options, extra_points_s), "x1"

    monkeypatch.setattr(whole_body_solve, "warm_start_motion", lambda task, body, posture: object())
    monkeypatch.setattr(whole_body_solve, "_solve_at", solve_at)
    refined_result = replace(solved, solve_s=30.0)
    result = solve_whole_body(task, options)
    assert [extra for extra, _ in calls] == [(), (0.4137,)]
    assert calls[1][1][1] == "x0"  # from the unrefined solution
    assert result.refinement.points_s == (0.4137,) and result.refinement.unrefined is failing
    assert result.total_solve_s == pytest.approx(130.0)
    summary = result.summary()
    assert summary["solve_s"] == pytest.approx(130.0) and summary["point_refinement"]["points_s"] == [0.4137]
    assert "1 point(s) added at t = 0.414 s" in result.describe()

    calls.clear()
    report = replace(solved.knots[3], violated=(("dynamics[7]", 0.02),))
    refined_result = replace(solved, knots=solved.knots[:3] + (report,) + solved.knots[4:], solve_s=30.0)
    kept = solve_whole_body(task, options)
    assert len(calls) == 2 and kept.success and kept.dense is failing
    assert kept.refinement.points_s == () and kept.total_solve_s == pytest.approx(130.0)
    assert "the refined solve failed" in kept.describe()

    calls.clear()
    assert solve_whole_body(task, options, refinements=0) is first and len(calls) == 1
    monkeypatch.setattr(whole_body_solve, "_solve_at", lambda *a, **k: calls.append(a) or (solved, None, None))
    assert solve_whole_body(task, options) is solved


def test_failing_instants_are_the_worst_of_each_failing_run():
    """Runs of samples below the CoP margin or above strength (beyond its tolerance), each
    reported at its worst sample; a sample without a CoP fails; one at strength does not."""
    t = np.arange(10) * 0.1
    cop = np.array([0.02, 0.005, 0.0, 0.02, 0.02, 0.02, 0.02, np.nan, 0.02, 0.02])
    ratio = np.array([0.5, 0.5, 0.5, 1.0005, 1.1, 1.2, 0.5, 0.5, 0.5, 1.0])
    assert failing_instants(t, cop, ratio) == tuple(t[[2, 5, 7]])
    assert failing_instants(t, np.full(10, 0.05), np.full(10, 0.9)) == ()


class _StepEngine:
    """A solver stand-in: each solve returns its start plus one, a success by its own verdict."""

    def __init__(self):
        self.starts = []

    def Solve(self, prog, guess, settings):
        self.starts.append(float(guess[0]))
        x = np.asarray(guess, float) + 1.0

        class Result:
            def GetSolution(self):
                return x

            def is_success(self):
                return True
        return Result()


def test_a_solve_is_restarted_from_where_it_stopped_until_accepted():
    """solve_with_restarts: each restart starts where the last solve stopped, the solves stop
    at the first accepted result, and never exceed ``restarts`` + 1; without ``accept`` the
    solver's own success ends them (the symmetric lifts' rule)."""
    engine = _StepEngine()
    result, attempts, _ = solve_with_restarts(engine, None, np.zeros(1), None, 5,
                                              accept=lambda r: r.GetSolution()[0] >= 3.0)
    assert attempts == 3 and result.GetSolution()[0] == 3.0 and engine.starts == [0.0, 1.0, 2.0]
    engine = _StepEngine()
    _, attempts, _ = solve_with_restarts(engine, None, np.zeros(1), None, 2, accept=lambda r: False)
    assert attempts == 3 and engine.starts == [0.0, 1.0, 2.0]
    engine = _StepEngine()
    _, attempts, _ = solve_with_restarts(engine, None, np.zeros(1), None, 2)
    assert attempts == 1


@pytest.mark.slow
@solved_twist_group
def test_twist_trajopt_keeps_the_arms_in_listings_plane(solved_twist):
    """At every point of the program (the even frames) the upper arms' rotation vectors
    (from a separate plant and scipy's rotation log) have no torsion about the hanging arm's
    axis: Listing's plane, the default shoulder law, holds in the whole-body problem too."""
    task, result, sim = solved_twist
    sc = build_scene(SceneDescription.of_task(task, sim.motion.body).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    for q in sim.motion.q[::2]:
        plant.SetPositions(ctx, q)
        for s in ("r", "l"):
            R = plant.CalcRelativeTransform(ctx, plant.GetFrameByName("trunk"),
                                            plant.GetFrameByName(f"upper_arm_{s}")).rotation().matrix()
            r = Rotation.from_matrix(R).as_rotvec()
            axis = plant.GetJointByName(f"shoulder_{s}_rotation").revolute_axis()
            assert abs(r @ axis) < 1e-4


@pytest.mark.slow
@solved_twist_group
def test_kinetics_least_effort_split_is_a_better_split_the_program_allows(solved_twist):
    """At every program point (frame 2c of the resample) the program's own torques and feet's
    wrenches give the generalized forces without ground forces, tau_free = tau + B w (B the
    feet's generalized-force maps at that posture, by the kinetics' plant). The kinetics'
    least-effort split of that tau_free, with the program's cones (its CoP margin), is a
    realizable split there: it supplies the same ground wrench (to 1e-6 N), each foot's share
    inside the program's cone (to 1e-6 of body weight), no torque above its strength (the
    split has no strength bound: one joint may go past the program's strength fraction while
    the sum falls); and it needs no more leg effort than the program's own split. (Not equal:
    SNOPT's stop is not optimal in the feet's wrenches; the kinetics report the motion's
    loads with the better split.)"""
    task, result, sim = solved_twist
    kin = KineticsModel(sim.motion.body)
    split = kin.least_effort()
    nv = kin.plant.num_velocities()
    strengths = joint_strengths(task.subject, JOINT_NAMES)
    bw = kin.total_mass_kg * np.linalg.norm(kin.g_W)

    def leg_effort(tau):
        return sum((t / s.limit_for(t)) ** 2 for s, t in zip(strengths, tau[kin.v_joint])
                   if s.joint.startswith(("hip", "knee", "ankle")))

    for c, report in enumerate(result.knots):
        kin.kinematics(sim.motion.q[2 * c], np.zeros(nv), np.zeros(nv))  # the point's posture
        feet = kin.foot_wrench_maps(margin_m=result.options.cop_margin_m)
        B = np.hstack([b for _, b in feet])
        w_prog = report.foot_wrenches.reshape(-1)
        tau_prog = np.zeros(nv)
        tau_prog[kin.v_joint] = report.torque_Nm
        tau_free = tau_prog + B @ w_prog
        shares = split.split(tau_free, feet)
        assert shares is not None, c
        w_qp = np.concatenate([cn.wrench_C(F, cop, tz) for (cn, _), (_, F, cop, tz) in zip(feet, shares)])
        tau_qp = tau_free - B @ w_qp
        assert np.abs(tau_qp[kin.v_pelvis:kin.v_pelvis + 6]).max() < 1e-6, c
        for k, (contact, _) in enumerate(feet):
            assert np.all(contact.cone() @ w_qp[6 * k:6 * k + 6] <= 1e-6 * bw), (c, contact.side)
        for s, t in zip(strengths, tau_qp[kin.v_joint]):
            assert abs(t) <= s.limit_for(t), (c, s.joint)
        assert leg_effort(tau_qp) <= leg_effort(tau_prog) + 1e-9, c
