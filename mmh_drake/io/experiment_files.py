"""The output folder of ``mmh-drake batch``: grows trial by trial, each trial written atomically.

Layout::

    OUT/experiment.json        the experiment (its file's text) and its design key (name and trial ids)
    OUT/trials/<trial>/        one folder per finished trial, moved into place when complete:
                               summary.json (the table row, the time spent per step), and for a
                               successful trial joint_angles.csv + motion.json + box_path.csv,
                               frame_positions.csv, kinetics.csv (what ``mmh-drake analyze`` reads)
    OUT/results.parquet        the tidy table (:mod:`mmh_drake.experiments.table`), and
    OUT/results.csv            the same as CSV; both replaced atomically at the end of a run

A trial folder exists only when complete (:func:`~mmh_drake.io.output_folder.atomic_output_folder`),
so an interrupted batch leaves finished trials and nothing half-written; a rerun finds them
and runs only the rest, and the trials whose task changed since (another fingerprint in
their summary.json). The folder of another experiment (another name or other trials) is
refused, so two designs never mix in one table.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pandas as pd

from ..errors import InputError
from .output_folder import PARTIAL_MARK, atomic_output_folder, check_output_folder

EXPERIMENT_JSON = "experiment.json"
TRIALS_FOLDER = "trials"
RESULTS_PARQUET, RESULTS_CSV = "results.parquet", "results.csv"
TRIAL_SUMMARY = "summary.json"
BATCH_ENTRIES = frozenset({EXPERIMENT_JSON, TRIALS_FOLDER, RESULTS_PARQUET, RESULTS_CSV})


def is_batch_folder(path) -> bool:
    return (Path(path) / EXPERIMENT_JSON).is_file()


def prepare_batch_folder(out, experiment_text: str, key: str, field: str = "--out") -> Path:
    """Create ``out`` for a batch, or accept an earlier batch folder of the same experiment
    (same design ``key``); anything else is refused with one line. Removes the temporary
    folders an interrupted run may have left (never a finished trial)."""
    out = Path(out)
    allowed = "a new folder, or the folder of an earlier batch of the same experiment"
    if out.exists() and not out.is_dir():
        raise InputError(field, f"{out} exists and is not a folder", allowed)
    if out.is_dir() and any(out.iterdir()):
        if not is_batch_folder(out):
            raise InputError(field, f"{out} is not empty and holds no batch ({EXPERIMENT_JSON} missing)", allowed)
        foreign = sorted(p.name for p in out.iterdir() if p.name not in BATCH_ENTRIES)
        if foreign:
            raise InputError(field, f"{out} holds files mmh-drake batch did not write ({', '.join(foreign[:3])})",
                             allowed)
        earlier = json.loads((out / EXPERIMENT_JSON).read_text()).get("design_key")
        if earlier != key:
            raise InputError(field, f"{out} holds a batch of another experiment (another name or other trials)",
                             allowed)
    else:
        check_output_folder(out, field)
        out.mkdir(parents=True, exist_ok=True)
        _write_atomically(out / EXPERIMENT_JSON, json.dumps(
            {"design_key": key, "experiment_file": experiment_text}, indent=2).encode() + b"\n")
    trials = out / TRIALS_FOLDER
    trials.mkdir(exist_ok=True)
    for stale in trials.glob(f".*{PARTIAL_MARK}*"):
        shutil.rmtree(stale, ignore_errors=True)
    return out


def finished_trials(out) -> dict[str, str]:
    """{trial: fingerprint} of the trials whose folder is complete."""
    trials = Path(out) / TRIALS_FOLDER
    if not trials.is_dir():
        return {}
    return {p.name: json.loads((p / TRIAL_SUMMARY).read_text()).get("fingerprint", "")
            for p in trials.iterdir() if (p / TRIAL_SUMMARY).is_file()}


def write_trial(out, trial_id: str, files: dict[str, bytes]) -> Path:
    """Write one trial's folder atomically (complete, or not at all)."""
    target = Path(out) / TRIALS_FOLDER / trial_id
    with atomic_output_folder(target, f"trial {trial_id}") as tmp:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
    return target


def trial_folder(out, trial_id: str) -> Path:
    return Path(out) / TRIALS_FOLDER / trial_id


def read_trial_row(out, trial_id: str) -> dict:
    return json.loads((trial_folder(out, trial_id) / TRIAL_SUMMARY).read_text())["row"]


def read_trial_summary(out, trial_id: str) -> dict:
    return json.loads((trial_folder(out, trial_id) / TRIAL_SUMMARY).read_text())


def write_results(out, table: pd.DataFrame) -> tuple[Path, Path]:
    """``results.parquet`` (pyarrow) and ``results.csv``, each replaced atomically."""
    out = Path(out)
    paths = out / RESULTS_PARQUET, out / RESULTS_CSV
    tmp = [p.with_name(f".{p.name}{PARTIAL_MARK}") for p in paths]
    table.to_parquet(tmp[0], engine="pyarrow", index=False)
    table.to_csv(tmp[1], index=False)
    for t, p in zip(tmp, paths):
        os.replace(t, p)
    return paths


def read_results(out) -> pd.DataFrame:
    """The table of a batch folder (``results.parquet``)."""
    path = Path(out) / RESULTS_PARQUET
    if not path.is_file():
        raise InputError("RESULT_DIR", f"{out} has no {RESULTS_PARQUET}", "a finished mmh-drake batch folder")
    return pd.read_parquet(path, engine="pyarrow")


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}{PARTIAL_MARK}")
    tmp.write_bytes(data)
    os.replace(tmp, path)
