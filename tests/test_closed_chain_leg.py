"""The closed-chain leg: six joint angles in closed form from the pelvis pose, checked against
Drake's forward kinematics of the same plant."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from mmh_drake.scene.builder import SceneDescription, build_scene
from mmh_drake.tasks.loader import load_task
from mmh_drake.trajopt.closed_chain_leg import MIN_KNEE_FLEXION_RAD, ClosedChainLeg
from mmh_drake.trajopt.foot_rooted import FootRootedPositions


@pytest.fixture(scope="module")
def worker():
    sc = build_scene(SceneDescription.of_task(load_task("twist_slow_20lb")).worker_only())
    return sc


def _set(plant, q, names, values):
    for n, v in zip(names, values):
        q[plant.GetJointByName(n).position_start()] = v


def test_closed_leg_angles_are_those_that_placed_the_foot(worker):
    """Random pelvis poses and left-leg angles (knee flexed): Drake's forward kinematics places
    the foot; the closed form recovers the six angles from the pelvis and foot poses alone."""
    plant, ctx = worker.plant, worker.plant_context
    rng = np.random.default_rng(0)
    leg0 = ClosedChainLeg.of_plant(plant, ctx, "l")
    index = [plant.GetJointByName(n).position_start() for n in leg0.joint_names()]
    lo = np.radians([-30, -40, -40, np.degrees(MIN_KNEE_FLEXION_RAD) + 1.0, -45, -14])  # knee beyond its least
    hi = np.radians([115, 28, 40, 130, 18, 34])
    for _ in range(100):
        q = worker.q_standing.copy()
        q[:6] += rng.normal(0.0, 0.2, 6)
        q[index] = rng.uniform(lo, hi)
        plant.SetPositions(ctx, q)
        leg = ClosedChainLeg.of_plant(plant, ctx, "l")
        X_WP = plant.GetFrameByName("pelvis").CalcPoseInWorld(ctx)
        angles = leg.angles(X_WP.rotation().matrix(), X_WP.translation())
        np.testing.assert_allclose(angles, q[index], atol=1e-10)
        assert leg.reach_cosine(X_WP.rotation().matrix(), X_WP.translation()) == pytest.approx(np.cos(q[index[3]]))


def test_out_of_reach_the_knee_stays_at_its_least_flexion(worker):
    """The pelvis raised so the foot is out of reach: the knee is held at the least flexion and
    the reach cosine says by how much (above its bound)."""
    plant, ctx = worker.plant, worker.plant_context
    plant.SetPositions(ctx, worker.q_standing)
    leg = ClosedChainLeg.of_plant(plant, ctx, "l")
    X_WP = plant.GetFrameByName("pelvis").CalcPoseInWorld(ctx)
    p = X_WP.translation() + [0.0, 0.0, 0.05]
    assert leg.angles(X_WP.rotation().matrix(), p)[3] == pytest.approx(MIN_KNEE_FLEXION_RAD, abs=1e-12)
    assert leg.reach_cosine(X_WP.rotation().matrix(), p) > 1.0


def test_to_the_straight_knee_the_angles_are_those_that_placed_the_foot(worker):
    """Left-leg angles with the knee flexed less than the program's least flexion, but not
    straight: followed to the straight knee, the closed form recovers them (Drake's forward
    kinematics placed the foot), where the program's leg holds the knee at its least flexion."""
    plant, ctx = worker.plant, worker.plant_context
    rng = np.random.default_rng(3)
    leg0 = ClosedChainLeg.of_plant(plant, ctx, "l")
    index = [plant.GetJointByName(n).position_start() for n in leg0.joint_names()]
    for knee in np.radians([0.5, 2.0, 4.0, 4.9]):
        q = worker.q_standing.copy()
        q[:6] += rng.normal(0.0, 0.2, 6)
        q[index] = np.radians(rng.uniform([-30, -40, -40, 0, -45, -14], [115, 28, 40, 0, 18, 34]))
        q[index[3]] = knee
        plant.SetPositions(ctx, q)
        leg = ClosedChainLeg.of_plant(plant, ctx, "l")
        X_WP = plant.GetFrameByName("pelvis").CalcPoseInWorld(ctx)
        R, p = X_WP.rotation().matrix(), X_WP.translation()
        np.testing.assert_allclose(leg.angles(R, p, to_straight_knee=True), q[index], atol=1e-8)
        assert leg.angles(R, p)[3] == pytest.approx(MIN_KNEE_FLEXION_RAD, abs=1e-12)


@pytest.fixture(scope="module")
def rooted(worker):
    """Both feet rooted; the legs start flexed alike, so the left foot is within reach."""
    plant = worker.plant
    q = worker.q_standing.copy()
    for s in ("r", "l"):
        _set(plant, q, [f"hip_{s}_flexion", f"knee_{s}_flexion", f"ankle_{s}_dorsiflexion"],
             np.radians([25.0, 45.0, 20.0]))
    # Standing on the model's own feet: the pelvis placed by the right foot.
    r = FootRootedPositions(plant, plant.ToAutoDiffXd(), worker.q_standing, "foot_r", closed_leg="l")
    return r, r.joint_coordinates(q)


