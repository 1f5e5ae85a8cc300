"""Per-frame IK of a step or carry task: lift, walk, set down (``--method frame-ik``).

The plan (:func:`mmh_drake.planning.carry_path.plan_walking_task`) gives the handling box
paths and the footsteps; the frames are solved in time order with one
:class:`~mmh_drake.ik.frame_ik.FrameIK`, warm started from frame to frame:

1. lift frames: both feet flat where they stand, static balance over both feet, the
   nominal posture blending from the pickup posture to relaxed standing as in a lift;
2. the walk is planned from the pelvis position the lift ends with
   (:func:`mmh_drake.planning.walk_path.plan_walk`); walk frames hold the feet where the
   walk has them (the stance foot fixed on its footprint, flat or rolling about its heel or
   toe; the swing foot's ankle on its path, heel and toe clear of the floor), the pelvis on
   the gait plan's path, and the box at the
   carrying hold moved with the pelvis. No static balance constraint: the pelvis path
   carries the balance (see :mod:`mmh_drake.planning.walk_path`); the CoM margin over the
   feet in contact is measured and reported. The clearance constraints (box vs shanks,
   thighs, pelvis, trunk; body vs platform) hold throughout;
3. set-down frames: the feet flat side by side at the destination, the pelvis free again,
   static balance over both feet, the nominal posture relaxed standing.

Every phase starts and ends at rest, so the phases join without jumps in posture or velocity.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..body.geometry import body_geometry
from ..ik.constraints import FOOT_POINT_MASKS
from ..ik.frame_ik import PELVIS_TRANSLATION, FrameIK
from ..ik.postures import nominal_blend
from ..ik.report import FrameReport, IKFrameError
from ..planning.box_geometry import handle_positions_W
from ..planning.carry_path import WalkingTaskPlan, plan_walking_task
from ..planning.gait import FEET
from ..planning.walk_path import SOLE_POINTS, WalkPath, plan_walk
from ..scene.support import convex_polygon, sole_corners


@dataclass(frozen=True)
class SampledBoxPath:
    """The box path of a step or carry task at the frames (N first; m, rad, s, W): the
    sampled fields of :class:`~mmh_drake.planning.hand_path.BoxPath`."""

    time_s: np.ndarray
    p_WBox: np.ndarray
    v_WBox: np.ndarray
    a_WBox: np.ndarray
    yaw_rad: np.ndarray
    yaw_rate_radps: np.ndarray
    yaw_accel_radps2: np.ndarray
    p_WHandleR: np.ndarray
    p_WHandleL: np.ndarray
    duration_s: float

    @property
    def frames(self) -> int:
        return len(self.time_s)


@dataclass(frozen=True, eq=False)
class WalkingSolution:
    """The solved frames of a step or carry task: ``q`` (N, nq) plant order, one report per
    frame, the box path, ``foot_contact`` (N, 2) right/left on the floor, ``balance_enforced``
    (N,) whether the static balance constraint applied (lift and set-down frames), the task
    plan and the walk (feet and pelvis path)."""

    q: np.ndarray
    reports: tuple[FrameReport, ...]
    path: SampledBoxPath
    foot_contact: np.ndarray
    balance_enforced: np.ndarray
    plan: WalkingTaskPlan
    walk: WalkPath

    def summary(self) -> dict:
        """The ``gait`` entry of summary.json: gait parameters, timing, the planned pelvis rise
        and fall per step (m) and the CoM margin over the feet in contact while walking (m,
        measured, not constrained)."""
        out = self.plan.gait_summary()
        out["pelvis_excursion_per_step_m"] = [float(e) for e in self.walk.excursions_m()]
        walking = ~self.balance_enforced
        if walking.any():
            out["min_com_margin_walking_m"] = float(min(r.com_margin_m for r, w in zip(self.reports, walking) if w))
        return out


def standing_foot_points(scene) -> dict[str, dict[str, np.ndarray]]:
    """{side: {point: p_W}} of the sole points and ankles in the scene's standing posture (m)."""
    plant, ctx = scene.plant, scene.plant_context
    plant.SetPositions(ctx, scene.q_standing)
    return {s: {n: plant.GetFrameByName(f"{n}_{s}").CalcPoseInWorld(ctx).translation().copy()
                for n in SOLE_POINTS + ("ankle",)} for s in FEET}


def walk_support_polygon(points_by_side) -> np.ndarray:
    """CCW corners (k, 2) of the hull of the sole rectangles of feet given by their sole points
    ({point: p_W}, m), one mapping per foot."""
    return convex_polygon(np.vstack([sole_corners(*(p[n] for n in SOLE_POINTS)) for p in points_by_side]))


