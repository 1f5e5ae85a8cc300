"""Step and carry tasks with the per-frame IK (issue 12): the walk, the feet, the pelvis, the
box and the kinetics with the contact schedule, measured on the solved motion with a plant
of its own (the kinetics model's), not read back from the IK's constraints."""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from mmh_drake.analysis.niosh_lifting_equation import lift_geometry_from_task
from mmh_drake.body.geometry import body_geometry
from mmh_drake.body.joints import CSV_POSITION_COLUMNS
from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.dynamics.inverse_dynamics import KineticsModel
from mmh_drake.dynamics.smoothing import smooth_derivatives
from mmh_drake.errors import TaskFileError
from mmh_drake.io.footprints_files import footprint_array, read_footprints
from mmh_drake.io.simulation_files import write_outputs
from mmh_drake.motion.columns import unwrap_pelvis_angles
from mmh_drake.planning.gait import plan_footsteps
from mmh_drake.planning.walk_path import SOLE_POINTS, plan_walk
from mmh_drake.simulation.simulate import simulate_task
from mmh_drake.tasks.loader import load_task
from mmh_drake.tasks.variants import vary_task
from mmh_drake.viz.meshcat import animate_motion, start_quiet_meshcat

#: The feet must not slide and must not sink (m): the issue's 1 mm.
SLIDE_TOL_M = 1e-3
#: A sole point this close to the floor counts as touching it (m).
TOUCH_M = 1e-3
STEP_TASKS = ("step_fast_10lb", "step_fast_20lb", "step_slow_10lb", "step_slow_20lb")
WALKING_TASKS = STEP_TASKS + ("carry_slow_20lb",)


def sole_points(motion):
    """{(side, point): (N, 3)} sole points in W by forward kinematics on the kinetics
    model's plant (built apart from the IK's scene)."""
    kin = KineticsModel(motion.body)
    plant = kin.plant
    ctx = plant.CreateDefaultContext()
    q = kin.columns.to_q(motion.columns)
    out = {(s, n): np.zeros((motion.frames, 3)) for s in "rl" for n in SOLE_POINTS}
    for k in range(motion.frames):
        plant.SetPositions(ctx, q[k])
        for (s, n), arr in out.items():
            arr[k] = plant.GetFrameByName(f"{n}_{s}").CalcPoseInWorld(ctx).translation()
    return out


def check_walk(result):
    """The physics every step and carry motion must show; returns the measured figures."""
    motion, walking = result.motion, result.walking
    assert result.succeeded_frames == result.frames, [r.describe() for r in result.reports if not r.success]
    pts = sole_points(motion)
    lowest = min(p[:, 2].min() for p in pts.values())
    assert lowest > -SLIDE_TOL_M, f"a sole point {lowest * 1e3:.2f} mm below the floor"
    # Stance feet do not slide: over each stretch of contact on one footprint, every sole
    # point touching the floor stays where it touched it horizontally (the foot may roll
    # about it; a point that leaves or reaches the floor moves up or down, not along it).
    contact = motion.foot_contact
    slide = 0.0
    for i, side in enumerate("rl"):
        k = 0
        while k < motion.frames:
            if not contact[k, i]:
                k += 1
                continue
            j = k
            while j + 1 < motion.frames and contact[j + 1, i]:
                j += 1
            for n in SOLE_POINTS:
                p = pts[(side, n)][k:j + 1]
                touching = p[:, 2] < TOUCH_M
                if touching.sum() > 1:
                    first = p[np.flatnonzero(touching)[0]]
                    slide = max(slide, float(np.max(np.linalg.norm(p[touching, :2] - first[:2], axis=1))))
            # Something touches the floor whenever the foot is in contact.
            assert min(pts[(side, n)][k:j + 1, 2].min() for n in SOLE_POINTS) < TOUCH_M
            k = j + 1
    assert slide < SLIDE_TOL_M, f"a stance foot slides {slide * 1e3:.2f} mm"
    # The swing foot clears the floor: at mid-swing its heel and toe are at least 1 cm up
    # (normal minimum toe clearance is 1-2 cm).
    t = motion.time_s
    clearance = []
    for (a, b), f in zip(walking.plan.footsteps.swing_intervals_s(), walking.plan.footsteps.steps_taken):
        k = int(np.argmin(np.abs(t - 0.5 * (a + b))))
        clearance.append(min(pts[(f.foot, "toe")][k, 2], pts[(f.foot, "heel")][k, 2]))
    assert min(clearance) > 0.01, clearance
    # The pelvis rises and falls by 2 to 6 cm per step (measured on the solved motion).
    z = motion.position("pelvis_z")
    exc = walking.walk.excursions_m(motion.time_s, z)
    assert len(exc) >= 1 and np.all((exc >= 0.02) & (exc <= 0.06)), exc
    # The box stays in front of the body while walking, clear of the legs.
    walk = walking.plan.phase == "walk"
    ahead = result.path.p_WBox[walk, 0] - motion.position("pelvis_x")[walk]
    assert np.all(ahead > 0.5 * result.task.load.size_m[0]), ahead.min()
    assert min(r.min_clearance_m for r in result.reports) > result.task.clearance_m - 1e-3
    return {"slide_m": slide, "lowest_m": lowest, "excursions_m": exc, "toe_clearance_m": min(clearance)}


