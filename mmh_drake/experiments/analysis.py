"""Statistics and coordination of a whole batch (``mmh-drake analyze BATCH_DIR``).

From the batch folder's table (:mod:`.table`) and trial folders: peaks by condition (mean
(SD) over subjects), the marginal means of every factor level, the Type I ANOVA of the six
responses of Table 4.5, and per successful trial the coordination analysis
(:mod:`mmh_drake.analysis.coordination`): its PCA eigenvalues (``pca_by_trial``), the mean
over trials of the correlation matrix, eigenvalue table and eigenvectors (the original
reports one exemplary trial and the average proportion of variance), and the relative phase
hip minus right knee on normalised time, mean and SD per condition.

Measured trials (optional): a folder with one sub-folder per trial, named as the batch's
(``s1_lift_fast_10lb_r1``), holding the measured motion (``joint_angles.csv`` + ``motion.json``
of ``mmh-drake fit-markers``) and, for Table 4.4, its peaks: ``kinetics_summary.json`` (of
``mmh-drake kinetics``) or a ``summary.json`` with ``peaks``. Motions are compared by
:func:`mmh_drake.analysis.comparison.compare_motions` (lift phase, 50 or 100 normalised
frames, MSE and MNDP per joint).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.anova import ANOVA_RESPONSES, anova_tables
from ..analysis.comparison import compare_motions
from ..analysis.condition_stats import marginal_means, motion_errors_by_factor, peaks_by_condition, prediction_errors
from ..analysis.coordination import Coordination, coordination
from ..analysis.phase import COORDINATION_JOINTS
from ..analysis.validation import TaskKind
from ..errors import InputError, MmhError
from ..io.analysis_files import read_frame_positions
from ..io.experiment_files import read_results, trial_folder
from ..io.motion_files import read_motion
from .table import peak_values

#: Samples of normalised time on which relative phases are averaged over trials.
RELATIVE_PHASE_SAMPLES = 101


@dataclass(frozen=True)
class ExperimentAnalysis:
    factors: tuple[str, ...]
    table: pd.DataFrame
    peaks_by_condition: pd.DataFrame
    marginal_means: pd.DataFrame
    anova: pd.DataFrame
    pca_by_trial: pd.DataFrame
    pca_eigenvalues: pd.DataFrame
    pca_correlation: pd.DataFrame
    pca_eigenvectors: pd.DataFrame
    relative_phase: pd.DataFrame
    skipped_coordination: tuple[tuple[str, str], ...]
    notes: tuple[str, ...] = ()
    prediction_errors: pd.DataFrame | None = None
    motion_errors_by_factor: pd.DataFrame | None = None
    motion_errors_by_trial: pd.DataFrame | None = None

    def main_effects(self) -> list[dict]:
        """Per response and factor with two or more levels among the successful trials: the
        marginal mean at each level and the ANOVA p of its main effect."""
        out = []
        for r in ANOVA_RESPONSES:
            for f in self.factors:
                mm = self.marginal_means[self.marginal_means["factor"] == f]
                if len(mm) < 2:
                    continue
                row = self.anova[(self.anova["response"] == r) & (self.anova["term"] == f)]
                out.append({"response": r, "factor": f, "means": dict(zip(mm["level"], mm[r].astype(float))),
                            "p": float(row["p"].iloc[0]) if len(row) else None})
        return out

    def summary(self) -> dict:
        t = self.table
        return {"trials": len(t), "succeeded": int(t["success"].sum()), "failed": int((~t["success"]).sum()),
                "factors": list(self.factors), "main_effects": self.main_effects(),
                "pca_mean_proportion_first_component": float(self.pca_eigenvalues["proportion"].iloc[0])
                if len(self.pca_eigenvalues) else None,
                "coordination_skipped": [{"trial": a, "reason": b} for a, b in self.skipped_coordination],
                "notes": list(self.notes)}


def factor_names(table: pd.DataFrame) -> tuple[str, ...]:
    """The factor columns of a batch table (between ``index`` and ``subject``)."""
    cols = list(table.columns)
    return tuple(cols[cols.index("index") + 1:cols.index("subject")])


def analyze_experiment(batch_dir, measured_dir=None) -> ExperimentAnalysis:
    """The analysis of a batch folder (see the module docstring)."""
    batch_dir = Path(batch_dir)
    table = read_results(batch_dir)
    factors = factor_names(table)
    if not table["success"].any():
        raise InputError("RESULT_DIR", f"{batch_dir}: no trial succeeded", "a batch with successful trials")
    coords, skipped = {}, []
    for trial in table.loc[table["success"], "trial"]:
        try:
            coords[trial] = coordination(*read_frame_positions(trial_folder(batch_dir, trial)))
        except MmhError as e:  # e.g. a joint that does not move: no phase angle; said in the summary
            skipped.append((trial, str(e)))
    ok = table[table["success"]]
    extra = {}
    if measured_dir is not None:
        extra = _measured(batch_dir, table, factors, Path(measured_dir))
    notes = []
    try:
        anova = anova_tables(table, factors)
    except InputError as e:  # e.g. one trial per cell: no error term; the rest of the analysis stands
        anova = pd.DataFrame(columns=["response", "term", "DF", "SS", "MS", "F", "p"])
        notes.append(f"no ANOVA: {e}")
    return ExperimentAnalysis(factors, table, peaks_by_condition(table, factors), marginal_means(table, factors),
                              anova, *_pca_tables(ok, factors, coords), _relative_phase(ok, factors, coords),
                              tuple(skipped), tuple(notes), **extra)


def _pca_tables(ok: pd.DataFrame, factors, coords: dict[str, Coordination]):
    rows = []
    for _, r in ok.iterrows():
        c = coords.get(r["trial"])
        if c is None:
            continue
        rows.append(c.pca.eigenvalue_table().assign(**{f: r[f] for f in ("trial", *factors, "subject",
                                                                         "replication")}))
    by_trial = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    lead = ["trial", *factors, "subject", "replication"]
    if rows:
        by_trial = by_trial[lead + [c for c in by_trial.columns if c not in lead]]
    cs = list(coords.values())
    if not cs:
        empty = pd.DataFrame()
        return by_trial, empty, empty, empty
    names = list(COORDINATION_JOINTS)
    lam = np.array([c.pca.eigenvalues for c in cs])
    eigen = pd.DataFrame({"component": np.arange(1, len(names) + 1), "eigenvalue": lam.mean(axis=0),
                          "eigenvalue_sd": lam.std(axis=0, ddof=1) if len(cs) > 1 else np.nan,
                          "proportion": (lam / lam.sum(axis=1, keepdims=True)).mean(axis=0)})
    eigen["cumulative"] = eigen["proportion"].cumsum()
    eigen["trials"] = len(cs)
    corr = pd.DataFrame(np.mean([c.pca.correlation for c in cs], axis=0), index=names, columns=names)
    vectors = pd.DataFrame(np.mean([c.pca.eigenvectors for c in cs], axis=0), index=names,
                           columns=[f"Prin{k + 1}" for k in range(len(names))])
    return by_trial, eigen, corr, vectors


def _relative_phase(ok: pd.DataFrame, factors, coords: dict[str, Coordination]) -> pd.DataFrame:
    tau = np.linspace(0.0, 1.0, RELATIVE_PHASE_SAMPLES)
    rows = []
    for levels, group in ok.groupby(list(factors), observed=True, sort=True):
        levels = levels if isinstance(levels, tuple) else (levels,)
        curves = [np.interp(tau, coords[t].portrait.relative_time, coords[t].portrait.relative_phase_hip_knee_rad[:, 0])
                  for t in group["trial"] if t in coords]
        if not curves:
            continue
        a = np.array(curves)
        sd = a.std(axis=0, ddof=1) if len(a) > 1 else np.full(len(tau), np.nan)
        rows.append(pd.DataFrame({**dict(zip(factors, levels)), "relative_time": tau, "mean_rad": a.mean(axis=0),
                                  "sd_rad": sd, "trials": len(a)}))
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()


def _measured(batch_dir: Path, table: pd.DataFrame, factors, measured_dir: Path) -> dict:
    if not measured_dir.is_dir():
        raise InputError("--measured", f"{measured_dir} is not a folder", "a folder with one sub-folder per trial")
    errors, peaks = [], []
    for _, r in table[table["success"]].iterrows():
        folder = measured_dir / r["trial"]
        if not folder.is_dir():
            continue
        simulated = read_motion(trial_folder(batch_dir, r["trial"]))
        measured = read_motion(folder)
        kind = TaskKind.LIFT if r["task"].startswith("lift") else TaskKind.CARRY if r["task"].startswith("step") \
            else TaskKind.TWIST
        cmp = compare_motions(simulated, measured, kind=kind).table
        errors.append(cmp.assign(trial=r["trial"], **{f: r[f] for f in factors}))
        measured_peaks = _read_peaks(folder)
        if measured_peaks is not None:
            peaks.append({"trial": r["trial"], **peak_values(measured_peaks)})
    if not errors:
        raise InputError("--measured", f"{measured_dir} has no folder named as a successful trial",
                         "sub-folders named as the batch's trials, e.g. " + str(table["trial"].iloc[0]))
    by_trial = pd.concat(errors, ignore_index=True)
    by_trial = by_trial[["trial", *factors] + [c for c in by_trial.columns if c not in ("trial", *factors)]]
    measured_table = pd.DataFrame(peaks, columns=["trial", *peak_values(None)])
    return {"prediction_errors": prediction_errors(table, measured_table),
            "motion_errors_by_factor": motion_errors_by_factor(by_trial, factors),
            "motion_errors_by_trial": by_trial}


def _read_peaks(folder: Path) -> dict | None:
    for name in ("kinetics_summary.json", "summary.json"):
        path = folder / name
        if path.is_file():
            peaks = json.loads(path.read_text()).get("peaks")
            if peaks:
                return peaks
    return None

