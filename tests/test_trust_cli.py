"""Issue 9 (Trust): every mistake a user can make on the command line is one line naming
the field, exit code 2, no traceback, no output folder left; wrong numbers are refused or
flagged. The CLI runs in-process (an escaping exception fails the test as a traceback
would); tests/test_trust_interrupt.py runs it as a real process."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from mmh_drake.body.joints import CSV_POSITION_COLUMNS, JOINT_NAMES, joint_limits_rad
from mmh_drake.cli import simulate as simulate_cli
from mmh_drake.cli.main import main
from mmh_drake.io.output_folder import PARTIAL_MARK
from mmh_drake.motion.plausibility import MAX_JOINT_SPEED_RAD_S


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_refused(rc, err, field, *gone):
    """Exit 2, one line on stderr naming ``field``, no traceback, nothing written."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert field in lines[0], lines[0]
    assert "Traceback" not in err
    for path in gone:
        assert not path.exists(), f"{path} was left behind"
        assert not [p for p in path.parent.iterdir() if PARTIAL_MARK in p.name], "temporary folder left behind"


@pytest.fixture(scope="module")
def sim3(tmp_path_factory):
    """simulate default --subject 3 (20 frames, no HTML): a motion of subject 3."""
    out = tmp_path_factory.mktemp("sim3") / "out"
    assert main(["simulate", "default", "--subject", "3", "--frames", "20", "--no-html", "--out", str(out)]) == 0
    return out


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the (long) simulation is started: checks must come first."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the simulation ran although the input was bad")
    monkeypatch.setattr(simulate_cli, "simulate_task", forbidden)


def no_simulation_solve(*args, **kwargs):
    raise AssertionError("the trajectory optimization ran although the input was bad")


def copy_motion(src, dst):
    dst.mkdir()
    for name in ("joint_angles.csv", "motion.json", "box_path.csv"):
        shutil.copy(src / name, dst / name)
    return dst


# --- wrong numbers -----------------------------------------------------------------------------

def test_kinetics_uses_the_motions_subject_and_refuses_another(sim3, tmp_path, capsys):
    out = tmp_path / "kin"
    rc, stdout, err = run(capsys, "kinetics", sim3, "--out", out)
    assert rc == 0, err
    assert stdout.splitlines()[0].startswith("subject 3 ("), stdout  # the model named is subject 3's
    # Same motion, same body, same load path: the simulation's own kinetics (to solver precision).
    ours, theirs = pd.read_csv(out / "kinetics.csv"), pd.read_csv(sim3 / "kinetics.csv")
    assert np.allclose(ours["l5s1_compression_N"], theirs["l5s1_compression_N"], rtol=1e-9, atol=1e-6)
    other = tmp_path / "kin1"
    rc, _, err = run(capsys, "kinetics", sim3, "--subject", "1", "--out", other)
    assert_refused(rc, err, "subject", other)
    assert "subject 3 (" in err and "subject 1 (" in err  # both subjects named


def test_kinetics_ground_split_is_chosen_said_and_refused_with_plates(sim3, tmp_path, capsys):
    """A per-frame IK motion is split by the lever rule unless --ground-split says otherwise;
    the summary says which rule; the L5/S1 loads (from the trunk, arms and load above) do not
    depend on it; --ground-split beside measured plates is refused in one line."""
    lever, least = tmp_path / "lever", tmp_path / "least"
    rc, _, err = run(capsys, "kinetics", sim3, "--out", lever)
    assert rc == 0, err
    rc, _, err = run(capsys, "kinetics", sim3, "--ground-split", "least-effort", "--out", least)
    assert rc == 0, err
    a, b = (json.loads((d / "kinetics_summary.json").read_text()) for d in (lever, least))
    assert a["ground_split"] == "lever-rule" and a["lever_rule_frames"] == []
    assert b["ground_split"] == "least-effort"
    ka, kb = pd.read_csv(lever / "kinetics.csv"), pd.read_csv(least / "kinetics.csv")
    np.testing.assert_allclose(ka["l5s1_compression_N"], kb["l5s1_compression_N"], rtol=1e-9, atol=1e-6)
    rows = np.zeros((30, 13))
    rows[:, 0] = np.linspace(0, 2.0, 30)
    np.savetxt(tmp_path / "plates.csv", rows, delimiter=",")
    out = tmp_path / "both"
    rc, _, err = run(capsys, "kinetics", sim3, "--ground-split", "lever-rule", "--grf", tmp_path / "plates.csv",
                     "--out", out)
    assert_refused(rc, err, "--ground-split", out)


