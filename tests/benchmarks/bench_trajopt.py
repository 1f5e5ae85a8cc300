"""Benchmark of the trajectory optimization beside the per-frame IK, on the symmetric lifts and the twists.

Run from the repository root (CPU-heavy: use ``nice`` on a shared machine)::

    python tests/benchmarks/bench_trajopt.py                          # 5 symmetric lifts, 25 and 50 knots
    python tests/benchmarks/bench_trajopt.py --tasks twist_slow_20lb --knots 12 16
        # a twist: the whole-body problem (knots = its whole_body_knots)
    python tests/benchmarks/bench_trajopt.py --tasks default --knots 25 --json trajopt.json
    python tests/benchmarks/bench_trajopt.py --knots 25 --processes 1
        # the symmetric lifts' knots all in one process (default: 2, this process and a worker)
    nice -n 10 python tests/benchmarks/bench_trajopt.py --subjects 1 2 3 4 5 6 7 8 9 10 --knots 25
        # the subjects sweep (~15 min on 2 cores): the symmetric original-condition lifts of
        # each packaged subject, one knot count, no per-frame IK column
    nice -n 10 python tests/benchmarks/bench_trajopt.py --subjects 1 2 3 4 5 6 7 8 9 10 --knots 25 \
        --whole-body-knots 12 --tasks twist_slow_10lb twist_slow_20lb twist_fast_10lb twist_fast_20lb
        # the twists' sweep (whole-body problem at 12 knots)
    nice -n 10 python tests/benchmarks/bench_trajopt.py --tasks default --subjects 1 2 3 --knots 25 --free-stance
        # the same with the stance offset a decision variable (column "stance m")

For every task, in the same run and process (after one warm-up of each method):

* per-frame IK: seconds of ``simulate_task`` at 50 frames (box path, program, all frames);
* trajopt: seconds of ``solve_trajopt`` per 50-frame lift (warm start by the per-frame IK,
  program build, SNOPT solve, checks, 50-frame resample) at each knot count, the solve
  seconds alone, knot evaluations, solves (restarts), the verdict; a symmetric lift's knots
  shared by ``--processes`` processes (the solution is the same for any count);
* the kinetics of both motions by the project's own inverse dynamics
  (``analyze_motion``): min CoP support margin (m; >= 0.01 is the issue's acceptance),
  peak L5/S1 moment (N m) and compression (N), and for trajopt the peak torque/strength;
* between the two knot counts, the relative change of the L5/S1 peaks (target <= 3 %).

Prints a table; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.simulation.simulate import simulate_task
from mmh_drake.tasks.loader import load_task
from mmh_drake.trajopt.problem import TrajoptOptions
from mmh_drake.trajopt.simulation_result import simulation_result
from mmh_drake.trajopt.solve import TrajoptSolver, solve_trajopt

SYMMETRIC_LIFTS = ("default", "lift_slow_10lb", "lift_slow_20lb", "lift_fast_10lb", "lift_fast_20lb")
FRAMES = 50


def kinetics_figures(motion) -> dict:
    table = analyze_motion(motion).table
    return {"min_cop_support_margin_m": float(np.nanmin(table["cop_support_margin_m"])),
            "l5s1_moment_peak_Nm": float(table["l5s1_extension_moment_Nm"].abs().max()),
            "l5s1_compression_peak_N": float(table["l5s1_compression_N"].max())}


def bench_task(name: str, knots: tuple[int, ...], solver: TrajoptSolver, processes: int) -> dict:
    task = load_task(name)
    t0 = time.perf_counter()
    ik = simulate_task(task, frames=FRAMES, keep_going=True)
    row = {"task": name, "ik_s": time.perf_counter() - t0, "ik": kinetics_figures(ik.motion), "trajopt": {}}
    for n in knots:
        t0 = time.perf_counter()
        r = solve_trajopt(task, TrajoptOptions(knots=n, whole_body_knots=n), solver, frames=FRAMES,
                          processes=processes)
        row["trajopt"][n] = {"total_s": time.perf_counter() - t0, "solve_s": r.total_solve_s, "evaluations": r.evaluations,
                             "attempts": r.attempts, "verdict": r.status.describe(), "success": r.success,
                             "violated": r.violated[:3], "peak_torque_ratio": r.peak_torque_ratio,
                             **kinetics_figures(r.motion)}
    if len(knots) >= 2:
        a, b = row["trajopt"][knots[0]], row["trajopt"][knots[-1]]
        row["l5s1_change"] = {k: abs(b[k] - a[k]) / abs(a[k]) for k in ("l5s1_moment_peak_Nm", "l5s1_compression_peak_N")}
    return row


def sweep_row(name: str, subject: int, knots: int, solver: TrajoptSolver, free_stance: bool = False,
              whole_body_knots: int | None = None, processes: int = 1) -> dict:
    """One (task, subject) of the subjects sweep: solved, min CoP margin, peak torque/strength,
    frames failing the per-frame checks, L5/S1 peaks, stance offset, seconds."""
    task = load_task(name, subject_override=subject)
    t0 = time.perf_counter()
    options = TrajoptOptions(knots=knots, whole_body_knots=whole_body_knots or knots, free_stance=free_stance)
    r = solve_trajopt(task, options, solver, frames=FRAMES, processes=processes)
    total_s = time.perf_counter() - t0
    worst = max(r.peak_torque_ratio, key=r.peak_torque_ratio.get)
    frames_failed = sum(not rep.success for rep in simulation_result(r).reports)
    return {"task": name, "subject": subject, "success": r.success, "verdict": r.status.describe(),
            "formulation": r.formulation, "knots_used": r.knots_used, "total_s": total_s, "min_cop_support_margin_m": r.min_cop_support_margin_m,
            "max_torque_ratio": r.peak_torque_ratio[worst], "max_torque_joint": worst, "frames_failed": frames_failed,
            "stance_offset_m": r.stance_offset_m, "violated": r.violated[:3],
            "dense_min_cop_support_margin_m": r.dense.min_cop_support_margin_m,
            "dense_max_torque_ratio": max(r.dense.peak_torque_ratio.values()), "dense_max_torque_joint": r.dense.worst_joint,
            "strength_check": None if r.strength_check is None else r.strength_check.describe(),
            "attempts": r.attempts, "dense_passes": r.dense.passes,
            "knot_fallback": None if r.knot_fallback is None else r.knot_fallback.describe(),
            "refinement": None if r.refinement is None else r.refinement.describe(),
            **kinetics_figures(r.motion)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", default=list(SYMMETRIC_LIFTS))
    p.add_argument("--knots", nargs="+", type=int, default=[25, 50])
    p.add_argument("--solver", choices=[s.value for s in TrajoptSolver], default="snopt")
    p.add_argument("--json", help="also write the rows to this file")
    p.add_argument("--subjects", nargs="+", type=int, help="sweep these packaged subjects (first --knots only)")
    p.add_argument("--free-stance", action="store_true", help="the stance offset is a decision variable (sweep)")
    p.add_argument("--whole-body-knots", type=int, help="knots of the whole-body problem in a sweep (default: --knots)")
    p.add_argument("--processes", type=int, default=2,
                   help="processes sharing a symmetric lift's knots (default 2; a sweep running beside another: 1)")
    args = p.parse_args(argv)
    solver = TrajoptSolver(args.solver)
    if args.subjects:
        tasks = args.tasks
        rows = []
        print(f"{'task':16s} {'subj':>4s} {'knots':>5s} {'solved':>6s} {'CoP m':>7s} {'max t/S':>7s} {'joint':>22s} "
              f"{'dense CoP':>9s} {'dense t/S':>9s} "
              f"{'bad fr':>6s} {'L5S1 Nm':>8s} {'comp N':>7s} {'stance m':>8s} {'s':>6s}  verdict")
        for name in tasks:
            for sid in args.subjects:
                r = sweep_row(name, sid, args.knots[0], solver, args.free_stance, args.whole_body_knots,
                              args.processes)
                rows.append(r)
                print(f"{name:16s} {sid:4d} {r['knots_used']:5d} {str(r['success']):>6s} {r['min_cop_support_margin_m']:7.3f} "
                      f"{r['max_torque_ratio']:7.2f} {r['max_torque_joint']:>22s} "
                      f"{r['dense_min_cop_support_margin_m']:9.3f} {r['dense_max_torque_ratio']:9.2f} {r['frames_failed']:6d} "
                      f"{r['l5s1_moment_peak_Nm']:8.1f} {r['l5s1_compression_peak_N']:7.0f} {r['stance_offset_m']:+8.3f} "
                      f"{r['total_s']:6.1f}  {r['verdict']}"
                      + ("" if r["success"] else f" {r['violated']} {r['strength_check'] or ''}")
                      + ("" if r["refinement"] is None else f"; {r['refinement']}"), flush=True)
        certified = sum(r["success"] and "INFO" not in r["verdict"] for r in rows)
        print(f"solved {sum(r['success'] for r in rows)}/{len(rows)} ({certified} certified optimal by the solver, "
              "the others accepted feasible by the independent check)")
        if args.json:
            with open(args.json, "w") as f:
                json.dump(rows, f, indent=2, default=str)
        return 0
    # Warm-up: imports, first plant builds and SNOPT's first call are not the method's cost.
    simulate_task(load_task("default"), frames=10)
    rows = []
    print(f"{'task':16s} {'IK s':>6s} {'IK CoP m':>9s} {'IK L5S1':>8s} | {'knots':>5s} {'total s':>8s} {'solve s':>8s} "
          f"{'evals':>6s} {'CoP m':>7s} {'L5S1 Nm':>8s} {'comp N':>7s} {'max t/S':>7s}  verdict")
    for name in args.tasks:
        row = bench_task(name, tuple(args.knots), solver, args.processes)
        rows.append(row)
        for n, t in row["trajopt"].items():
            print(f"{name:16s} {row['ik_s']:6.2f} {row['ik']['min_cop_support_margin_m']:9.3f} "
                  f"{row['ik']['l5s1_moment_peak_Nm']:8.1f} | {n:5d} {t['total_s']:8.1f} {t['solve_s']:8.1f} "
                  f"{t['evaluations']:6d} {t['min_cop_support_margin_m']:7.3f} {t['l5s1_moment_peak_Nm']:8.1f} "
                  f"{t['l5s1_compression_peak_N']:7.0f} {max(t['peak_torque_ratio'].values()):7.2f}  {t['verdict']}"
                  + ("" if t["success"] else f" FAILED {t['violated']}"))
        if "l5s1_change" in row:
            c = row["l5s1_change"]
            print(f"{'':16s} L5/S1 peak change {args.knots[0]} -> {args.knots[-1]} knots: moment "
                  f"{100 * c['l5s1_moment_peak_Nm']:.1f} %, compression {100 * c['l5s1_compression_peak_N']:.1f} %")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
