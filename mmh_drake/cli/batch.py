"""``mmh-drake batch``: run an experiment file's trials and write its tidy table.

The experiment file, its tasks, every trial's varied task, ``--workers``/``--scheduler``
and ``--out`` are checked before anything is simulated (one line, exit 2).
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from ..experiments.design import design_trials
from ..experiments.loader import experiment_file, load_experiment
from ..experiments.runner import check_workers, default_workers, run_batch
from ..io.experiment_files import RESULTS_CSV, RESULTS_PARQUET

HELP = "run an experiment file (factors x subjects x replications) on local processes or a dask cluster"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("experiment", metavar="EXPERIMENT",
                   help="experiment file (a path, or a packaged experiment, e.g. experiment_original)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help=f"local worker processes (default: the cores, {default_workers()})")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="a dask.distributed scheduler (tcp://host:8786) whose workers run the trials")
    p.add_argument("--out", type=Path, help="batch folder (default: the experiment's `out`); an earlier batch "
                   "folder of the same experiment is resumed: only missing trials run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    check_workers(args.workers, args.scheduler)
    path = experiment_file(args.experiment)
    experiment = load_experiment(path)
    trials = design_trials(experiment)
    result = run_batch(experiment, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress, trials=trials, experiment_text=path.read_text())
    table = result.table
    changed = f", {result.changed} of them changed since the last run" if result.changed else ""
    print(f"batch {experiment.name}: {len(table)} trials ({result.ran} run now{changed}, {result.skipped} found "
          "finished), "
          f"{int(table['success'].sum())} succeeded, {len(result.failed)} failed; {result.wall_time_s:.1f} s")
    if result.failed:
        reasons = Counter(r.split(" (allowed")[0] for r in table.loc[~table["success"], "reason"])
        for reason, n in reasons.most_common(3):
            print(f"  failed x{n}: {reason}")
    print(f"wrote {result.out / RESULTS_PARQUET} and {RESULTS_CSV}")
    return 0
