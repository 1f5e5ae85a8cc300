"""The trajectory optimization's motion as a :class:`~mmh_drake.simulation.simulate.SimulationResult`, with per-frame checks.

So :func:`mmh_drake.io.simulation_files.write_outputs` writes the same files as for the
per-frame IK, and every tool downstream works unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..body.joints import SIDES
from ..dynamics.analyze import analyze_motion
from ..ik.report import FrameOutcome, FrameReport
from ..motion.motion import Motion
from ..planning.hand_path import plan_box_path
from ..scene.builder import SceneDescription, build_scene
from ..scene.support import polygon_margin, support_polygon
from ..simulation.simulate import SimulationResult
from .result import TrajoptResult


class TrajoptOutcome(Protocol):
    """What a :class:`TrajoptSimulationResult` needs of the solve it wraps: a lift's or twist's
    :class:`TrajoptResult`, or a step's or carry's
    :class:`~mmh_drake.trajopt.walking.WalkingTrajoptResult`."""

    kinetics: object

    def summary(self) -> dict: ...


@dataclass(frozen=True, eq=False)
class TrajoptSimulationResult(SimulationResult):
    """A :class:`~mmh_drake.simulation.simulate.SimulationResult` of the trajectory
    optimization, so :func:`mmh_drake.io.simulation_files.write_outputs` writes the same
    files; ``summary()`` adds the trajopt numbers (:meth:`TrajoptResult.summary`).
    ``path`` is the original's planned box path (the initial guess's), not the box path of
    the motion (that is ``motion.load``); ``ik_ms`` spreads the solve time over the frames."""

    trajopt: TrajoptOutcome | None = None

    def summary(self) -> dict:
        out = super().summary()
        out.update(self.trajopt.summary())
        return out

    def kinetics(self):
        """The kinetics the trajectory optimization computed of this same motion (the
        positions, load and contacts; only ``frame_ok`` was added), else computed here."""
        return self.trajopt.kinetics if self.trajopt.kinetics is not None else super().kinetics()


def simulation_result(result: TrajoptResult) -> TrajoptSimulationResult:
    """The :class:`TrajoptSimulationResult` of ``result``: per-frame reports of the
    resampled motion (grips at the box's handles, feet where the optimizer put them,
    clearance, static CoM margin for information; a frame fails when a grip or foot is off
    by more than 1 mm, the clearance is short by more than 1 mm, or the needed CoP is
    outside the feet), velocities from the spline itself."""
    task, motion = result.task, result.motion
    description = SceneDescription.of_task(task, motion.body)
    sc = build_scene(description)
    plant, ctx = sc.plant, sc.plant_context
    kin = result.kinetics if result.kinetics is not None else analyze_motion(motion)
    cop = kin.table["cop_support_margin_m"].to_numpy()
    handles = {"r": np.asarray(task.load.p_BoxHandleR), "l": np.asarray(task.load.p_BoxHandleL)}
    shift = np.array([result.stance_offset_m, 0.0, 0.0])
    plant.SetPositions(ctx, sc.q_standing)
    polygon = support_polygon(plant, ctx) + shift[:2]
    feet_standing = np.array([plant.GetFrameByName(f"{p}_{s}").CalcPoseInWorld(ctx).translation()
                              for s in SIDES for p in ("heel", "toe")]) + shift  # where the optimizer put them
    yaw = np.zeros(motion.frames) if motion.load.yaw_rad is None else motion.load.yaw_rad
    reports = []
    for i in range(motion.frames):
        q = motion.q[i]
        plant.SetPositions(ctx, q)
        sc.set_box_pose(motion.load.p_WLoad[i], yaw[i])
        c, s_ = np.cos(yaw[i]), np.sin(yaw[i])
        R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        hand = max(np.linalg.norm(plant.GetFrameByName(f"grip_{s}").CalcPoseInWorld(ctx).translation()
                                  - motion.load.p_WLoad[i] - R @ h) for s, h in handles.items())
        feet = np.array([plant.GetFrameByName(f"{p}_{s}").CalcPoseInWorld(ctx).translation()
                         for s in SIDES for p in ("heel", "toe")])
        foot_error = float(np.max(np.linalg.norm(feet - feet_standing, axis=1)))
        pairs, box_platform = sc.signed_distances(q)
        d_min, pair = pairs[0] if pairs else (np.inf, "")
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        com_margin = polygon_margin(polygon, com)  # static CoM: for information only
        violated = []
        if hand > 1e-3:
            violated.append(("grips", float(hand)))
        if foot_error > 1e-3:
            violated.append(("feet", foot_error))
        if d_min < task.clearance_m - 1e-3:
            violated.append((f"clearance:{pair}", float(task.clearance_m - d_min)))
        if cop[i] < 0:
            violated.append(("cop_support", float(-cop[i])))
        ok = result.success and not violated
        reports.append(FrameReport(i, ok, result.status.describe(), float(hand), float(d_min), pair, com_margin,
                                   float(box_platform), (), tuple(violated), 1e3 * result.total_solve_s / motion.frames, 1,
                                   "per-frame IK fitted by the spline",
                                   FrameOutcome.SOLVED if ok else FrameOutcome.FAILED))
    motion = Motion(motion.time_s, motion.q, motion.body, motion.load, frame_ok=np.array([r.success for r in reports]),
                    source=motion.source, label=motion.label)
    return TrajoptSimulationResult(task, motion, description, result.v_columns,
                                   plan_box_path(task, motion.frames), tuple(reports),
                                   np.array([r.solve_ms for r in reports]), result.build_s,
                                   result.warm_start_s + result.build_s + result.total_solve_s, result.solver.value,
                                   trajopt=result)

