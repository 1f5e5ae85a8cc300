"""Kinematics of a planned walk: where each foot is at every instant, and the pelvis path.

Input: a :class:`~mmh_drake.planning.gait.FootstepPlan` (footprints with heel-strike and
toe-off times), the sole points of the standing feet and the pelvis position where the walk
starts. Output: a :class:`WalkPath` that gives, at any time, each foot's pose (so the IK can
hold the feet exactly there), which feet are on the floor, and the pelvis position (which
the IK holds too). Pure numpy/scipy; W as in :mod:`mmh_drake.planning.gait` (x forward, y
left, z up, m, s, rad).

Feet: the three rockers of stance (Perry, J. (1992). *Gait Analysis: Normal and
Pathological Function*, SLACK; Perry & Burnfield 2010, ch. 4)
---------------------------------------------------------------------------------------
A foot pose is its standing pose pitched by ``pitch_rad`` about the ankle's medio-lateral
axis (positive: heel up) and translated by ``delta_m``. Per footprint:

* **heel rocker** (loading response, heel strike to the other foot's toe off): a foot that
  lands ahead of the other strikes with the toes up by :data:`HEEL_STRIKE_PITCH_RAD` and
  rolls down about its fixed heel point until flat;
* **ankle rocker** (mid-stance): flat and fixed on its footprint;
* **forefoot rocker** (terminal stance and pre-swing, to toe off): a foot with the other
  one ahead lifts its heel about its fixed toe point up to :data:`TOE_OFF_PITCH_RAD` at
  toe off, from when the hip passes over its ankle (so that the ankle never has to
  dorsiflex much on a flat foot; in steady walking that is near mid-stance, about 30 % of
  the gait cycle, where Perry places heel rise at 31 %).

A foot that lands beside the other (the closing step, a short last step: less than
:data:`AHEAD_M` ahead) or leaves from beside it (the first step from standing) lands or
leaves flat. The point the foot rolls about never moves while
the foot is in contact (no sliding), and no sole point goes below the floor.

Why the feet roll instead of standing flat through stance (the issue asks for "stance foot
flat"): at toe off the trailing ankle is about 0.5 m behind the hips (default subject, the
formula's 0.74 m steps); a flat foot there is within the leg's reach only with the pelvis
about 17 cm below standing height and the shank leaning about 40 deg over the foot, twice the
ankle's 20 deg dorsiflexion range (AAOS 1965, :mod:`mmh_drake.body.joints`). With the
rockers the stance foot is flat from the end of loading response until the hip passes over
its ankle, and the point it rolls about is fixed throughout.

Swing: from the pose at toe off to the pose at heel strike, translation and pitch along the
minimum-jerk profile s(tau), plus a lift of :data:`SWING_LIFT_M` x 16 tau^2 (1 - tau)^2, and
lifted further (smoothly, :func:`plan_walk`) wherever the leg could not reach the planned
ankle from the pelvis path -- early swing, while the foot is still behind. The IK holds only
the swing foot's ankle on this path and its heel and toe on the line of progression above the
floor (:func:`mmh_drake.ik.constraints.set_swing_foot`); the foot's pitch is left to the
posture cost, since a prescribed swing-foot angle drove the ankle into its dorsiflexion limit.
The toe clearance is measured on the solved motion.

Pelvis: cubic splines (the original's choice, dissertation section 3.1.2.5)
---------------------------------------------------------------------------
Clamped cubic splines (at rest at both ends) per coordinate through knots at the start, the
middle of each single support, the middle of each double support and the end:

* x: ahead of the midpoint of the two footprints at mid double support by
  :data:`PELVIS_LEAD_FRACTION` of their distance
  (so the pelvis advances one step length per step period: nearly constant speed in steady
  walking; the lead puts the hips over the leading foot's heel early enough for the leading
  leg to reach it at heel strike without a deep drop of the pelvis);
* y: shifted :data:`PELVIS_SWAY_M` toward the stance foot at mid single support, centred
  at mid double support;
* z: highest at mid single support and :data:`PELVIS_EXCURSION_M` lower at mid double
  support (the original: highest near mid-stance, lowest in double support), no higher than
  where the walk starts; then every knot is lowered where needed until the legs reach the
  planned feet with the knees flexed at least :data:`MIN_KNEE_FLEXION_RAD` at every instant
  (hip joint centres level with the pelvis origin, :attr:`BodyGeometry.hip_half_width_m`
  to each side), keeping each step's rise and fall between :data:`PELVIS_EXCURSION_MIN_M`
  and :data:`PELVIS_EXCURSION_MAX_M`.

Balance with the per-frame IK: the pelvis path carries it. A static CoM-over-the-stance-foot
constraint is wrong for walking (the CoM passes over the stance foot only at mid-stance and
is ahead of it, falling toward the next footprint, for the second half of single support);
the IK therefore holds the pelvis on this path while walking and applies the static balance
constraint only while both feet stand still (lift and set-down). Whether the floor can
produce the motion is then checked by the inverse dynamics (the centre of pressure it needs
against the support polygon of the feet in contact, ``min_cop_support_margin_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import SolverError
from .gait import FEET, Footstep, FootstepPlan

#: Toes up at heel strike (rad). Model choice below the 20-25 deg foot-floor angle at
#: initial contact in normal gait (Perry 1992: ankle at neutral, shank inclined forward):
#: with 20 deg the landing ankle of the closing steps reaches its dorsiflexion limit.
HEEL_STRIKE_PITCH_RAD = math.radians(15.0)
#: Heel up at toe off (rad). Model choice: Perry's pre-swing ends with ~20 deg ankle
#: plantar flexion on a forward-inclined shank; 35 deg keeps the trailing ankle within its
#: range at the formula's step length.
TOE_OFF_PITCH_RAD = math.radians(35.0)
#: Peak extra lift of the swing foot (m): keeps the toe off the floor in swing (normal
#: minimum toe clearance is about 1-2 cm, Winter 1992); model choice.
SWING_LIFT_M = 0.04
#: Peak-to-peak vertical excursion of the pelvis per step (m): about 4-5 cm in normal
#: walking (Saunders, Inman & Eberhart 1953; Perry 1992); model choice within that band.
PELVIS_EXCURSION_M = 0.045
#: Where the legs' reach forces the pelvis lower, a step's rise and fall may widen to
#: these bounds (m) before the neighbouring knots come down too.
PELVIS_EXCURSION_MIN_M, PELVIS_EXCURSION_MAX_M = 0.03, 0.055
#: The feet on the floor stay this much (m) inside the leg's reach; the swing foot uses it.
REACH_MARGIN_M = 0.005
#: Lateral shift of the pelvis toward the stance foot (m): half the ~4 cm side-to-side
#: excursion of normal walking (Perry 1992); model choice.
PELVIS_SWAY_M = 0.02
#: How far the pelvis is ahead of the footprints' midpoint at mid double support, as a
#: fraction of their distance (8 cm at a 0.74 m step). Model choice: with the pelvis at the
#: midpoint the leading leg reaches its heel at heel strike only with the pelvis about 10 cm
#: below standing height.
PELVIS_LEAD_FRACTION = 0.11
#: The legs are never fully straight: at least this knee flexion (rad) at every instant.
MIN_KNEE_FLEXION_RAD = math.radians(10.0)
#: Dense samples per second of the reach check of the pelvis path.
CHECK_RATE_HZ = 400.0
#: Sole points of a foot (the IK's constraint points and the support polygon's).
SOLE_POINTS = ("heel", "toe", "sole_lateral", "sole_medial")
#: A foot counts as ahead of (or behind) the other when their footprints are this far
#: apart along x (m): closer ones (the closing step, a short last step) land and leave flat.
AHEAD_M = 0.1


def pitch_matrix(pitch_rad: float) -> np.ndarray:
    """Rotation about W's y axis by ``pitch_rad`` (positive lifts a point behind the axis)."""
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class FootPose:
    """A foot's pose relative to standing: pitched by ``pitch_rad`` about the standing
    ankle's medio-lateral axis, then translated by ``delta_m`` (3,) (m, W)."""

    delta_m: np.ndarray
    pitch_rad: float

    def apply(self, p_ankle_standing, p_standing) -> np.ndarray:
        """Where a point of the foot at ``p_standing`` (m, W, in the standing pose) is."""
        a = np.asarray(p_ankle_standing, float)
        return a + self.delta_m + pitch_matrix(self.pitch_rad) @ (np.asarray(p_standing, float) - a)


