"""Constraint and cost builders: each adds one family to any ``MathematicalProgram``.

Every builder takes the program, the worker's position variables ``q`` (plant order), the
``plant`` and a ``plant_context`` (the context the evaluators compute in; for a motion over
many knots, one context per knot) and returns the bindings it added as a dict
``{name: binding}``; every evaluator is given that name as its description, which is what
failure reports print. Drake's own constraint classes are used throughout, so gradients
are analytic (AutoDiff through the plant). Units SI, W the world frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from pydrake.multibody.inverse_kinematics import (ComPositionConstraint, MinimumDistanceLowerBoundConstraint,
                                                  PositionConstraint, PositionCost)

from ..body.joints import SIDES
from ..scene.support import polygon_halfplanes

#: The three points of a sole and which of their coordinates are fixed (x, y, z): heel x, y,
#: z, toe y, z and lateral sole z are six independent scalar equalities per foot (an
#: orientation constraint with theta = 0 has a vanishing gradient there and stalls SNOPT).
FOOT_POINT_MASKS = (("heel", (1, 1, 1)), ("toe", (0, 1, 1)), ("sole_lateral", (0, 0, 1)))


def named(name: str, binding):
    """Give ``binding``'s evaluator the description ``name`` (what reports print)."""
    binding.evaluator().set_description(name)
    return binding


def add_joint_limits(prog, q, plant) -> dict:
    """The plant's position limits as one bounding box on ``q`` (``joint_limits``)."""
    b = prog.AddBoundingBoxConstraint(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits(), q)
    return {"joint_limits": named("joint_limits", b)}


def add_angle_bounds(prog, variables, bound_rad: float, name: str) -> dict:
    """|variable| <= ``bound_rad`` for each of ``variables`` (e.g. the pelvis tilt)."""
    return {name: named(name, prog.AddBoundingBoxConstraint(-bound_rad, bound_rad, list(variables)))}


def foot_targets(plant, plant_context, sides: Iterable[str] = SIDES) -> dict[str, dict[str, np.ndarray]]:
    """Where the sole points of the feet ``sides`` are in the plant's current posture:
    ``{side: {point: p_W}}`` (m), the targets of :func:`add_foot_constraints`."""
    return {s: {point: plant.GetFrameByName(f"{point}_{s}").CalcPoseInWorld(plant_context).translation().copy()
                for point, _ in FOOT_POINT_MASKS} for s in sides}


def add_foot_constraints(prog, q, plant, plant_context, targets: Mapping[str, Mapping[str, np.ndarray]]) -> dict:
    """Feet in contact flat and fixed at ``targets`` (from :func:`foot_targets`): six scalar
    equalities per foot (:data:`FOOT_POINT_MASKS`), bindings ``foot_<side>.<point>``."""
    W = plant.world_frame()
    out = {}
    for side, points in targets.items():
        for point, mask in FOOT_POINT_MASKS:
            p = np.asarray(points[point], float)
            c = PositionConstraint(plant=plant, frameA=W, p_AQ_lower=np.where(mask, p, -np.inf),
                                   p_AQ_upper=np.where(mask, p, np.inf), frameB=plant.GetFrameByName(f"{point}_{side}"),
                                   p_BQ=np.zeros(3), plant_context=plant_context)
            out[f"foot_{side}.{point}"] = named(f"foot_{side}", prog.AddConstraint(c, q))
    return out


def set_foot_targets(bindings: Mapping[str, object], targets: Mapping[str, Mapping[str, np.ndarray]]) -> None:
    """Move the feet of :func:`add_foot_constraints` (its ``bindings``) to new ``targets``
    ({side: {point: p_W}}, m): per frame of a walk, the stance foot where it stands (flat or
    rolling about its heel or toe) and the swing foot along its planned path."""
    for side, points in targets.items():
        for point, mask in FOOT_POINT_MASKS:
            p = np.asarray(points[point], float)
            bindings[f"foot_{side}.{point}"].evaluator().set_bounds(np.where(mask, p, -np.inf), np.where(mask, p, np.inf))


def add_point_constraints(prog, q, plant, plant_context, frames: Mapping[str, str]) -> dict:
    """Position constraints on the origins of ``frames`` ({binding name: frame name}) in W,
    unbounded until their bounds are set (e.g. the swing foot's ankle, per frame)."""
    W = plant.world_frame()
    out = {}
    for name, frame in frames.items():
        c = PositionConstraint(plant=plant, frameA=W, p_AQ_lower=np.full(3, -np.inf), p_AQ_upper=np.full(3, np.inf),
                               frameB=plant.GetFrameByName(frame), p_BQ=np.zeros(3), plant_context=plant_context)
        out[name] = named(name.split(".")[0], prog.AddConstraint(c, q))
    return out


