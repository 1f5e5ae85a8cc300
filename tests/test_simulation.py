"""The simulate pipeline: every lift/twist task for every subject, checked independently.

The checks (:mod:`helpers.independent_checks`) do not use the IK's own scene or reports.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from mmh_drake.body.anthropometry import Table
from mmh_drake.body.joints import CSV_POSITION_COLUMNS, JOINT_LIMITS_DEG
from mmh_drake.body.model import make_whole_body
from mmh_drake.ik.report import IKFrameError
from mmh_drake.io.simulation_files import OUTPUT_FILES, write_outputs
from mmh_drake.resources import list_tasks
from mmh_drake.motion.columns import PositionColumns
from mmh_drake.simulation.simulate import simulate_task
from mmh_drake.tasks.loader import load_task
from mmh_drake.tasks.schema import ShoulderLawForm
from mmh_drake.tasks.variants import vary_task

from helpers.independent_checks import CLEARANCE_TOL_M, COM_TOL_M, HAND_TOL_M, LIMIT_TOL_RAD, IndependentCheck, check_motion

LIFT_TWIST_TASKS = [t for t in list_tasks() if t.startswith(("lift_", "twist_"))]
SUBJECTS = [str(i) for i in range(1, 11)]
@pytest.mark.slow
@pytest.mark.parametrize("table", ["winter1990", "deleva1996"])
@pytest.mark.parametrize("name", LIFT_TWIST_TASKS)
def test_every_frame_succeeds_for_every_subject(name, table):
    """All frames of the 8 tasks x 10 subjects, with either anthropometric table: hands
    <= 1 mm, clearance >= task - 1 mm, CoM inside the shrunk polygon, joint limits -- each
    measured independently."""
    

    assert len(LIFT_TWIST_TASKS) == 8
    for sid in SUBJECTS:
        task = vary_task(load_task(name, sid), table=Table.parse(table))
        result = simulate_task(task)  # raises IKFrameError on any failed frame
        assert result.frames == task.default_frames == (50 if task.kind == "lift" else 100)
        assert result.succeeded_frames == result.frames
        hand, clearance, com, limit_excess = check_motion(result)
        where = f"{name}, subject {sid}, {table}"
        assert hand.max() <= HAND_TOL_M, where
        assert clearance.min() >= task.clearance_m - CLEARANCE_TOL_M, where
        assert com.min() >= -COM_TOL_M, where
        assert limit_excess <= LIMIT_TOL_RAD, where
        # The reports agree with the independent measurements (FCL's capsule-box distance
        # is iterative: exact near contact, ~0.1 mm off at 9 cm, checked by brute force).
        assert np.allclose([r.min_clearance_m for r in result.reports], clearance, atol=5e-4), where
        assert np.allclose([r.com_margin_m for r in result.reports], com, atol=1e-6), where
        # The shoulder law (Listing's plane by default): no torsion of the upper arm about
        # the hanging arm's axis; rotation vectors of upper_arm in trunk from a separate
        # plant (scipy's rotation log), projected on the rotation joint's axis.
        assert task.listing_law.form is ShoulderLawForm.LISTING_PLANE
        m = make_whole_body(task.subject, task.table)
        columns = PositionColumns.of_plant(m.plant, m.instance)
        ctx = m.plant_context(m.create_context())
        trunk = m.plant.GetFrameByName("trunk")
        for row in result.q_columns:
            m.plant.SetPositions(ctx, columns.to_q(row))
            for s in ("r", "l"):
                R = m.plant.CalcRelativeTransform(ctx, trunk, m.plant.GetFrameByName(f"upper_arm_{s}")).rotation()
                axis = m.plant.GetJointByName(f"shoulder_{s}_rotation").revolute_axis()
                assert abs(Rotation.from_matrix(R.matrix()).as_rotvec() @ axis) < 1e-5, where


def _joint_accelerations(result):
    angles = result.q_columns[:, :len(JOINT_LIMITS_DEG)]
    dt = np.diff(result.time_s)
    assert np.allclose(dt, dt[0])
    return np.diff(angles, 2, axis=0) / dt[0] ** 2


@pytest.mark.parametrize("sid", SUBJECTS)
def test_two_second_lift_has_no_jumps(sid):
    """Finite-difference joint accelerations of the default lift stretched to 2 s (50 frames)."""
    task = vary_task(load_task("default", sid), duration_s=2.0)
    acc = _joint_accelerations(simulate_task(task))
    assert np.abs(acc).max() < 50.0


@pytest.mark.parametrize("name, sid", [("default", None), ("twist_slow_20lb", "5")])
def test_peak_angles_do_not_depend_on_the_frame_count(name, sid):
    """Each joint's largest and smallest angle agree within 1 deg at 50 and 100 frames."""
    task = load_task(name, sid)
    a, b = simulate_task(task, frames=50), simulate_task(task, frames=100)
    n = len(JOINT_LIMITS_DEG)
    for f in (np.max, np.min):
        diff = np.degrees(np.abs(f(a.q_columns[:, :n], axis=0) - f(b.q_columns[:, :n], axis=0)))
        assert diff.max() < 1.0, CSV_POSITION_COLUMNS[int(diff.argmax())]