@pytest.fixture(scope="module")
def carry():
    return simulate_task(load_task("carry_slow_20lb"))


@pytest.fixture(scope="module")
def step():
    return simulate_task(load_task("step_slow_20lb"))


def test_step_task_files_complete_the_twelve_conditions():
    tasks = {n: load_task(n) for n in STEP_TASKS}
    for name, t in tasks.items():
        speed, mass = name.split("_")[1:]
        assert t.kind == "step" and t.frames == 100 and t.walk.distance_m == 0.5
        assert t.load.mass_kg == pytest.approx(float(mass[:-2]) * 0.45359237)
        lift = load_task(f"lift_{speed}_{mass}")
        # The same mean load speeds as the lift: durations in the lift's slow/fast ratio.
        ratio = tasks[f"step_slow_{mass}"].duration_s / tasks[f"step_fast_{mass}"].duration_s
        assert ratio == pytest.approx(load_task(f"lift_slow_{mass}").duration_s
                                      / load_task(f"lift_fast_{mass}").duration_s, rel=0.01)
        assert t.workstation.platform.size_m == lift.workstation.platform.size_m
    assert tasks["step_fast_20lb"].walk.speed_m_per_s > tasks["step_slow_20lb"].walk.speed_m_per_s
    carry = load_task("carry_slow_20lb")
    assert carry.kind == "carry" and carry.walk.distance_m >= 3.0 and carry.frames == 100


def test_walk_section_required_and_refused(tmp_path):
    with pytest.raises(TaskFileError, match="walk"):
        vary_task(load_task("lift_slow_20lb"), kind="carry")
    with pytest.raises(TaskFileError, match="walk"):
        vary_task(load_task("step_slow_20lb"), kind="lift")


def test_step_task_walks(step):
    m = check_walk(step)
    g = step.summary()["gait"]
    assert g["steps"] == 2 and g["distance_m"] == 0.5
    assert m["slide_m"] < SLIDE_TOL_M


def test_carry_walks_three_metres(carry):
    check_walk(carry)
    fp = carry.walking.plan.footsteps
    assert fp.distance_m == 3.0
    # The feet stand where the footprints say, at mid single support (the stance heel).
    pts = sole_points(carry.motion)
    t = carry.time_s
    for f in fp.footsteps:
        inside = (t > f.time_on_s) & (t < f.time_off_s)
        flat = [k for k in np.flatnonzero(inside)
                if all(pts[(f.foot, n)][k, 2] < TOUCH_M for n in ("heel", "toe"))]
        assert flat, f
        heel = pts[(f.foot, "heel")][flat[0]]
        assert math.dist(heel[:2], (f.x_m, f.y_m)) < SLIDE_TOL_M


def phase_junction_steps(result):
    """At the two junctions of lift, walk and set-down: (the frame-to-frame steps (2, 29), the
    largest step per column within the phases (29,), the largest joint speed there, rad/s)."""
    t, cols = result.time_s, unwrap_pelvis_angles(result.motion.columns)
    dq = np.abs(np.diff(cols, axis=0))
    phase = result.walking.plan.phase
    junction = np.flatnonzero(phase[1:] != phase[:-1])
    assert len(junction) == 2
    inside = np.ones(len(dq), bool)
    inside[junction] = False
    _, v, _ = smooth_derivatives(t, cols)
    joints = slice(0, len(CSV_POSITION_COLUMNS) - 6)
    return dq[junction], dq[inside].max(axis=0), float(np.abs(v[junction][:, joints]).max())


