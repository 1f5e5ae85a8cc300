"""mmh-drake batch and analyze on a small experiment: the table, resuming, a dask cluster,
failed trials, bad experiment files, and the statistics of the result."""

import dataclasses
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmh_drake.cli.main import main
from mmh_drake.experiments.design import design_trials, replication_draw
from mmh_drake.experiments.loader import load_experiment
from mmh_drake.experiments.runner import run_batch
from mmh_drake.experiments.schema import CLIP_SDS
from mmh_drake.experiments.table import RUN_COLUMNS, table_columns
from mmh_drake.io.experiment_files import RESULTS_CSV, RESULTS_PARQUET, TRIALS_FOLDER
from mmh_drake.tasks.variants import vary_task

SMALL = """
name = "small"
task = "{range}_{speed}_{weight}"
subjects = [4, 8]
replications = 2
method = "frame-ik"
out = "batch"
frames = 20
[factors]
range = ["lift"]
speed = ["fast", "slow"]
weight = ["10lb", "20lb"]
[variation]
seed = 5
duration_sd = 0.05
start_forward_sd_m = 0.005
"""


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    root = tmp_path_factory.mktemp("experiment")
    exp = write(root / "small.toml", SMALL)
    out = root / "batch"
    assert main(["batch", str(exp), "--workers", "2", "--out", str(out), "--no-progress"]) == 0
    return exp, out


def stable(table: pd.DataFrame) -> pd.DataFrame:
    """The table without the run's own measurements."""
    return table.drop(columns=list(RUN_COLUMNS))


def test_the_table_has_a_row_per_trial_with_the_promised_columns(batch):
    exp, out = batch
    table = pd.read_parquet(out / RESULTS_PARQUET)
    assert list(table.columns) == table_columns(["range", "speed", "weight"])
    assert len(table) == 2 * 4 * 2 and table["success"].all() and (table["reason"] == "").all()
    assert list(table["trial"]) == [t.trial_id for t in design_trials(load_experiment(exp))]
    csv = pd.read_csv(out / RESULTS_CSV)
    assert np.allclose(csv["l5s1_compression_N"], table["l5s1_compression_N"])
    for j in ("ankle", "knee", "hip", "l5s1", "shoulder", "elbow"):
        assert table[f"{j}_moment_Nm"].gt(0).all()
        assert table[f"{j}_moment_rel_time"].between(0, 1).all()
    # LI = load / RWL at the origin (the destination's RWL is 0 for these tasks: H 76 cm > 63 cm).
    load_kg = np.where(table["weight"] == "20lb", 20, 10) * 0.45359237
    assert np.allclose(table["lifting_index_origin"], load_kg / table["rwl_origin_kg"])
    assert (table["rwl_destination_kg"] == 0).all() and table["lifting_index"].isna().all()
    # Physics: with the same subject, speed and replication's motion plan, the 20 lb box loads
    # the elbows and L5/S1 more than the 10 lb one.
    key = ["subject", "speed", "replication"]
    heavy = table[table["weight"] == "20lb"].set_index(key)
    light = table[table["weight"] == "10lb"].set_index(key)
    assert (heavy["elbow_moment_Nm"] > light["elbow_moment_Nm"]).all()
    assert (heavy["l5s1_compression_N"] > light["l5s1_compression_N"]).all()
    # Replications differ (seeded variation), and by no more than the clipped draw allows.
    durations = table.groupby(["subject", "speed", "weight"], observed=True)["duration_s"].nunique()
    assert (durations == 2).all()
    assert (table["duration_scale"] - 1).abs().max() <= 0.05 * CLIP_SDS + 1e-12
    assert table["start_forward_offset_m"].abs().max() <= 0.005 * CLIP_SDS + 1e-12
    # Each trial folder is small: the tables analyze needs, no figures or animation.
    files = {p.name for p in (out / TRIALS_FOLDER / table["trial"][0]).iterdir()}
    assert files == {"summary.json", "joint_angles.csv", "motion.json", "box_path.csv", "frame_positions.csv",
                     "kinetics.csv"}