def test_kinetics_refuses_joint_angles_in_degrees(sim3, tmp_path, capsys):
    motion = copy_motion(sim3, tmp_path / "deg")
    df = pd.read_csv(motion / "joint_angles.csv")
    for j in JOINT_NAMES:
        df[j] = np.degrees(df[j])
    df.to_csv(motion / "joint_angles.csv", index=False)
    out = tmp_path / "kin"
    rc, _, err = run(capsys, "kinetics", motion, "--out", out)
    assert_refused(rc, err, "column", out)
    assert "range of motion" in err and "radians" in err


def test_kinetics_refuses_a_step_faster_than_a_person(sim3, tmp_path, capsys):
    """Sampled at 100 Hz, one elbow step of 1.5 x the fastest elbow motion on record
    (still inside the elbow's range of motion) is refused, naming the lines and the bound."""
    motion = copy_motion(sim3, tmp_path / "jump")
    df = pd.read_csv(motion / "joint_angles.csv")
    dt = 0.01
    df["time_s"] = dt * np.arange(len(df))  # the lift 10 x faster: steps up to ~10 rad/s, plausible
    step = 1.5 * MAX_JOINT_SPEED_RAD_S * dt
    lo, hi = joint_limits_rad("elbow_r_flexion")
    assert lo + 0.5 + step < hi
    df["elbow_r_flexion"] = np.where(np.arange(len(df)) >= 10, lo + 0.5 + step, lo + 0.5)
    df.to_csv(motion / "joint_angles.csv", index=False)
    out = tmp_path / "kin"
    rc, _, err = run(capsys, "kinetics", motion, "--out", out)
    assert_refused(rc, err, "column elbow_r_flexion", out)
    assert "lines 11-12" in err and "Dillman" in err


def test_initial_posture_in_degrees_is_refused_before_simulating(tmp_path, capsys, no_simulation):
    posture = tmp_path / "posture.csv"
    pd.DataFrame([{j: 70.0 if "flexion" in j else 0.0 for j in JOINT_NAMES}]).to_csv(posture, index=False)
    out = tmp_path / "out"
    rc, _, err = run(capsys, "simulate", "default", "--initial-posture", posture, "--out", out)
    assert_refused(rc, err, "--initial-posture", out)
    assert "range of motion" in err


def test_partial_initial_posture_needs_the_flag(tmp_path, capsys, no_simulation):
    posture = tmp_path / "knees.csv"
    pd.DataFrame([{"knee_r_flexion": 1.2, "knee_l_flexion": 1.2}]).to_csv(posture, index=False)
    out = tmp_path / "out"
    rc, _, err = run(capsys, "simulate", "default", "--initial-posture", posture, "--out", out)
    assert_refused(rc, err, "--initial-posture", out)
    assert "lacks 21 of the 23 joints" in err and "lumbar_flexion" in err and "--partial-posture" in err


def test_keep_going_excludes_failed_frames_from_peaks(sim3, tmp_path, capsys):
    """A motion whose frame 7 failed (and is absurd): kinetics marks it, leaves it out of
    every peak and the verdict, and says so."""
    motion = copy_motion(sim3, tmp_path / "failed")
    df = pd.read_csv(motion / "joint_angles.csv")
    df.loc[7, "lumbar_flexion"] += 1.0  # a broken posture, 57 deg off its neighbours
    df.loc[7, "frame_ok"] = False
    df.to_csv(motion / "joint_angles.csv", index=False)
    meta = json.loads((motion / "motion.json").read_text())
    meta["frame_ok"][7] = False
    (motion / "motion.json").write_text(json.dumps(meta))
    out = tmp_path / "kin"
    rc, stdout, err = run(capsys, "kinetics", motion, "--out", out)
    assert rc == 0, err
    tab = pd.read_csv(out / "kinetics.csv")
    assert tab["frame_ok"].tolist() == [k != 7 for k in range(len(tab))]
    peaks = json.loads((out / "kinetics_summary.json").read_text())["peaks"]
    assert peaks["excluded_frames"] == [7] and peaks["frames_used"] == len(tab) - 1
    ok = tab["frame_ok"].to_numpy()
    assert peaks["l5s1_compression_N"]["value"] == pytest.approx(tab["l5s1_compression_N"][ok].max(), rel=1e-12)
    assert peaks["l5s1_compression_static_N"]["value"] == pytest.approx(
        tab["l5s1_compression_static_N"][ok].max(), rel=1e-12)
    assert peaks["niosh"]["frames"] == len(tab) - 1
    assert "1 frame(s) of the motion failed" in err and "excluded" in err
    assert f"over {len(tab) - 1} of {len(tab)} frames" in stdout


