"""The double-support split of the ground wrench: least effort against independent computations.

The least-effort split (a convex QP per frame, Clarabel, in the generalized forces of the
feet's wrenches) is checked against: the whole-body residual (the feet supply the needed
wrench), corner forces found by a linear program (the feet can supply each share), a
general-purpose optimizer over the corner forces whose cost runs Drake's inverse dynamics
with those forces applied (the QP is that minimum), the lever rule (never more effort when
the lever rule's split is realizable), mirror symmetry, and the fallback where no split
exists.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from mmh_drake.body.joints import JOINT_NAMES, SIDES
from mmh_drake.body.model import BodyModel
from mmh_drake.body.strength import joint_strengths
from mmh_drake.dynamics.analyze import analyze_motion
from mmh_drake.dynamics.ground_split import GroundSplit, default_ground_split
from mmh_drake.dynamics.inverse_dynamics import KineticsModel, posture_on_floor
from mmh_drake.motion.motion import LoadPath, Motion, MotionSource

from helpers.contact_checks import realizable_by_corners

LOAD_KG = 9.0
#: A twisting, reaching posture on symmetric legs (both soles flat on the floor), the load
#: held to the right of the body's midline.
POSTURE = {"lumbar_flexion": 0.5, "lumbar_rotation": 0.35, "lumbar_bending": 0.1, "hip_r_flexion": 0.5,
           "hip_l_flexion": 0.5, "knee_r_flexion": 0.6, "knee_l_flexion": 0.6, "ankle_r_dorsiflexion": 0.2,
           "ankle_l_dorsiflexion": 0.2, "shoulder_r_flexion": 1.1, "shoulder_l_flexion": 0.7,
           "elbow_r_flexion": 0.3, "elbow_l_flexion": 0.6}


@pytest.fixture(scope="module")
def kin():
    return KineticsModel(BodyModel.from_subject())


def _state(kin, posture=POSTURE, upper_body_motion=True, seed=3):
    """(q, v, vdot) at ``posture`` on the floor; the trunk and arms moving (legs at rest)."""
    cols = posture_on_floor(kin, posture)
    q, v, vd = kin.state_from_columns(cols[None], np.zeros((1, len(cols))), np.zeros((1, len(cols))))
    q, v, vd = q[0], v[0], vd[0]
    if upper_body_motion:
        rng = np.random.default_rng(seed)
        upper = [kin.v_joint[i] for i, j in enumerate(JOINT_NAMES) if j.startswith(("lumbar", "shoulder", "elbow"))]
        v[upper] = rng.uniform(-1.0, 1.0, len(upper))
        vd[upper] = rng.uniform(-4.0, 4.0, len(upper))
    return q, v, vd


def _effort(kin, tau):
    """sum_j (tau_j / S_j(tau_j))^2 over the joints, S the strength in the torque's direction."""
    s = joint_strengths(kin.subject, JOINT_NAMES)
    t = tau[kin.v_joint]
    return float(sum((x / (j.positive_Nm if x >= 0 else j.negative_Nm)) ** 2 for x, j in zip(t, s)))


def _frame(kin, q, v, vd, split, **kw):
    return kin.frame_dynamics(q, v, vd, LOAD_KG, **kw, split=split)


def test_contact_wrench_round_trip(kin):
    """wrench_C inverts floor_wrench: a wrench in the contact frame, written as force, CoP and
    free moment on the floor and back, to 1e-9."""
    kin.kinematics(*_state(kin, upper_body_motion=False))
    contact = kin.foot_wrench_maps()[0][0]
    w = np.array([12.0, -7.0, 400.0, 3.0, -5.0, 1.5])
    np.testing.assert_allclose(contact.wrench_C(*contact.floor_wrench(w)), w, atol=1e-9)


def test_least_effort_feet_supply_the_needed_wrench_and_can_each_supply_their_share(kin):
    """Zero whole-body residual (< 1e-6 N, N m against ~800 N of weight), and each foot's
    wrench is a sum of corner forces in its friction pyramids (LP, 1e-6 N of slack); the
    needed CoP is inside the feet (so no fallback)."""
    q, v, vd = _state(kin)
    f = _frame(kin, q, v, vd, GroundSplit.LEAST_EFFORT)
    assert not f.lever_rule_fallback
    assert f.cop_support_margin_m > 0.0
    assert np.abs(f.residual).max() < 1e-6
    contacts = {c.side: c for c, _ in kin.foot_wrench_maps()}
    for side, F_W, cop, tz in f.feet:
        c = contacts[side]
        w = c.wrench_C(F_W, cop, tz)  # about the sole centre, in the contact frame
        assert realizable_by_corners(c, w, tol=1e-6), (side, w)
        assert F_W[2] > 0.0


