"""The whole-body (3D) trajectory optimization: its pieces against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.scene.builder import SceneDescription, build_scene
from mmh_drake.simulation.simulate import simulate_task
from mmh_drake.tasks.loader import load_task
from mmh_drake.trajopt.contact import FootContact
from mmh_drake.trajopt.floating_base import velocities_and_accelerations
from mmh_drake.trajopt.parametrization import RestSplineBasis
from mmh_drake.trajopt.problem import TrajoptOptions
from mmh_drake.trajopt.simulation_result import simulation_result
from mmh_drake.trajopt.solve import solve_trajopt
from mmh_drake.trajopt.whole_body import WholeBodyLiftProblem
from mmh_drake.trajopt.whole_body_solve import warm_start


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


def _realizable_by_corners(contact: FootContact, w: np.ndarray) -> bool:
    """Is wrench w (in C, about the centre) a sum of corner forces in the pyramids? (LP)"""
    P = contact.corners_C()
    A_eq = np.zeros((6, 12))
    A_ub = []
    for i, p in enumerate(P):
        A_eq[:3, 3 * i:3 * i + 3] = np.eye(3)
        A_eq[3:, 3 * i:3 * i + 3] = [[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]]
        for j in (0, 1):
            for s in (1.0, -1.0):
                row = np.zeros(12)
                row[3 * i + j], row[3 * i + 2] = s, -contact.mu
                A_ub.append(row)
    res = linprog(np.zeros(12), A_ub=np.array(A_ub), b_ub=np.zeros(len(A_ub)), A_eq=A_eq, b_eq=w,
                  bounds=[(None, None), (None, None), (0, None)] * 4, method="highs")
    return res.status == 0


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
        assert in_cone == _realizable_by_corners(c, w), w
        inside += in_cone
    assert 150 < inside < 1350


@pytest.fixture(scope="module")
def twist_problem():
    task = load_task("twist_slow_20lb")
    warm = simulate_task(task, frames=15, keep_going=True)
    problem = WholeBodyLiftProblem(task, TrajoptOptions(whole_body_knots=6), body=warm.motion.body)
    return problem, warm_start(problem, warm.motion)


def test_dynamics_jacobian_equals_full_autodiff(twist_problem):
    """The dynamics rows' Jacobian (AutoDiff in q, qd; mass matrix and contact and grip
    Jacobians for the linear parts) equals the AutoDiff of all 149 inputs, at a perturbed
    warm-start point of a twist."""
    problem, guess = twist_problem
    b = problem.bindings["dynamics_3"]
    x = guess[problem.prog.FindDecisionVariableIndices(b.variables())].copy()
    rng = np.random.default_rng(0)
    x[:3 * problem.nq] += 0.05 * rng.standard_normal(3 * problem.nq)
    x[-(problem.ngrf + 23):] += 10.0 * rng.random(problem.ngrf + 23)
    ref = problem.dynamics_reference(InitializeAutoDiff(x).reshape(-1))
    values, J = problem.dynamics_jacobian(x)
    np.testing.assert_allclose(values, ExtractValue(ref).reshape(-1), atol=1e-12)
    np.testing.assert_allclose(J, ExtractGradient(ref), atol=1e-9 * np.abs(J).max())


def test_warm_start_split_is_inside_the_cones(twist_problem):
    """The warm start's ground wrenches lie in their cones (what the solver starts from)."""
    problem, guess = twist_problem
    for c in range(len(problem.t_points)):
        b = problem.bindings[f"ground_{c}"]
        values = b.evaluator().Eval(guess[problem.prog.FindDecisionVariableIndices(b.variables())])
        assert values.max() <= 1e-6


@pytest.fixture(scope="module")
def solved_twist():
    """The slow 20 lb lift with a 45 degree twist, whole-body trajopt at 8 knots (fewer than
    the default 12: the suite's time), sampled at 60 frames (between knots and midpoints)."""
    task = load_task("twist_slow_20lb")
    result = solve_trajopt(task, TrajoptOptions(whole_body_knots=8), frames=60)
    return task, result, simulation_result(result)


