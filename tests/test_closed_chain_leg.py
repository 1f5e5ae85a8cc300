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