def test_replication_draws_do_not_depend_on_order():
    exp = load_experiment_text(SMALL)
    a = replication_draw(exp, 1, 3, 2)
    replication_draw(exp, 0, 0, 1)
    assert replication_draw(exp, 1, 3, 2) == a
    assert replication_draw(exp, 1, 3, 1) != a


def load_experiment_text(text):
    with tempfile.TemporaryDirectory() as d:
        return load_experiment(write(Path(d) / "e.toml", text))


def test_a_trials_fingerprint_follows_its_task():
    trial = design_trials(load_experiment_text(SMALL))[0]
    changed = dataclasses.replace(trial, task=vary_task(trial.task, duration_s=trial.task.duration_s + 0.01))
    assert changed.fingerprint != trial.fingerprint
    assert dataclasses.replace(trial, index=99).fingerprint == trial.fingerprint  # the position is not the trial


def test_an_interrupted_batch_resumes_and_gives_the_same_table(batch, tmp_path, capsys):
    exp, out = batch
    resumed = tmp_path / "batch"
    shutil.copytree(out, resumed)
    full = pd.read_parquet(out / RESULTS_PARQUET)
    # The state an interruption leaves: some trials not written, one half-written (a
    # temporary folder), no table yet.
    gone = list(full["trial"][[1, 6, 12]])
    for trial in gone:
        shutil.rmtree(resumed / TRIALS_FOLDER / trial)
    (resumed / TRIALS_FOLDER / f".{gone[0]}.partial-abc123").mkdir()
    (resumed / TRIALS_FOLDER / f".{gone[0]}.partial-abc123" / "joint_angles.csv").write_text("time_s\n0\n")
    (resumed / RESULTS_PARQUET).unlink()
    (resumed / RESULTS_CSV).unlink()
    # A trial computed from an earlier version of its task (another fingerprint) is stale.
    stale = resumed / TRIALS_FOLDER / full["trial"][9] / "summary.json"
    stale.write_text(stale.read_text().replace('"fingerprint": "', '"fingerprint": "old'))
    rc, stdout, err = run(capsys, "batch", exp, "--workers", "1", "--out", resumed, "--no-progress")
    assert rc == 0, err
    assert "(4 run now, 1 of them changed since the last run, 12 found finished)" in stdout
    again = pd.read_parquet(resumed / RESULTS_PARQUET)
    pd.testing.assert_frame_equal(stable(again), stable(full), check_exact=False, rtol=1e-12)
    assert not list((resumed / TRIALS_FOLDER).glob(".*partial*"))
    # A finished batch run again does nothing and keeps its table.
    rc, stdout, _ = run(capsys, "batch", exp, "--out", resumed, "--no-progress")
    assert rc == 0 and "(0 run now, 16 found finished)" in stdout


def test_a_dask_cluster_runs_the_same_trials_through_the_same_code(batch, tmp_path):
    from distributed import LocalCluster
    exp, out = batch
    experiment = load_experiment(exp)
    subset = design_trials(experiment)[:3]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        result = run_batch(experiment, tmp_path / "cluster", scheduler=cluster.scheduler_address, progress=False,
                           trials=subset)
    assert result.ran == 3 and not result.failed
    local = pd.read_parquet(out / RESULTS_PARQUET).iloc[:3]
    pd.testing.assert_frame_equal(stable(result.table), stable(local), check_exact=False, rtol=1e-12)