def _pose_about(pivot_target, pivot_standing, ankle_standing, pitch: float) -> FootPose:
    """The pose pitched by ``pitch`` whose point ``pivot_standing`` is at ``pivot_target``."""
    a = np.asarray(ankle_standing, float)
    delta = np.asarray(pivot_target, float) - a - pitch_matrix(pitch) @ (np.asarray(pivot_standing, float) - a)
    return FootPose(delta, pitch)


def min_jerk(tau) -> np.ndarray:
    tau = np.clip(np.asarray(tau, float), 0.0, 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)


@dataclass(frozen=True)
class FootPhase:
    """One phase of one foot from ``t0_s`` to ``t1_s``: ``kind`` is ``flat``, ``heel_rocker``,
    ``forefoot_rocker`` or ``swing``; the pose moves from ``start`` to ``end`` along the
    minimum-jerk profile (swing: plus the lift)."""

    foot: str
    kind: str
    t0_s: float
    t1_s: float
    start: FootPose
    end: FootPose
    pivot: str | None  # the sole point held fixed ('heel', 'toe'), None when flat or swinging

    @property
    def in_contact(self) -> bool:
        return self.kind != "swing"

    def pose(self, t: float, standing: dict[str, np.ndarray]) -> FootPose:
        tau = 0.0 if self.t1_s <= self.t0_s else (t - self.t0_s) / (self.t1_s - self.t0_s)
        s = float(min_jerk(tau))
        pitch = (1 - s) * self.start.pitch_rad + s * self.end.pitch_rad
        if self.pivot is not None:  # roll about the fixed point: the pose follows from the pitch
            target = self.start.apply(standing["ankle"], standing[self.pivot])
            return _pose_about(target, standing[self.pivot], standing["ankle"], pitch)
        delta = (1 - s) * self.start.delta_m + s * self.end.delta_m
        if self.kind == "swing":
            tau = min(max(tau, 0.0), 1.0)
            delta = delta + [0.0, 0.0, SWING_LIFT_M * 16.0 * tau * tau * (1 - tau) ** 2]
        return FootPose(delta, pitch)


