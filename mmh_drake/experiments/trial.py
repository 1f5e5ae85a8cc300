"""One trial in a worker process: simulate, kinetics, peaks, the NIOSH equation, small files.

:func:`run_trial` never raises for a trial that fails (IK frame, trajopt infeasible or not
applicable, implausible motion): the outcome says why, and the batch goes on. It returns
the trial's table row and the bytes of its files, so that the process that owns the output
folder writes them (a dask cluster's workers need not share its file system).

Per-process cache (:data:`_MODELS`): the body model (generated URDF) and the
:class:`~mmh_drake.dynamics.inverse_dynamics.KineticsModel` (a Drake plant) of every subject
are built once per worker process and reused by all its trials; the IK program is built
per trial by :func:`~mmh_drake.simulation.simulate.simulate_task` (about 15 ms of a
0.3-0.5 s trial, measured; the box path and the IK solves dominate).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from ..analysis.niosh_lifting_equation import niosh_lifting_equation_for_task
from ..analysis.peaks import kinetics_peaks
from ..body.model import BodyModel
from ..dynamics.analyze import analyze_motion
from ..dynamics.inverse_dynamics import KineticsModel
from ..errors import MmhError
from ..io.experiment_files import TRIAL_SUMMARY
from ..io.frame_positions_files import write_frame_positions
from ..io.kinetics_files import KINETICS_CSV, write_kinetics_csv
from ..io.motion_files import write_motion
from ..motion.plausibility import check_motion_speeds
from ..simulation.simulate import simulate_task
from ..tasks.schema import Method
from ..trajopt.problem import TrajoptOptions
from ..trajopt.solve import simulation_result, solve_trajopt
from .design import Trial
from .table import equation_values, peak_values

#: (subject, table) -> (BodyModel, KineticsModel), per worker process.
_MODELS: dict = {}


@dataclass(frozen=True)
class TrialOutcome:
    """``row`` the table row (see :mod:`.table`); ``files`` {file name: bytes} of the trial
    folder (empty for a failed trial except its summary); ``timings_s`` where the time went."""

    row: dict
    files: dict[str, bytes]
    timings_s: dict[str, float]


def models(task) -> tuple[BodyModel, KineticsModel]:
    """The cached body and kinetics models of ``task``'s subject (built on first use)."""
    key = (task.subject, task.table)
    if key not in _MODELS:
        body = BodyModel.from_subject(task.subject, task.table)
        _MODELS[key] = (body, KineticsModel(body))
    return _MODELS[key]


def trial_row(trial: Trial) -> dict:
    """The row of ``trial`` before it runs: design columns, the NIOSH lifting equation of
    its task (it rates the task, not the motion), ``success`` False, empty motion columns."""
    task = trial.task
    return {"trial": trial.trial_id, "index": trial.index, **trial.levels, "subject": trial.subject,
            "replication": trial.replication, "task": task.name, "method": trial.method.value,
            "duration_s": task.duration_s, "duration_scale": trial.duration_scale,
            "start_forward_offset_m": trial.start_forward_offset_m, "success": False, "reason": "",
            "frames": trial.frames or task.frames, **peak_values(None),
            **equation_values(niosh_lifting_equation_for_task(task).to_dict()), "wall_time_s": math.nan}


def failed_outcome(trial: Trial, reason: str) -> TrialOutcome:
    """A failed trial's outcome (e.g. its worker died): the row with the reason, no files but the summary."""
    row = {**trial_row(trial), "reason": _one_line(reason)}
    return TrialOutcome(row, {TRIAL_SUMMARY: _summary_bytes(trial, row, {})}, {})


def run_trial(trial: Trial) -> TrialOutcome:
    """Simulate one trial (see the module docstring)."""
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    row = trial_row(trial)
    files: dict[str, bytes] = {}
    peaks = None
    try:
        body, kinetics_model = models(trial.task)
        timings["models_s"] = time.perf_counter() - t0
        t = time.perf_counter()
        result = _simulate(trial, body)
        motion = result.motion
        check_motion_speeds(motion.time_s, motion.columns, "simulated motion", motion.frame_ok, first_line=0,
                            row_label="frames")
        timings["simulate_s"] = time.perf_counter() - t
        t = time.perf_counter()
        kin = analyze_motion(motion, model=kinetics_model)
        peaks = kinetics_peaks(kin, motion.frame_ok)
        timings["kinetics_s"] = time.perf_counter() - t
        t = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            names = [p.name for p in write_motion(motion, out)]
            names.append(write_frame_positions(motion, out).name)
            names.append(write_kinetics_csv(out / KINETICS_CSV, kin, motion.frame_ok).name)
            files = {n: (out / n).read_bytes() for n in names}
        timings["files_s"] = time.perf_counter() - t
        row.update(success=True, frames=motion.frames, **peak_values(peaks))
    except MmhError as e:
        row["reason"] = _one_line(str(e))
    except Exception as e:  # a bug must not stop the batch either; the reason says where
        where = traceback.extract_tb(e.__traceback__)[-1]
        row["reason"] = _one_line(f"{type(e).__name__}: {e} ({Path(where.filename).name}:{where.lineno})")
    row["wall_time_s"] = time.perf_counter() - t0
    files[TRIAL_SUMMARY] = _summary_bytes(trial, row, timings, peaks)
    return TrialOutcome(row, files, timings)


def _summary_bytes(trial: Trial, row: dict, timings: dict, peaks: dict | None = None) -> bytes:
    """summary.json of a trial: its fingerprint, its row, where the time went and the
    kinetics peaks (:func:`~mmh_drake.analysis.peaks.kinetics_peaks`, as in a simulate
    folder's summary)."""
    summary = {"fingerprint": trial.fingerprint, "row": row, "timings_s": timings, "peaks": peaks}
    return (json.dumps(summary, indent=2, default=_json_number) + "\n").encode()


def _simulate(trial: Trial, body: BodyModel):
    task = trial.task
    if trial.method is Method.TRAJOPT:
        solved = solve_trajopt(task, TrajoptOptions(technique=task.solver.technique), frames=trial.frames, body=body)
        if not solved.success:
            raise SolverErrorText(solved.describe_failure())
        return simulation_result(solved)
    return simulate_task(task, frames=trial.frames, body=body)


class SolverErrorText(MmhError):
    """A trajectory optimization that did not solve (its own description as the reason)."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _json_number(x):
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serializable: {type(x).__name__}")