def test_phases_join_without_jumps(carry):
    """Lift, walk and set-down join at rest: no joint speed at a junction beyond what the
    motion has elsewhere, and no frame-to-frame step larger than the largest inside a phase."""
    steps, inside, speed = phase_junction_steps(carry)
    # A jump would be a step at the junction far beyond any step within the phases.
    assert np.all(steps <= inside + 1e-9)
    # The phases join at rest: at a junction every joint is slower than 1 rad/s.
    assert speed < 1.0


def test_carry_kinetics_single_support_and_balance(carry):
    """Single support: the whole ground reaction on the stance foot. Residual zero, and the
    ground plus load forces balance the rate of change of the total momentum computed from
    the centre-of-mass acceleration (Drake's CoM Jacobian, not the inverse dynamics)."""
    check_contact_schedule_kinetics(carry.motion, min_single_support_frames=10)


def check_contact_schedule_kinetics(motion, min_single_support_frames: int) -> None:
    """The kinetics of a walking motion follow its contact schedule: no force on a swinging
    foot, an upward one on the stance foot, zero residual, and the momentum balance."""
    kin_result = analyze_motion(motion)
    contact = motion.foot_contact
    single = contact.sum(axis=1) == 1
    assert single.sum() >= min_single_support_frames
    for i, side in enumerate("rl"):
        swing = single & ~contact[:, i]
        stance = single & contact[:, i]
        assert np.all(kin_result.foot_forces_W[side][swing] == 0.0)
        assert np.all(kin_result.foot_forces_W[side][stance][:, 2] > 0.0)
    weight = (motion.body.subject.body_mass_kg + motion.load_mass_kg) * 9.81
    assert np.abs(kin_result.residual).max() < 1e-6 * weight
    assert momentum_balance_error(motion, kin_result) < 1e-6 * weight


def momentum_balance_error(motion, kin_result) -> float:
    """The largest |foot forces + load force on the hands - M (a_com - g)| over the frames (N),
    with a_com from Drake's CoM Jacobian at the kinetics' smoothed state."""
    model = KineticsModel(motion.body)
    plant = model.plant
    ctx = plant.CreateDefaultContext()
    pos, vel, acc = smooth_derivatives(motion.time_s, unwrap_pelvis_angles(motion.columns))
    q, v, vd = model.state_from_columns(pos, vel, acc)
    W = plant.world_frame()
    M = plant.CalcTotalMass(ctx)
    g = plant.gravity_field().gravity_vector()
    worst = 0.0
    for k in range(motion.frames):
        plant.SetPositions(ctx, q[k])
        plant.SetVelocities(ctx, v[k])
        J = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, JacobianWrtVariable.kV, W, W)
        a_com = J @ vd[k] + plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, JacobianWrtVariable.kV, W, W)
        F = kin_result.foot_forces_W["r"][k] + kin_result.foot_forces_W["l"][k] + kin_result.hand_force_W[k]
        worst = max(worst, float(np.linalg.norm(F - M * (a_com - g))))
    return worst


def test_outputs_footprints_and_gait(carry, tmp_path):
    paths, summary = write_outputs(carry, tmp_path / "out", html=False)
    names = {p.name for p in paths}
    assert "footprints.csv" in names
    back = read_footprints(tmp_path / "out" / "footprints.csv")
    assert np.allclose(footprint_array(back), footprint_array(carry.walking.plan.footsteps.footsteps), atol=1e-8)
    gait = summary["gait"]
    assert gait["step_length_m"] == pytest.approx(math.sqrt(0.004 * 78.0 * 1.75))
    assert gait["duration_s"] == pytest.approx(carry.time_s[-1])
    assert all(0.02 <= e <= 0.06 for e in gait["pelvis_excursion_per_step_m"])
    assert "l5s1_compression_N" in summary["peaks"] and {"stance_moments.png", "stance_moments.csv"} <= names
    table = pd.read_csv(tmp_path / "out" / "stance_moments.csv")
    assert np.array_equal(table[["contact_r", "contact_l"]].to_numpy(), carry.motion.foot_contact)
    kin = pd.read_csv(tmp_path / "out" / "kinetics.csv")
    assert np.allclose(table["knee_r_flexion_moment_Nm"], kin["knee_r_flexion_moment_Nm"], rtol=1e-5, atol=1e-3)
    # Single-support peaks of the stance legs: both legs stand alone, hip, knee and ankle.
    peaks = gait["single_support_peaks"]
    assert set(peaks) == {"r", "l"} and all(set(p) == {"hip", "knee", "ankle"} for p in peaks.values())
    single = carry.motion.foot_contact.sum(axis=1) == 1
    t_single = carry.time_s[single]
    assert all(min(abs(t_single - j["time_s"])) < 1e-9 for p in peaks.values() for j in p.values())


