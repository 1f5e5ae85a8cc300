"""The output folder of ``mmh-drake simulate``: tables, summary, figures and the replay.

Files: ``joint_angles.csv`` + ``motion.json`` + ``box_path.csv`` (:mod:`mmh_drake.io.motion_files`),
``joint_velocities.csv`` (time_s + CSV_POSITION_COLUMNS, rad/s and m/s, then ``frame_ok``),
``constraints.csv`` (per frame: success, hand error, clearance and the closest pair, CoM
margin, active and violated constraints), ``kinetics.csv``
(:mod:`mmh_drake.io.kinetics_files`), ``summary.json`` (with the kinetics ``peaks`` of the
frames that passed and ``excluded_from_peaks``, and ``niosh_lifting_equation``: RWL and LI
of the task's box path, :meth:`~mmh_drake.analysis.niosh_lifting_equation.NioshLiftingResult.to_dict`),
``joint_angles.png``, ``kinetics.png`` and ``animation.html`` (a self-contained Meshcat
recording); step and carry tasks add ``footprints.csv`` (:mod:`mmh_drake.io.footprints_files`)
and the ``gait`` entry of ``summary.json`` (with the stance legs' peak moments) and
``stance_moments.png`` (:mod:`mmh_drake.plots.stance`) with its table ``stance_moments.csv``
(:mod:`mmh_drake.io.stance_files`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.niosh_lifting_equation import niosh_lifting_equation_for_task
from ..analysis.peaks import kinetics_peaks
from ..body.joints import CSV_POSITION_COLUMNS
from ..dynamics.stance import stance_moment_peaks
from ..plots.joint_angles import plot_joint_angles
from ..plots.kinetics import plot_kinetics
from ..plots.stance import plot_stance_moments
from ..simulation.simulate import SimulationResult
from ..viz.meshcat import animate_motion
from .footprints_files import write_footprints
from .frame_positions_files import write_frame_positions
from .kinetics_files import KINETICS_CSV, KINETICS_PNG, ground_split_summary, write_kinetics_csv
from .motion_files import FRAME_OK_COLUMN, time_table, write_motion
from .output_folder import atomic_output_folder
from .stance_files import write_stance_table

OUTPUT_FILES = ("joint_angles.csv", "motion.json", "joint_velocities.csv", "box_path.csv", "constraints.csv",
                "summary.json", "joint_angles.png", "kinetics.csv", "kinetics.png", "animation.html",
                "frame_positions.csv")
#: Step and carry tasks only: the stance legs' moments.
STANCE_PNG = "stance_moments.png"


def constraints_table(result: SimulationResult) -> pd.DataFrame:
    """Per-frame checks as a DataFrame (the content of ``constraints.csv``)."""
    rows = [{"frame": r.index, "time_s": t, "success": r.success, "solution_result": r.solution_result,
             "hand_error_m": r.hand_error_m, "min_clearance_m": r.min_clearance_m, "closest_pair": r.closest_pair,
             "com_margin_m": r.com_margin_m, "box_platform_m": r.box_platform_m, "active": ";".join(r.active),
             "violated": ";".join(f"{n}:{a:.6g}" for n, a in r.violated), "attempts": r.attempts,
             "ik_ms": r.solve_ms} for r, t in zip(result.reports, result.time_s)]
    return pd.DataFrame(rows)


def json_default(x):
    """JSON encoding of numpy scalars and arrays."""
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serializable: {type(x).__name__}")


def write_outputs(result: SimulationResult, out_dir, html: bool = True, kinetics: bool = True,
                  meshcat=None, field: str = "out_dir") -> tuple[list[Path], dict]:
    """Write the files of ``mmh-drake simulate`` as the folder ``out_dir``, atomically
    (:func:`mmh_drake.io.output_folder.atomic_output_folder`: a temporary folder moved into
    place when complete; an earlier output folder there is replaced as a whole, a folder
    with other files refused; ``field`` names it in errors). Returns the paths written and the summary
    (``summary.json``'s content). Frames that failed (``--keep-going``) are marked
    ``frame_ok`` False in every per-frame table and left out of the peaks."""
    out = Path(out_dir)
    with atomic_output_folder(out, field) as tmp:
        names, summary = _write_files(result, tmp, html, kinetics, meshcat)
    return [out / n for n in names], summary


def _write_files(result: SimulationResult, out: Path, html: bool, kinetics: bool, meshcat) -> tuple[list[str], dict]:
    task, t = result.task, result.time_s
    frame_ok = result.motion.frame_ok
    written = [p.name for p in write_motion(result.motion, out)]
    written.append(write_frame_positions(result.motion, out).name)

    def put(name):
        written.append(name)
        return out / name

    velocities = time_table(t, result.v_columns, CSV_POSITION_COLUMNS)
    velocities[FRAME_OK_COLUMN] = frame_ok
    velocities.to_csv(put("joint_velocities.csv"), index=False)
    constraints_table(result).to_csv(put("constraints.csv"), index=False)
    if result.walking is not None:  # step and carry tasks: the footstep plan
        written.append(write_footprints(result.walking.plan.footsteps, out).name)
    summary = result.summary()
    # From the task (its box path, load and [niosh]), not the motion: the equation rates the job.
    summary["niosh_lifting_equation"] = niosh_lifting_equation_for_task(task).to_dict()
    if kinetics:
        kin = result.kinetics()
        write_kinetics_csv(put(KINETICS_CSV), kin, frame_ok)
        summary["peaks"] = kinetics_peaks(kin, frame_ok)
        summary.update(ground_split_summary(kin))
        summary["excluded_from_peaks"] = [int(k) for k in np.flatnonzero(~frame_ok)]
        plot_kinetics(kin, put(KINETICS_PNG), frame_ok=frame_ok)
        if result.walking is not None:  # the stance legs' moments of a step or carry
            summary["gait"]["single_support_peaks"] = stance_moment_peaks(kin, result.motion.foot_contact, frame_ok)
            plot_stance_moments(kin, result.motion.foot_contact, put(STANCE_PNG), title=f"{task.name}: stance legs")
            written.append(write_stance_table(kin, result.motion.foot_contact, out, frame_ok).name)
    put("summary.json").write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
    plot_joint_angles(t, result.q_columns, put("joint_angles.png"), title=f"{task.name}: {task.subject.name}")
    if html:
        animate_motion(result.motion, result.scene, meshcat=meshcat, html_path=put("animation.html"),
                       footsteps=None if result.walking is None else result.walking.plan.footsteps.footsteps)
    return written, summary