# --- bad input: one line, nothing written ------------------------------------------------------

@pytest.mark.parametrize("where", ["file", "under_file"])
def test_out_that_is_a_file_is_refused_first(tmp_path, capsys, no_simulation, where):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    out = blocker if where == "file" else blocker / "sub" / "out"
    rc, _, err = run(capsys, "simulate", "default", "--out", out)
    assert_refused(rc, err, "--out")
    assert blocker.read_text() == "not a folder"  # still the same file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


def test_kinetics_out_that_is_a_file_is_refused(sim3, tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    rc, _, err = run(capsys, "kinetics", sim3, "--out", blocker)
    assert_refused(rc, err, "--out")
    assert blocker.read_text() == "x"


def test_out_with_foreign_files_is_not_replaced(tmp_path, capsys, no_simulation):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.docx").write_text("precious")
    rc, _, err = run(capsys, "simulate", "default", "--out", out)
    assert rc == 2 and "--out" in err and "thesis.docx" in err and len(err.strip().splitlines()) == 1
    assert (out / "thesis.docx").read_text() == "precious"


def _table_with_bad_cell(src, dst, column, row, value="abc"):
    df = pd.read_csv(src, dtype=str)
    df.loc[row, column] = value
    df.to_csv(dst, index=False)


@pytest.mark.parametrize("case", ["joint_angles", "load_position", "empty_joint_angles"])
def test_kinetics_csv_errors_name_file_line_and_column(sim3, tmp_path, capsys, case):
    motion = copy_motion(sim3, tmp_path / "m")
    args = ["kinetics", motion]
    if case == "joint_angles":
        _table_with_bad_cell(sim3 / "joint_angles.csv", motion / "joint_angles.csv", "knee_r_flexion", 4)
        expected = "joint_angles.csv, line 6, column knee_r_flexion: 'abc' is not a number"
    elif case == "load_position":
        _table_with_bad_cell(sim3 / "box_path.csv", tmp_path / "load.csv", "z", 2, "")
        args += ["--load-position", tmp_path / "load.csv"]
        expected = "load.csv, line 4, column z: is empty"
    else:
        (motion / "joint_angles.csv").write_text("")
        expected = "joint_angles.csv is empty"
    out = tmp_path / "kin"
    rc, _, err = run(capsys, *args, "--out", out)
    assert_refused(rc, err, expected, out)


@pytest.mark.parametrize("case", ["empty", "non_numeric", "nan"])
def test_grf_csv_errors_name_file_line_and_column(sim3, tmp_path, capsys, case):
    t = pd.read_csv(sim3 / "joint_angles.csv")["time_s"].to_numpy()
    grf = pd.DataFrame({"time_s": t, "both_force_x_N": 0.0, "both_force_y_N": 0.0, "both_force_z_N": 800.0,
                        "both_cop_x_m": 0.05, "both_cop_y_m": 0.0, "both_cop_z_m": 0.0}).astype(str)
    path = tmp_path / "grf.csv"
    if case == "empty":
        path.write_text("")
        expected = "grf.csv is empty"
    else:
        grf.loc[3, "both_force_z_N"] = "12,5" if case == "non_numeric" else "nan"
        if case == "non_numeric":
            grf.loc[3, "both_force_z_N"] = "12N"
        grf.to_csv(path, index=False)
        expected = "grf.csv, line 5, column both_force_z_N"
    out = tmp_path / "kin"
    rc, _, err = run(capsys, "kinetics", sim3, "--grf", path, "--out", out)
    assert_refused(rc, err, expected, out)
    assert "shape" not in err and "finite rows" not in err  # no internals


def test_msm2017_grf_with_a_word_is_one_line(sim3, tmp_path, capsys):
    rows = np.zeros((30, 13))
    rows[:, 0] = np.linspace(0, 2.0, 30)
    text = "\n".join(",".join(f"{v:g}" for v in r) for r in rows).replace("0.137931", "oops", 1)
    assert "oops" in text
    (tmp_path / "plates.csv").write_text(text + "\n")
    out = tmp_path / "kin"
    rc, _, err = run(capsys, "kinetics", sim3, "--grf", tmp_path / "plates.csv", "--out", out)
    assert_refused(rc, err, "plates.csv, line 3, column 1: 'oops' is not a number", out)


@pytest.mark.parametrize("case", ["non_numeric", "empty", "unknown_column"])
def test_initial_posture_csv_errors(tmp_path, capsys, no_simulation, case):
    row = {j: 0.1 for j in JOINT_NAMES}
    path = tmp_path / "posture.csv"
    if case == "empty":
        path.write_text("")
        expected = "posture.csv is empty"
    else:
        if case == "non_numeric":
            row["hip_l_flexion"] = "ten"
            expected = "posture.csv, line 2, column hip_l_flexion: 'ten' is not a number"
        else:
            row["knee_flexion"] = 1.0
            expected = "unknown column(s) knee_flexion"
        pd.DataFrame([row]).to_csv(path, index=False)
    out = tmp_path / "out"
    rc, _, err = run(capsys, "simulate", "default", "--initial-posture", path, "--out", out)
    assert_refused(rc, err, expected, out)


def test_bad_flag_values_are_refused_first(sim3, tmp_path, capsys, no_simulation, monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setattr(simulate_cli, "solve_trajopt", no_simulation_solve)
    for processes in ("0", "-1", "100000"):
        rc, _, err = run(capsys, "simulate", "default", "--method", "trajopt", "--processes", processes, "--out", out)
        assert_refused(rc, err, "--processes", out)
    rc, _, err = run(capsys, "simulate", "default", "--frames", "3", "--out", out)
    assert_refused(rc, err, "--frames", out)
    rc, _, err = run(capsys, "simulate", "default", "--partial-posture", "--out", out)
    assert_refused(rc, err, "--partial-posture", out)
    rc, _, err = run(capsys, "kinetics", sim3, "--cutoff-hz", "0", "--out", out)
    assert_refused(rc, err, "--cutoff-hz", out)
    rc, _, err = run(capsys, "kinetics", sim3, "--load-kg", "-5", "--out", out)
    assert_refused(rc, err, "--load-kg", out)


# --- output folders ----------------------------------------------------------------------------

def test_rerun_replaces_the_folder_as_a_whole(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "default", "--frames", "20", "--out", str(out)]) == 0
    assert (out / "animation.html").is_file()
    assert main(["simulate", "lift_slow_10lb", "--frames", "20", "--no-html", "--out", str(out)]) == 0
    assert not (out / "animation.html").exists()  # the other task's replay is gone with the rest
    assert json.loads((out / "summary.json").read_text())["task"] == "lift_slow_10lb"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failure_while_writing_leaves_the_previous_results(tmp_path, capsys, monkeypatch):
    import mmh_drake.io.simulation_files as files

    out = tmp_path / "out"
    assert main(["simulate", "default", "--frames", "20", "--no-html", "--out", str(out)]) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(files, "plot_joint_angles", broken)
    rc, _, err = run(capsys, "simulate", "lift_slow_10lb", "--frames", "20", "--no-html", "--out", out)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "No space left" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# --- console, tables and plots -----------------------------------------------------------------

def test_simulate_console_shows_the_cop_margin_and_warns_when_negative(tmp_path, capsys):
    out = tmp_path / "out"
    rc, stdout, err = run(capsys, "simulate", "default", "--frames", "20", "--out", out)
    assert rc == 0, err
    margin = json.loads((out / "summary.json").read_text())["peaks"]["min_cop_support_margin_m"]
    assert f"min_cop_support_margin_m {margin:.3f} m" in stdout
    # The default lift needs the CoP outside the feet (README: known static-balance limitation).
    assert margin < 0 and "warning" in err and "outside the feet" in err
    assert "localhost" not in stdout + err and "http" not in stdout + err  # no dead Meshcat URL


def test_kinetics_csv_marks_clipped_compression(sim3):
    tab = pd.read_csv(sim3 / "kinetics.csv")
    assert list(tab.columns[-3:]) == ["l5s1_compression_clipped", "l5s1_compression_static_clipped", "frame_ok"]
    assert (tab["l5s1_compression_clipped"] == (tab["l5s1_extension_moment_Nm"] < 0)).all()
    assert (tab["l5s1_compression_static_clipped"] == (tab["l5s1_extension_moment_static_Nm"] < 0)).all()
    # Where the muscle force is clipped to zero the compression is the axial force alone:
    # the reaction force along the trunk, never more than the force's magnitude.
    clipped = tab["l5s1_compression_clipped"].to_numpy()
    force = np.linalg.norm(tab[[f"l5s1_force_{c}_N" for c in "xyz"]].to_numpy(), axis=1)
    assert np.all(tab["l5s1_compression_N"].to_numpy()[clipped] <= force[clipped] + 1e-6)
    assert np.all(tab["l5s1_compression_N"].to_numpy()[~clipped] > 0)


def test_joint_angles_csv_keeps_its_columns_and_adds_frame_ok(sim3):
    ang = pd.read_csv(sim3 / "joint_angles.csv")
    assert list(ang.columns) == ["time_s", *CSV_POSITION_COLUMNS, "frame_ok"]
    assert ang["frame_ok"].all()
    assert math.isclose(ang["time_s"].iloc[0], 0.0)


def test_keep_going_on_a_100_kg_box_marks_and_excludes_failed_frames(tmp_path, capsys):
    """The 100 kg lift fails some frames (balance): with --keep-going every per-frame table
    marks them, the peaks and the NIOSH verdict use only the frames that passed, and the
    summary and the console say so."""
    task = tmp_path / "heavy.toml"
    task.write_text('extends = "lift_slow_20lb"\nname = "heavy"\n[load]\nmass = 100.0\nunit = "kg"\n')
    out = tmp_path / "out"
    rc, stdout, err = run(capsys, "simulate", task, "--keep-going", "--no-html", "--out", out)
    assert rc == 0, err
    con = pd.read_csv(out / "constraints.csv")
    failed = con.index[~con["success"]].tolist()
    assert failed, "the 100 kg lift is expected to fail frames; without failures this test shows nothing"
    for name in ("joint_angles.csv", "joint_velocities.csv", "kinetics.csv"):
        assert pd.read_csv(out / name)["frame_ok"].tolist() == con["success"].tolist(), name
    summary = json.loads((out / "summary.json").read_text())
    peaks = summary["peaks"]
    assert summary["failed_frames"] == failed and summary["excluded_from_peaks"] == failed
    assert peaks["excluded_frames"] == failed and peaks["frames_used"] == len(con) - len(failed)
    kin = pd.read_csv(out / "kinetics.csv")
    ok = kin["frame_ok"].to_numpy()
    assert peaks["l5s1_compression_N"]["value"] == pytest.approx(kin["l5s1_compression_N"][ok].max(), rel=1e-12)
    level = {"below action limit": 0, "above action limit": 1, "above maximum permissible limit": 2}
    assert level[peaks["niosh"]["verdict"]] == kin["niosh_level"][ok].max()
    assert f"{len(failed)} failed frame(s) excluded" in stdout
    assert f"{len(failed)} frame(s) failed" in err and "excluded from peaks" in err


def test_trajopt_torques_above_strength_between_points_are_warned(tmp_path, capsys, monkeypatch):
    """The program bounds torques at its points only; when the kinetics of the written motion
    find a joint above its strength (here one ratio is raised on a real solve's result) the run
    says which joint and how far, on stderr, and still writes its results."""
    real = simulate_cli.solve_trajopt

    def over(*args, **kwargs):
        r = real(*args, **kwargs)
        return dataclasses.replace(r, peak_torque_ratio={**r.peak_torque_ratio, "lumbar_flexion": 1.2})

    monkeypatch.setattr(simulate_cli, "solve_trajopt", over)
    out = tmp_path / "res"
    rc, _, err = run(capsys, "simulate", "default", "--method", "trajopt", "--frames", "20", "--no-html", "--out", out)
    assert rc == 0 and (out / "summary.json").exists()
    warned = [line for line in err.splitlines() if "of its strength" in line]
    assert len(warned) == 1 and "lumbar_flexion at 1.20 of its strength" in warned[0], err
