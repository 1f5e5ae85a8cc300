"""The walk of a step or carry task (task section ``[walk]``): how far the feet travel and
how fast, with its ranges. Kept apart from :mod:`mmh_drake.tasks.schema` because the gait
planner (:mod:`mmh_drake.planning.gait`) owns the ranges and the default speed."""

from __future__ import annotations

from dataclasses import dataclass

from ..planning.gait import DEFAULT_SPEED_M_PER_S, DISTANCE_RANGE_M, SPEED_RANGE_M_PER_S

#: Task kinds that walk: lift, one step forward with the box and place (``step``, the
#: original's third range of lift), and lift, walk a distance and lower (``carry``).
WALKING_KINDS = ("step", "carry")
WALK_DISTANCE_RANGE_M = DISTANCE_RANGE_M
WALK_SPEED_RANGE_M_PER_S = SPEED_RANGE_M_PER_S


@dataclass(frozen=True)
class Walk:
    """A straight walk along W's x between the lift and the set-down: the feet start side by
    side at the origin and end side by side ``distance_m`` (m) ahead; ``speed_m_per_s`` the
    walking speed (step length and cadence follow from it and the stature, Bruderlin &
    Calvert 1989); ``lead_foot`` ``"r"`` or ``"l"`` steps first."""

    distance_m: float
    speed_m_per_s: float = DEFAULT_SPEED_M_PER_S
    lead_foot: str = "r"

