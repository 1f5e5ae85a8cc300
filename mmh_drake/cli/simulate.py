"""``mmh-drake simulate``: simulate a task file and write its output folder.

Everything that can be checked is checked before the simulation starts (task file,
``--frames``, ``--out``, ``--initial-posture``); the output folder is written atomically
(:mod:`mmh_drake.io.output_folder`), so a failed or interrupted run leaves earlier results
as they were.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .process_options import add_process_argument, processes_of
from ..analysis.niosh_lifting_equation import NioshLiftingResult, niosh_lifting_equation_for_task
from ..errors import InputError, SolverError
from ..io.motion_files import read_posture
from ..io.output_folder import check_output_folder
from ..io.simulation_files import write_outputs
from ..motion.plausibility import check_motion_speeds
from ..planning.hand_path import FRAMES_RANGE
from ..simulation.simulate import simulate_task
from ..tasks.loader import load_task
from ..tasks.schema import Method
from ..trajopt.problem import TrajoptOptions
from ..trajopt.solve import simulation_result, solve_trajopt
from ..trajopt.walking import solve_walking_trajopt, walking_simulation_result


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("task", help="task file (a path, or the name of a packaged task, e.g. default or twist_fast_20lb)")
    p.add_argument("--subject", help="subject id from the packaged subjects table (default: the task file's subject)")
    p.add_argument("--frames", type=int, help=f"frame count, {FRAMES_RANGE[0]} to {FRAMES_RANGE[1]} "
                   "(default: 50 for a lift, 100 for a twist)")
    p.add_argument("--out", type=Path, help="output folder (default: results/<task name>); written when complete, "
                   "replacing an earlier output folder there as a whole")
    p.add_argument("--no-html", action="store_true", help="do not write animation.html")
    p.add_argument("--initial-posture", type=Path, metavar="CSV",
                   help="pickup posture to start from (e.g. measured): a CSV with the joint-angle columns of "
                   "joint_angles.csv in rad; its first row is used; every joint must be given")
    p.add_argument("--partial-posture", action="store_true",
                   help="with --initial-posture: allow a posture that lacks joints; they start at standing (0 rad)")
    p.add_argument("--keep-going", action="store_true",
                   help="keep failed frames (marked frame_ok False in every table, excluded from the peaks) "
                   "instead of stopping at the first")
    p.add_argument("--method", choices=[m.value for m in Method],
                   help="frame-ik: the original's per-frame IK along a planned box path; trajopt: the whole lift as "
                   "one optimal control problem; a step or carry as a lift, a dynamically balanced walk and a set-down "
                   "(default: the task's [solver] method)")
    p.add_argument("--knots", type=int, default=None,
                   help=f"with --method trajopt: knots of the dynamics and constraints (default "
                   f"{TrajoptOptions().knots} for a symmetric lift, {TrajoptOptions().whole_body_knots} for the "
                   f"whole-body problem of a twist, whose dynamics also hold midway between knots)")
    add_process_argument(p)
    p.add_argument("--free-stance", action="store_true",
                   help="with --method trajopt: the optimizer chooses where the feet stand (one forward offset of "
                   "both feet, within +-0.3 m of the task's stance, kept for the whole lift)")


def run(args) -> int:
    task = load_task(args.task, args.subject)
    if args.frames is not None and not FRAMES_RANGE[0] <= args.frames <= FRAMES_RANGE[1]:
        raise InputError("--frames", f"{args.frames} is out of range", f"{FRAMES_RANGE[0]} to {FRAMES_RANGE[1]}")
    out = args.out if args.out is not None else Path("results") / task.name
    check_output_folder(out, "--out")
    processes = processes_of(args)
    if args.partial_posture and args.initial_posture is None:
        raise InputError("--partial-posture", "given without --initial-posture", "use both, or neither")
    # Checked here, before solving, so a task the equation cannot rate fails fast (write_outputs
    # computes the same for summary.json).
    niosh = niosh_lifting_equation_for_task(task)
    posture = None
    if args.initial_posture is not None:
        posture = read_posture(args.initial_posture, partial=args.partial_posture)
    method = Method(args.method) if args.method is not None else task.solver.method
    if method is Method.TRAJOPT and task.walks and args.free_stance:
        raise InputError("--free-stance", f"given for {task.name}, a {task.kind} task",
                         "lifts and twists only: a walk starts with the heels at the origin")
    if method is Method.TRAJOPT:
        result = _trajopt(task, args, posture, processes)
    else:
        result = simulate_task(task, frames=args.frames, keep_going=args.keep_going, initial_posture=posture,
                               progress=True)
    motion = result.motion
    try:
        check_motion_speeds(motion.time_s, motion.columns, "simulated motion", motion.frame_ok, first_line=0,
                            row_label="frames")
    except InputError as e:
        found = "the trajectory optimization" if method is Method.TRAJOPT else "the IK"
        raise SolverError(f"{e}; {found} found no motion a person could make from this start"
                          + (" (check --initial-posture)" if posture is not None else "")) from None
    _, summary = write_outputs(result, out, html=not args.no_html, field="--out")
    print_summary(task, result, summary, out, niosh)
    return 0


#: Peak torque / strength from which a trajopt motion is warned to be above strength: a split
#: kept within strength by its QP may end a hair above 1.00, which is not "above".
ABOVE_STRENGTH_RATIO = 1.005


def _trajopt(task, args, posture, processes: int):
    """The trajectory optimization's SimulationResult; a failed solve stops the run unless
    ``--keep-going`` (its frames are then marked like failed IK frames)."""
    knots = {}
    if args.knots is not None:
        if not 4 <= args.knots <= 200:
            raise InputError("--knots", f"{args.knots} is out of range", "4 to 200")
        knots = {"knots": args.knots, "whole_body_knots": args.knots}
    options = TrajoptOptions(technique=task.solver.technique, free_stance=args.free_stance, **knots)
    if task.walks:
        # Lift, walk, set-down: a failed phase leaves no motion to keep, so it always stops the run.
        trajopt = solve_walking_trajopt(task, options, frames=args.frames, initial_posture=posture,
                                        processes=processes)
        result = walking_simulation_result(trajopt)
    else:
        trajopt = solve_trajopt(task, options, frames=args.frames, initial_posture=posture, processes=processes)
        if not trajopt.success and not (args.keep_going or task.solver.keep_going):
            raise SolverError(trajopt.describe_failure())
        result = simulation_result(trajopt)
    print(trajopt.describe())
    # The program bounds torques at its points only; the kinetics see every frame.
    over = {j: r for j, r in trajopt.peak_torque_ratio.items() if r >= ABOVE_STRENGTH_RATIO}
    if over:
        worst = max(over, key=over.get)
        fraction = trajopt.options.strength_fraction
        # A walk is followed frame by frame by the per-frame IK, which knows no strength.
        why = (f"the walk is not held to strength; the lift and set-down programs hold {fraction:.2f} at their "
               "points only" if task.walks else f"the program holds {fraction:.2f} at its points only")
        print(f"mmh-drake simulate: warning: the motion needs {worst} at {over[worst]:.2f} of its strength "
              f"({len(over)} joint(s) above strength; {why})", file=sys.stderr)
    dense = None if task.walks else trajopt.dense  # a walk's motion is per-frame IK frames, not a spline
    if dense is not None:
        j = dense.worst_joint
        if dense.min_cop_support_margin_m < 0.0 or dense.peak_torque_ratio[j] >= ABOVE_STRENGTH_RATIO:
            print(f"mmh-drake simulate: warning: {dense.describe()}: between its points the motion "
                  + ("needs the centre of pressure outside the feet" if dense.min_cop_support_margin_m < 0.0 else
                     f"needs {j} at {dense.peak_torque_ratio[j]:.2f} of its strength"), file=sys.stderr)
    return result


def print_summary(task, result, summary: dict, out: Path, niosh: NioshLiftingResult) -> None:
    s = summary
    print(f"{task.name} ({task.subject.name}): {s['succeeded_frames']}/{s['frames']} frames, "
          f"max hand error {1e3 * s['max_hand_error_m']:.3f} mm, min clearance {1e3 * s['min_clearance_m']:.1f} mm "
          f"(task {1e3 * task.clearance_m:.0f} mm), min CoM margin {1e3 * s['min_com_margin_m']:.1f} mm; "
          + (f"trajopt {s['solve_s']:.1f} s solve, {s['knots']} knots; {s['wall_time_s']:.2f} s"
             if s.get("method") == "trajopt" else
             f"IK {s['ik_ms_median']:.2f} ms median, {s['ik_ms_max']:.1f} ms max; {s['wall_time_s']:.2f} s"))
    peaks = summary.get("peaks")
    excluded = summary.get("excluded_from_peaks", [])
    if peaks:
        c = peaks["l5s1_compression_N"]
        scope = f" ({peaks['frames_used']} of {s['frames']} frames: {len(excluded)} failed frame(s) excluded)" \
            if excluded else ""
        print(f"L5/S1{scope}: peak compression {c['value']:.0f} N at {100 * c['relative_time']:.0f} % of the task "
              f"(static {peaks['l5s1_compression_static_N']['value']:.0f} N), peak moment "
              f"{peaks['l5s1_moment_Nm']['value']:.0f} N m; NIOSH: {peaks['niosh']['verdict']}")
        margin = peaks.get("min_cop_support_margin_m")
        if margin is not None:
            print(f"min_cop_support_margin_m {margin:.3f} m (centre of pressure the motion needs, from the edge of "
                  "the feet's support; negative: outside the feet)")
            if margin < 0:
                print(f"mmh-drake simulate: warning: the motion needs the centre of pressure {-1e3 * margin:.0f} mm "
                      "outside the feet; the feet alone cannot support it as simulated", file=sys.stderr)
    elif "peaks" in summary:
        print("L5/S1: no peaks, every frame failed")
    print(niosh.describe())
    print(f"wrote {out}/")
    if result.failed_frames:  # only with --keep-going: without it the first failure stops the run
        bad = result.reports[result.failed_frames[0]]
        print(f"mmh-drake simulate: warning: {len(result.failed_frames)} frame(s) failed (kept, marked frame_ok "
              f"False, excluded from peaks and the NIOSH verdict); first: {bad.describe()}", file=sys.stderr)
