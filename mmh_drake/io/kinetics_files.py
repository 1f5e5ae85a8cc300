"""``kinetics.csv`` and ``kinetics_summary.json``: the kinetics of a motion on disk.

``kinetics.csv`` is :data:`~mmh_drake.dynamics.result.KINETICS_COLUMNS` (unchanged), then
three columns: ``l5s1_compression_clipped`` and ``l5s1_compression_static_clipped`` (True
where the net L5/S1 moment is flexion: the single-equivalent-muscle model has no flexor,
so its muscle force is set to 0 and the compression is the axial reaction force alone,
see :mod:`mmh_drake.dynamics.low_back`), and ``frame_ok`` (False for a frame whose posture
failed its checks; such frames are excluded from the peaks and verdicts).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .motion_files import FRAME_OK_COLUMN

KINETICS_CSV, KINETICS_SUMMARY_JSON, KINETICS_PNG = "kinetics.csv", "kinetics_summary.json", "kinetics.png"
#: The top-down against bottom-up L5/S1 figure of a motion with measured plates.
AGREEMENT_PNG = "l5s1_agreement.png"
CLIPPED_COLUMNS = ("l5s1_compression_clipped", "l5s1_compression_static_clipped")


def compression_clipped(result) -> tuple[np.ndarray, np.ndarray]:
    """(N,) bool, dynamic and static: True where the net L5/S1 moment is flexion, so the
    single-equivalent-muscle compression holds no muscle force."""
    return (np.asarray(result.low_back.extension_moment_Nm) < 0.0,
            np.asarray(result.low_back_static.extension_moment_Nm) < 0.0)


def kinetics_csv_table(result, frame_ok=None) -> pd.DataFrame:
    """The content of kinetics.csv (see the module docstring)."""
    tab = result.table.copy()
    for name, flags in zip(CLIPPED_COLUMNS, compression_clipped(result)):
        tab[name] = flags
    tab[FRAME_OK_COLUMN] = np.ones(len(tab), bool) if frame_ok is None else np.asarray(frame_ok, bool)
    return tab


def write_kinetics_csv(path, result, frame_ok=None) -> Path:
    kinetics_csv_table(result, frame_ok).to_csv(path, index=False)
    return Path(path)


def ground_split_summary(result) -> dict:
    """The summary entries saying how the feet shared the ground wrench: ``ground_split``
    (``lever-rule``, ``least-effort`` or ``measured`` for force plates) and
    ``lever_rule_frames`` (frames where least effort found no split the soles could supply
    and the lever rule shared the wrench)."""
    split = result.ground_split
    return {"ground_split": "measured" if split is None else split.value,
            "lever_rule_frames": [int(k) for k in result.lever_rule_frames]}


def write_kinetics_summary(path, summary: dict) -> Path:
    """``kinetics_summary.json``: ``summary`` (the peaks, :func:`ground_split_summary`'s
    entries, the L5/S1 agreement with plates) as indented JSON."""
    Path(path).write_text(json.dumps(summary, indent=2) + "\n")
    return Path(path)
