"""The output folder of ``mmh-drake analyze``: tables (CSV) and figures of one trial or an experiment.

One trial (a ``simulate`` output folder, a batch's trial folder, or a fit-markers folder):
``phase_angles.csv`` (time, relative time, then per joint the angle (rad), angular velocity
(rad/s), their normalised forms and the phase angle (rad)), ``relative_phase.csv`` (hip
minus right and left knee, rad), ``pca_correlation.csv`` (Table 4.6), ``pca_eigenvalues.csv``
(Table 4.7), ``pca_eigenvectors.csv`` (Table 4.8), ``phase_planes.png``, ``relative_phase.png``.

An experiment (a ``batch`` output folder): ``peaks_by_condition.csv`` (mean (SD) over
subjects), ``marginal_means.csv``, ``anova.csv`` (Table 4.5: response, term, DF, SS, MS, F,
p), ``pca_by_trial.csv`` (eigenvalues, proportions of every trial), ``pca_eigenvalues.csv``,
``pca_correlation.csv`` and ``pca_eigenvectors.csv`` (means over the trials),
``relative_phase_by_condition.csv`` and ``.png`` (hip minus knee on normalised time, mean
and SD per condition), ``peaks_by_condition.png``, ``analysis_summary.json`` and, with
measured trials, ``prediction_errors.csv`` (Table 4.4) and ``motion_errors_by_factor.csv``
(Tables 4.2-4.3), ``motion_errors_by_trial.csv``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.coordination import Coordination
from ..analysis.validation import SAGITTAL_POINTS
from ..errors import InputError
from ..plots.coordination import plot_peaks_by_condition, plot_phase_planes, plot_relative_phase, \
    plot_relative_phase_by_condition
from .csv_tables import read_csv_table
from .frame_positions_files import FRAME_POSITIONS_FILE
from .output_folder import atomic_output_folder

ANALYSIS_SUMMARY = "analysis_summary.json"


def read_frame_positions(folder) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(time_s (N,), {point: (N, 3)}) from a folder's ``frame_positions.csv``."""
    path = Path(folder) / FRAME_POSITIONS_FILE
    if not path.is_file():
        raise InputError("RESULT_DIR", f"{folder} has no {FRAME_POSITIONS_FILE}",
                         "a simulate, batch trial or fit-markers output folder")
    columns = ["time_s"] + [f"{n}_{a}_m" for n in SAGITTAL_POINTS for a in "xyz"]
    table = read_csv_table(path, "RESULT_DIR", "the frame_positions.csv mmh-drake writes", required=columns,
                           numeric=columns, min_rows=5)
    return table["time_s"].to_numpy(float), {n: table[[f"{n}_{a}_m" for a in "xyz"]].to_numpy(float)
                                             for n in SAGITTAL_POINTS}


def phase_table(c: Coordination) -> pd.DataFrame:
    pp = c.portrait
    cols = {"time_s": pp.time_s, "relative_time": pp.relative_time}
    for k, j in enumerate(pp.joints):
        cols[f"{j}_angle_rad"] = pp.angle_rad[:, k]
        cols[f"{j}_velocity_rad_s"] = pp.velocity_rad_s[:, k]
        cols[f"{j}_angle_normalised"] = pp.angle_normalised[:, k]
        cols[f"{j}_velocity_normalised"] = pp.velocity_normalised[:, k]
        cols[f"{j}_phase_rad"] = pp.phase_rad[:, k]
    return pd.DataFrame(cols)


def relative_phase_table(c: Coordination) -> pd.DataFrame:
    pp = c.portrait
    return pd.DataFrame({"time_s": pp.time_s, "relative_time": pp.relative_time,
                         "hip_minus_knee_r_rad": pp.relative_phase_hip_knee_rad[:, 0],
                         "hip_minus_knee_l_rad": pp.relative_phase_hip_knee_rad[:, 1]})


def write_trial_analysis(c: Coordination, out, title: str, field: str = "--out") -> list[Path]:
    """The one-trial analysis folder (see the module docstring), written atomically."""
    out = Path(out)
    with atomic_output_folder(out, field) as tmp:
        _write_coordination(c, tmp, title)
        names = sorted(p.name for p in tmp.iterdir())
    return [out / n for n in names]


def _write_coordination(c: Coordination, folder: Path, title: str) -> None:
    phase_table(c).to_csv(folder / "phase_angles.csv", index=False, float_format="%.10g")
    relative_phase_table(c).to_csv(folder / "relative_phase.csv", index=False, float_format="%.10g")
    c.pca.correlation_table().to_csv(folder / "pca_correlation.csv", float_format="%.10g")
    c.pca.eigenvalue_table().to_csv(folder / "pca_eigenvalues.csv", index=False, float_format="%.10g")
    c.pca.eigenvector_table().to_csv(folder / "pca_eigenvectors.csv", float_format="%.10g")
    plot_phase_planes(c.portrait, folder / "phase_planes.png", title=title)
    plot_relative_phase(c.portrait, folder / "relative_phase.png", title=title)


def write_experiment_analysis(analysis, out, field: str = "--out") -> list[Path]:
    """The experiment analysis folder of an :class:`~mmh_drake.experiments.analysis.ExperimentAnalysis`."""
    out = Path(out)
    a = analysis
    with atomic_output_folder(out, field) as tmp:
        a.peaks_by_condition.to_csv(tmp / "peaks_by_condition.csv", index=False, float_format="%.10g")
        a.marginal_means.to_csv(tmp / "marginal_means.csv", index=False, float_format="%.10g")
        a.anova.to_csv(tmp / "anova.csv", index=False, float_format="%.10g")
        a.pca_by_trial.to_csv(tmp / "pca_by_trial.csv", index=False, float_format="%.10g")
        a.pca_eigenvalues.to_csv(tmp / "pca_eigenvalues.csv", index=False, float_format="%.10g")
        a.pca_correlation.to_csv(tmp / "pca_correlation.csv", float_format="%.10g")
        a.pca_eigenvectors.to_csv(tmp / "pca_eigenvectors.csv", float_format="%.10g")
        a.relative_phase.to_csv(tmp / "relative_phase_by_condition.csv", index=False, float_format="%.10g")
        plot_relative_phase_by_condition(a.relative_phase, a.factors, tmp / "relative_phase_by_condition.png")
        plot_peaks_by_condition(a.peaks_by_condition, a.factors, tmp / "peaks_by_condition.png")
        if a.prediction_errors is not None:
            a.prediction_errors.to_csv(tmp / "prediction_errors.csv", index=False, float_format="%.10g")
            a.motion_errors_by_factor.to_csv(tmp / "motion_errors_by_factor.csv", index=False, float_format="%.10g")
            a.motion_errors_by_trial.to_csv(tmp / "motion_errors_by_trial.csv", index=False, float_format="%.10g")
        (tmp / ANALYSIS_SUMMARY).write_text(json.dumps(a.summary(), indent=2) + "\n")
        names = sorted(p.name for p in tmp.iterdir())
    return [out / n for n in names]