def set_swing_foot(bindings: Mapping[str, object], side: str, p_ankle_W, y_m: float, floor_z_m: float,
                   clearance_z_m: float | None = None) -> None:
    """A swing foot: its ankle at ``p_ankle_W`` (m, W; binding ``foot_<side>.ankle`` of
    :func:`add_point_constraints`), heel and toe on the line y = ``y_m`` (no yaw), heel and
    toe at least at ``clearance_z_m`` (default the floor) and the sole edge above the floor;
    its pitch and roll are left to the posture cost (the ankle stays near neutral instead of
    following a prescribed foot angle)."""
    lift = floor_z_m if clearance_z_m is None else max(floor_z_m, clearance_z_m)
    inf = np.inf
    p = np.asarray(p_ankle_W, float)
    bindings[f"foot_{side}.ankle"].evaluator().set_bounds(p, p)
    bindings[f"foot_{side}.heel"].evaluator().set_bounds(np.array([-inf, y_m, lift]), np.array([inf, y_m, inf]))
    bindings[f"foot_{side}.toe"].evaluator().set_bounds(np.array([-inf, y_m, lift]), np.array([inf, y_m, inf]))
    bindings[f"foot_{side}.sole_lateral"].evaluator().set_bounds(np.array([-inf, -inf, floor_z_m]),
                                                                 np.full(3, inf))


def release_point(bindings: Mapping[str, object], name: str) -> None:
    """Unbind a constraint of :func:`add_point_constraints`."""
    bindings[name].evaluator().set_bounds(np.full(3, -np.inf), np.full(3, np.inf))


def add_position_bounds(prog, variables, name: str) -> dict:
    """A bounding box on ``variables`` (e.g. the pelvis translation), unbounded until its
    bounds are set (``binding.evaluator().set_bounds``), under ``name``."""
    n = len(variables)
    b = prog.AddBoundingBoxConstraint(np.full(n, -np.inf), np.full(n, np.inf), list(variables))
    return {name: named(name, b)}


def add_grip_constraints(prog, q, plant, plant_context, box_frame, p_BoxHandle: Mapping[str, np.ndarray]) -> dict:
    """Grip frame ``grip_<side>`` at the handle point ``p_BoxHandle[side]`` (m, box frame):
    three equalities per hand, bindings ``grip_<side>``."""
    out = {}
    for s, p_BH in p_BoxHandle.items():
        c = PositionConstraint(plant=plant, frameA=box_frame, p_AQ_lower=p_BH, p_AQ_upper=p_BH,
                               frameB=plant.GetFrameByName(f"grip_{s}"), p_BQ=np.zeros(3), plant_context=plant_context)
        out[f"grip_{s}"] = named(f"grip_{s}", prog.AddConstraint(c, q))
    return out


def add_grip_costs(prog, q, plant, plant_context, box_frame, p_BoxHandle: Mapping[str, np.ndarray],
                   weight_per_m2: float) -> dict:
    """``weight_per_m2 |p_Grip - p_Handle|^2`` per hand: the original's end-point residual
    (x - phi)^T (x - phi), which also steers SQP from infeasible guesses."""
    out = {}
    for s, p_BH in p_BoxHandle.items():
        c = PositionCost(plant=plant, frameA=box_frame, p_AP=p_BH, frameB=plant.GetFrameByName(f"grip_{s}"),
                         p_BQ=np.zeros(3), C=weight_per_m2 * np.eye(3), plant_context=plant_context)
        out[f"grip_cost_{s}"] = named(f"grip_cost_{s}", prog.AddCost(c, q))
    return out


def add_clearance_constraint(prog, q, plant, plant_context, clearance_m: float, influence_offset_m: float) -> dict:
    """Signed distance >= ``clearance_m`` between every geometry pair the scene does not
    filter (box vs legs and trunk, body vs platforms), smoothly penalized within
    ``influence_offset_m`` above the bound (``clearance``)."""
    c = MinimumDistanceLowerBoundConstraint(plant=plant, bound=clearance_m, plant_context=plant_context,
                                            influence_distance_offset=influence_offset_m)
    return {"clearance": named("clearance", prog.AddConstraint(c, q))}


def add_com_constraint(prog, q, com, plant, plant_context) -> dict:
    """``com`` (3 variables, m, W) = centre of mass of everything in the plant (body and
    load) at ``q`` (``com``)."""
    c = ComPositionConstraint(plant=plant, model_instances=None, expressed_frame=plant.world_frame(),
                              plant_context=plant_context)
    return {"com": named("com", prog.AddConstraint(c, np.concatenate([q, com])))}


def add_balance_constraint(prog, com_xy, polygon: np.ndarray, margin_m: float) -> dict:
    """Static balance: the horizontal CoM ``com_xy`` inside the support polygon (CCW corners
    (k, 2), m, W) shrunk by ``margin_m`` (``balance``), as linear inequalities."""
    A, c = polygon_halfplanes(polygon)
    b = prog.AddLinearConstraint(A, np.full(len(c), -np.inf), c - margin_m, com_xy)
    return {"balance": named("balance", b)}
