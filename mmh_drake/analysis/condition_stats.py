"""Statistics of an experiment's table by condition (the original's Tables 4.2-4.4).

* :func:`peaks_by_condition`: per condition (one level of every factor) and response, the
  mean and SD over subjects of each subject's mean over its replications (n = subjects with
  a successful trial), failed trials left out.
* :func:`marginal_means`: the mean of a response at each level of each factor (over all
  successful trials), the main effects' direction in numbers.
* :func:`prediction_errors`: Table 4.4's form, predicted against measured peaks of the
  same trials: mean (SD) of each, and the mean prediction error (predicted - measured).
* :func:`motion_errors_by_factor`: Tables 4.2-4.3's form, mean MSE and MNDP per joint at
  each level of each factor (N trials), from per-trial comparisons.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .anova import ANOVA_RESPONSES

#: Responses summarised by condition: Table 4.4's peaks, L5/S1 moment and the static compression.
CONDITION_RESPONSES = ("ankle_moment_Nm", "knee_moment_Nm", "hip_moment_Nm", "l5s1_moment_Nm", "shoulder_moment_Nm",
                       "elbow_moment_Nm", "l5s1_compression_N", "l5s1_compression_static_N")


def mean_sd(values) -> str:
    """The original's "mean (SD)" text."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return ""
    sd = v.std(ddof=1) if v.size > 1 else float("nan")
    return f"{v.mean():.4g} ({sd:.3g})"


def peaks_by_condition(table: pd.DataFrame, factors, responses=CONDITION_RESPONSES) -> pd.DataFrame:
    """Rows: condition x response with ``n_subjects``, ``mean``, ``sd`` (over subjects, ddof 1)
    and ``mean_sd`` text."""
    ok = table[table["success"]]
    per_subject = ok.groupby([*factors, "subject"], observed=True)[list(responses)].mean().reset_index()
    rows = []
    for levels, group in per_subject.groupby(list(factors), observed=True, sort=True):
        levels = levels if isinstance(levels, tuple) else (levels,)
        for r in responses:
            v = group[r].dropna().to_numpy(float)
            rows.append({**dict(zip(factors, levels)), "response": r, "n_subjects": len(v),
                         "mean": v.mean() if len(v) else np.nan,
                         "sd": v.std(ddof=1) if len(v) > 1 else np.nan, "mean_sd": mean_sd(v)})
    return pd.DataFrame(rows)


def marginal_means(table: pd.DataFrame, factors, responses=ANOVA_RESPONSES) -> pd.DataFrame:
    """Rows: factor, level, n (successful trials) and the mean of every response."""
    ok = table[table["success"]]
    rows = []
    for f in factors:
        for level, group in ok.groupby(f, observed=True, sort=True):
            rows.append({"factor": f, "level": str(level), "n": len(group),
                         **{r: group[r].mean() for r in responses}})
    return pd.DataFrame(rows)


def prediction_errors(predicted: pd.DataFrame, measured: pd.DataFrame, responses=CONDITION_RESPONSES) -> pd.DataFrame:
    """Table 4.4's form over the trials in both tables (rows indexed by ``trial``): per
    response ``n``, predicted and measured ``mean (SD)``, and the mean prediction error
    (predicted - measured) with its SD."""
    joined = predicted.set_index("trial")[list(responses)].add_suffix("_predicted").join(
        measured.set_index("trial")[list(responses)].add_suffix("_measured"), how="inner")
    rows = []
    for r in responses:
        p, m = joined[f"{r}_predicted"].to_numpy(float), joined[f"{r}_measured"].to_numpy(float)
        keep = np.isfinite(p) & np.isfinite(m)
        e = p[keep] - m[keep]
        rows.append({"response": r, "n": int(keep.sum()), "predicted": mean_sd(p[keep]), "measured": mean_sd(m[keep]),
                     "mean_prediction_error": e.mean() if e.size else np.nan,
                     "sd_prediction_error": e.std(ddof=1) if e.size > 1 else np.nan})
    return pd.DataFrame(rows)


def motion_errors_by_factor(errors: pd.DataFrame, factors) -> pd.DataFrame:
    """Tables 4.2-4.3's form. ``errors`` has a row per trial and joint with the factor
    columns, ``joint``, ``mse_rad2`` and ``mndp``; returns per factor, level and joint the
    number of trials ``N`` and the mean MSE and MNDP."""
    rows = []
    for f in factors:
        for (level, joint), group in errors.groupby([f, "joint"], observed=True, sort=True):
            rows.append({"factor": f, "level": str(level), "joint": joint, "N": len(group),
                         "mean_mse_rad2": group["mse_rad2"].mean(), "mean_mndp": group["mndp"].mean()})
    return pd.DataFrame(rows)
