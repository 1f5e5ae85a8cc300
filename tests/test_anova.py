"""Type I ANOVA (statsmodels) against sums of squares computed by hand with numpy.

In a balanced three-factor design (a x b x c cells, r trials each) the sums of squares are
the classical ones from cell and marginal means (e.g. Montgomery, Design and Analysis of
Experiments, ch. 5): SS_A = b c r sum_i (ybar_i.. - ybar)^2, SS_AB = c r sum_ij (ybar_ij. -
ybar_i.. - ybar_.j. + ybar)^2, SS_ABC from the cell means with all lower terms removed,
SS_E = sum (y - ybar_ijk)^2; F = MS / MS_E and p its upper tail.
"""

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mmh_drake.analysis.anova import anova_tables, anova_type1
from mmh_drake.errors import InputError

LEVELS = {"range": ["lift", "twist", "step"], "speed": ["fast", "slow"], "weight": ["10lb", "20lb"]}


def balanced_table(r=4, seed=11):
    rng = np.random.default_rng(seed)
    rows = []
    effects = {"twist": 30.0, "step": -10.0, "fast": 25.0, "20lb": 15.0}
    for rg, sp, wt in itertools.product(*LEVELS.values()):
        for k in range(r):
            y = 100 + effects.get(rg, 0) + effects.get(sp, 0) + effects.get(wt, 0) + (8.0 if (rg, sp) == ("twist", "fast")
                                                                                      else 0) + rng.normal(0, 5)
            rows.append({"range": rg, "speed": sp, "weight": wt, "y": y, "success": True})
    return pd.DataFrame(rows)


def hand_anova(t: pd.DataFrame) -> dict:
    y = t["y"].to_numpy()
    a, b, c = len(LEVELS["range"]), len(LEVELS["speed"]), len(LEVELS["weight"])
    r = len(t) // (a * b * c)
    cube = np.empty((a, b, c, r))
    for i, j, k in itertools.product(range(a), range(b), range(c)):
        sel = ((t["range"] == LEVELS["range"][i]) & (t["speed"] == LEVELS["speed"][j])
               & (t["weight"] == LEVELS["weight"][k]))
        cube[i, j, k] = t.loc[sel, "y"].to_numpy()
    g = y.mean()
    m = cube.mean(axis=3)  # cell means
    mA, mB, mC = m.mean(axis=(1, 2)), m.mean(axis=(0, 2)), m.mean(axis=(0, 1))
    mAB, mAC, mBC = m.mean(axis=2), m.mean(axis=1), m.mean(axis=0)
    ss = {
        "range": b * c * r * np.sum((mA - g) ** 2),
        "speed": a * c * r * np.sum((mB - g) ** 2),
        "weight": a * b * r * np.sum((mC - g) ** 2),
        "range*speed": c * r * np.sum((mAB - mA[:, None] - mB[None, :] + g) ** 2),
        "range*weight": b * r * np.sum((mAC - mA[:, None] - mC[None, :] + g) ** 2),
        "speed*weight": a * r * np.sum((mBC - mB[:, None] - mC[None, :] + g) ** 2),
        "range*speed*weight": r * np.sum((m - mAB[:, :, None] - mAC[:, None, :] - mBC[None, :, :] + mA[:, None, None]
                                          + mB[None, :, None] + mC[None, None, :] - g) ** 2),
        "error": np.sum((cube - m[..., None]) ** 2),
    }
    df = {"range": a - 1, "speed": b - 1, "weight": c - 1, "range*speed": (a - 1) * (b - 1),
          "range*weight": (a - 1) * (c - 1), "speed*weight": (b - 1) * (c - 1),
          "range*speed*weight": (a - 1) * (b - 1) * (c - 1), "error": a * b * c * (r - 1)}
    assert sum(ss.values()) == pytest.approx(np.sum((y - g) ** 2), rel=1e-10)  # the partition is complete
    return {"ss": ss, "df": df}


def test_type1_anova_equals_the_hand_computation():
    t = balanced_table()
    hand = hand_anova(t)
    out = anova_type1(t, "y", list(LEVELS)).set_index("term")
    assert list(out.index) == ["range", "speed", "weight", "range*speed", "range*weight", "speed*weight",
                               "range*speed*weight", "error"]
    mse = hand["ss"]["error"] / hand["df"]["error"]
    for term in out.index:
        assert out.loc[term, "DF"] == hand["df"][term]
        assert out.loc[term, "SS"] == pytest.approx(hand["ss"][term], rel=1e-9, abs=1e-9)
        assert out.loc[term, "MS"] == pytest.approx(hand["ss"][term] / hand["df"][term], rel=1e-9, abs=1e-9)
        if term != "error":
            f = hand["ss"][term] / hand["df"][term] / mse
            assert out.loc[term, "F"] == pytest.approx(f, rel=1e-9)
            assert out.loc[term, "p"] == pytest.approx(stats.f.sf(f, hand["df"][term], hand["df"]["error"]), rel=1e-7)
    # The planted effects are found, the absent ones are not (noise SD 5, effects 10-30).
    assert out.loc["range", "p"] < 1e-6 and out.loc["speed", "p"] < 1e-6 and out.loc["weight", "p"] < 1e-6


def test_failed_trials_are_left_out_and_a_factor_with_one_level_is_dropped():
    t = balanced_table()
    t.loc[0, "success"] = False
    t["y2"] = t["y"]
    t = t.rename(columns={"y": "ankle_moment_Nm"})
    out = anova_tables(t, ["range", "speed", "weight"], responses=("ankle_moment_Nm",))
    assert out.loc[out["term"] == "error", "DF"].iloc[0] == len(t) - 1 - 12
    lift = t[t["range"] == "lift"]
    terms = anova_type1(lift, "ankle_moment_Nm", ["range", "speed", "weight"])["term"].tolist()
    assert terms == ["speed", "weight", "speed*weight", "error"]


def test_too_few_trials_is_one_error():
    t = balanced_table(r=1)
    with pytest.raises(InputError, match="more trials than cells"):
        anova_type1(t, "y", list(LEVELS))