@pytest.mark.slow
def test_twist_trajopt_is_balanced_within_strength(solved_twist):
    """Solved; by the project's own inverse dynamics of the sampled motion (independent of the
    program's ground wrenches): the needed centre of pressure at least 1 cm inside the feet
    at every frame, no joint torque above its strength, zero floating-base residual."""
    task, result, sim = solved_twist
    assert result.formulation == "whole-body"
    assert result.success, result.describe_failure()
    kin = analyze_motion(sim.motion).table
    assert kin["cop_support_margin_m"].min() >= 0.01
    for joint, ratio in result.peak_torque_ratio.items():
        assert ratio <= 1.0, joint
    assert kin["residual_moment_Nm"].abs().max() < 1e-6


@pytest.mark.slow
def test_twist_trajopt_carries_the_box_from_start_to_end_pose(solved_twist):
    """The box starts at its start pose and ends at its end pose turned 45 degrees, at rest;
    at every knot (a separate plant, the spline evaluated there) the grips are at the box's
    handles and the heels and toes where they stood, to 1e-5 m. (Between knots the splines
    of hands, box and feet drift apart by millimetres: the frame reports say by how much.)"""
    task, result, sim = solved_twist
    load = sim.motion.load
    np.testing.assert_allclose(load.p_WLoad[0], task.start_box_position_m, atol=1e-6)
    np.testing.assert_allclose(load.p_WLoad[-1], task.end_box_position_m, atol=1e-6)
    assert load.yaw_rad[0] == pytest.approx(0.0, abs=1e-6)
    assert np.degrees(load.yaw_rad[-1]) == pytest.approx(task.twist_deg, abs=1e-4)
    v = sim.v_columns
    assert np.abs(v[0]).max() < 1e-9 and np.abs(v[-1]).max() < 1e-9
    sc = build_scene(SceneDescription.of_task(task, sim.motion.body).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    plant.SetPositions(ctx, sc.q_standing)
    points = [f"{p}_{s}" for s in ("r", "l") for p in ("heel", "toe")]
    standing = np.array([plant.GetFrameByName(n).CalcPoseInWorld(ctx).translation() for n in points])
    n = result.options.whole_body_knots
    t = np.linspace(0.0, task.duration_s, n)
    B0, _, _ = RestSplineBasis(task.duration_s, n + 4).matrices(t)
    values = B0 @ result.z
    nq = plant.num_positions()
    handles = {"r": np.asarray(task.load.p_BoxHandleR), "l": np.asarray(task.load.p_BoxHandleL)}
    for row in values:
        plant.SetPositions(ctx, row[:nq])
        feet = np.array([plant.GetFrameByName(p).CalcPoseInWorld(ctx).translation() for p in points])
        assert np.abs(feet - standing).max() < 1e-5
        c, s_ = np.cos(row[nq + 3]), np.sin(row[nq + 3])
        R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        for side, h in handles.items():
            grip = plant.GetFrameByName(f"grip_{side}").CalcPoseInWorld(ctx).translation()
            assert np.linalg.norm(grip - row[nq:nq + 3] - R @ h) < 1e-5


@pytest.mark.slow
def test_twist_trajopt_keeps_the_arms_in_listings_plane(solved_twist):
    """At every knot the upper arms' rotation vectors (from a separate plant and scipy's
    rotation log) have no torsion about the hanging arm's axis: Listing's plane, the default
    shoulder law, holds in the whole-body problem too."""
    task, result, sim = solved_twist
    problem_knots = np.linspace(0.0, task.duration_s, result.options.whole_body_knots)
    sc = build_scene(SceneDescription.of_task(task, sim.motion.body).worker_only())
    plant, ctx = sc.plant, sc.plant_context
    B0, _, _ = RestSplineBasis(task.duration_s, result.options.whole_body_knots + 4).matrices(problem_knots)
    q_knots = B0 @ result.z[:, :plant.num_positions()]
    for q in q_knots:
        plant.SetPositions(ctx, q)
        for s in ("r", "l"):
            R = plant.CalcRelativeTransform(ctx, plant.GetFrameByName("trunk"),
                                            plant.GetFrameByName(f"upper_arm_{s}")).rotation().matrix()
            r = Rotation.from_matrix(R).as_rotvec()
            axis = plant.GetJointByName(f"shoulder_{s}_rotation").revolute_axis()
            assert abs(r @ axis) < 1e-4
