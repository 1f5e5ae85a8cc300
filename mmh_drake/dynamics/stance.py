"""The stance-phase joint moments of a walk: each leg's sagittal hip, knee and ankle moments
while its foot carries the body alone (single support), from a :class:`KineticsResult` and
the motion's contact schedule (``Motion.foot_contact``). N m; signs as in kinetics.csv
(positive = flexion / dorsiflexion moment of the joint)."""

from __future__ import annotations

import numpy as np

from ..body.joints import SIDES

#: Joint -> kinetics.csv column pattern of its sagittal moment.
STANCE_MOMENTS = {"hip": "hip_{s}_flexion_moment_Nm", "knee": "knee_{s}_flexion_moment_Nm",
                  "ankle": "ankle_{s}_dorsiflexion_moment_Nm"}


def single_support(foot_contact) -> dict[str, np.ndarray]:
    """Per side, (N,) bool: that foot alone is on the floor."""
    c = np.asarray(foot_contact, bool)
    return {s: c[:, i] & ~c[:, 1 - i] for i, s in enumerate(SIDES)}


def stance_moment_peaks(kinetics, foot_contact, frame_ok=None) -> dict:
    """``{side: {joint: {"max_abs_Nm", "signed_Nm", "time_s"}}}``: the largest moment (by
    magnitude, with its sign and time) of each stance leg's hip, knee and ankle over its
    single-support frames (that pass, ``frame_ok``); empty for a side that never stands alone."""
    table = kinetics.table
    t = np.asarray(kinetics.time_s, float)
    ok = np.ones(len(t), bool) if frame_ok is None else np.asarray(frame_ok, bool)
    out = {}
    for s, alone in single_support(foot_contact).items():
        mask = alone & ok
        if not mask.any():
            continue
        out[s] = {}
        for joint, pattern in STANCE_MOMENTS.items():
            m = np.asarray(table[pattern.format(s=s)], float)
            k = np.flatnonzero(mask)[int(np.argmax(np.abs(m[mask])))]
            out[s][joint] = {"max_abs_Nm": float(abs(m[k])), "signed_Nm": float(m[k]), "time_s": float(t[k])}
    return out
