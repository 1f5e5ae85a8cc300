"""Kinetics of a whole motion: smoothing, inverse dynamics per frame, reactions, low back.

See :mod:`mmh_drake.dynamics.inverse_dynamics` for the pipeline. Units SI, W the world frame.
"""

from __future__ import annotations

import numpy as np

from ..body.joints import CSV_POSITION_COLUMNS, SIDES
from ..body.model import BodyModel
from ..errors import InputError, check_range
from ..motion.columns import unwrap_pelvis_angles
from ..motion.motion import Motion
from .ground_reaction import GroundReaction, load_support_force, plate_wrenches, wrench_to_cop
from .ground_split import GroundSplit, default_ground_split
from .inverse_dynamics import L5S1_BOTTOM_UP, REACTION_JOINTS, KineticsModel, _cross
from .low_back import low_back_load
from .result import KineticsResult, kinetics_table
from .smoothing import DEFAULT_CUTOFF_HZ, smooth_derivatives

LOAD_MASS_RANGE_KG = (0.0, 100.0)


def analyze_motion(motion: Motion, grf: GroundReaction | None = None, cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                   model: KineticsModel | None = None, split: GroundSplit | None = None) -> KineticsResult:
    """Kinetics of a motion (simulated or measured) with its own body, load and foot
    contacts. ``grf`` a :class:`~mmh_drake.dynamics.ground_reaction.GroundReaction` in W
    (plates under the feet and/or the box) or None for the split between the feet in
    contact, by ``split`` (default :func:`~mmh_drake.dynamics.ground_split.default_ground_split`
    of the motion's source); ``model`` reuses a :class:`KineticsModel` of the motion's body."""
    load = motion.load
    split = default_ground_split(motion.source) if split is None else split
    return analyze_columns(motion.body, motion.time_s, motion.columns, motion.load_mass_kg,
                           None if load is None else load.p_WLoad, grf, cutoff_hz, model, motion.foot_contact, split)


