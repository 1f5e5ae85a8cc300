"""Benchmark of ``mmh-drake batch``: wall time of a whole experiment with 1 and 2 workers.

Run from the repository root (CPU-heavy: use ``nice`` on a shared machine)::

    python tests/benchmarks/bench_batch.py                         # experiment_original, 1 and 2 workers
    python tests/benchmarks/bench_batch.py --ranges lift twist     # without the step conditions
    python tests/benchmarks/bench_batch.py --subjects 4 --workers 2  # a quick look
    python tests/benchmarks/bench_batch.py --method trajopt --workers 2
    python tests/benchmarks/bench_batch.py --json batch.json --keep results/bench_batch   # then analyze them

For each worker count, a fresh batch folder (a temporary one) and the same code path as the
command (:func:`mmh_drake.experiments.runner.run_batch`: a dask LocalCluster of single-threaded
worker processes, cluster start-up and shutdown included): the wall time, trials per second,
failures (grouped by reason), where the time of a trial goes (mean seconds per step, by
range, from each trial's ``summary.json``) and the load average before and after (other
processes on the machine inflate the figures). Then the speed-up of 2 over 1 worker.
Prints a table; asserts nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from collections import Counter
from pathlib import Path

import pandas as pd

from mmh_drake.experiments.design import design_trials
from mmh_drake.experiments.loader import load_experiment
from mmh_drake.experiments.runner import run_batch
from mmh_drake.io.experiment_files import read_trial_summary
from mmh_drake.tasks.schema import Method


def bench(experiment, trials, workers: int, keep: Path | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "batch" if keep is None else keep / f"workers{workers}"
        if out.exists():
            raise SystemExit(f"{out} exists: a benchmark starts from an empty batch folder")
        load_before = os.getloadavg()
        t0 = time.perf_counter()
        result = run_batch(experiment, out, workers=workers, progress=True, trials=trials)
        wall = time.perf_counter() - t0
        load_after = os.getloadavg()
        steps = []
        for t in trials:
            s = read_trial_summary(result.out, t.trial_id)
            steps.append({"range": t.levels.get("range", ""), "wall_time_s": s["row"]["wall_time_s"],
                          **s.get("timings_s", {})})
    table = result.table
    failed = table.loc[~table["success"]]
    reasons = Counter(f"{g}: {r.split(' (allowed')[0][:90]}" for g, r in zip(failed["task"], failed["reason"]))
    per_step = pd.DataFrame(steps).groupby("range").mean(numeric_only=True).round(3).to_dict(orient="index")
    return {"workers": workers, "trials": len(trials), "wall_s": wall, "trials_per_s": len(trials) / wall,
            "succeeded": int(table["success"].sum()), "failed": len(result.failed),
            "failure_reasons": dict(reasons.most_common(12)), "mean_s_per_trial_by_range": per_step,
            "sum_trial_s": float(pd.DataFrame(steps)["wall_time_s"].sum()),
            "load_before": load_before, "load_after": load_after}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", default="experiment_original")
    ap.add_argument("--ranges", nargs="+", help="run only these levels of the range factor")
    ap.add_argument("--subjects", nargs="+", help="run only these subjects (ids)")
    ap.add_argument("--method", choices=[m.value for m in Method], help="override the experiment's method")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--keep", type=Path, help="keep each run's batch folder as KEEP/workers<N> (for analyze)")
    args = ap.parse_args()
    experiment = load_experiment(args.experiment)
    if args.method:
        experiment = dataclasses.replace(experiment, method=Method(args.method))
    trials = design_trials(experiment)
    if args.ranges:
        trials = [t for t in trials if t.levels.get("range") in args.ranges]
    if args.subjects:
        trials = [t for t in trials if t.subject in args.subjects]
    print(f"{experiment.name}: {len(trials)} trials, method {experiment.method.value}, "
          f"{os.cpu_count()} CPUs, OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '')!r}")
    rows = [bench(experiment, trials, w, args.keep) for w in args.workers]
    print("\n| workers | trials | succeeded | failed | wall s | trials/s | sum of trial s | load before / after |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['workers']} | {r['trials']} | {r['succeeded']} | {r['failed']} | {r['wall_s']:.1f} | "
              f"{r['trials_per_s']:.2f} | {r['sum_trial_s']:.1f} | {r['load_before'][0]:.2f} / {r['load_after'][0]:.2f} |")
    for r in rows:
        print(f"workers {r['workers']}: mean s per trial by range {r['mean_s_per_trial_by_range']}")
        for reason, n in r["failure_reasons"].items():
            print(f"  failed x{n}: {reason}")
    by = {r["workers"]: r["wall_s"] for r in rows}
    if 1 in by and 2 in by:
        print(f"speed-up 1 -> 2 workers: {by[1] / by[2]:.2f}x")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