def test_animation_draws_the_footprints(carry):
    meshcat = start_quiet_meshcat()
    animate_motion(carry.motion, carry.scene, meshcat=meshcat, footsteps=carry.walking.plan.footsteps.footsteps)
    n = len(carry.walking.plan.footsteps.footsteps)
    assert all(meshcat.HasPath(f"footprints/{k:02d}_{f.foot}")
               for k, f in enumerate(carry.walking.plan.footsteps.footsteps)) and n >= 8


@pytest.mark.slow
@pytest.mark.parametrize("subject", range(1, 11))
@pytest.mark.parametrize("task", WALKING_TASKS)
def test_all_subjects_walk(task, subject):
    check_walk(simulate_task(load_task(task, subject)))


def standing_points(g):
    """The standing sole points and ankles of a geometry's feet, from its dimensions alone."""
    out = {}
    for side, sign in (("r", -1.0), ("l", 1.0)):
        y = sign * g.hip_half_width_m
        a = g.heel_behind_ankle_m
        out[side] = {"heel": np.array([0.0, y, 0.0]), "toe": np.array([g.foot_length_m, y, 0.0]),
                     "sole_lateral": np.array([a, y + sign * 0.5 * g.foot_width_m, 0.0]),
                     "sole_medial": np.array([a, y - sign * 0.5 * g.foot_width_m, 0.0]),
                     "ankle": np.array([a, y, g.ankle_height_m])}
    return out


def test_pelvis_path_of_a_long_walk():
    """The original's pelvis: nearly constant forward speed in steady walking, highest in
    single support, lowest in double support, rising and falling 2-6 cm per step."""
    g = body_geometry(load_task("default").subject)
    plan = plan_footsteps(6.0, 1.75, 1.3, 0.0, half_step_width_m=g.hip_half_width_m)
    walk = plan_walk(plan, standing_points(g), g.p_WPelvis_standing, thigh_m=g.segments["thigh"].length_m,
                     shank_m=g.segments["shank"].length_m, hip_half_width_m=g.hip_half_width_m)
    hs = plan.heel_strike_times_s
    t = np.linspace(hs[1], hs[4], 600)  # three steady steps, away from the start and the end
    v = walk.pelvis_position(t, 1)[:, 0]
    assert np.all(np.abs(v / plan.gait.speed_m_per_s - 1.0) < 0.05), (v.min(), v.max())
    z = walk.pelvis_position(t)[:, 2]
    ds = plan.double_support_intervals_s()
    in_ds = np.any((t[:, None] >= ds[:, 0]) & (t[:, None] <= ds[:, 1]), axis=1)
    for a, b in zip(hs[1:4], hs[2:5]):  # each step period: heel strike to heel strike
        k = (t >= a) & (t < b)
        assert in_ds[k][np.argmin(z[k])] and not in_ds[k][np.argmax(z[k])]
    exc = walk.excursions_m()
    assert np.all((exc >= 0.02) & (exc <= 0.06)), exc


def test_niosh_destination_is_measured_where_the_walk_ends():
    """The step condition sets the box down one step further, from one step further: its
    destination H, V and A are the lift's (same box relative to the feet), its origin too."""
    step, lift = (lift_geometry_from_task(load_task(n)) for n in ("step_slow_20lb", "lift_slow_20lb"))
    assert step.horizontal_destination_m == pytest.approx(lift.horizontal_destination_m, abs=1e-9)
    assert step.vertical_destination_m == pytest.approx(lift.vertical_destination_m, abs=1e-9)
    assert step.horizontal_origin_m == pytest.approx(lift.horizontal_origin_m, abs=1e-9)
