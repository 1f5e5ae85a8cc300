"""mmh-drake validate on the msm2017 stoop lift: the task it writes, the simulation, the comparison."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmh_drake.analysis.validation import frame_positions
from mmh_drake.body.joints import JOINT_NAMES
from mmh_drake.cli.main import main
from mmh_drake.io.motion_files import read_motion, read_posture
from mmh_drake.measured.validation_task import DEFAULT_BOX_DEPTH_M, measured_task
from mmh_drake.tasks.loader import load_task

DATA = Path(__file__).parent / "data" / "msm2017-stoop"
#: The msm2017 box (depth, width, height; m): its model in the data's repository
#: (``simulation/OCP/PRE/vuaHuman2d_15kgBox_BaumgarteDisabled.lua``), 0.25 m along the lift and
#: 0.35 m high, the hands' loop constraints 0.125 m either side of its mid-plane.
BOX_SIZE_M = (0.25, 0.25, 0.35)
ARGS = [str(DATA / "stoop1_t169_f620f800.c3d"), "--static", str(DATA / "neu_t169_f250f350.c3d"),
        "--stature-m", "1.73", "--body-mass-kg", "81.68", "--sex", "male", "--load-kg", "15",
        "--box-trajectory", str(DATA / "stoop1_t169_f620f800_15kgBox_2D.csv"),
        "--box-size-m", *map(str, BOX_SIZE_M),
        "--grf", str(DATA / "stoop1_t169_f620f800_F1Cop1F2Cop2.csv")]


def _in_task_frame(p_W, mt):
    c, s = np.cos(mt.yaw_rad), np.sin(mt.yaw_rad)
    d = np.asarray(p_W) - mt.origin_W
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    out = tmp_path_factory.mktemp("validate") / "out"
    assert main(["validate", *ARGS, "--out", str(out)]) == 0
    return out


def test_the_task_is_the_measured_lift(validated):
    task = load_task(validated / "task.toml")
    v = json.loads((validated / "validation.json").read_text())
    t0, t1 = v["lift_phase_s"]
    assert task.duration_s == pytest.approx(t1 - t0, abs=1e-3)
    # README: the box is lifted at about 2.4 to 3.6 s; lift-off is 1 cm above its rest.
    assert 1.9 <= t0 <= 2.6 and 2.8 <= t1 <= 3.6
    assert task.subject.stature_m == 1.73 and task.subject.body_mass_kg == 81.68
    assert task.load.mass_kg == 15.0
    # The box starts on the floor in front of the feet and ends higher and closer.
    start, end = np.asarray(task.start_box_position_m), np.asarray(task.end_box_position_m)
    assert 0.2 < start[0] < 0.7 and start[2] < 0.2 and end[2] > start[2] + 0.3
    # The measured box, standing on the floor: at lift-off (1 cm above its rest) its bottom is
    # 1 cm up; its back face is behind the fitted grips, its front face ahead of them.
    assert task.load.size_m == pytest.approx(BOX_SIZE_M)
    assert start[2] - 0.5 * BOX_SIZE_M[2] == pytest.approx(0.01, abs=0.003)
    # The handles are the fitted hands at lift-off (none moved onto the box).
    measured = read_motion(validated / "measured")
    k = int(np.searchsorted(measured.time_s, t0))
    P = frame_positions(measured)
    mt = measured_task(measured, BOX_SIZE_M)
    for side, handle in (("r", task.load.p_BoxHandleR), ("l", task.load.p_BoxHandleL)):
        p_grip = _in_task_frame(P[f"grip_{side}"][k], mt)
        assert start + np.asarray(handle) == pytest.approx(p_grip, abs=1e-4)
    # The initial posture is the fitted one at lift-off.
    posture = read_posture(validated / "initial_posture.csv")
    for j in JOINT_NAMES:
        assert posture[j] == pytest.approx(measured.position(j)[k], abs=1e-9)


def test_validate_writes_comparison_and_loads_of_both(validated):
    tab = pd.read_csv(validated / "comparison.csv")
    assert {"sagittal_hip_r", "sagittal_knee_l", "hip_r_flexion"} <= set(tab.joint)
    assert np.all(tab.mse_rad2 >= 0) and np.all((tab.mndp >= 0) & (tab.mndp <= 1))
    v = json.loads((validated / "validation.json").read_text())
    loads = v["loads_over_the_lift"]
    for key in ("l5s1_compression_N", "l5s1_extension_moment_Nm"):
        assert loads[key]["measured"] > 0 and loads[key]["simulated"] > 0
    assert v["l5s1_agreement"]["meets_target"]
    sim = read_motion(validated / "simulated")
    assert sim.frames == 50 and sim.frame_ok.all()
    for name in ("comparison.png", "measured/model.urdf", "measured_kinetics/kinetics.csv", "simulated/kinetics.csv"):
        assert (validated / name).is_file(), name


def test_validate_refuses_a_bad_load_before_fitting(tmp_path, capsys):
    out = tmp_path / "v"
    args = [a if a != "15" else "150" for a in ARGS]
    assert main(["validate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--load-kg" in err and "150" in err and len(err.strip().splitlines()) == 1 and not out.exists()


def test_validate_refuses_a_process_count_the_machine_lacks_before_fitting(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["validate", *ARGS, "--method", "trajopt", "--processes", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--processes" in err and " 0 " in err and len(err.strip().splitlines()) == 1 and not out.exists()


def test_validate_refuses_a_malformed_box_trajectory_before_fitting(tmp_path, capsys):
    bad = tmp_path / "box.csv"
    bad.write_text("1,2\n3,4\n")
    out = tmp_path / "v"
    args = [str(bad) if a.endswith("_15kgBox_2D.csv") else a for a in ARGS]
    assert main(["validate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "2 columns" in err and not out.exists()


def test_without_a_measured_box_its_size_is_guessed_and_said(validated):
    """No --box-size-m: the default task's depth, the width between the grips, height twice the
    tracked point's rest height; the same box centre path up to that point's offset."""
    measured = read_motion(validated / "measured")
    guessed, given = measured_task(measured), measured_task(measured, BOX_SIZE_M)
    assert guessed.box_size_m[0] == DEFAULT_BOX_DEPTH_M and not guessed.box_size_measured and given.box_size_measured
    assert guessed.box_size_m[1] == pytest.approx(guessed.p_BoxHandleL[1] - guessed.p_BoxHandleR[1])
    lift = 0.5 * BOX_SIZE_M[2] - 0.5 * guessed.box_size_m[2]  # the centre above the tracked point
    assert given.start_box_m - guessed.start_box_m == pytest.approx([0, 0, lift], abs=1e-12)
    assert given.end_box_m - guessed.end_box_m == pytest.approx([0, 0, lift], abs=1e-12)
    text = (validated / "task.toml").read_text()
    assert "# The measured box" in text and "guessed" not in text
    notes = json.loads((validated / "validation.json").read_text())["notes"]
    assert not any("box size not given" in n for n in notes)


@pytest.mark.parametrize("size, says", [(("0.25", "0.25", "0.05"), "rests 0.118 m above the floor"),
                                        (("0", "0.25", "0.35"), "DEPTH: 0 m is out of range"),
                                        (("0.25", "0.05", "0.35"), "grip at lift-off")])
def test_validate_refuses_a_box_that_cannot_be_the_measured_one(tmp_path, capsys, size, says):
    i = ARGS.index("--box-size-m")
    args = ARGS[:i + 1] + list(size) + ARGS[i + 4:]
    out = tmp_path / "v"
    assert main(["validate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--box-size-m" in err and says in err and not out.exists(), err


@pytest.mark.slow
def test_trajopt_balances_the_measured_lift_and_its_loads_are_closer_to_the_measured(validated, tmp_path):
    """validate --method trajopt: the whole lift optimised with dynamic balance. Its needed
    centre of pressure stays inside the feet, and its peak L5/S1 moment and compression are
    nearer the measured motion's than those of the per-frame IK, whose static balance makes
    the floor push outside the feet (README, Trajectory optimization)."""
    out = tmp_path / "trajopt"
    assert main(["validate", *ARGS, "--method", "trajopt", "--out", str(out)]) == 0
    summary = json.loads((out / "simulated" / "summary.json").read_text())
    ik_summary = json.loads((validated / "simulated" / "summary.json").read_text())
    # The needed centre of pressure by the kinetics of each simulated motion (its "peaks").
    assert summary["method"] == "trajopt" and summary["peaks"]["min_cop_support_margin_m"] >= 0.01
    assert ik_summary["peaks"]["min_cop_support_margin_m"] < 0.0
    assert max(summary["peak_torque_ratio"].values()) <= 1.0 + 1e-6
    to, ik = (json.loads((d / "validation.json").read_text())["loads_over_the_lift"] for d in (out, validated))
    for key in ("l5s1_compression_N", "l5s1_extension_moment_Nm"):
        assert to[key]["measured"] == pytest.approx(ik[key]["measured"], rel=1e-9)  # one measured motion
        assert abs(to[key]["relative_difference"]) < abs(ik[key]["relative_difference"])
