"""Simulate a task by the original method: box path -> per-frame IK -> motion.

:func:`simulate_task` plans the box path (:func:`mmh_drake.planning.hand_path.plan_box_path`),
solves the whole-body IK of every frame (:class:`mmh_drake.ik.frame_ik.FrameIK`, warm started
by linear extrapolation of the two previous frames) and returns the :class:`Motion` with its
frame reports and velocities.

Velocities: the same smoothing differentiator as the kinetics
(:func:`mmh_drake.dynamics.smoothing.smooth_derivatives`, the frequency response of a
zero-lag second-order Butterworth filter at 6 Hz, independent of the frame rate).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..body.joints import CSV_POSITION_COLUMNS
from ..body.model import BodyModel
from ..dynamics.analyze import analyze_motion
from ..dynamics.result import KineticsResult
from ..dynamics.smoothing import smooth_derivatives
from ..errors import InputError
from ..ik.frame_ik import FrameIK
from ..ik.postures import nominal_blend
from ..ik.report import FrameReport, IKFrameError
from ..motion.columns import unwrap_pelvis_angles
from ..motion.motion import LoadPath, Motion, MotionSource
from ..planning.hand_path import BoxPath, plan_box_path
from ..scene.builder import SceneDescription, build_scene
from ..tasks.schema import Task
from .walking import WalkingSolution, solve_walking_task


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulated task. Arrays have the frame count N first; SI units, W frame.

    ``motion`` the predicted :class:`~mmh_drake.motion.motion.Motion` (body, load along the
    box path, both feet in contact, ``frame_ok`` from the reports); ``scene`` its scene
    description; ``v_columns`` (N, 29) velocities in ``CSV_POSITION_COLUMNS`` order (rad/s,
    m/s); ``path`` the box path; ``reports`` one :class:`~mmh_drake.ik.report.FrameReport`
    per frame; ``ik_ms`` (N,) solver time per frame; ``build_s`` path planning + program
    build (s); ``wall_time_s`` the whole call."""

    task: Task
    motion: Motion
    scene: SceneDescription
    v_columns: np.ndarray
    path: BoxPath
    reports: tuple[FrameReport, ...]
    ik_ms: np.ndarray
    build_s: float
    wall_time_s: float
    solver: str
    #: Step and carry tasks: the walk (footsteps, feet and pelvis path, contact schedule).
    walking: WalkingSolution | None = None

    @property
    def time_s(self) -> np.ndarray:
        return self.motion.time_s

    def kinetics(self) -> KineticsResult:
        """The motion's kinetics (:func:`~mmh_drake.dynamics.analyze.analyze_motion`: its own
        body, load and foot contacts, the split rule of its source)."""
        return analyze_motion(self.motion)

    @property
    def q(self) -> np.ndarray:
        """(N, nq) worker positions in plant order."""
        return self.motion.q

    @property
    def q_columns(self) -> np.ndarray:
        """(N, 29) positions in ``CSV_POSITION_COLUMNS`` order (rad, m)."""
        return self.motion.columns

    @property
    def names(self) -> list[str]:
        return list(self.motion.body.position_names)

    @property
    def frames(self) -> int:
        return len(self.time_s)

    @property
    def succeeded_frames(self) -> int:
        return sum(r.success for r in self.reports)

    @property
    def failed_frames(self) -> list[int]:
        return [r.index for r in self.reports if not r.success]

    def summary(self) -> dict:
        """The numbers of ``summary.json`` (lengths m, times ms or s)."""
        ok = [r for r in self.reports if r.success] or list(self.reports)
        # While walking the CoM margin is measured, not constrained: the gait entry reports it.
        balanced = [r for k, r in enumerate(self.reports)
                    if self.walking is None or self.walking.balance_enforced[k]] or list(self.reports)
        out = {
            "task": self.task.name, "subject": self.task.subject.name, "frames": self.frames,
            "succeeded_frames": self.succeeded_frames, "solver": self.solver,
            "max_hand_error_m": float(max(r.hand_error_m for r in self.reports)),
            "min_clearance_m": float(min(r.min_clearance_m for r in self.reports)),
            "min_com_margin_m": float(min(r.com_margin_m for r in balanced)),
            "ik_ms_median": float(np.median(self.ik_ms)), "ik_ms_p95": float(np.percentile(self.ik_ms, 95)),
            "ik_ms_max": float(np.max(self.ik_ms)), "wall_time_s": float(self.wall_time_s),
            "build_s": float(self.build_s), "clearance_m": self.task.clearance_m,
            "balance_margin_m": self.task.balance_margin_m,
            "closest_pair": min(ok, key=lambda r: r.min_clearance_m).closest_pair,
            "failed_frames": self.failed_frames,
        }
        if self.walking is not None:
            out["gait"] = self.walking.summary()
        return out