def test_a_failed_trial_is_recorded_with_its_reason_and_the_batch_goes_on(tmp_path, capsys):
    # trajopt refuses the walking tasks (step) before solving: failed trials, quickly.
    text = SMALL.replace('method = "frame-ik"', 'method = "trajopt"').replace('range = ["lift"]', 'range = ["step"]') \
        .replace('speed = ["fast", "slow"]', 'speed = ["fast"]').replace("subjects = [4, 8]", "subjects = [4]")
    exp = write(tmp_path / "trajopt_twist.toml", text)
    rc, stdout, err = run(capsys, "batch", exp, "--workers", "1", "--out", tmp_path / "b", "--no-progress")
    assert rc == 0, err
    table = pd.read_parquet(tmp_path / "b" / RESULTS_PARQUET)
    assert len(table) == 4 and not table["success"].any()
    assert table["reason"].str.contains("it walks").all()
    assert table["rwl_origin_kg"].gt(0).all()  # the task is still rated
    assert "4 failed" in stdout and "it walks" in stdout


@pytest.mark.parametrize("change, field", [
    (("replications = 2", "replications = 0"), "replications"),
    (("replications = 2", "replications = 2\nrepeats = 3"), "repeats"),
    (('range = ["lift"]', 'range = ["lift", "hop"]'), "task"),
    (('task = "{range}_{speed}_{weight}"', 'task = "{range}_{speed}"'), "task"),
    (("subjects = [4, 8]", "subjects = [4, 11]"), "subjects"),
    (('method = "frame-ik"', 'method = "ik"'), "method"),
    (("duration_sd = 0.05", "duration_sd = 0.5"), "variation.duration_sd"),
    (("start_forward_sd_m = 0.005", "start_forward_sd_m = 0.04"), "trial s4_lift_"),
    (("seed = 5", 'seed = "x"'), "variation.seed"),
    (("frames = 20", "frames = 3"), "frames"),
])
def test_a_bad_experiment_file_is_one_line_and_exit_2(tmp_path, capsys, change, field):
    exp = write(tmp_path / "bad.toml", SMALL.replace(*change))
    out = tmp_path / "never"
    rc, stdout, err = run(capsys, "batch", exp, "--out", out, "--no-progress")
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"mmh-drake batch: error: {field}"), err
    assert not out.exists()


def test_bad_batch_arguments_are_one_line_and_exit_2(batch, tmp_path, capsys):
    exp, out = batch
    for argv, expected in [
        (["nope.toml"], "EXPERIMENT: no experiment file"),
        ([exp, "--workers", "0"], "--workers: 0 is out of range"),
        ([exp, "--scheduler", "tcp://127.0.0.1:1"], "--scheduler: cannot connect"),
    ]:
        rc, _, err = run(capsys, "batch", *argv, "--out", tmp_path / "x", "--no-progress")
        assert rc == 2 and len(err.strip().splitlines()) == 1 and expected in err, err
    other = write(tmp_path / "other.toml", SMALL.replace('name = "small"', 'name = "other"'))
    rc, _, err = run(capsys, "batch", other, "--out", out, "--no-progress")
    assert rc == 2 and "holds a batch of another experiment" in err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    rc, _, err = run(capsys, "batch", exp, "--out", foreign, "--no-progress")
    assert rc == 2 and "holds no batch" in err and (foreign / "notes.txt").read_text() == "mine"


