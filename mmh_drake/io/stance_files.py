"""``stance_moments.csv`` of a step or carry: per frame the contact schedule and each leg's
sagittal hip, knee and ankle moments (``time_s, contact_r, contact_l, single_support_r,
single_support_l``, then ``<joint>_<side>_..._moment_Nm`` as in kinetics.csv, and
``l5s1_compression_N``), so the stance phases can be read off a table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..body.joints import SIDES
from ..dynamics.stance import STANCE_MOMENTS, single_support

STANCE_CSV = "stance_moments.csv"


def stance_table(kinetics, foot_contact, frame_ok=None) -> pd.DataFrame:
    """The table of :data:`STANCE_CSV` (N m, N, s; booleans for the contact columns)."""
    c = np.asarray(foot_contact, bool)
    cols = {"time_s": np.asarray(kinetics.time_s, float)}
    cols.update({f"contact_{s}": c[:, i] for i, s in enumerate(SIDES)})
    cols.update({f"single_support_{s}": m for s, m in single_support(c).items()})
    for s in SIDES:
        for pattern in STANCE_MOMENTS.values():
            name = pattern.format(s=s)
            cols[name] = np.asarray(kinetics.table[name], float)
    cols["l5s1_compression_N"] = np.asarray(kinetics.table["l5s1_compression_N"], float)
    if frame_ok is not None:
        cols["frame_ok"] = np.asarray(frame_ok, bool)
    return pd.DataFrame(cols)


def write_stance_table(kinetics, foot_contact, out_dir, frame_ok=None) -> Path:
    """Write :data:`STANCE_CSV` into ``out_dir``; returns its path."""
    path = Path(out_dir) / STANCE_CSV
    stance_table(kinetics, foot_contact, frame_ok).to_csv(path, index=False, float_format="%.6g")
    return path
