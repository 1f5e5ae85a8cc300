"""``mmh-drake kinetics``: inverse dynamics and L5/S1 loads of a motion on disk.

``mmh-drake kinetics MOTION [--load-kg KG] [--load-position CSV] [--grf CSV]
[--grf-offset-m X Y Z] [--ground-split RULE] [--cutoff-hz HZ] [--out DIR]`` (and, only for a table without
``motion.json``, the subject options) reads ``joint_angles.csv`` (or the folder holding it)
with its ``motion.json``, whose model, load and foot contacts are used; it writes
``kinetics.csv``, ``kinetics_summary.json`` and ``kinetics.png`` into ``--out`` atomically.
With ``--grf`` the L5/S1 extension moment is also found bottom-up (pelvis, legs, plates):
kinetics.csv gets :data:`~mmh_drake.analysis.l5s1_agreement.AGREEMENT_COLUMNS`, the
summary ``l5s1_agreement`` and the folder ``l5s1_agreement.png``. A GRF record on another
clock than the motion (no overlap) is
shifted to start with it; for a marker fit (``summary.json`` with ``R_WL``) it is rotated
from lab axes into W like the markers.
Every input is read and checked (plausible motion, well-formed CSVs, writable ``--out``)
before the inverse dynamics runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.l5s1_agreement import agreement_summary, agreement_table
from ..analysis.peaks import kinetics_peaks
from ..body.model import BodyModel
from ..dynamics.analyze import analyze_motion
from ..dynamics.analyze import LOAD_MASS_RANGE_KG
from ..dynamics.ground_split import GroundSplit
from ..dynamics.smoothing import CUTOFF_RANGE_HZ, DEFAULT_CUTOFF_HZ
from ..errors import InputError, check_range
from ..io.grf_files import read_grf_csv
from ..io.kinetics_files import AGREEMENT_PNG, KINETICS_CSV, KINETICS_PNG, KINETICS_SUMMARY_JSON, kinetics_csv_table, \
    ground_split_summary, write_kinetics_csv, write_kinetics_summary
from ..io.measured_files import SUMMARY_FILE
from ..io.motion_files import read_load_positions, read_motion
from ..measured.ground import measured_grf
from ..io.output_folder import atomic_output_folder, check_output_folder
from ..motion.motion import LoadPath
from ..plots.kinetics import plot_kinetics
from ..plots.l5s1_agreement import plot_l5s1_agreement
from .subject_options import add_subject_arguments, subject_from_args


#: Figure of the top-down and bottom-up L5/S1 moments (with --grf).


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("motion", type=Path, help="joint_angles.csv, or the folder holding it and its motion.json")
    add_subject_arguments(p, "only for a table without motion.json; with one, its model is used and a different "
                          "subject is refused")
    p.add_argument("--load-kg", type=float, default=None,
                   help="load in the hands, kg, 0 to 100 (default: the motion's load, else 0)")
    p.add_argument("--load-position", type=Path,
                   help="CSV with time_s and x, y, z (simulate's box_path.csv) or load_x_m, load_y_m, load_z_m: "
                   "load centre in W, m (default: the motion's load path, else between the grips)")
    p.add_argument("--grf", type=Path, help="ground reaction CSV in W (msm2017 13-column file or the documented "
                   "header layout, see mmh_drake.io.grf_files.read_grf_csv); default: split between the feet")
    p.add_argument("--grf-offset-m", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="add this to the GRF centres of pressure (lab origin in W), m")
    p.add_argument("--ground-split", choices=[g.value for g in GroundSplit], default=None,
                   help="without --grf, how the feet share the ground wrench in double support: lever-rule or "
                   "least-effort (see mmh_drake.dynamics.ground_split; default: least-effort for a trajopt motion, "
                   "else lever-rule)")
    p.add_argument("--cutoff-hz", type=float, default=DEFAULT_CUTOFF_HZ,
                   help=f"smoothing cut-off, Hz, {CUTOFF_RANGE_HZ[0]:g} to {CUTOFF_RANGE_HZ[1]:g} (default 6)")
    p.add_argument("--out", type=Path, default=Path("kinetics_out"),
                   help="output folder (default kinetics_out); written when complete, replacing an earlier "
                   "output folder there as a whole")


def _load(motion, args) -> LoadPath | None:
    """The motion's load, with --load-kg / --load-position where given."""
    own = motion.load
    mass = args.load_kg
    if own is not None and own.mass_kg is not None and mass is not None and abs(mass - own.mass_kg) > 1e-9:
        raise InputError("--load-kg", f"{mass:g} kg, but the motion was made with a {own.mass_kg:g} kg load",
                         f"{own.mass_kg:g} kg (or omit --load-kg)")
    p, yaw = (own.p_WLoad, own.yaw_rad) if own is not None else (None, None)
    if args.load_position is not None:
        p, yaw = read_load_positions(args.load_position, motion.time_s)
    if mass is None:
        mass = own.mass_kg if own is not None and own.mass_kg is not None else 0.0
    if mass == 0.0 and p is None:
        return None
    return LoadPath(mass, p, yaw, None if own is None else own.size_m)


