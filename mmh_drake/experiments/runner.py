"""Run an experiment's trials on local worker processes or a dask.distributed cluster, resumably.

One code path for both: a :class:`distributed.Client`, either of a
:class:`distributed.LocalCluster` of ``workers`` single-threaded processes (the default) or
of the scheduler at ``scheduler`` (``tcp://host:8786``; its workers need mmh-drake
installed, not the output folder: they return each trial's row and file contents, and this
process writes them). Each worker process keeps its Drake models between trials
(:mod:`.trial`).

Resumable: trials whose folder is complete in ``out`` (with the trial's current fingerprint:
a task file edited since makes its trials run again) are not run again; every finished
trial is written atomically as soon as it arrives, so an interrupted batch loses only the
trials in flight. The table is built from the trial folders in design order, so a resumed
batch gives the same table as an uninterrupted one (up to the run's own ``wall_time_s``).
"""

from __future__ import annotations

import logging
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from ..errors import InputError
from ..io.experiment_files import finished_trials, prepare_batch_folder, read_trial_row, write_results, write_trial
from .design import Trial, design_key, design_trials
from .schema import Experiment
from .table import experiment_table
from .trial import TrialOutcome, failed_outcome, run_trial

WORKERS_RANGE = (1, 256)


@dataclass(frozen=True)
class BatchResult:
    """``table`` every trial of the design (tidy, :mod:`.table`); ``ran`` trials run now (of
    which ``changed`` had a finished folder of an earlier version of their task),
    ``skipped`` found finished; ``failed`` trial ids of failed trials in the table;
    ``wall_time_s`` of this run; ``out`` the batch folder."""

    table: pd.DataFrame
    ran: int
    changed: int
    skipped: int
    failed: tuple[str, ...]
    wall_time_s: float
    out: Path


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def check_workers(workers: int | None, scheduler: str | None) -> None:
    if workers is not None and scheduler is not None:
        raise InputError("--workers", "given with --scheduler", "one of them: local processes or a cluster")
    if workers is not None and not WORKERS_RANGE[0] <= workers <= WORKERS_RANGE[1]:
        raise InputError("--workers", f"{workers} is out of range", f"{WORKERS_RANGE[0]} to {WORKERS_RANGE[1]}")


def run_batch(experiment: Experiment, out=None, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, trials: list[Trial] | None = None, experiment_text: str = "") -> BatchResult:
    """Run every trial of ``experiment`` not yet finished in ``out`` (default the
    experiment's ``out``); see the module docstring. ``trials`` a subset of the design
    (default all)."""
    t0 = time.perf_counter()
    check_workers(workers, scheduler)
    design = design_trials(experiment) if trials is None else trials
    out = prepare_batch_folder(experiment.out if out is None else out, experiment_text,
                               design_key(experiment.name, design))
    done = finished_trials(out)
    todo = [t for t in design if done.get(t.trial_id) != t.fingerprint]
    changed = sum(t.trial_id in done for t in todo)
    if todo:
        with _client(workers, scheduler, len(todo)) as client:
            _run(client, todo, out, progress)
    rows = [read_trial_row(out, t.trial_id) for t in design]
    table = experiment_table(rows, experiment.factors)
    write_results(out, table)
    failed = tuple(table.loc[~table["success"], "trial"])
    return BatchResult(table, len(todo), changed, len(design) - len(todo), failed, time.perf_counter() - t0, out)


@contextmanager
def _client(workers: int | None, scheduler: str | None, trials: int):
    # dask is imported here, not at module level: `mmh-drake --help` and the experiment
    # checks should not wait for it.
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise InputError("--scheduler", f"cannot connect to {scheduler} ({e})",
                             "the address of a running dask scheduler, e.g. tcp://host:8786") from None
        with client:
            yield client
        return
    n = min(workers or default_workers(), trials)
    # ":0": the scheduler's HTTP server (dashboard) on a free port; None still binds 8787 in
    # distributed 2026.11 and warns when another cluster holds it.
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _run(client, todo: list[Trial], out: Path, progress: bool) -> None:
    from distributed import as_completed
    futures = {client.submit(run_trial, t, key=f"mmh-trial-{t.trial_id}-{t.index}", pure=False): t for t in todo}
    failed = 0
    with tqdm(total=len(todo), desc="batch", unit="trial", file=sys.stderr, disable=not progress,
              dynamic_ncols=True) as bar:
        for future in as_completed(futures):
            trial = futures[future]
            try:
                outcome: TrialOutcome = future.result()
            except Exception as e:  # the worker died or the task could not run: recorded, the batch goes on
                outcome = failed_outcome(trial, f"worker failed: {type(e).__name__}: {e}")
            write_trial(out, trial.trial_id, outcome.files)
            failed += not outcome.row["success"]
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
