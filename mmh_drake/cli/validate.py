"""``mmh-drake validate TRIAL --static STATIC --stature-m H --body-mass-kg M --sex S --load-kg M
--box-trajectory CSV [--box-size-m D W H] [--grf CSV] [--method frame-ik|trajopt] --out DIR``: fit a measured lift,
simulate the task it defines, and compare motion and loads
(:func:`mmh_drake.validation.run.validate_trial`; files: :mod:`mmh_drake.io.validation_files`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..analysis.comparison import format_table
from ..body.anthropometry import Subject
from ..dynamics.analyze import LOAD_MASS_RANGE_KG
from ..errors import check_range
from ..io.grf_files import read_grf_csv
from ..io.measured_files import MODEL_FILE
from ..io.output_folder import atomic_output_folder, check_output_folder
from ..io.validation_files import write_validation
from ..measured.fit import read_box_trajectory
from ..measured.marker_sets import DEFAULT_MARKER_SET
from ..tasks.schema import BOX_SIZE_RANGE_M, Method
from ..validation.run import validate_trial
from .process_options import add_process_argument, processes_of
from .subject_options import add_measured_trial_arguments

HELP = "fit a measured lift, simulate the task it defines, compare motion (MSE, MNDP) and L5/S1 loads"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_measured_trial_arguments(p)
    p.add_argument("--load-kg", type=float, required=True,
                   help=f"box mass, kg ({LOAD_MASS_RANGE_KG[0]:g} to {LOAD_MASS_RANGE_KG[1]:g})")
    p.add_argument("--box-trajectory", type=Path, required=True, metavar="CSV",
                   help="box trajectory (msm2017 sagittal CSV, or time_s,x,y,z in m, lab axes)")
    p.add_argument("--box-size-m", type=float, nargs=3, metavar=("DEPTH", "WIDTH", "HEIGHT"),
                   help="the measured box, m (each {:g} to {:g}): depth along the lift, width between the hands, "
                        "height; without it the size is guessed from the data (the default task's depth)"
                        .format(*BOX_SIZE_RANGE_M))
    p.add_argument("--grf", type=Path, help="measured ground reaction CSV (see mmh-drake kinetics --grf)")
    p.add_argument("--marker-set", default=DEFAULT_MARKER_SET, help="marker set name or TOML file")
    p.add_argument("--out", type=Path, required=True, help="output folder (written when complete)")
    p.add_argument("--method", choices=[m.value for m in Method], default=Method.FRAME_IK.value,
                   help="simulation method: frame-ik (the original's per-frame IK) or trajopt (the whole lift "
                        "optimised; the fitted pickup posture fixes its first knot)")
    add_process_argument(p)


def run(args) -> int:
    out = check_output_folder(args.out, "--out")
    processes = processes_of(args)
    check_range("--load-kg", args.load_kg, *LOAD_MASS_RANGE_KG, "kg")
    box_size_m = None
    if args.box_size_m is not None:
        box_size_m = tuple(check_range(f"--box-size-m {name}", x, *BOX_SIZE_RANGE_M, "m")
                           for name, x in zip(("DEPTH", "WIDTH", "HEIGHT"), args.box_size_m))
    subject = Subject(args.trial.stem, args.sex, args.stature_m, args.body_mass_kg)
    read_box_trajectory(args.box_trajectory)  # its errors before the fit (lab axes suffice to check it)
    grf = read_grf_csv(args.grf) if args.grf is not None else None
    result = validate_trial(args.trial, args.static, subject, args.load_kg, args.box_trajectory, grf,
                            marker_set=args.marker_set, method=Method(args.method),
                            urdf_path=out / "measured" / MODEL_FILE, box_size_m=box_size_m, processes=processes)
    if result.trajopt is not None:
        print(result.trajopt.describe())
    with atomic_output_folder(out, "--out") as tmp:
        summary = write_validation(result, tmp)
    for note in [*result.notes, *result.comparison.notes]:
        print(f"note: {note}")
    phase = result.measured_task.phase_s
    print(f"{summary['label']}: marker RMS mean {100 * summary['marker_rms_mean_m']:.2f} cm, max "
          f"{100 * summary['marker_rms_max_m']:.2f} cm; lift {phase[0]:.2f} to {phase[1]:.2f} s; "
          f"simulated {summary['simulated_frames_ok']}/{summary['simulated_frames']} frames ok")
    print(format_table(result.comparison.table))
    for key, label in (("l5s1_compression_N", "L5/S1 compression (N)"),
                       ("l5s1_extension_moment_Nm", "L5/S1 extension moment (N m)")):
        e = result.loads[key]
        print(f"peak {label}: measured {e['measured']:.0f}, simulated {e['simulated']:.0f} "
              f"({100 * e['relative_difference']:+.0f} %)")
    print(f"wrote {out}/")
    return 0