def run(args) -> int:
    out = check_output_folder(args.out, "--out")
    if args.load_kg is not None:
        check_range("--load-kg", args.load_kg, *LOAD_MASS_RANGE_KG, "kg")
    check_range("--cutoff-hz", args.cutoff_hz, *CUTOFF_RANGE_HZ, "Hz")
    split = None if args.ground_split is None else GroundSplit.parse(args.ground_split)
    if split is not None and args.grf is not None:
        raise InputError("--ground-split", f"{split.value} given with --grf", "one of them: measured plates give "
                         "each foot's force")
    subject = subject_from_args(args, default=None)
    body = None if subject is None else BodyModel.from_subject(subject, args.table or "winter1990")
    motion = read_motion(args.motion, body)
    motion = dataclasses.replace(motion, load=_load(motion, args))
    grf = None
    if args.grf is not None:
        grf, notes = measured_grf(read_grf_csv(args.grf), motion.time_s, fit_rotation(args.motion),
                                  args.grf_offset_m)
        for note in notes:
            print(f"note: {note}")
        grf.resample(motion.time_s)  # refuses a record that does not span the motion, before computing
    result = analyze_motion(motion, grf, args.cutoff_hz, split=split)
    ok = motion.frame_ok
    peaks = kinetics_peaks(result, ok)
    agreement = agreement_summary(result, ok) if grf is not None else None
    with atomic_output_folder(out, "--out") as tmp:
        if agreement is None:
            write_kinetics_csv(tmp / KINETICS_CSV, result, ok)
        else:
            pd.concat([kinetics_csv_table(result, ok), agreement_table(result)], axis=1).to_csv(
                tmp / KINETICS_CSV, index=False)
        summary = {"peaks": peaks, **ground_split_summary(result)}
        if agreement is not None:
            summary["l5s1_agreement"] = agreement
        write_kinetics_summary(tmp / KINETICS_SUMMARY_JSON, summary)
        plot_kinetics(result, tmp / KINETICS_PNG, frame_ok=ok)
        if agreement is not None:
            plot_l5s1_agreement(result, tmp / AGREEMENT_PNG, title=f"{motion.label}: L5/S1 from above and below",
                                frame_ok=ok)
    print_summary(motion, peaks, out)
    print_ground_split(ground_split_summary(result))
    if agreement is not None:
        print_agreement(agreement)
    return 0


def print_ground_split(entries: dict) -> None:
    rule, fallback = entries["ground_split"], entries["lever_rule_frames"]
    if rule == "measured":
        return
    print(f"  double support shared by the {rule.replace('-', ' ')}" + (
        f" (lever rule at {len(fallback)} frame(s) the soles could not support)" if fallback else ""))


def fit_rotation(motion_path: Path) -> np.ndarray:
    """R_WL of the marker fit that wrote the motion's folder (its ``summary.json``), else identity."""
    folder = motion_path if motion_path.is_dir() else motion_path.parent
    if (folder / SUMMARY_FILE).is_file():
        R_WL = json.loads((folder / SUMMARY_FILE).read_text()).get("R_WL")
        if R_WL is not None:
            return np.asarray(R_WL, float)
    return np.eye(3)


def print_agreement(a: dict) -> None:
    print(f"  L5/S1 extension moment peak: top-down {a['top_down_peak_Nm']:.1f} N m at "
          f"{a['top_down_peak_time_s']:.2f} s, "
          f"bottom-up {a['bottom_up_peak_Nm']:.1f} N m at {a['bottom_up_peak_time_s']:.2f} s: "
          f"{100 * a['peak_relative_difference']:.1f} % apart (target {100 * a['target']:g} %); per-frame "
          f"difference RMS {a['rms_difference_Nm']:.1f} N m, max {a['max_abs_difference_Nm']:.1f} N m")
    m = a["standing_cop_margin_m"]
    if m is not None and m < 0:
        print(f"mmh-drake kinetics: warning: the measured centre of pressure lies {-1e3 * m:.0f} mm outside the "
              "feet during the first 0.2 s of standing: the plates' origin may differ from the markers' "
              "(see --grf-offset-m)", file=sys.stderr)


def print_summary(motion, peaks: dict | None, out: Path) -> None:
    print(f"{motion.body.describe()}: {motion.frames} frames, load {motion.load_mass_kg:g} kg")
    failed = [int(k) for k in np.flatnonzero(~motion.frame_ok)]
    if failed:
        print(f"mmh-drake kinetics: warning: {len(failed)} frame(s) of the motion failed their checks "
              f"(frames {', '.join(map(str, failed[:10]))}{' ...' if len(failed) > 10 else ''}); they are marked "
              "frame_ok False in kinetics.csv and excluded from the peaks and the NIOSH verdict", file=sys.stderr)
    if peaks is None:
        print("  no peaks: every frame failed")
    else:
        for key in ("ankle", "knee", "hip", "l5s1", "shoulder", "elbow"):
            e = peaks[f"{key}_moment_Nm"]
            print(f"  peak {key:<9}moment {e['value']:8.1f} N m at {e['relative_time']:.2f}")
        c = peaks["l5s1_compression_N"]
        scope = f" over {peaks['frames_used']} of {motion.frames} frames" if failed else ""
        print(f"  peak L5/S1 compression {c['value']:.0f} N at {c['relative_time']:.2f} "
              f"(static {peaks['l5s1_compression_static_N']['value']:.0f} N){scope}: {peaks['niosh']['verdict']}")
        margin = peaks.get("min_cop_support_margin_m")
        if margin is not None:
            print(f"  min_cop_support_margin_m {margin:.3f} m")
            if margin < 0:
                print(f"mmh-drake kinetics: warning: the motion needs the centre of pressure {-1e3 * margin:.0f} mm "
                      "outside the feet", file=sys.stderr)
    print(f"wrote {out / KINETICS_CSV}, {out / KINETICS_SUMMARY_JSON}, {out / KINETICS_PNG}")
