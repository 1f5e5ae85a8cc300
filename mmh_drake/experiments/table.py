"""The tidy table of an experiment: one row per trial (pandas; Parquet and CSV on disk).

Columns, in order (units in the names):

* ``trial`` (folder name), ``index`` (design order), one column per factor (``range``,
  ``speed``, ``weight``), ``subject``, ``replication``, ``task``, ``method``;
* ``duration_s``, ``duration_scale``, ``start_forward_offset_m``: the replication's variation;
* ``success`` (bool) and ``reason`` (why a trial failed, empty when it succeeded), ``frames``;
* ``{ankle,knee,hip,l5s1,shoulder,elbow}_moment_Nm`` peak moment (larger side) and
  ``..._moment_rel_time`` its time (0 at the first frame, 1 at the last);
  ``l5s1_extension_moment_Nm``, ``l5s1_compression_N`` (dynamic) with
  ``l5s1_compression_rel_time``, ``l5s1_compression_static_N``, ``l5s1_shear_N``,
  ``min_cop_support_margin_m`` (:func:`mmh_drake.analysis.peaks.kinetics_peaks`);
* ``niosh_compression_verdict`` (the compression against the action and maximum
  permissible limits, :mod:`mmh_drake.analysis.niosh`), and the revised NIOSH lifting
  equation of the trial's task: ``rwl_kg`` and ``lifting_index`` (the governing end; LI
  empty where RWL = 0), ``rwl_origin_kg``, ``rwl_destination_kg``, ``lifting_index_origin``,
  ``lifting_index_destination`` (:mod:`mmh_drake.analysis.niosh_lifting_equation`);
* ``wall_time_s`` of the trial in its worker (a measurement: differs between runs).

A failed trial has its factors, subject, replication, reason, NIOSH equation (it rates the
task, not the motion) and wall time; its motion columns are empty (NaN).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..analysis.peaks import PEAK_JOINTS

PEAK_COLUMNS = tuple(c for j in PEAK_JOINTS for c in (f"{j}_moment_Nm", f"{j}_moment_rel_time")) + (
    "l5s1_extension_moment_Nm", "l5s1_compression_N", "l5s1_compression_rel_time", "l5s1_compression_static_N",
    "l5s1_shear_N", "min_cop_support_margin_m")
NIOSH_COLUMNS = ("niosh_compression_verdict", "rwl_kg", "lifting_index", "rwl_origin_kg", "rwl_destination_kg",
                 "lifting_index_origin", "lifting_index_destination")
#: Columns that differ between two runs of the same trials (measurements of the run itself).
RUN_COLUMNS = ("wall_time_s",)


def table_columns(factor_names) -> list[str]:
    return ["trial", "index", *factor_names, "subject", "replication", "task", "method", "duration_s",
            "duration_scale", "start_forward_offset_m", "success", "reason", "frames", *PEAK_COLUMNS,
            *NIOSH_COLUMNS, *RUN_COLUMNS]


def peak_values(peaks: dict | None) -> dict:
    """The peak columns from :func:`~mmh_drake.analysis.peaks.kinetics_peaks` (NaN without peaks)."""
    out = {c: math.nan for c in PEAK_COLUMNS}
    out["niosh_compression_verdict"] = ""
    if not peaks:
        return out
    for j in PEAK_JOINTS:
        out[f"{j}_moment_Nm"] = peaks[f"{j}_moment_Nm"]["value"]
        out[f"{j}_moment_rel_time"] = peaks[f"{j}_moment_Nm"]["relative_time"]
    out["l5s1_extension_moment_Nm"] = peaks["l5s1_extension_moment_Nm"]["value"]
    out["l5s1_compression_N"] = peaks["l5s1_compression_N"]["value"]
    out["l5s1_compression_rel_time"] = peaks["l5s1_compression_N"]["relative_time"]
    out["l5s1_compression_static_N"] = peaks["l5s1_compression_static_N"]["value"]
    out["l5s1_shear_N"] = peaks["l5s1_shear_N"]["value"]
    margin = peaks.get("min_cop_support_margin_m")
    out["min_cop_support_margin_m"] = math.nan if margin is None else margin
    out["niosh_compression_verdict"] = peaks["niosh"]["verdict"]
    return out


def equation_values(niosh: dict) -> dict:
    """The lifting-equation columns from ``NioshLiftingResult.to_dict()`` (None LIs -> NaN)."""
    def num(x):
        return math.nan if x is None else float(x)
    return {k: num(niosh[k]) for k in ("rwl_kg", "lifting_index", "rwl_origin_kg", "rwl_destination_kg",
                                       "lifting_index_origin", "lifting_index_destination")}


def experiment_table(rows: list[dict], factors) -> pd.DataFrame:
    """The rows as the tidy table in trial order, columns in :func:`table_columns` order;
    ``factors`` (name, levels) pairs: factors become ordered categoricals with the levels in
    the experiment file's order (whichever levels the rows hold)."""
    names = [name for name, _ in factors]
    table = pd.DataFrame(rows, columns=table_columns(names)).sort_values("index", kind="stable").reset_index(drop=True)
    for name, levels in factors:
        table[name] = pd.Categorical(table[name], categories=list(levels), ordered=True)
    table["subject"] = table["subject"].astype(str)
    table["success"] = table["success"].astype(bool)
    table["reason"] = table["reason"].fillna("").astype(str)
    table["niosh_compression_verdict"] = table["niosh_compression_verdict"].fillna("").astype(str)
    for c in ("index", "replication", "frames"):
        table[c] = table[c].astype(np.int64)
    return table