def test_rooted_positions_hold_both_feet_at_every_posture(worker, rooted):
    """Joint coordinates perturbed around a flexed stance: by forward kinematics of the full q
    both feet's soles stay where they stood, to rounding."""
    r, qj0 = rooted
    plant, ctx = worker.plant, worker.plant_context
    plant.SetPositions(ctx, worker.q_standing)
    frames = [plant.GetFrameByName(f"{p}_{s}") for s in ("r", "l") for p in ("heel", "toe", "sole_lateral")]
    standing = np.array([f.CalcPoseInWorld(ctx).translation() for f in frames])
    rng = np.random.default_rng(1)
    for _ in range(30):
        qj = qj0 + rng.normal(0.0, 0.05, len(qj0))
        q = r.positions(qj)
        X_WP = r.pelvis_pose(qj)
        assert r.leg.reach_cosine(X_WP.rotation().matrix(), X_WP.translation()) < r.leg.max_reach_cosine()
        plant.SetPositions(ctx, q)
        feet = np.array([f.CalcPoseInWorld(ctx).translation() for f in frames])
        np.testing.assert_allclose(feet, standing, atol=1e-12)


def test_closed_leg_rates_and_gradients_are_the_paths_derivatives(rooted):
    """The rates of the derived positions (the pelvis and the closed leg) equal central
    differences of the positions along q_j(t) with a much larger step; their AutoDiff
    gradients equal finite differences."""
    r, qj0 = rooted
    rng = np.random.default_rng(2)
    qd, qdd = rng.normal(0.0, 0.5, len(qj0)), rng.normal(0.0, 2.0, len(qj0))
    q, v, a = r.rates(qj0, qd, qdd)
    h = 1e-3

    def path(t):
        return r.positions(qj0 + qd * t + 0.5 * qdd * t * t)

    np.testing.assert_allclose(v, (path(h) - path(-h)) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(a, (path(h) - 2 * q + path(-h)) / (h * h), atol=1e-3)
    J = ExtractGradient(r.positions(InitializeAutoDiff(qj0).reshape(-1)))
    np.testing.assert_allclose(ExtractValue(r.positions(InitializeAutoDiff(qj0).reshape(-1))).reshape(-1), q,
                               atol=1e-14)
    eps = 1e-6
    fd = np.column_stack([(r.positions(qj0 + eps * e) - r.positions(qj0 - eps * e)) / (2 * eps)
                          for e in np.eye(len(qj0))])
    np.testing.assert_allclose(J, fd, atol=1e-7)


def test_followed_to_the_straight_knee_a_motion_keeps_both_feet_and_its_rates(worker):
    """A stance whose left knee needs 3 degrees, less than the program's least flexion (the
    right knee at 3 degrees, the legs otherwise straight): followed to the straight knee,
    both feet stay where they stood (Drake's forward kinematics) and the derived positions'
    rates are the path's derivatives, as within the least flexion. Held at the least
    flexion, the left foot leaves its place."""
    plant, ctx = worker.plant, worker.plant_context
    r = FootRootedPositions(plant, plant.ToAutoDiffXd(), worker.q_standing, "foot_r", closed_leg="l")
    q = worker.q_standing.copy()
    _set(plant, q, ["knee_r_flexion"], [np.radians(3.0)])
    qj = r.joint_coordinates(q)
    plant.SetPositions(ctx, worker.q_standing)
    frames = [plant.GetFrameByName(f"{p}_l") for p in ("heel", "toe", "sole_lateral")]
    standing = np.array([f.CalcPoseInWorld(ctx).translation() for f in frames])

    def left_foot_error(q_full):
        plant.SetPositions(ctx, q_full)
        return np.abs(np.array([f.CalcPoseInWorld(ctx).translation() for f in frames]) - standing).max()

    straight = r.positions(qj, leg_to_straight_knee=True)
    knee_l = plant.GetJointByName("knee_l_flexion").position_start()
    assert 0.0 < straight[knee_l] < MIN_KNEE_FLEXION_RAD
    assert left_foot_error(straight) < 1e-12
    assert left_foot_error(r.positions(qj)) > 1e-5  # held at 5 degrees: the foot off by the excess
    rng = np.random.default_rng(4)
    qd, qdd = rng.normal(0.0, 0.2, len(qj)), rng.normal(0.0, 1.0, len(qj))
    q0, v, a = r.rates(qj, qd, qdd, leg_to_straight_knee=True)
    h = 1e-3

    def path(t):
        return r.positions(qj + qd * t + 0.5 * qdd * t * t, leg_to_straight_knee=True)

    def first(step):
        return (path(step) - path(-step)) / (2 * step)

    def second(step):
        return (path(step) - 2 * q0 + path(-step)) / (step * step)

    # Near the straight knee the path's higher derivatives are large (the knee moves 19 times
    # faster than the hip-ankle distance's cosine at 3 degrees): the references are Richardson
    # extrapolations of two steps (error of order h^4), and the rates' own central differences
    # at RATE_STEP_S (0.1 h) are off by about 1e-2 of a single step-h difference's 0.6 %.
    np.testing.assert_allclose(v, (4.0 * first(h / 2) - first(h)) / 3.0, rtol=2e-4, atol=1e-6)
    np.testing.assert_allclose(a, (4.0 * second(h / 2) - second(h)) / 3.0, rtol=2e-4, atol=1e-4)