def _first_time_above(spline, value: float, t0: float, t1: float) -> float:
    """The first time in [t0, t1] at which ``spline`` reaches ``value`` (t1 if never)."""
    ts = np.linspace(t0, t1, 200)
    above = np.flatnonzero(spline(ts) >= value)
    return float(ts[above[0]]) if above.size else t1


def _foot_phases(plan: FootstepPlan, foot: str, standing: dict[str, np.ndarray], pelvis_x) -> list[FootPhase]:
    """The phases of ``foot`` over the whole plan, in time order (``pelvis_x``: the pelvis
    path's x spline, which says when the hip passes over the ankle)."""
    mine = [f for f in plan.footsteps if f.foot == foot]
    other = [f for f in plan.footsteps if f.foot != foot]
    y0 = standing["heel"][1]

    def other_at(t: float) -> Footstep:
        on = [f for f in other if f.time_on_s <= t + 1e-12]
        return on[-1]

    def flat(f: Footstep) -> FootPose:
        return FootPose(np.array([f.x_m, f.y_m - y0, 0.0]), 0.0)

    def at_point(f: Footstep, point: str, pitch: float) -> FootPose:
        target = flat(f).apply(standing["ankle"], standing[point])
        return _pose_about(target, standing[point], standing["ankle"], pitch)

    phases: list[FootPhase] = []
    for i, f in enumerate(mine):
        t_on, t_off = f.time_on_s, f.time_off_s
        t_flat, t_rise = t_on, t_off
        if f.step > 0 and f.x_m > other_at(t_on).x_m + AHEAD_M:  # lands ahead: heel rocker
            t_flat = min(p.time_off_s for p in other if p.time_off_s > t_on)
            phases.append(FootPhase(foot, "heel_rocker", t_on, t_flat, at_point(f, "heel", -HEEL_STRIKE_PITCH_RAD),
                                    flat(f), "heel"))
        leaves = i + 1 < len(mine)
        if leaves and other_at(t_off).x_m > f.x_m + AHEAD_M:  # the other foot ahead: forefoot rocker
            ankle_x = flat(f).apply(standing["ankle"], standing["ankle"])[0]
            t_rise = max(_first_time_above(pelvis_x, ankle_x, t_flat, t_off), t_flat)
        phases.append(FootPhase(foot, "flat", t_flat, t_rise, flat(f), flat(f), None))
        if t_rise < t_off:
            phases.append(FootPhase(foot, "forefoot_rocker", t_rise, t_off, flat(f),
                                    at_point(f, "toe", TOE_OFF_PITCH_RAD), "toe"))
        if leaves:
            nxt = mine[i + 1]
            start = phases[-1].end
            lands_ahead = nxt.x_m > other_at(nxt.time_on_s).x_m + AHEAD_M
            end = at_point(nxt, "heel", -HEEL_STRIKE_PITCH_RAD) if lands_ahead else flat(nxt)
            phases.append(FootPhase(foot, "swing", t_off, nxt.time_on_s, start, end, None))
    return phases


