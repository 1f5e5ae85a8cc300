"""Benchmark of step and carry tasks with the trajectory optimization (lift, balanced walk, set-down).

Run from the repository root (CPU-heavy: use ``nice`` on a shared machine)::

    python tests/benchmarks/bench_walking_trajopt.py                     # the default subject's five walking tasks
    nice -n 10 python tests/benchmarks/bench_walking_trajopt.py --tasks step_slow_20lb step_slow_10lb \\
        step_fast_10lb --subjects 1 2 3 4 5 6 7 8 9 10                     # the subjects sweep (~35 min, one core)

For every task and subject, in one process: ``solve_walking_trajopt`` (the verdict, seconds of
each phase, CoM corrections and the CoM model kept) and, of the assembled motion by the project's own inverse dynamics,
the least needed-CoP margin over all frames (m; >= 0.01 is the issue's acceptance) and the
peak torque/strength. Prints a table; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from mmh_drake.tasks.loader import load_task
from mmh_drake.trajopt.walking import solve_walking_trajopt

WALKING_TASKS = ("step_slow_20lb", "step_slow_10lb", "step_fast_20lb", "step_fast_10lb", "carry_slow_20lb")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(WALKING_TASKS))
    parser.add_argument("--subjects", nargs="+", default=[None], help="packaged subject ids (default: the task's)")
    args = parser.parse_args()
    print("| task | subject | outcome | min CoP margin m | peak torque / strength | corrections (CoM model) | "
          "lift / walk / set-down s | total s |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.tasks:
        for subject in args.subjects:
            t0 = time.perf_counter()
            r = solve_walking_trajopt(load_task(name, subject))
            total = time.perf_counter() - t0
            if not r.success:
                print(f"| {name} | {subject or 'task'} | failed: {r.failure} | | | | | {total:.0f} |", flush=True)
                continue
            joint = max(r.peak_torque_ratio, key=r.peak_torque_ratio.get)
            print(f"| {name} | {subject or 'task'} | solved | {r.min_cop_support_margin_m:.3f} | "
                  f"{r.peak_torque_ratio[joint]:.2f} ({joint.replace('_r_', '_')}) | "
                  f"{r.corrections} ({r.com_model.value}) | "
                  f"{r.lift.solve_s:.0f} / {r.walk_s:.0f} / {r.set_down.solve_s:.0f} | {total:.0f} |", flush=True)


if __name__ == "__main__":
    main()