def test_least_effort_is_the_minimum_over_corner_forces_by_inverse_dynamics(kin):
    """An independent minimisation (SLSQP over the 24 corner-force components, friction
    pyramids and the needed total as constraints, the cost by Drake's inverse dynamics with
    those forces applied as ground wrenches) finds no split of less effort than the QP, and
    reaches the QP's within 1e-4 (relative): the QP is the minimum."""
    q, v, vd = _state(kin)
    qp = _frame(kin, q, v, vd, GroundSplit.LEAST_EFFORT)
    free = _frame(kin, q, v, vd, GroundSplit.LEVER_RULE, ground=None)  # no ground forces
    needed = free.tau[kin.v_pelvis:kin.v_pelvis + 6]  # moment about the pelvis origin, force (W)
    p_pelvis = kin.kinematics(q, v, vd).p[kin.seg["pelvis"]]
    contacts = [c for c, _ in kin.foot_wrench_maps()]
    corners = [np.array([c.p_WC + c.R_WC @ p for p in c.corners_C()]) for c in contacts]
    mu = contacts[0].mu
    bw = kin.total_mass_kg * 9.81

    def wrenches(x):
        x = x.reshape(2, 4, 3) * bw
        out = []
        for side, c, pts, fs in zip(SIDES, contacts, corners, x):
            F = fs.sum(axis=0)
            M_O = np.cross(pts, fs).sum(axis=0)
            if F[2] <= 1e-9:
                out.append((side, F, c.p_WC, 0.0))
                continue
            cop = np.array([-(M_O[1] - c.p_WC[2] * F[0]) / F[2], (M_O[0] + c.p_WC[2] * F[1]) / F[2], c.p_WC[2]])
            out.append((side, F, cop, float(M_O[2] - (cop[0] * F[1] - cop[1] * F[0]))))
        return out

    def total(x):
        x = x.reshape(-1, 3) * bw
        pts = np.vstack(corners)
        F = x.sum(axis=0)
        M_P = np.cross(pts - p_pelvis, x).sum(axis=0)
        return np.concatenate([M_P, F]) / bw

    def effort(x):
        return _effort(kin, _frame(kin, q, v, vd, GroundSplit.LEVER_RULE, ground=wrenches(x)).tau)

    pyramids = []
    for k in range(8):
        for j in (0, 1):
            for s in (1.0, -1.0):
                row = np.zeros(24)
                row[3 * k + j], row[3 * k + 2] = -s, mu
                pyramids.append(row)
    pyramids = np.array(pyramids)
    x0 = np.tile([0.0, 0.0, 1.0 / 8.0], 8)
    fit = minimize(effort, x0, method="SLSQP", options={"maxiter": 300, "ftol": 1e-12},
                   constraints=[{"type": "eq", "fun": lambda x: total(x) - needed / bw},
                                {"type": "ineq", "fun": lambda x: pyramids @ x},
                                {"type": "ineq", "fun": lambda x: x.reshape(8, 3)[:, 2]}])
    assert fit.success, fit.message
    e_qp = _effort(kin, qp.tau)
    assert e_qp <= fit.fun + 1e-6
    assert fit.fun <= e_qp * (1.0 + 1e-4)


def test_least_effort_never_takes_more_effort_than_a_realizable_lever_rule(kin):
    """Where the lever rule's split is one the feet can supply, least effort is at most its
    effort (it is one of the candidates), and the L5/S1 and arm moments do not change (only
    the legs' torques depend on the split)."""
    q, v, vd = _state(kin)
    le = _frame(kin, q, v, vd, GroundSplit.LEAST_EFFORT)
    lr = _frame(kin, q, v, vd, GroundSplit.LEVER_RULE)
    contacts = {c.side: c for c, _ in kin.foot_wrench_maps()}
    for side, F_W, cop, tz in lr.feet:
        assert realizable_by_corners(contacts[side], contacts[side].wrench_C(F_W, cop, tz), tol=1e-6)
    assert _effort(kin, le.tau) <= _effort(kin, lr.tau) + 1e-9
    upper = [kin.v_joint[i] for i, j in enumerate(JOINT_NAMES) if j.startswith(("lumbar", "shoulder", "elbow"))]
    np.testing.assert_allclose(le.tau[upper], lr.tau[upper], atol=1e-6)
    np.testing.assert_allclose(le.reactions["l5s1"][1], lr.reactions["l5s1"][1], atol=1e-6)