@dataclass(frozen=True)
class WalkPath:
    """The feet and the pelvis of one walk. ``standing`` holds, per foot, the standing W
    positions (m) of its sole points and ankle; ``pelvis`` the three splines x, y, z (m)
    of the pelvis origin over [plan.start_time_s, plan.end_time_s]."""

    plan: FootstepPlan
    standing: dict[str, dict[str, np.ndarray]]
    phases: dict[str, tuple[FootPhase, ...]]
    pelvis: tuple[CubicSpline, CubicSpline, CubicSpline]
    leg_reach_m: float
    hip_half_width_m: float
    raise_time_s: np.ndarray  # the grid of ``raise_m``
    raise_m: dict[str, np.ndarray]  # per foot: extra lift of the swing foot (m) on that grid

    def phase(self, foot: str, t: float) -> FootPhase:
        t = float(np.clip(t, self.plan.start_time_s, self.plan.end_time_s))
        for p in self.phases[foot]:
            if p.t0_s <= t <= p.t1_s:
                return p
        return self.phases[foot][-1]

    def foot_pose(self, foot: str, t: float) -> FootPose:
        t = float(np.clip(t, self.plan.start_time_s, self.plan.end_time_s))
        pose = self.phase(foot, t).pose(t, self.standing[foot])
        dz = float(np.interp(t, self.raise_time_s, self.raise_m[foot]))
        return FootPose(pose.delta_m + [0.0, 0.0, dz], pose.pitch_rad) if dz else pose

    def foot_points(self, foot: str, t: float, points=SOLE_POINTS + ("ankle",)) -> dict[str, np.ndarray]:
        """W positions (m) of the foot's sole points (and ankle) at time ``t`` (s)."""
        pose, st = self.foot_pose(foot, t), self.standing[foot]
        return {n: pose.apply(st["ankle"], st[n]) for n in points}

    def in_contact(self, t) -> np.ndarray:
        """(N, 2) bool, right and left: the foot is on the floor (heel strike to toe off)."""
        t = np.atleast_1d(np.asarray(t, float))
        return np.array([[self.phase(f, tk).in_contact for f in FEET] for tk in t]).reshape(-1, 2)

    def pelvis_position(self, t, derivative: int = 0) -> np.ndarray:
        """(N, 3) pelvis origin (m, W) or its ``derivative``-th time derivative."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), self.plan.start_time_s, self.plan.end_time_s)
        return np.stack([s(t, derivative) for s in self.pelvis], axis=-1)

    def excursions_m(self, t=None, z=None) -> np.ndarray:
        """Vertical rise and fall of the pelvis per step (m): at each double support between
        two single supports, the lower of the pelvis heights at the two neighbouring
        mid-stances (mid single support, where the original has the pelvis highest) minus the
        lowest pelvis height in the double support. ``t``, ``z`` (s, m) default to the
        planned path on a dense grid; pass a solved motion's to measure that."""
        if t is None:
            t = np.linspace(self.plan.start_time_s, self.plan.end_time_s, 2001)
            z = self.pelvis_position(t)[:, 2]
        t, z = np.asarray(t, float), np.asarray(z, float)
        swings = self.plan.swing_intervals_s()
        mid = np.interp(swings.mean(axis=1), t, z)
        out = []
        for k in range(len(swings) - 1):
            ds = (t >= swings[k, 1]) & (t <= swings[k + 1, 0])
            if ds.any():
                out.append(min(mid[k], mid[k + 1]) - z[ds].min())
        return np.array(out)


def leg_reach_m(thigh_m: float, shank_m: float, min_knee_flexion_rad: float = MIN_KNEE_FLEXION_RAD) -> float:
    """Hip-to-ankle distance (m) with the knee flexed by ``min_knee_flexion_rad``."""
    return math.sqrt(thigh_m ** 2 + shank_m ** 2 + 2.0 * thigh_m * shank_m * math.cos(min_knee_flexion_rad))