def simulate_task(task: Task, frames: int | None = None, keep_going: bool = False, initial_posture=None,
                  progress: bool = False, disable: tuple[str, ...] = (),
                  body: BodyModel | None = None) -> SimulationResult:
    """Simulate ``task`` at ``frames`` frames (default the task's: 50 for a lift, 100 for a
    twist, a step or a carry; step and carry: :mod:`mmh_drake.simulation.walking`).

    ``initial_posture``: the pickup posture, e.g. from measured data, as a mapping
    {CSV column name: value} or an array in ``CSV_POSITION_COLUMNS`` order (rad, m); it
    replaces the semi-squat key posture as first guess and as the nominal posture at the
    start. A frame that fails after the retries raises :class:`~mmh_drake.ik.report.IKFrameError`
    (frame, violated constraint, amount) unless ``keep_going`` (or the task's
    ``solver.keep_going``) is set; then it is kept with ``success=False`` and marked in
    ``motion.frame_ok``. ``disable`` removes named IK constraints (e.g. ``("clearance",
    "balance")``) to show what they do; the frame reports still measure them. ``body``
    reuses an already generated model of the task's subject.
    """
    t_start = time.perf_counter()
    path = None if task.walks else plan_box_path(task, frames)
    description = SceneDescription.of_task(task, body)
    scene = build_scene(description)
    ik = FrameIK(task, scene)
    ik.disable(*disable)
    if initial_posture is not None:
        ik.use_pickup_posture(posture_q(initial_posture, scene))
    build_s = time.perf_counter() - t_start
    keep_going = keep_going or task.solver.keep_going
    if task.walks:
        walking = solve_walking_task(task, ik, frames, keep_going, progress)
        load = LoadPath(task.load.mass_kg, walking.path.p_WBox, walking.path.yaw_rad, task.load.size_m)
        motion = Motion(walking.path.time_s, walking.q, description.body, load, foot_contact=walking.foot_contact,
                        frame_ok=np.array([r.success for r in walking.reports]), source=MotionSource.FRAME_IK,
                        label=task.name)
        _, v_columns, _ = smooth_derivatives(motion.time_s, unwrap_pelvis_angles(motion.columns))
        return SimulationResult(task, motion, description, v_columns, walking.path, walking.reports,
                                np.array([r.solve_ms for r in walking.reports]), build_s,
                                time.perf_counter() - t_start, task.solver.name, walking)
    T = path.time_s[-1]
    qs, reports = [], []
    # The bar appears only when a run takes longer than a second.
    for k in tqdm(range(path.frames), desc=task.name, unit="frame", file=sys.stderr, disable=not progress,
                  leave=False, delay=1.0):
        guess = None if k == 0 else qs[-1] if k == 1 else 2.0 * qs[-1] - qs[-2]
        q, report = ik.solve(k, path.p_WBox[k], path.yaw_rad[k], guess,
                             blend=float(nominal_blend(path.time_s[k] / T)))
        if not report.success and not keep_going:
            raise IKFrameError(report)
        qs.append(q)
        reports.append(report)
    load = LoadPath(task.load.mass_kg, path.p_WBox, path.yaw_rad, task.load.size_m)
    motion = Motion(path.time_s, np.array(qs), description.body, load,
                    frame_ok=np.array([r.success for r in reports]), source=MotionSource.FRAME_IK, label=task.name)
    _, v_columns, _ = smooth_derivatives(path.time_s, unwrap_pelvis_angles(motion.columns))
    return SimulationResult(task, motion, description, v_columns, path, tuple(reports),
                            np.array([r.solve_ms for r in reports]), build_s, time.perf_counter() - t_start,
                            task.solver.name)


def posture_q(posture, scene) -> np.ndarray:
    """Plant-order q of a user posture given by CSV column names (others standing) or as
    all values in CSV column order."""
    if isinstance(posture, Mapping):
        unknown = sorted(set(posture) - set(CSV_POSITION_COLUMNS))
        if unknown:
            raise InputError("initial_posture", f"unknown column(s) {unknown}", ", ".join(CSV_POSITION_COLUMNS))
        base = dict(zip(CSV_POSITION_COLUMNS, scene.columns.to_columns(scene.q_standing)))
        base.update({k: float(v) for k, v in posture.items()})
        posture = [base[c] for c in CSV_POSITION_COLUMNS]
    values = np.asarray(posture, float)
    if values.shape != (len(CSV_POSITION_COLUMNS),) or not np.all(np.isfinite(values)):
        raise InputError("initial_posture", f"{values.size} values" if values.ndim == 1 else f"shape {values.shape}",
                         f"{len(CSV_POSITION_COLUMNS)} finite values in CSV_POSITION_COLUMNS order, or a mapping")
    return scene.columns.to_q(values, scene.q_standing)
