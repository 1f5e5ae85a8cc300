"""Cross-field checks of a task: boxes above the floor, clear of the platform, apart, in reach."""

from __future__ import annotations

import math

from ..errors import TaskFileError
from ..planning.box_geometry import box_intersects_platform, handle_positions_W
from ..planning.reach import reach_model
from .schema import CONTACT_TOL_M, MIN_TRAVEL_M, Task


def check_layout(task: Task) -> None:
    """Cross-field checks: boxes above the floor, clear of the platform, apart, in reach."""
    ws, load = task.workstation, task.load
    half_h = 0.5 * load.size_m[2]
    ends = (("start_box_position_m", task.start_box_position_m, 0.0),
            ("end_box_position_m", task.end_box_position_m, task.twist_rad))
    for key, p, yaw in ends:
        if p[2] - half_h < ws.floor_height_m - CONTACT_TOL_M:
            raise TaskFileError(key, f"the box bottom is at {p[2] - half_h:.3f} m, below the floor",
                                f"box centre z >= floor + half the box height = {ws.floor_height_m + half_h:.4f} m")
        if ws.platform is not None and box_intersects_platform(load, p, yaw, ws.platform):
            raise TaskFileError(key, "the box is inside the platform",
                                "a position where the box rests on or beside the platform without penetrating it")
    if math.dist(task.start_box_position_m, task.end_box_position_m) < MIN_TRAVEL_M:
        raise TaskFileError("end_box_position_m", "the box ends where it starts",
                            f"at least {MIN_TRAVEL_M:g} m from start_box_position_m")
    reach = reach_model(task.subject, task.table)
    # A step or carry task sets the box down from where the walk ends, distance_m ahead.
    walked = 0.0 if task.walk is None else task.walk.distance_m
    for key, p, yaw in ends:
        stance_x = walked if key == "end_box_position_m" else 0.0
        for side, p_WH in zip(("right", "left"), handle_positions_W(load, p, yaw)):
            d = reach.distance_m(p_WH - [stance_x, 0.0, 0.0])
            if d > reach.radius_m:
                raise TaskFileError(key, f"the {side} handle is out of reach of {task.subject.name}: "
                                         f"{d:.2f} m from the hips' squat-to-stand line",
                                    f"grips within {reach.radius_m:.2f} m of it (trunk + arm length)")