def hold_feet_on_walk(ik: FrameIK, walk: WalkPath, t_s: float, enforce: bool = False,
                      com_target_xy=None) -> np.ndarray:
    """Put ``ik``'s feet where ``walk`` has them at ``t_s`` (s): the feet in contact held at
    their sole points, a swinging foot by its ankle; the support polygon of the feet in contact,
    with the static balance constraint applied if ``enforce`` (else only measured) and the soft
    CoM preference at ``com_target_xy`` (m, W; default the polygon's centre). Returns the
    contact (right, left)."""
    feet = {s: walk.foot_points(s, t_s) for s in FEET}
    on = walk.in_contact(t_s)[0]
    ik.set_feet({s: {p: feet[s][p] for p, _ in FOOT_POINT_MASKS} for s in FEET},
                swing={s: feet[s]["ankle"] for s, c in zip(FEET, on) if not c})
    ik.set_support(walk_support_polygon([feet[s] for s, c in zip(FEET, on) if c]), enforce=enforce,
                   com_target_xy=com_target_xy)
    return on


def solve_walking_task(task, ik: FrameIK, frames: int | None = None, keep_going: bool = False,
                       progress: bool = False) -> WalkingSolution:
    """Solve every frame of the step or carry ``task`` with ``ik`` (see the module doc). A
    frame that fails after the retries raises IKFrameError unless ``keep_going``."""
    scene = ik.scene
    g = scene.description.body.geometry or body_geometry(task.subject, task.table)
    standing = standing_foot_points(scene)
    plan = plan_walking_task(task, frames, g, half_step_width_m=abs(float(standing["r"]["heel"][1])))
    t = plan.time_s
    n = len(t)
    i_pelvis = [scene.index[name] for name in PELVIS_TRANSLATION]
    qs, reports = [], []
    p_box, yaw = np.zeros((n, 3)), np.zeros(n)
    contact = np.ones((n, 2), bool)
    enforced = np.ones(n, bool)
    bar = tqdm(total=n, desc=task.name, unit="frame", file=sys.stderr, disable=not progress, leave=False, delay=1.0)
    walk = None
    p_pelvis0 = com_offset = None

    def solve(k, box, box_yaw, blend):
        guess = None if k == 0 else qs[-1] if k == 1 else 2.0 * qs[-1] - qs[-2]
        q, report = ik.solve(k, box, box_yaw, guess, blend=blend)
        if not report.success and not keep_going:
            bar.close()
            raise IKFrameError(report)
        qs.append(q)
        reports.append(report)
        p_box[k], yaw[k] = box, box_yaw
        bar.update()

    for k in range(n):
        if plan.phase[k] == "lift":
            box, box_yaw = plan.handling_box(t[k])
            solve(k, box, box_yaw, float(nominal_blend(t[k] / plan.t_lift_s)))
            continue
        if walk is None:  # the walk starts where the lift left the pelvis, at rest
            p_pelvis0 = qs[-1][i_pelvis]
            scene.plant.SetPositions(scene.plant_context, qs[-1])
            com_offset = scene.plant.CalcCenterOfMassPositionInWorld(scene.plant_context)[:2] - p_pelvis0[:2]
            walk = plan_walk(plan.footsteps, standing, p_pelvis0, thigh_m=g.segments["thigh"].length_m,
                             shank_m=g.segments["shank"].length_m, hip_half_width_m=g.hip_half_width_m)
        if plan.phase[k] == "walk":
            p_pelvis = walk.pelvis_position(t[k])[0]
            on = hold_feet_on_walk(ik, walk, t[k], com_target_xy=p_pelvis[:2] + com_offset)
            ik.set_pelvis_position(p_pelvis)
            contact[k], enforced[k] = on, False
            solve(k, plan.hold_m + p_pelvis - p_pelvis0, 0.0, 1.0)
            continue
        if not enforced[k - 1]:  # first set-down frame: stand still again
            hold_feet_on_walk(ik, walk, plan.t_walk_end_s, enforce=True)
            ik.set_pelvis_position(None)
        box, box_yaw = plan.handling_box(t[k])
        solve(k, box, box_yaw, 1.0)
    bar.close()
    path = _sampled_path(task, plan, walk, p_pelvis0, p_box, yaw)
    return WalkingSolution(np.array(qs), tuple(reports), path, contact, enforced, plan, walk)


def _sampled_path(task, plan: WalkingTaskPlan, walk: WalkPath, p_pelvis0, p_box, yaw) -> SampledBoxPath:
    t = plan.time_s
    v, a = np.zeros_like(p_box), np.zeros_like(p_box)
    yaw_rate, yaw_acc = np.zeros(len(t)), np.zeros(len(t))
    for k, tk in enumerate(t):
        if plan.phase[k] == "walk":
            v[k], a[k] = walk.pelvis_position(tk, 1)[0], walk.pelvis_position(tk, 2)[0]
        else:
            (v[k], yaw_rate[k]), (a[k], yaw_acc[k]) = plan.handling_box(tk, 1), plan.handling_box(tk, 2)
    handles = [handle_positions_W(task.load, pk, yk) for pk, yk in zip(p_box, yaw)]
    return SampledBoxPath(t, p_box, v, a, yaw, yaw_rate, yaw_acc, np.array([h[0] for h in handles]),
                          np.array([h[1] for h in handles]), plan.duration_s)
