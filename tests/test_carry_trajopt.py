"""Step and carry tasks with ``--method trajopt`` (issue 12): the handling phases optimized,
the walk dynamically balanced by its CoM program, checked on the solved motion by the
project's whole-body inverse dynamics and by forward kinematics on the kinetics model's plant
(not by the program's own rows)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mmh_drake.body.geometry import body_geometry
from mmh_drake.body.joints import CSV_POSITION_COLUMNS
from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.errors import InputError
from mmh_drake.planning.carry_path import plan_walking_task
from mmh_drake.planning.gait import plan_footsteps
from mmh_drake.planning.walk_path import SOLE_POINTS, plan_walk
from mmh_drake.tasks.loader import load_task
from mmh_drake.dynamics.smoothing import smooth_derivatives
from mmh_drake.scene.support import polygon_margin
from mmh_drake.trajopt.walk_com import (GRAVITY_MPS2, ROLLING_PATCH_FRACTION, FrameSampling, foot_support,
                                        plan_com_path, support_region)
from mmh_drake.trajopt.walking import (HOLD_PELVIS_PITCH_MAX_RAD, WALK_COP_MARGIN_M, solve_walking_trajopt,
                                       walking_simulation_result)
from mmh_drake.trajopt.problem import TrajoptOptions
from test_carry import check_contact_schedule_kinetics, check_walk, phase_junction_steps, standing_points

#: The issue's acceptance: the needed centre of pressure at least this far inside the feet (m).
COP_MARGIN_M = 0.01

#: The tests of each solved walk share one xdist worker, so each walk is solved once.
step_group = pytest.mark.xdist_group("solved_step")
carry_group = pytest.mark.xdist_group("solved_carry")


@pytest.fixture(scope="module")
def step():
    result = solve_walking_trajopt(load_task("step_slow_20lb"))
    assert result.success, result.describe_failure()
    return result


@pytest.fixture(scope="module")
def carry():
    result = solve_walking_trajopt(load_task("carry_slow_20lb"))
    assert result.success, result.describe_failure()
    return result


def _walk(distance_m=1.5):
    g = body_geometry(load_task("default").subject)
    plan = plan_footsteps(distance_m, 1.75, 1.3, 0.0, half_step_width_m=g.hip_half_width_m, initiation_s=0.5,
                          termination_s=0.5)
    return plan_walk(plan, standing_points(g), g.p_WPelvis_standing, thigh_m=g.segments["thigh"].length_m,
                     shank_m=g.segments["shank"].length_m, hip_half_width_m=g.hip_half_width_m)


def test_com_program_matches_the_point_mass_it_models():
    """The program's CoM path, simulated forward as a point mass at its height over the CoP it
    says it needs (scipy's ODE solver, not the program's differences), reproduces itself; and
    that CoP stays the margin inside the feet in contact."""
    walk = _walk()
    z = 0.95
    c0 = np.array([0.1, 0.0])
    path = plan_com_path(walk, lambda t: z, c0, c0 + [walk.plan.distance_m, 0.0],
                         lambda t: walk.pelvis_position(t)[0, :2] + [0.02, 0.0], margin_m=0.02)
    assert path.shortfall_m < 1e-6
    assert path.support_margin_m[1:-1].min() > 0.02 - 1e-6
    w2 = GRAVITY_MPS2 / z
    t = path.time_s

    def rhs(tk, x):
        p = np.array([np.interp(tk, t, path.zmp_xy[:, i]) for i in range(2)])
        return np.concatenate([x[2:], w2 * (x[:2] - p)])

    # Unstable dynamics: integrate each 0.3 s window from the program's state at its start.
    worst = 0.0
    for a in range(1, len(t) - 31, 30):
        v0 = (path.p_WCom_xy[a + 1] - path.p_WCom_xy[a - 1]) / (t[a + 1] - t[a - 1])
        sol = solve_ivp(rhs, (t[a], t[a + 30]), np.concatenate([path.p_WCom_xy[a], v0]), max_step=1e-3,
                        rtol=1e-9, atol=1e-12)
        worst = max(worst, float(np.linalg.norm(sol.y[:2, -1] - path.p_WCom_xy[a + 30])))
    # The program's second differences on its 10 ms grid against the ODE: well under 1 mm in 0.3 s.
    assert worst < 1e-3, worst


def test_com_program_frame_rows_hold_the_cop_the_kinetics_computes():
    """With frames, the program's CoP rows are the point-mass CoP the kinetics computes: the
    path sampled at the frames, with the frames before and after it, smoothed by the kinetics'
    spline (scipy's, called here on the samples, not the program's operator); that CoP,
    plus the correction, stays the margin inside the feet at every walk frame."""
    walk = _walk()
    c0 = np.array([0.1, 0.0])
    c1 = c0 + [walk.plan.distance_m, 0.0]
    t0, t1 = walk.plan.start_time_s, walk.plan.end_time_s
    dt = 1.0 / 24.0
    t_before = t0 - dt * np.arange(12, 0, -1)  # a standing lead-in (the lift's frames)
    t_walk = np.arange(t0, t1 + 1e-9, dt)
    t_after = t_walk[-1] + dt * np.arange(1, 13)

    def z_of(t):
        return 0.95 + 0.02 * np.sin(2 * np.pi * 1.7 * (t - t0))

    fixed = np.full((len(t_before) + len(t_walk) + len(t_after), 3), np.nan)
    fixed[:len(t_before)] = [c0[0], c0[1], z_of(t0)]
    fixed[len(t_before) + len(t_walk):] = [c1[0], c1[1], z_of(t_walk[-1])]
    frames = FrameSampling(np.concatenate([t_before, t_walk, t_after]), fixed)
    e = np.array([0.01, -0.005])
    path = plan_com_path(walk, z_of, c0, c1, lambda t: walk.pelvis_position(t)[0, :2] + [0.02, 0.0],
                         correction_xy=lambda t: e, margin_m=0.02, frames=frames)
    assert path.shortfall_m < 1e-6
    xyz = fixed.copy()
    w = frames.walk_frames
    xyz[w, 0] = np.interp(t_walk, path.time_s, path.p_WCom_xy[:, 0])
    xyz[w, 1] = np.interp(t_walk, path.time_s, path.p_WCom_xy[:, 1])
    xyz[w, 2] = z_of(t_walk)
    _, _, a = smooth_derivatives(frames.time_s, xyz)
    cop = xyz[w, :2] - (xyz[w, 2] / (GRAVITY_MPS2 + a[w, 2]))[:, None] * a[w, :2]
    np.testing.assert_allclose(path.frame_point_mass_cop_xy, cop, atol=1e-9)
    np.testing.assert_allclose(path.frame_time_s, t_walk)
    margins = [polygon_margin(support_region(walk, tk), p + e) for tk, p in zip(t_walk, cop)]
    assert min(margins) > 0.02 - 1e-6, min(margins)


@pytest.mark.parametrize("name", ["step_slow_20lb", "carry_slow_20lb"])
def test_a_longer_walk_keeps_the_platform_and_the_timing(name):
    """Walking further to reach the platform (a small subject's set-down): the footprints end
    that much further, the set-down's box and platform in the final stance's frame are that
    much closer, so in W they stay where the task has them, and the lift is the same phase."""
    task = load_task(name)
    a = plan_walking_task(task)
    b = plan_walking_task(task, extra_distance_m=0.12)
    assert b.footsteps.distance_m == pytest.approx(a.footsteps.distance_m + 0.12, abs=1e-12)
    assert b.footsteps.footsteps[-1].x_m == pytest.approx(a.footsteps.distance_m + 0.12, abs=1e-12)
    for plan in (a, b):
        end_W = np.asarray(plan.set_down_task.end_box_position_m) + plan.walk_offset_m
        np.testing.assert_allclose(end_W, task.end_box_position_m, atol=1e-12)
        top_W = np.asarray(plan.set_down_task.workstation.platform.top_centre_m) + plan.walk_offset_m
        np.testing.assert_allclose(top_W, task.workstation.platform.top_centre_m, atol=1e-12)
    assert b.lift_task == a.lift_task and b.t_lift_s == a.t_lift_s
    assert b.set_down_task.duration_s == a.set_down_task.duration_s
    with pytest.raises(InputError, match="extra_distance_m"):
        plan_walking_task(task, extra_distance_m=-0.1)


def test_a_rolling_foot_stands_on_the_strip_at_its_pivot():
    walk = _walk()
    t = np.linspace(walk.plan.start_time_s, walk.plan.end_time_s, 400)
    seen = set()
    for tk in t:
        for i, s in enumerate("rl"):
            if not walk.in_contact(tk)[0, i]:
                continue
            pose = walk.foot_pose(s, tk)
            pts = walk.foot_points(s, tk, SOLE_POINTS)
            patch = foot_support(pts, pose.pitch_rad)
            if abs(pose.pitch_rad) < 1e-3:
                continue
            pivot = "toe" if pose.pitch_rad > 0 else "heel"
            seen.add(pivot)
            # The pivot is on the floor, and the strip spans the share of the sole's length from it.
            assert abs(pts[pivot][2]) < 1e-6
            along = (pts["toe"][:2] - pts["heel"][:2]) / np.linalg.norm(pts["toe"][:2] - pts["heel"][:2])
            d = (patch - pts[pivot][:2]) @ along
            length = np.linalg.norm(pts["toe"] - pts["heel"])
            assert np.max(np.abs(d)) == pytest.approx(ROLLING_PATCH_FRACTION * length, abs=1e-9)
    assert seen == {"toe", "heel"}
    # In single support the region is one foot's; in double support it spans both.
    widths = [np.ptp(support_region(walk, tk)[:, 1]) for tk in t]
    assert min(widths) < 0.1 < max(widths)


@step_group
def test_step_walks_with_dynamic_balance(step):
    """Every frame solved, the feet fixed while in contact, and the centre of pressure the
    motion needs, by the inverse dynamics of the whole body, inside the feet in contact at
    every frame -- where the per-frame IK's walk needs it up to 0.8 m outside."""
    sim = walking_simulation_result(step)
    check_walk(sim)
    kin = analyze_motion(sim.motion)
    margin = kin.table["cop_support_margin_m"].to_numpy()
    assert np.nanmin(margin) >= COP_MARGIN_M, np.nanmin(margin)
    assert step.min_cop_support_margin_m == pytest.approx(np.nanmin(margin), abs=1e-9)
    assert max(step.peak_torque_ratio.values()) <= 1.005
    assert max(step.walk_cop_margins_m) >= WALK_COP_MARGIN_M
    # The lift ends, and the walk starts, with the pelvis near upright (its pitch bound).
    hold = step.lift.motion.columns[-1, CSV_POSITION_COLUMNS.index("pelvis_pitch")]
    assert abs(hold) <= HOLD_PELVIS_PITCH_MAX_RAD + 1e-6, hold
    # No joint turns faster between walk frames than joints do in walking: the knee's swing
    # peaks at about 6 rad/s at natural speed (Winter 2009, "Biomechanics and Motor Control of
    # Human Movement", gait data). A walk frame solved far from its neighbours (0.8 rad at
    # 20 frames/s: 16 rad/s) is no motion a body performs.
    m = step.motion
    angles = [i for i, c in enumerate(CSV_POSITION_COLUMNS) if c not in ("pelvis_x", "pelvis_y", "pelvis_z")]
    walk = np.flatnonzero(step.walking.plan.phase == "walk")
    rate = np.abs(np.diff(m.columns[:, angles], axis=0)) / np.diff(m.time_s)[:, None]
    assert rate[walk[0] - 1:walk[-1] + 1].max() <= 10.0


@step_group
def test_step_kinetics_single_support_and_momentum(step):
    """Single support: the whole ground reaction on the stance foot; residual zero; ground and
    load forces balance the rate of change of momentum from Drake's CoM Jacobian."""
    check_contact_schedule_kinetics(step.motion, min_single_support_frames=5)


@step_group
def test_step_phases_join_without_jumps(step):
    """Lift, walk and set-down join at rest. The set-down starts from the sagittal part of
    the posture the walk ends with (both sides alike), so the join may step by the walk's
    small asymmetry: within 1 deg."""
    sim = walking_simulation_result(step)
    steps, inside, speed = phase_junction_steps(sim)
    assert np.all(steps <= inside + math.radians(1.0))
    assert speed < 1.0
    assert step.phase_join_jump_rad < math.radians(1.0)


@carry_group
def test_carry_walks_with_dynamic_balance(carry):
    """The 3 m carry: every frame solved, the stance feet fixed, the needed centre of pressure
    inside the feet in contact at every frame by the whole-body inverse dynamics, one foot
    taking the whole ground reaction in single support, the phases joined at rest, and the
    box kept clear of the body (the per-frame check of every walk frame) although it is
    carried further out than at the hold while walking."""
    sim = walking_simulation_result(carry)
    check_walk(sim)
    kin = analyze_motion(sim.motion)
    assert np.nanmin(kin.table["cop_support_margin_m"].to_numpy()) >= COP_MARGIN_M
    assert carry.walking.plan.footsteps.distance_m >= 3.0
    check_contact_schedule_kinetics(sim.motion, min_single_support_frames=20)
    steps, inside, speed = phase_junction_steps(sim)
    assert np.all(steps <= inside + math.radians(1.0)) and speed < 1.0


@carry_group
@pytest.mark.xfail(strict=True, reason="the carry's walk needs about 2 times the knee's strength (README)")
def test_carry_walk_is_within_strength(carry):
    """Known limitation: the per-frame IK follows the balanced CoM path frame by frame and
    knows nothing of strength; the walk's knee, hip and lumbar moments exceed it."""
    assert max(carry.peak_torque_ratio.values()) <= 1.005


def test_cli_step_trajopt_writes_the_walk(tmp_path):
    out = tmp_path / "step"
    p = subprocess.run([sys.executable, "-m", "mmh_drake.cli.main", "simulate", "step_slow_20lb", "--method",
                        "trajopt", "--out", str(out), "--no-html"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "trajopt" and summary["trajopt_formulation"] == "lift, walk, set-down"
    assert summary["succeeded_frames"] == summary["frames"] == 100
    assert summary["min_cop_support_margin_m"] >= COP_MARGIN_M
    assert {"lift", "set_down"} <= set(summary["phases"]) and summary["gait"]["steps"] == 2
    assert (out / "footprints.csv").exists() and (out / "stance_moments.csv").exists()


def test_walking_trajopt_refuses_a_free_stance_and_a_lift(tmp_path):
    out = tmp_path / "x"
    p = subprocess.run([sys.executable, "-m", "mmh_drake.cli.main", "simulate", "step_slow_20lb", "--method",
                        "trajopt", "--free-stance", "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 2 and not out.exists()
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--free-stance" in lines[0] and "Traceback" not in p.stderr
    with pytest.raises(InputError, match="free_stance"):
        solve_walking_trajopt(load_task("step_slow_20lb"), TrajoptOptions(free_stance=True))
    with pytest.raises(InputError, match="does not walk"):
        solve_walking_trajopt(load_task("lift_slow_20lb"))