def _knots(plan: FootstepPlan):
    """Knot times of the pelvis splines and what they are: start, mid single support
    (with the stance foot), mid double support (with the two footprints), end."""
    swings = plan.swing_intervals_s()
    knots = [(plan.start_time_s, "start", None)]
    for k, ((a0, a1), step) in enumerate(zip(swings, plan.steps_taken)):
        stance = FEET[1 - FEET.index(step.foot)]
        knots.append((0.5 * (a0 + a1), "single", stance))
        if k + 1 < len(swings):
            knots.append((0.5 * (a1 + swings[k + 1][0]), "double", None))
    knots.append((plan.end_time_s, "end", None))
    return knots


def plan_walk(plan: FootstepPlan, standing: dict[str, dict[str, np.ndarray]], p_WPelvis0, *, thigh_m: float,
              shank_m: float, hip_half_width_m: float) -> WalkPath:
    """The :class:`WalkPath` of ``plan`` for feet whose standing sole points and ankles are
    ``standing`` ({'r'|'l': {point: p_W}}, heels at x = 0), with the pelvis at rest at
    ``p_WPelvis0`` (m, W) when the walk starts; it ends at rest ``plan.distance_m`` ahead at
    the same height. Raises SolverError if no pelvis height lets the legs reach the feet."""
    p0 = np.asarray(p_WPelvis0, float)
    reach = leg_reach_m(thigh_m, shank_m)
    knots = _knots(plan)
    t_k = np.array([k[0] for k in knots])
    mid_x = {}
    x_k, y_k = [], []
    for t, kind, stance in knots:
        if kind == "start":
            x_k.append(p0[0]); y_k.append(p0[1])
        elif kind == "end":
            x_k.append(p0[0] + plan.distance_m); y_k.append(p0[1])
        elif kind == "double":
            feet = [f for f in plan.footsteps if f.time_on_s <= t <= f.time_off_s]
            xs = [f.x_m for f in feet]
            mid_x[t] = float(np.mean(xs)) + PELVIS_LEAD_FRACTION * (max(xs) - min(xs))
            x_k.append(p0[0] + mid_x[t]); y_k.append(p0[1])
        else:
            x_k.append(np.nan)  # filled below from the neighbouring knots
            y_k.append(p0[1] + (PELVIS_SWAY_M if stance == "l" else -PELVIS_SWAY_M))
    x_k = np.array(x_k)
    known = ~np.isnan(x_k)
    x_k[~known] = np.interp(t_k[~known], t_k[known], x_k[known])
    sx = CubicSpline(t_k, x_k, bc_type="clamped")
    sy = CubicSpline(t_k, np.array(y_k), bc_type="clamped")
    phases = {f: tuple(_foot_phases(plan, f, standing[f], sx)) for f in FEET}
    t = np.linspace(plan.start_time_s, plan.end_time_s, max(50, int(CHECK_RATE_HZ * (plan.end_time_s - plan.start_time_s))))
    ankles = {f: np.array([_pose_at(phases[f], tk, standing[f]).apply(standing[f]["ankle"], standing[f]["ankle"])
                           for tk in t]) for f in FEET}
    contact = {f: np.array([_phase_at(phases[f], tk).in_contact for tk in t]) for f in FEET}
    hips_xy = {f: np.stack([sx(t), sy(t) + (hip_half_width_m if f == "l" else -hip_half_width_m)], axis=-1)
               for f in FEET}
    # Height bound of the pelvis from the feet on the floor (the swing foot is lifted to suit
    # the pelvis below, not the other way round), with a margin that the swing foot keeps.
    z_max = np.full(len(t), np.inf)
    d2 = {f: np.sum((hips_xy[f] - ankles[f][:, :2]) ** 2, axis=1) for f in FEET}
    for f in FEET:
        reach_c = reach - REACH_MARGIN_M
        if np.any(d2[f][contact[f]] >= reach_c ** 2):
            k = int(np.argmax(np.where(contact[f], d2[f], 0.0)))
            raise SolverError(f"walk planning: at t = {t[k]:.2f} s the {f} foot is {math.sqrt(d2[f][k]):.2f} m from "
                              f"the hip, beyond the leg's reach {reach_c:.2f} m; walk more slowly")
        bound = ankles[f][:, 2] + np.sqrt(np.maximum(reach_c ** 2 - d2[f], 0.0))
        z_max = np.where(contact[f], np.minimum(z_max, bound), z_max)
    # Standing on both feet side by side before the first toe off and after the last heel
    # strike, the pelvis may be where the lift left it (knees as the IK put them).
    swings = plan.swing_intervals_s()
    standing_still = (t <= swings[0, 0]) | (t >= swings[-1, 1])
    z_max[standing_still] = np.maximum(z_max[standing_still], p0[2] + 1e-3)
    z_k = _pelvis_heights(knots, t, z_max, p0[2])
    sz = _lower_until_reachable(knots, t_k, z_k, t, z_max)
    # The swing foot goes up where the planned path would leave it out of the leg's reach
    # (early swing, when it is still behind): smoothly, zero wherever it is within reach by
    # the margin, so at toe off and heel strike.
    z = sz(t)
    raise_m = {}
    for f in FEET:
        need = z - np.sqrt(np.maximum(reach ** 2 - d2[f], 0.0)) - ankles[f][:, 2]
        raise_m[f] = np.where(contact[f], 0.0, _smooth_positive(need, REACH_MARGIN_M))
    return WalkPath(plan, standing, phases, (sx, sy, sz), reach, hip_half_width_m, t, raise_m)