def analyze_columns(body: BodyModel, time_s, q_columns, load_mass_kg: float, p_WLoad=None, grf=None,
                    cutoff_hz: float = DEFAULT_CUTOFF_HZ, model: KineticsModel | None = None,
                    foot_contact=None, split: GroundSplit = GroundSplit.LEVER_RULE) -> KineticsResult:
    """Kinetics of a joint-angle table of ``body``.

    ``time_s`` (N,), ``q_columns`` (N, 29) in ``CSV_POSITION_COLUMNS`` order (rad, m);
    ``load_mass_kg`` the point-mass load in the hands, at ``p_WLoad`` ((N, 3) or (3,), m, W;
    default the grip midpoint); ``foot_contact`` (N, 2) feet on the ground (right, left;
    default: a foot within 3 cm of the lowest sole point); ``split`` the double-support rule
    (:mod:`mmh_drake.dynamics.ground_split`). See :func:`analyze_motion`.
    """
    kin = model if model is not None else KineticsModel(body)
    if kin.body.fingerprint != body.fingerprint:
        raise InputError("model", f"was built for {kin.body.describe()}", f"a KineticsModel of {body.describe()}")
    t = np.asarray(time_s, float).reshape(-1)
    cols = np.array(q_columns, float)
    if cols.ndim != 2 or cols.shape != (len(t), len(CSV_POSITION_COLUMNS)):
        raise InputError("q_columns", f"shape {cols.shape}",
                         f"({len(t)}, {len(CSV_POSITION_COLUMNS)}) in CSV_POSITION_COLUMNS order")
    m = check_range("load_mass_kg", load_mass_kg, *LOAD_MASS_RANGE_KG, "kg")
    if not isinstance(split, GroundSplit):
        raise InputError("split", f"{split!r}", ", ".join(g.value for g in GroundSplit))
    cols = unwrap_pelvis_angles(cols)
    pos, vel, acc = smooth_derivatives(t, cols, cutoff_hz)
    q, v, vd = kin.state_from_columns(pos, vel, acc)
    n = len(t)
    contact = None if foot_contact is None else np.asarray(foot_contact, bool)
    if contact is not None and contact.shape != (n, 2):
        raise InputError("foot_contact", f"shape {contact.shape}", f"({n}, 2): right, left per frame")
    if p_WLoad is not None:
        pl = np.broadcast_to(np.asarray(p_WLoad, float), (n, 3)) if np.size(p_WLoad) == 3 else np.asarray(p_WLoad, float)
        if pl.shape != (n, 3):
            raise InputError("p_WLoad", f"shape {np.shape(p_WLoad)}", f"(3,) or ({n}, 3) in m")
        p_L, _, a_L = smooth_derivatives(t, pl, cutoff_hz)
    if grf is not None:
        if not isinstance(grf, GroundReaction):
            raise InputError("grf", f"{type(grf).__name__}", "a GroundReaction or None")
        grf = grf.resample(t)
    support = load_support_force(grf, n) if grf is not None and grf.by_assignment("box") else None
    foot_plates = grf is not None and any(p.assignment != "box" for p in grf.plates)

    dyn, sta = [], []
    zeros = np.zeros(kin.plant.num_velocities())
    for k in range(n):
        pk = None if p_WLoad is None else p_L[k]
        sk = None if support is None else support[k]
        ground = plate_wrenches(grf, k) if foot_plates else "split"
        ck = None if contact is None else contact[k]
        dyn.append(kin.frame_dynamics(q[k], v[k], vd[k], m, pk, None if pk is None else a_L[k], sk, ground, ck,
                                      split))
        sta.append(kin.frame_dynamics(q[k], zeros, zeros, m, pk, None if pk is None else np.zeros(3), sk, "split",
                                      ck, split))

    def stack(frames):
        return {name: (np.array([f.reactions[name][0] for f in frames]),
                       np.array([f.reactions[name][1] for f in frames])) for name in REACTION_JOINTS}

    reactions, reactions_static = stack(dyn), stack(sta)
    R_WT = np.array([f.R_WB[kin.seg["trunk"]] for f in dyn])
    lb = low_back_load(*reactions["l5s1"], R_WT)
    lbs = low_back_load(*reactions_static["l5s1"], R_WT)
    tau = np.array([f.tau for f in dyn])[:, kin.v_joint]
    tau_static = np.array([f.tau for f in sta])[:, kin.v_joint]
    residual = np.array([f.residual for f in dyn])
    w_W = np.array([f.w_WB for f in dyn])
    w_B = np.einsum("nkji,nkj->nki", np.array([f.R_WB for f in dyn]), w_W)
    feet = [_combine_feet(f.feet) for f in dyn]
    foot_F = {s: np.array([f[s][0] for f in feet]) for s in SIDES}
    foot_cop = {s: np.array([f[s][1] for f in feet]) for s in SIDES}
    foot_tz = {s: np.array([f[s][2] for f in feet]) for s in SIDES}
    hands = np.array([f.hand_force_W for f in dyn])
    tab = kinetics_table(t, tau, reactions["l5s1"], lb, lbs, residual, np.array([f.cop_support_margin_m for f in dyn]))
    bottom_up = (np.array([f.reactions[L5S1_BOTTOM_UP][0] for f in dyn]),
                 np.array([f.reactions[L5S1_BOTTOM_UP][1] for f in dyn]))
    fallback = tuple(int(k) for k, f in enumerate(dyn) if f.lever_rule_fallback)
    return KineticsResult(t, tab, reactions, reactions_static, tau_static, lb, lbs, w_W, w_B, foot_F, foot_cop,
                          foot_tz, hands, residual, bottom_up, low_back_load(*bottom_up, R_WT),
                          None if foot_plates else split, fallback)


def _combine_feet(feet) -> dict:
    """side -> (total force, CoP and free moment of the side's combined wrench)."""
    out = {}
    for s in SIDES:
        mine = [(np.asarray(F), np.asarray(c), tz) for side, F, c, tz in feet if side == s]
        F = sum((e[0] for e in mine), np.zeros(3))
        if not mine or F[2] <= 0:
            out[s] = (F, np.zeros(3), 0.0)
            continue
        M_O = sum(_cross(c, Fi) + np.array([0.0, 0.0, tz]) for Fi, c, tz in mine)
        cop, tz = wrench_to_cop(F, M_O, float(np.mean([c[2] for _, c, _ in mine])))
        out[s] = (F, cop, float(tz))
    return out

