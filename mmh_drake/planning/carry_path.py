"""The plan of a step or carry task: lift to a carrying hold, walk, set down.

Three phases on one clock (s), each starting and ending at rest so that they join without
jumps in position or velocity:

1. **lift** (``t`` in [0, ``t_lift_s``]): the original's key-posture path
   (:func:`mmh_drake.planning.hand_path.plan_box_path`) from the start box to the carrying
   hold, standing where the task starts;
2. **walk** ([``t_lift_s``, ``t_walk_end_s``]): the footstep plan of ``task.walk``
   (:func:`mmh_drake.planning.gait.plan_footsteps`, starting when the box reaches the hold);
   the box moves with the pelvis (the hold is kept relative to it, so the box bobs with the
   pelvis path of :mod:`mmh_drake.planning.walk_path`, which needs the pelvis position the
   lift ends with and is therefore planned by the simulation once the lift is solved);
3. **set-down** ([``t_walk_end_s``, end]): the key-posture path from the hold to the end
   box, planned in the frame of the final stance (``task.walk.distance_m`` ahead).

The carrying hold (model choice): the box centred on the mid-line, its near face one
clearance in front of the abdomen (where the lift path's closest key posture puts it), the
hands at the height of the elbows with the upper arms hanging -- forearms about horizontal,
the box bottom near hip height, so the thighs swing below it (with the hands at knuckle
height the box would sit in front of the thighs, which swing forward by about 10 cm).

``task.duration_s`` is the time of the two handling phases together, shared in proportion
to their straight-line box travel (the same mean load speed in both, as the lift and twist
conditions define their durations); the walk takes the footstep plan's time.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..body.geometry import BodyGeometry, body_geometry
from ..errors import InputError, check_range
from ..tasks.schema import FRAMES_RANGE, Task, Workstation
from .gait import FootstepPlan, plan_footsteps
from .hand_path import BODY_FRONT_FRACTION, BoxPath, plan_box_path

PHASES = ("lift", "walk", "set_down")


def carry_hold_m(task: Task, g: BodyGeometry) -> np.ndarray:
    """Box centre (3,) (m, W) of the carrying hold while standing at the start (see module doc)."""
    depth = task.load.size_m[0]
    x = g.heel_behind_ankle_m + BODY_FRONT_FRACTION * task.subject.stature_m + task.clearance_m + 0.5 * depth
    shoulder_z = g.hip_joint_height_m + g.l5s1_above_hips_m + g.shoulder_above_l5s1_m
    elbow_z = shoulder_z - g.segments["upper_arm"].length_m
    handle_z = 0.5 * (task.load.p_BoxHandleR[2] + task.load.p_BoxHandleL[2])
    return np.array([x, 0.0, elbow_z - handle_z])


@dataclass(frozen=True)
class WalkingTaskPlan:
    """What can be planned of a step or carry task before any posture is known.

    ``time_s`` (N,) the frame times; ``phase`` (N,) the phase of each frame (:data:`PHASES`);
    ``lift`` and ``set_down`` the two handling paths (``set_down`` in the final stance's
    frame and on its own clock: add ``walk_offset_m`` and ``t_walk_end_s``); ``footsteps``
    the walk; ``hold_m`` the box centre at the carrying hold at the start (m, W)."""

    task: Task
    time_s: np.ndarray
    phase: np.ndarray
    t_lift_s: float
    t_walk_end_s: float
    duration_s: float
    lift: BoxPath
    set_down: BoxPath
    footsteps: FootstepPlan
    hold_m: np.ndarray
    #: The handling phases as lifts of their own (kind lift, no walk): ``lift_task`` from the
    #: start box to the hold, standing at the start; ``set_down_task`` from the hold to the
    #: end box, in the final stance's frame (the platform shifted back by ``walk_offset_m``).
    lift_task: Task
    set_down_task: Task

    @property
    def walk_offset_m(self) -> np.ndarray:
        return np.array([self.footsteps.distance_m, 0.0, 0.0])

    def handling_box(self, t_s: float, derivative: int = 0) -> tuple[np.ndarray, float]:
        """Box centre (m, W) and yaw (rad), or their time derivatives, at ``t_s`` in the lift
        or the set-down phase."""
        if t_s <= self.t_lift_s + 1e-12:
            return (self.lift.position_at([t_s], derivative)[0], float(self.lift.yaw_at([t_s], derivative)[0]))
        tau = t_s - self.t_walk_end_s
        p = self.set_down.position_at([tau], derivative)[0] + (self.walk_offset_m if derivative == 0 else 0.0)
        return p, float(self.set_down.yaw_at([tau], derivative)[0])

    def gait_summary(self) -> dict:
        """Gait parameters and timing (SI; the ``gait`` entry of summary.json)."""
        g, fp = self.footsteps.gait, self.footsteps
        return {"speed_m_per_s": g.speed_m_per_s, "step_length_m": g.step_length_m,
                "step_frequency_per_min": g.step_frequency_per_min, "step_period_s": g.step_period_s,
                "double_support_fraction": g.double_support_fraction, "distance_m": fp.distance_m,
                "steps": len(fp.steps_taken), "lead_foot": self.task.walk.lead_foot,
                "lift_s": self.t_lift_s, "walk_s": self.t_walk_end_s - self.t_lift_s,
                "set_down_s": self.duration_s - self.t_walk_end_s, "duration_s": self.duration_s}


def plan_walking_task(task: Task, frames: int | None = None, geometry: BodyGeometry | None = None,
                      half_step_width_m: float | None = None, initiation_s: float = 0.0,
                      termination_s: float = 0.0, start_step_fractions: tuple[float, ...] = (),
                      extra_distance_m: float = 0.0) -> WalkingTaskPlan:
    """Plan the lift, the footsteps and the set-down of a step or carry ``task`` at
    ``frames`` frames (default the task's, 100). ``half_step_width_m`` is the feet's
    lateral offset (default the hip joints', :attr:`BodyGeometry.hip_half_width_m`).
    ``initiation_s`` and ``termination_s`` lengthen the walk's first and last double support
    (s) and ``start_step_fractions`` shorten its first steps
    (:func:`mmh_drake.planning.gait.plan_footsteps`). ``extra_distance_m`` (m, 0 to 1)
    walks that much further than the task's distance, towards the platform (which stays
    where the task has it), with the phases timed as for the task's distance.
    Raises SolverError if a handling path would hit the floor or the platform."""
    if task.walk is None:
        raise InputError("task", f"{task.name} is a {task.kind} task, not a step or carry", "kind step or carry")
    n = task.frames if frames is None else frames
    lo, hi = FRAMES_RANGE
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not lo <= n <= hi:
        raise InputError("frames", f"{n!r} is not a frame count", f"an integer from {lo} to {hi}")
    g = geometry if geometry is not None else body_geometry(task.subject, task.table)
    walk = task.walk
    extra = check_range("extra_distance_m", extra_distance_m, 0.0, 1.0, "m")
    offset = np.array([walk.distance_m + extra, 0.0, 0.0])
    hold = carry_hold_m(task, g)
    start = np.asarray(task.start_box_position_m, float)
    end_task = np.asarray(task.end_box_position_m, float) - [walk.distance_m, 0.0, 0.0]  # times as planned
    travel_lift, travel_set = float(np.linalg.norm(hold - start)), float(np.linalg.norm(end_task - hold))
    end_local = np.asarray(task.end_box_position_m, float) - offset
    t_lift = task.duration_s * travel_lift / (travel_lift + travel_set)
    t_set = task.duration_s - t_lift
    ws = task.workstation
    lift_task = dataclasses.replace(task, kind="lift", walk=None, end_box_position_m=tuple(hold), duration_s=t_lift,
                                    twist_deg=0.0, workstation=Workstation(ws.floor_height_m, None))
    platform = ws.platform
    if platform is not None:
        platform = dataclasses.replace(platform, top_centre_m=tuple(np.asarray(platform.top_centre_m) - offset))
    set_task = dataclasses.replace(task, kind="lift", walk=None, start_box_position_m=tuple(hold),
                                   end_box_position_m=tuple(end_local), duration_s=t_set,
                                   workstation=Workstation(ws.floor_height_m, platform))
    lift = plan_box_path(lift_task, 10, g)
    set_down = plan_box_path(set_task, 10, g)
    w = g.hip_half_width_m if half_step_width_m is None else half_step_width_m
    steps = plan_footsteps(float(offset[0]), task.subject.stature_m, walk.speed_m_per_s, t_lift,
                           half_step_width_m=w, lead_foot=walk.lead_foot, initiation_s=initiation_s,
                           termination_s=termination_s, start_step_fractions=start_step_fractions)
    t_walk_end = steps.end_time_s
    total = t_walk_end + t_set
    t = np.linspace(0.0, total, int(n))
    phase = np.where(t <= t_lift, "lift", np.where(t < t_walk_end, "walk", "set_down"))
    return WalkingTaskPlan(task, t, phase, t_lift, t_walk_end, total, lift, set_down, steps, hold, lift_task,
                           set_task)


def hold_travel_m(task: Task, geometry: BodyGeometry | None = None) -> tuple[float, float]:
    """Straight-line box travel (m) of the lift (start to hold) and of the set-down (hold to
    end, in the final stance), for the durations in task files."""
    g = geometry if geometry is not None else body_geometry(task.subject, task.table)
    hold = carry_hold_m(task, g)
    end_local = np.asarray(task.end_box_position_m, float) - [task.walk.distance_m, 0.0, 0.0]
    return (math.dist(hold, task.start_box_position_m), math.dist(end_local, hold))