def test_velocities_are_the_derivative_of_the_angles():
    """joint_velocities = d/dt of joint_angles, up to the 6 Hz smoothing: within 10 % of each
    coordinate's peak speed of central differences (where a constraint switches on the
    motion has a kink, which a 6 Hz spline rounds off), and integrating the velocities
    gives back the displacement to 0.02 rad (m)."""
    from scipy.integrate import cumulative_trapezoid

    r = simulate_task(load_task("default"))
    central = np.gradient(r.q_columns, r.time_s, axis=0)
    err = np.abs(r.v_columns[1:-1] - central[1:-1]).max(axis=0)
    assert np.all(err <= 0.1 * np.abs(central).max(axis=0) + 1e-3)
    moved = cumulative_trapezoid(r.v_columns, r.time_s, axis=0) - (r.q_columns[1:] - r.q_columns[0])
    assert np.abs(moved).max() < 0.02


def _heavy_far_task():
    """A 20 kg load set down 0.95 m out: the CoM cannot stay over the feet at the end."""
    t = load_task("lift_slow_20lb")
    return vary_task(t, load={"mass_kg": 20.0}, end_box_position_m=(0.95, 0.0, 0.9017))


def test_infeasible_frame_names_frame_constraint_and_amount():
    with pytest.raises(IKFrameError) as err:
        simulate_task(_heavy_far_task())
    e = err.value
    assert e.frame > 30 and e.constraint == "balance" and e.amount > 0
    assert f"frame {e.frame}" in str(e) and "balance" in str(e)
    kept = simulate_task(_heavy_far_task(), keep_going=True)
    failed = [r.index for r in kept.reports if not r.success]
    assert failed[0] == e.frame and kept.succeeded_frames == kept.frames - len(failed)


def test_initial_posture_sets_the_technique():
    """A user pickup posture (here a deep squat in CSV columns) replaces the semi-squat."""
    task = load_task("default")
    squat = {"hip_r_flexion": 1.8, "hip_l_flexion": 1.8, "knee_r_flexion": 2.0, "knee_l_flexion": 2.0,
             "ankle_r_dorsiflexion": 0.3, "ankle_l_dorsiflexion": 0.3, "lumbar_flexion": 0.4}
    base = simulate_task(task, frames=20)
    deep = simulate_task(task, frames=20, initial_posture=squat)
    k = CSV_POSITION_COLUMNS.index("knee_r_flexion")
    assert deep.q_columns[0, k] > base.q_columns[0, k] + math.radians(10)
    with pytest.raises(Exception, match="initial_posture"):
        simulate_task(task, frames=20, initial_posture={"knee_flexion": 1.0})