def _smooth_positive(x, width: float) -> np.ndarray:
    """A C1 ramp of half-width w = ``width`` / 2: 0 for x <= -w, (x + w)^2 / (4 w) for |x| < w, x above."""
    x = np.asarray(x, float)
    w = 0.5 * width
    return np.where(x <= -w, 0.0, np.where(x >= w, x, (x + w) ** 2 / (4 * w)))


def _lower_until_reachable(knots, t_k, z_k, t, z_max) -> CubicSpline:
    """Lower knots until the spline stays under ``z_max`` with every step's rise and fall
    within [:data:`PELVIS_EXCURSION_MIN_M`, :data:`PELVIS_EXCURSION_MAX_M`]."""
    kinds = [k[1] for k in knots]
    for _ in range(500):
        changed = False
        for i, kind in enumerate(kinds):  # rise and fall per step within the band
            if kind == "double":
                lim = min(z_k[i - 1], z_k[i + 1]) - PELVIS_EXCURSION_MIN_M
                if z_k[i] > lim + 1e-9:
                    z_k[i], changed = lim, True
            elif kind == "single":
                lows = [z_k[j] for j in (i - 1, i + 1) if kinds[j] == "double"]
                if lows and z_k[i] > min(lows) + PELVIS_EXCURSION_MAX_M + 1e-9:
                    z_k[i], changed = min(lows) + PELVIS_EXCURSION_MAX_M, True
        sz = CubicSpline(t_k, z_k, bc_type="clamped")
        excess = sz(t) - z_max
        worst = int(np.argmax(excess))
        if excess[worst] > 0.0:
            # The end knots stay where the lift leaves the pelvis: lower their neighbours instead.
            j = min(max(int(np.argmin(np.abs(t_k - t[worst]))), 1), len(t_k) - 2)
            z_k[j] -= excess[worst] + 1e-3
            changed = True
        if not changed:
            return sz
    raise SolverError("walk planning: no pelvis height path lets the legs reach the planned feet")


def _phase_at(phases, t) -> FootPhase:
    for p in phases:
        if p.t0_s <= t <= p.t1_s:
            return p
    return phases[-1]


def _pose_at(phases, t, standing) -> FootPose:
    return _phase_at(phases, t).pose(t, standing)


def _pelvis_heights(knots, t, z_max, z0) -> np.ndarray:
    """First heights of the z knots: the highest the legs allow in each phase, capped by
    the start height, double supports one excursion below the neighbouring single supports."""
    times = [k[0] for k in knots]
    bounds = []  # the lowest z_max over the phase around each knot
    for i, (tk, kind, _) in enumerate(knots):
        lo = times[i - 1] if i > 0 else tk
        hi = times[i + 1] if i + 1 < len(times) else tk
        m = (t >= 0.5 * (lo + tk)) & (t <= 0.5 * (tk + hi))
        bounds.append(float(z_max[m].min()) if m.any() else z0)
    z = np.array([min(z0, b) for b in bounds])
    for i, (tk, kind, _) in enumerate(knots):
        if kind == "double":
            z[i] = min(z[i], min(z[i - 1], z[i + 1]) - PELVIS_EXCURSION_M)
    for i, (tk, kind, _) in enumerate(knots):
        if kind == "single":
            lows = [z[j] for j in (i - 1, i + 1) if knots[j][1] == "double"]
            if lows:
                z[i] = min(z[i], min(lows) + PELVIS_EXCURSION_M)
    z[0] = z[-1] = z0
    return z
