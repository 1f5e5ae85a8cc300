"""Analysis of variance of trial responses on the design's factors and all their interactions.

Fixed-effects linear model of a response on the factors (``range``, ``speed``, ``weight``)
and every interaction, fitted by ordinary least squares (statsmodels), with Type I
(sequential) sums of squares as the original's Table 4.5 (SAS's "Type I SS"): for each term,
the reduction of the residual sum of squares when it enters after the terms before it.
Terms enter main effects first, then two-way, then three-way interactions (patsy's order);
in a balanced design (every cell with the same number of trials) Type I sums of squares do
not depend on the order. Failed trials (no response) are left out, which can unbalance the
design; then the order matters and the table says what entered first.

Columns: ``term``, ``DF``, ``SS`` (Type I), ``MS`` = SS / DF, ``F`` = MS / MS_error, ``p``
(upper tail of F(DF, DF_error)); the last row is the error (residual).
"""

from __future__ import annotations

from itertools import combinations

import pandas as pd

from ..errors import InputError

#: Responses of the original's Table 4.5: peak moments and the peak L5/S1 compression.
ANOVA_RESPONSES = ("ankle_moment_Nm", "knee_moment_Nm", "hip_moment_Nm", "shoulder_moment_Nm", "elbow_moment_Nm",
                   "l5s1_compression_N")


def model_terms(factors) -> list[tuple[str, ...]]:
    """Every non-empty combination of ``factors``, by order then as listed."""
    return [c for k in range(1, len(factors) + 1) for c in combinations(factors, k)]


def anova_type1(table: pd.DataFrame, response: str, factors) -> pd.DataFrame:
    """Type I ANOVA of ``response`` on ``factors`` (those with at least two levels among the
    rows with a response) and all interactions (see the module docstring)."""
    # statsmodels is imported here: it takes a second to import and only analyze needs it.
    from statsmodels.formula.api import ols
    from statsmodels.stats.anova import anova_lm
    data = table[[response, *factors]].dropna()
    used = [f for f in factors if data[f].nunique() > 1]
    if not used or len(data) <= _cells(data, used):
        raise InputError("anova", f"{response}: {len(data)} trials with a response for "
                         f"{_cells(data, used) if used else 0} cells", "more trials than cells of the design, "
                         "and a factor with two or more levels")
    frame = pd.DataFrame({"y": data[response].astype(float)})
    for f in used:
        frame[f] = data[f].astype(str)
    formula = "y ~ " + " + ".join(":".join(f"C({f})" for f in term) for term in model_terms(used))
    fit = ols(formula, data=frame).fit()
    raw = anova_lm(fit, typ=1)
    names = {":".join(f"C({f})" for f in term): "*".join(term) for term in model_terms(used)}
    out = pd.DataFrame({"term": [names.get(i, "error" if i == "Residual" else i) for i in raw.index],
                        "DF": raw["df"].to_numpy(), "SS": raw["sum_sq"].to_numpy(),
                        "MS": raw["mean_sq"].to_numpy(), "F": raw["F"].to_numpy(), "p": raw["PR(>F)"].to_numpy()})
    out.insert(0, "response", response)
    return out


def anova_tables(table: pd.DataFrame, factors, responses=ANOVA_RESPONSES) -> pd.DataFrame:
    """:func:`anova_type1` of every response, stacked (successful trials only)."""
    ok = table[table["success"]]
    return pd.concat([anova_type1(ok, r, factors) for r in responses], ignore_index=True)


def _cells(data: pd.DataFrame, factors) -> int:
    return int(data.groupby(list(factors), observed=True).ngroups) if factors else 1


def format_anova(anova) -> str:
    """The ANOVA tables as text, one block per response (Table 4.5's layout)."""
    lines = []
    for response, block in anova.groupby("response", sort=False):
        lines.append(f"{response:<24}{'DF':>5}{'Type I SS':>14}{'Mean Square':>14}{'F Value':>10}{'Pr > F':>10}")
        for r in block.itertuples():
            f = "" if r.term == "error" else f"{r.F:.2f}"
            p = "" if r.term == "error" else ("<.0001" if r.p < 1e-4 else f"{r.p:.4f}")
            lines.append(f"  {r.term:<22}{int(r.DF):>5}{r.SS:>14.6g}{r.MS:>14.6g}{f:>10}{p:>10}")
        lines.append("")
    return "\n".join(lines)