def test_analyze_a_batch_writes_the_statistics(batch, tmp_path, capsys):
    _, out = batch
    dest = tmp_path / "analysis"
    rc, stdout, err = run(capsys, "analyze", out, "--out", dest)
    assert rc == 0, err
    anova = pd.read_csv(dest / "anova.csv")
    assert set(anova["response"]) == {"ankle_moment_Nm", "knee_moment_Nm", "hip_moment_Nm", "shoulder_moment_Nm",
                                      "elbow_moment_Nm", "l5s1_compression_N"}
    block = anova[anova["response"] == "l5s1_compression_N"].set_index("term")
    # One-level range is dropped; 16 trials in 4 cells leave 12 error DF; SS partition the total.
    assert list(block.index) == ["speed", "weight", "speed*weight", "error"]
    assert block.loc["error", "DF"] == 12
    table = pd.read_parquet(out / RESULTS_PARQUET)
    y = table["l5s1_compression_N"]
    assert block["SS"].sum() == pytest.approx(((y - y.mean()) ** 2).sum(), rel=1e-9)
    assert "Type I SS" in stdout and "l5s1_compression_N by weight" in stdout
    peaks = pd.read_csv(dest / "peaks_by_condition.csv")
    sel = peaks[(peaks["speed"] == "fast") & (peaks["weight"] == "20lb") & (peaks["response"] == "knee_moment_Nm")]
    per_subject = table[(table["speed"] == "fast") & (table["weight"] == "20lb")].groupby("subject")[
        "knee_moment_Nm"].mean()
    assert sel["mean"].iloc[0] == pytest.approx(per_subject.mean())
    assert sel["sd"].iloc[0] == pytest.approx(per_subject.std(ddof=1))
    eig = pd.read_csv(dest / "pca_eigenvalues.csv")
    assert eig["eigenvalue"].sum() == pytest.approx(9.0, abs=1e-6) and eig["trials"].iloc[0] == 16
    summary = json.loads((dest / "analysis_summary.json").read_text())
    assert summary["trials"] == 16 and summary["succeeded"] == 16
    for name in ("relative_phase_by_condition.png", "peaks_by_condition.png", "pca_by_trial.csv"):
        assert (dest / name).stat().st_size > 0


def test_analyze_against_measured_trials_that_are_the_simulations_gives_zero_error(batch, tmp_path, capsys):
    # The batch's own trial folders as "measured" trials: every prediction error, MSE and
    # MNDP must be exactly zero -- an identity, independent of what the simulations are.
    _, out = batch
    dest = tmp_path / "analysis"
    rc, _, err = run(capsys, "analyze", out, "--measured", out / TRIALS_FOLDER, "--out", dest)
    assert rc == 0, err
    pe = pd.read_csv(dest / "prediction_errors.csv")
    assert (pe["n"] == 16).all() and np.allclose(pe["mean_prediction_error"], 0.0)
    me = pd.read_csv(dest / "motion_errors_by_factor.csv")
    assert np.allclose(me["mean_mse_rad2"], 0.0) and np.allclose(me["mean_mndp"], 0.0)
    assert set(me["factor"]) == {"range", "speed", "weight"} and (me.groupby(["factor", "level"])["N"].first() > 0).all()


def test_analyze_one_trial(batch, tmp_path, capsys):
    _, out = batch
    trial = next((out / TRIALS_FOLDER).iterdir())
    dest = tmp_path / "one"
    rc, stdout, err = run(capsys, "analyze", trial, "--out", dest)
    assert rc == 0, err
    phase = pd.read_csv(dest / "phase_angles.csv")
    assert phase.filter(like="_phase_rad").abs().max().max() <= np.pi + 1e-9
    rel = pd.read_csv(dest / "relative_phase.csv")
    assert np.allclose(rel["hip_minus_knee_r_rad"],
                       np.angle(np.exp(1j * (phase["hip_phase_rad"] - phase["knee_r_phase_rad"]))), atol=1e-5)
    vec = pd.read_csv(dest / "pca_eigenvectors.csv", index_col=0).to_numpy()
    assert np.allclose(vec.T @ vec, np.eye(9), atol=1e-5)
    assert "first component" in stdout
    rc, _, err = run(capsys, "analyze", trial, "--measured", out, "--out", tmp_path / "x")
    assert rc == 2 and "--measured" in err


def test_the_packaged_experiment_is_the_original_design():
    exp = load_experiment("experiment_original")
    assert dict(exp.factors) == {"range": ("lift", "twist", "step"), "speed": ("fast", "slow"),
                                 "weight": ("10lb", "20lb")}
    assert exp.subjects == tuple(str(k) for k in range(1, 11)) and exp.replications == 3
    assert exp.trials == 360 and exp.method.value == "frame-ik"
    trials = design_trials(exp)
    assert len(trials) == 360 and len({t.trial_id for t in trials}) == 360
    assert {t.task.name for t in trials} == {f"{r}_{s}_{w}" for r in ("lift", "twist", "step")
                                             for s in ("fast", "slow") for w in ("10lb", "20lb")}