def test_write_outputs_files_and_columns(tmp_path):
    task = load_task("twist_slow_10lb")
    r = simulate_task(task, frames=20)
    written, _ = write_outputs(r, tmp_path, html=False)
    assert {p.name for p in written} == set(OUTPUT_FILES) - {"animation.html"}
    ang = pd.read_csv(tmp_path / "joint_angles.csv")
    assert list(ang.columns) == ["time_s", *CSV_POSITION_COLUMNS, "frame_ok"] and len(ang) == 20
    assert np.allclose(ang[list(CSV_POSITION_COLUMNS)].to_numpy(), r.q_columns) and ang["frame_ok"].all()
    vel = pd.read_csv(tmp_path / "joint_velocities.csv")
    assert list(vel.columns) == ["time_s", *CSV_POSITION_COLUMNS, "frame_ok"]
    box = pd.read_csv(tmp_path / "box_path.csv")
    assert list(box.columns) == ["time_s", "x", "y", "z", "yaw"]
    assert box["yaw"].iloc[-1] == pytest.approx(math.radians(task.twist_deg))
    con = pd.read_csv(tmp_path / "constraints.csv")
    assert {"success", "hand_error_m", "min_clearance_m", "com_margin_m", "active"} <= set(con.columns)
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("task", "subject", "frames", "succeeded_frames", "solver", "max_hand_error_m", "min_clearance_m",
                "min_com_margin_m", "ik_ms_median", "ik_ms_p95", "ik_ms_max", "wall_time_s"):
        assert key in s
    assert s["frames"] == s["succeeded_frames"] == 20 and s["solver"] == "snopt"
    assert s["max_hand_error_m"] == pytest.approx(con["hand_error_m"].max())


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mmh_drake.cli.main", "simulate", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_cli_writes_all_files(tmp_path):
    out = tmp_path / "run"
    p = _cli("default", "--subject", "3", "--frames", "15", "--out", out)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in out.iterdir()) == sorted(OUTPUT_FILES)
    html = (out / "animation.html").read_text()
    assert "<html" in html.lower() and "src=\"http" not in html  # self-contained
    assert json.loads((out / "summary.json").read_text())["subject"] == "subject 3"
    # Hands, clearance and balance from the files alone: joint_angles.csv and box_path.csv.
    ang, box = pd.read_csv(out / "joint_angles.csv"), pd.read_csv(out / "box_path.csv")
    task = load_task("default", "3")
    chk = IndependentCheck(task)
    for q, b in zip(ang[list(CSV_POSITION_COLUMNS)].to_numpy(), box[["x", "y", "z", "yaw"]].to_numpy()):
        hand, clearance, com = chk.frame(q, b[:3], b[3])
        assert hand <= HAND_TOL_M and clearance >= task.clearance_m - CLEARANCE_TOL_M and com >= -COM_TOL_M
    # Default output directory: results/<task name> under the working directory.
    p = _cli("lift_fast_10lb", "--frames", "10", "--no-html", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "results" / "lift_fast_10lb" / "joint_angles.csv").exists()
    assert not (tmp_path / "results" / "lift_fast_10lb" / "animation.html").exists()


@pytest.mark.parametrize("args, needle", [
    (("no_such_task",), "task"),
    (("default", "--frames", "3"), "frames"),
    (("default", "--subject", "99"), "subject"),
])
def test_cli_bad_input_is_one_line(args, needle, tmp_path):
    p = _cli(*args, "--out", tmp_path / "x")
    assert p.returncode != 0
    lines = [ln for ln in p.stderr.splitlines() if ln.strip() and not ln.startswith("INFO")]
    assert len(lines) == 1 and needle in lines[0], p.stderr


def test_cli_failed_frame_exits_nonzero(tmp_path):
    # 20 kg instead of 20 lb, set down 12.5 cm farther out than the packaged task.
    f = tmp_path / "heavy.toml"
    f.write_text(f'extends = "{load_task("lift_slow_20lb").source}"\n'
                 'end_box_position_m = [0.95, 0.0, 0.9017]\n[load]\nmass = 20.0\nunit = "kg"\n')
    p = _cli(f, "--out", tmp_path / "a", "--no-html")
    assert p.returncode != 0 and "frame" in p.stderr and "balance" in p.stderr
    p = _cli(f, "--out", tmp_path / "b", "--no-html", "--keep-going")
    assert p.returncode == 0 and "warning" in p.stderr and "frame" in p.stderr
    con = pd.read_csv(tmp_path / "b" / "constraints.csv")
    assert (~con["success"]).sum() > 0


def test_cli_initial_posture_from_a_csv_steers_the_technique(tmp_path):
    """A user-supplied pickup posture (e.g. measured) replaces the default semi-squat: a
    stoop (straighter knees, more lumbar flexion) must show in the first solved frame."""
    import pandas as pd

    base = tmp_path / "base"
    assert _cli("default", "--frames", "12", "--no-html", "--out", base).returncode == 0
    first = pd.read_csv(base / "joint_angles.csv").iloc[[0]].copy()
    stoop = first.copy()
    stoop[["knee_r_flexion", "knee_l_flexion"]] = 0.3
    stoop["lumbar_flexion"] = 0.9
    stoop.to_csv(tmp_path / "stoop.csv", index=False)
    out = tmp_path / "stoop"
    r = _cli("default", "--frames", "12", "--no-html", "--out", out, "--initial-posture", tmp_path / "stoop.csv")
    assert r.returncode == 0, r.stderr
    got = pd.read_csv(out / "joint_angles.csv").iloc[0]
    assert got["knee_r_flexion"] < first["knee_r_flexion"].item() - 0.2
    assert got["lumbar_flexion"] > first["lumbar_flexion"].item() + 0.05
    (tmp_path / "empty.csv").write_text("lumbar_flexion\n")
    bad = _cli("default", "--out", tmp_path / "x", "--initial-posture", tmp_path / "empty.csv")
    assert bad.returncode == 2 and "--initial-posture" in bad.stderr and "Traceback" not in bad.stderr