def test_least_effort_within_a_strength_bound_keeps_the_legs_within_it(kin):
    """With a bound on the legs' torques (a fraction of strength just below what the
    unbounded least-effort split needs), the split keeps every changed torque within it, at
    no less effort than without the bound; with a bound no split can meet, there is none."""
    q, v, vd = _state(kin)
    free = _frame(kin, q, v, vd, GroundSplit.LEVER_RULE, ground=None).tau
    feet = kin.foot_wrench_maps()
    split = kin.least_effort()
    strengths = joint_strengths(kin.subject, JOINT_NAMES)
    legs = [i for i, j in enumerate(JOINT_NAMES) if j.startswith(("hip", "knee", "ankle"))]

    def leg_ratios(shares):
        B = np.hstack([b for _, b in feet])
        w = np.concatenate([c.wrench_C(F, cop, tz) for (c, _), (_, F, cop, tz) in zip(feet, shares)])
        tau = (free - B @ w)[kin.v_joint]
        return np.array([abs(tau[i]) / strengths[i].limit_for(tau[i]) for i in legs]), _effort(kin, free - B @ w)

    ratios, effort = leg_ratios(split.split(free, feet))
    bound = 0.9 * ratios.max()
    bounded = split.split(free, feet, strength_fraction=bound)
    assert bounded is not None
    ratios_b, effort_b = leg_ratios(bounded)
    assert ratios_b.max() <= bound + 1e-6
    assert effort_b >= effort - 1e-9
    assert split.split(free, feet, strength_fraction=1e-3) is None


def test_least_effort_of_a_symmetric_posture_is_mirror_symmetric(kin):
    """A symmetric posture at rest with the load on the midline: the two feet carry mirror
    images (forces equal but for the sign of y, CoPs mirrored about the midline) to 1e-4 of
    body weight / 0.1 mm."""
    sym = {k: v for k, v in POSTURE.items() if not k.startswith(("lumbar_rotation", "lumbar_bending"))}
    sym["shoulder_l_flexion"] = sym["shoulder_r_flexion"]
    sym["elbow_l_flexion"] = sym["elbow_r_flexion"]
    q, v, vd = _state(kin, sym, upper_body_motion=False)
    f = _frame(kin, q, v, vd, GroundSplit.LEAST_EFFORT)
    (_, F_r, c_r, t_r), (_, F_l, c_l, t_l) = f.feet
    mid_y = 0.5 * (c_r[1] + c_l[1])
    bw = kin.total_mass_kg * 9.81
    assert np.abs(F_r - F_l * np.array([1, -1, 1])).max() < 1e-4 * bw
    assert abs(c_r[0] - c_l[0]) < 1e-4 and abs((c_r[1] - mid_y) + (c_l[1] - mid_y)) < 1e-4
    assert abs(t_r + t_l) < 1e-4 * bw


def test_least_effort_falls_back_on_the_lever_rule_where_no_feet_could_supply_the_wrench(kin):
    """Leaning far forward with the load at arm's length needs a CoP ahead of the toes: no
    split exists, so the frame is flagged and shared by the lever rule exactly."""
    lean = dict(POSTURE, lumbar_flexion=1.3, lumbar_rotation=0.0, hip_r_flexion=0.3, hip_l_flexion=0.3,
                knee_r_flexion=0.0, knee_l_flexion=0.0, ankle_r_dorsiflexion=0.0, ankle_l_dorsiflexion=0.0,
                shoulder_r_flexion=1.6, shoulder_l_flexion=1.6, elbow_r_flexion=0.0, elbow_l_flexion=0.0)
    q, v, vd = _state(kin, lean, upper_body_motion=False)
    le = kin.frame_dynamics(q, v, vd, 20.0, split=GroundSplit.LEAST_EFFORT)
    lr = kin.frame_dynamics(q, v, vd, 20.0, split=GroundSplit.LEVER_RULE)
    assert lr.cop_support_margin_m < 0.0
    assert le.lever_rule_fallback and not lr.lever_rule_fallback
    np.testing.assert_allclose(le.tau, lr.tau, atol=1e-9)


def test_the_trajectory_optimizations_motions_are_split_by_least_effort(kin):
    """The default rule by source; analyze_motion says which rule it used."""
    assert default_ground_split(MotionSource.TRAJOPT) is GroundSplit.LEAST_EFFORT
    for source in MotionSource:
        if source is not MotionSource.TRAJOPT:
            assert default_ground_split(source) is GroundSplit.LEVER_RULE
    q, _, _ = _state(kin, upper_body_motion=False)
    t = np.linspace(0.0, 1.0, 6)
    body = kin.body
    for source in (MotionSource.TRAJOPT, MotionSource.FRAME_IK):
        motion = Motion(t, np.tile(q, (len(t), 1)), body, LoadPath(LOAD_KG), source=source)
        res = analyze_motion(motion, model=kin)
        assert res.ground_split is default_ground_split(source)
        assert res.lever_rule_frames == ()
