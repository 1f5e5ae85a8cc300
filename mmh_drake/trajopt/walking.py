"""A step or carry task with ``--method trajopt``: lift, walk and set-down, each dynamically balanced.

The task plan (:func:`mmh_drake.planning.carry_path.plan_walking_task`) splits the task in three
phases, each at rest at both ends; each is solved so that the floor can produce it:

1. **lift** to the carrying hold: the whole-lift trajectory optimization of the phase as a lift
   of its own (:attr:`WalkingTaskPlan.lift_task`; :func:`mmh_drake.trajopt.solve.solve_trajopt`),
   with the task's ``--initial-posture`` if given;
2. **walk**: the feet of the footstep plan (:class:`~mmh_drake.planning.walk_path.WalkPath`, the
   same as with the per-frame IK), and a horizontal CoM path whose needed centre of pressure
   stays on the feet in contact (:func:`mmh_drake.trajopt.walk_com.plan_com_path`). The whole
   body follows it frame by frame (:class:`~mmh_drake.ik.frame_ik.FrameIK`: the CoM held on the
   path, the pelvis at the gait plan's height, the feet where the walk has them, the box moving
   with the CoM, :data:`BOX_WALK_SLACK_M` further out than at the hold; the posture cost pulls
   toward the posture predicted at constant joint rates and toward the one the lift ends
   with; a frame is warm started from that prediction, then from the frame before and the
   nominal posture, and only then from the lift's key postures, which put a frame far from
   its neighbours). The walk starts with
   :data:`~mmh_drake.planning.gait.INITIATION_S` more standing before the first toe off and ends
   with :data:`~mmh_drake.planning.gait.TERMINATION_S` more after the last heel strike: a
   balanced start has to shift the weight over the stance foot first; a walk long enough
   speeds up over its first steps (:data:`~mmh_drake.planning.gait.START_STEP_FRACTIONS`).
   The inverse dynamics of that motion gives the centre of pressure the whole body needs;
   its difference from the point-mass model's corrects the CoM program, which is solved
   again, up to :data:`MAX_CORRECTIONS` times, until the needed CoP is at least
   :data:`WALK_COP_MARGIN_M` inside the feet at every walk frame. The program keeps the CoP
   on the feet first at the frames, with the kinetics' smoothed accelerations
   (:attr:`WalkComModel.FRAMES`), and if that falls short again on its own 10 ms grid
   (:attr:`WalkComModel.GRID`); the better walk is kept. The walk fails if at best it is
   outside the feet. The lift ends with the pelvis near upright
   (:data:`HOLD_PELVIS_PITCH_MAX_RAD`), so the hips have the extension a step needs;
3. **set-down** from the hold onto the platform: the trajectory optimization of
   :attr:`WalkingTaskPlan.set_down_task`, starting from the posture the walk ends with (its
   sagittal part: the optimization of a symmetric lift holds both sides alike). Where its end
   grip falls short of the platform, the walk and the set-down are solved once more with the
   walk that much longer (:data:`MAX_REACH_STEP_M`).

The result is checked as a whole by the project's inverse dynamics of the assembled motion with
the contact schedule (:func:`mmh_drake.dynamics.analyze.analyze_motion`): every frame's needed
centre of pressure against the feet in contact, and the joint torques against strength.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from enum import Enum
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from ..body.geometry import body_geometry
from ..body.joints import CSV_POSITION_COLUMNS
from ..body.strength import joint_strengths, peak_torque_ratios
from ..dynamics.analyze import analyze_columns, analyze_motion
from ..dynamics.result import KineticsResult
from ..dynamics.smoothing import smooth_derivatives
from ..errors import InputError, SolverError
from ..ik.frame_ik import PELVIS_TRANSLATION, FrameIK
from ..ik.report import FrameOutcome, FrameReport
from ..ik.solvers import SNOPT_ITERATION_LIMITS, SolverStatus
from ..motion.columns import unwrap_pelvis_angles
from ..motion.motion import LoadPath, Motion, MotionSource
from ..planning.box_geometry import handle_positions_W
from ..planning.carry_path import WalkingTaskPlan, plan_walking_task
from ..planning.gait import INITIATION_S, START_STEP_FRACTIONS, TERMINATION_S
from ..planning.walk_path import WalkPath, min_jerk, plan_walk
from ..scene.builder import SceneDescription, build_scene
from ..simulation.walking import SampledBoxPath, WalkingSolution, hold_feet_on_walk, standing_foot_points
from ..tasks.schema import Task
from .dynamics import TORQUE_JOINTS
from .problem import TrajoptOptions
from .reproducible import one_blas_thread
from .result import TrajoptResult, TrajoptSolver
from .simulation_result import TrajoptSimulationResult
from .solve import solve_trajopt
from .walk_com import ComPath, FrameSampling, plan_com_path

#: Names of the shoulder-law rows of :meth:`FrameIK.check` (either form).
SHOULDER_LAW_ROWS = ("listing_", "donders_")

#: Corrections of the CoM program by the whole body's needed CoP (see the module doc); the
#: program kept is the one whose whole-body CoP came furthest inside the feet, since a
#: correction need not improve on the one before. A correction costs a walk of per-frame IK
#: solves (1 to 3 s for a 3 m carry); the corrections of a small subject's longer carry
#: walk came closer over the rounds, though not at each one, and took 20 to come inside the
#: feet.
MAX_CORRECTIONS = 20
#: The least needed-CoP margin (m) over the walk frames at which the corrections stop: the
#: issue's acceptance (>= 0.01 m inside the feet); the CoM program itself keeps the point-mass
#: CoP ``options.cop_margin_m`` inside the stricter support regions of
#: :func:`~mmh_drake.trajopt.walk_com.support_region`.
WALK_COP_MARGIN_M = 0.01
#: Extra margin (m) beyond the acceptance asked of the next CoM program where a walk frame fell short.
MARGIN_STEP_M = 0.01
#: Least frame rate (frames/s) of a walking task's motion when no frame count is asked for (the
#: task's 100 frames, the original's, are fewer for a long task): the kinetics' smoothing cuts off
#: at 6 Hz, below the Nyquist frequency of 15 frames/s; at the 10 frames/s of 100 frames over a
#: 3 m carry the walk's accelerations alias.
MIN_FRAME_RATE_HZ = 15.0
#: Share of the hold posture in the walk frames' nominal posture (the rest: the posture predicted
#: at constant joint rates from the two frames before). Model choice.
HOLD_PULL = 0.3
#: How far (m) the pelvis may go below the gait plan's height while walking. The plan's heights
#: let the legs reach the feet from the planned pelvis path; the balanced CoM path moves the
#: pelvis off that path by a few cm (subject 1, 1.62 m, could not reach its feet at the fifth
#: walk frame of step_slow_20lb with the height held). It may not go higher than the plan.
PELVIS_DROP_M = 0.02
#: The largest pelvis pitch (rad, either way) of the posture the lift ends with, the walk's
#: hold. People walk with the pelvis within a few degrees of its standing tilt (pelvic tilt
#: range about 4 deg over a stride, Perry & Burnfield 2010, "Gait Analysis", ch. 8), and the
#: stance hip extends some 10-20 deg by toe off (Winter 1991, "The Biomechanics and Motor
#: Control of Human Gait"). Left free, the lift's torque optimum holds the box with the pelvis
#: tilted 33 deg back and the hips at their 30 deg extension limit, which leaves a walk no hip
#: extension: it then pitches the pelvis at every step. Model choice: 10 deg.
HOLD_PELVIS_PITCH_MAX_RAD = math.radians(10.0)
#: Where the set-down's end grip falls short of the platform by more than MIN_REACH_STEP_M
#: and at most MAX_REACH_STEP_M (m, W x), the walk is solved once more with its last step
#: that much longer, plus REACH_MARGIN_M: people walk until they can reach where the box goes
#: (the task's walk distance is the default subject's; a 1.62 m subject's set-down grip ends
#: 0.12-0.15 m short of the platform). The platform stays where the task has it. Model choices.
MIN_REACH_STEP_M = 1e-3
MAX_REACH_STEP_M = 0.3
REACH_MARGIN_M = 0.02
#: Samples (per second) at which each handling phase's spline is resampled before it is
#: interpolated at the task's frames.
PHASE_SAMPLES_PER_S = 100
#: Rest (s) appended after the walk for the kinetics of the correction (the walk ends at rest;
#: the smoothing filter needs frames on both sides).
REST_PAD_S = 0.5
#: How much further forward (m, W x) than at the hold the box is carried while walking,
#: blended in over the standing start (:data:`~mmh_drake.planning.gait.INITIATION_S`) and out
#: over the standing end (:data:`~mmh_drake.planning.gait.TERMINATION_S`) by the minimum-jerk
#: profile. The box moves with the CoM of body and box, and the trunk does not: the swinging
#: legs move the CoM against the trunk by 5 to 8 cm over a 3 m carry's walk. At the hold the
#: box is one clearance from the trunk, so where the trunk comes forward of its place at the
#: hold the IK has to lean the trunk away and twist the arms to keep the clearance, and for
#: small subjects it ran out of posture in the first steps (the trunk at the box, shoulders
#: at their limits). Model choice: 3 cm, about half that excursion.
BOX_WALK_SLACK_M = 0.03


class WalkComModel(Enum):
    """Where the CoM program of the walk keeps the needed centre of pressure on the feet
    (:func:`~mmh_drake.trajopt.walk_com.plan_com_path`)."""

    #: At the motion's frames, from the accelerations the kinetics' smoothing gives there
    #: (:class:`~mmh_drake.trajopt.walk_com.FrameSampling`): what the acceptance judges.
    FRAMES = "frames"
    #: On the program's own 10 ms grid, from its finite-difference accelerations.
    GRID = "grid"


class _WalkRound(NamedTuple):
    """One solve of the walk: the least needed-CoP margin over its frames (m), which
    correction it was, the CoM program and the frames it gave."""

    margin_m: float
    correction: int
    com_path: ComPath
    q: np.ndarray
    reports: list
    p_box: np.ndarray
    contact: np.ndarray


class _Balanced(NamedTuple):
    """The corrections of one :class:`WalkComModel`: the best round (None if the first
    failed), each round's margin (m), and the failed frame that stopped them ("" if none)."""

    best: _WalkRound | None
    rounds: tuple[float, ...]
    failure: str

    @property
    def margin_m(self) -> float:
        return -np.inf if self.best is None else self.best.margin_m


@dataclass(frozen=True, eq=False)
class WalkingTrajoptResult:
    """A step or carry task solved by the three phases of the module doc.

    ``lift`` and ``set_down`` the phases' :class:`~mmh_drake.trajopt.result.TrajoptResult` (the
    set-down's in the final stance's frame); ``walking`` the solved frames of the whole task
    (positions, reports, box path, contact schedule, the plan and the walk); ``com_path`` the
    CoM program of the walk kept (the one whose whole-body CoP was furthest inside the feet);
    ``corrections`` how many corrections that program had;
    ``walk_cop_margins_m`` the least needed-CoP margin over the walk frames after each solve
    (m); ``motion`` and ``kinetics`` the assembled motion and its inverse dynamics;
    ``phase_join_jump_rad`` the largest joint-angle step from the walk's end to the set-down's
    first knot (rad; the set-down starts from the walk's sagittal part); times in s."""

    task: Task
    options: TrajoptOptions
    solver: TrajoptSolver
    lift: TrajoptResult
    set_down: TrajoptResult | None
    walking: WalkingSolution | None
    com_path: ComPath | None
    corrections: int
    walk_cop_margins_m: tuple[float, ...]
    motion: Motion | None
    kinetics: KineticsResult | None
    v_columns: np.ndarray | None
    min_cop_support_margin_m: float
    peak_torque_ratio: dict
    phase_join_jump_rad: float
    #: The largest torsion off Listing's plane in the handling phases (deg), where the
    #: sagittal optimization approximates the plane by shoulder rotation 0.
    max_listing_torsion_deg: float
    walk_s: float
    wall_time_s: float
    failure: str = ""
    #: Where the kept CoM program held the CoP (None: no walk was solved).
    com_model: WalkComModel | None = None
    #: How much further than the task's distance the walk went so that the set-down could
    #: reach the platform (m; :data:`MAX_REACH_STEP_M`).
    walk_extra_m: float = 0.0

    @property
    def success(self) -> bool:
        """Both handling phases solved, every walk frame solved and the walk's needed CoP
        at least the margin inside the feet (:attr:`failure` says what failed)."""
        return not self.failure

    @property
    def solve_s(self) -> float:
        return self.lift.solve_s + (0.0 if self.set_down is None else self.set_down.solve_s) + self.walk_s

    def describe_failure(self) -> str:
        return f"trajopt {self.task.name}: {self.failure}" if self.failure else f"trajopt {self.task.name}: solved"

    def describe(self) -> str:
        """One line for the console."""
        if self.failure:
            return f"trajopt: FAILED: {self.failure}"
        peak = max(self.peak_torque_ratio, key=self.peak_torque_ratio.get)
        return (f"trajopt: solved in {self.solve_s:.1f} s (lift {self.lift.solve_s:.1f} s, walk {self.walk_s:.1f} s "
                f"with {self.corrections} CoM correction(s), set-down {self.set_down.solve_s:.1f} s); "
                f"min CoP margin {self.min_cop_support_margin_m:.3f} m, peak torque/strength "
                f"{self.peak_torque_ratio[peak]:.2f} ({peak.replace('_r_', '_')})")

    def summary(self) -> dict:
        """The trajopt numbers of ``summary.json``."""
        phases = {"lift": self.lift.summary()}
        if self.set_down is not None:
            phases["set_down"] = self.set_down.summary()
        return {"method": "trajopt", "trajopt_formulation": "lift, walk, set-down",
                "trajopt_solver": self.solver.value, "knots": self.lift.knots_used, "solve_s": self.solve_s,
                "walk_s": self.walk_s, "walk_com_corrections": self.corrections,
                "walk_com_model": None if self.com_model is None else self.com_model.value,
                "walk_extra_distance_m": self.walk_extra_m,
                "walk_cop_margins_m": list(self.walk_cop_margins_m),
                "walk_com_shortfall_m": None if self.com_path is None else self.com_path.shortfall_m,
                "phase_join_jump_rad": self.phase_join_jump_rad,
                "max_listing_torsion_deg": self.max_listing_torsion_deg,
                "min_cop_support_margin_m": self.min_cop_support_margin_m,
                "peak_torque_ratio": self.peak_torque_ratio, "failure": self.failure, "phases": phases}


@one_blas_thread
def solve_walking_trajopt(task: Task, options: TrajoptOptions = TrajoptOptions(),
                          solver: TrajoptSolver = TrajoptSolver.SNOPT, frames: int | None = None, body=None,
                          initial_posture: dict | None = None, processes: int = 1) -> WalkingTrajoptResult:
    """Solve step or carry ``task`` by the three phases of the module doc at ``frames``
    frames (default the task's, or more for at least :data:`MIN_FRAME_RATE_HZ`). ``options``
    apply to both handling phases; ``initial_posture`` ({CSV column: value}) fixes the lift's
    first knot; ``processes`` share the handling phases' knots (:func:`solve_trajopt`'s).
    Never raises on a failed solve: the result says what failed."""
    if not task.walks:
        raise InputError("task", f"{task.name} is a {task.kind} task (it does not walk)",
                         "a step or carry task; solve_trajopt for lifts and twists")
    if options.free_stance:
        raise InputError("free_stance", "True for a step or carry task",
                         "False: the walk starts with the heels at the origin")
    t_start = time.perf_counter()
    description = SceneDescription.of_task(task, body)
    scene = build_scene(description)
    ik = FrameIK(task, scene)
    g = description.body.geometry or body_geometry(task.subject, task.table)
    standing = standing_foot_points(scene)
    half_width = abs(float(standing["r"]["heel"][1]))
    gait = {"half_step_width_m": half_width, "initiation_s": INITIATION_S, "termination_s": TERMINATION_S,
            "start_step_fractions": START_STEP_FRACTIONS}
    plan = plan_walking_task(task, frames, g, **gait)
    if frames is None and plan.duration_s * MIN_FRAME_RATE_HZ > len(plan.time_s):
        plan = plan_walking_task(task, math.ceil(plan.duration_s * MIN_FRAME_RATE_HZ), g, **gait)
    # The lift ends in a posture fit to walk (HOLD_PELVIS_PITCH_MAX_RAD).
    lift_options = replace(options, end_pelvis_pitch_max_rad=HOLD_PELVIS_PITCH_MAX_RAD)
    lift = solve_trajopt(plan.lift_task, lift_options, solver, frames=_phase_frames(plan.t_lift_s),
                         body=description.body, initial_posture=initial_posture, processes=processes)
    if not lift.success:
        return _failed(task, options, solver, lift, f"lift phase: {lift.describe_failure()}", t_start)

    # The walk, from where the lift ends; and where the set-down cannot reach the platform from
    # the walk's end, once more with the last step that much longer (WalkingTrajoptResult.walk_extra_m).
    hold = _hold_of(scene, g, lift, plan)
    extra_m = 0.0
    walk_s_before = 0.0
    while True:
        solved = _solve_walk(ik, description.body, task, options, plan, lift, hold, standing)
        walk, walk_frames, walk_s, tried = solved.walk, solved.frames, solved.seconds, solved.tried
        margins = tuple(m for _, b in tried for m in b.rounds)
        com_model, balanced = max(tried, key=lambda mb: mb[1].margin_m)
        if balanced.best is None:
            return _failed(task, options, solver, lift, balanced.failure + _longer(extra_m), t_start, walk_s=walk_s,
                           margins=margins)
        margin, used, com_path, q_walk, reports, p_box, contact = balanced.best
        if margin < 0.0:
            how = (f"is {-margin:.3f} m outside the feet" if np.isfinite(margin)
                   else "is nowhere: the floor would have to pull")
            stopped = "".join(f"; the {m.value} model's corrections stopped at a {b.failure}"
                              for m, b in tried if b.failure)
            return _failed(task, options, solver, lift, f"walk: the needed centre of pressure {how} at best, after "
                           f"{len(margins)} solve(s) of the CoM path with {' and '.join(m.value for m, _ in tried)} "
                           f"CoP rows{stopped}{_longer(extra_m)}", t_start, walk_s=walk_s, margins=margins,
                           com_path=com_path)

        # The set-down, from the posture the walk ends with (in the final stance's frame).
        q_end = q_walk[-1]
        end_cols = scene.columns.to_columns(q_end)
        shift = np.zeros(len(CSV_POSITION_COLUMNS))
        shift[CSV_POSITION_COLUMNS.index("pelvis_x")] = plan.footsteps.distance_m
        # In the final stance's frame: the per-frame IK warm start of the set-down starts there.
        posture = dict(zip(CSV_POSITION_COLUMNS, end_cols - shift))
        set_down = solve_trajopt(plan.set_down_task, options, solver, frames=_phase_frames(plan.duration_s -
                                                                                           plan.t_walk_end_s),
                                 body=description.body, initial_posture=posture, processes=processes)
        if set_down.success:
            break
        short = _reach_shortfall_m(plan, set_down)
        if extra_m > 0.0 or not MIN_REACH_STEP_M < short <= MAX_REACH_STEP_M:
            return _failed(task, options, solver, lift, f"set-down phase: {set_down.describe_failure()}"
                           f"{_longer(extra_m)}", t_start, walk_s=walk_s_before + walk_s)
        extra_m = short + REACH_MARGIN_M
        walk_s_before += walk_s
        plan = plan_walking_task(task, len(plan.time_s), g, **gait, extra_distance_m=extra_m)
    walk_s += walk_s_before
    t = plan.time_s
    lift_cols = _columns_at(lift.motion, t[plan.phase == "lift"])
    set_times = t[plan.phase == "set_down"] - plan.t_walk_end_s
    set_cols = _columns_at(set_down.motion, set_times) + shift
    first_set = set_down.motion.columns[0] + shift
    angles = [i for i, c in enumerate(CSV_POSITION_COLUMNS) if c not in ("pelvis_x", "pelvis_y", "pelvis_z")]
    jump = float(np.max(np.abs(first_set[angles] - end_cols[angles])))

    # The whole task.
    cols = np.vstack([lift_cols, np.array([scene.columns.to_columns(q) for q in q_walk[:-1]]), set_cols])
    q = np.array([scene.columns.to_q(c) for c in cols])
    p_load = np.vstack([_load_at(lift.motion, t[plan.phase == "lift"]), p_box[:-1],
                        _load_at(set_down.motion, set_times) + plan.walk_offset_m])
    foot_contact = np.ones((len(t), 2), bool)
    foot_contact[walk_frames] = contact[:-1]
    load = LoadPath(task.load.mass_kg, p_load, np.zeros(len(t)), task.load.size_m)
    motion = Motion(t, q, description.body, load, foot_contact=foot_contact, source=MotionSource.TRAJOPT,
                    label=task.name)
    kin = analyze_motion(motion)
    strengths = joint_strengths(task.subject, TORQUE_JOINTS)
    peak = peak_torque_ratios(kin.table, strengths)
    cop_all = kin.table["cop_support_margin_m"].to_numpy()
    all_reports, torsion = _reports(ik, plan, walk, motion, reports, walk_frames, cop_all, lift, set_down)
    motion = replace(motion, frame_ok=np.array([r.success for r in all_reports]))
    path = _sampled_path(task, t, p_load, plan.duration_s)
    walking = WalkingSolution(q, tuple(all_reports), path, foot_contact, plan.phase != "walk", plan, walk)
    _, v_columns, _ = smooth_derivatives(t, unwrap_pelvis_angles(motion.columns))
    return WalkingTrajoptResult(task, options, solver, lift, set_down, walking, com_path, used, margins, motion,
                                kin, v_columns, float(np.nanmin(cop_all)), peak, jump, float(np.degrees(torsion)),
                                walk_s, time.perf_counter() - t_start, com_model=com_model, walk_extra_m=extra_m)


class _Hold(NamedTuple):
    """Where the walk starts: the posture the lift ends with (q, plant order), its pelvis
    origin and the CoM of body and box there (m, W), the CoM's offset from the pelvis (m)
    and the leg lengths of :func:`~mmh_drake.planning.walk_path.plan_walk`. The same for
    every walk of the task, whatever its length."""

    q: np.ndarray
    p_pelvis_m: np.ndarray
    com_m: np.ndarray
    offset_m: np.ndarray
    legs: dict


class _SolvedWalk(NamedTuple):
    """The walk of one plan: its :class:`WalkPath`, the task frames that are walk frames, the
    seconds its corrections took and, per CoM model tried, its corrections (:class:`_Balanced`)."""

    walk: WalkPath
    frames: np.ndarray
    seconds: float
    tried: list


def _hold_of(scene, g, lift: TrajoptResult, plan: WalkingTaskPlan) -> _Hold:
    """The :class:`_Hold` of the lift's last posture, the box at the plan's hold."""
    q_hold = scene.columns.to_q(lift.motion.columns[-1])
    p_pelvis0 = q_hold[[scene.index[n] for n in PELVIS_TRANSLATION]]
    scene.plant.SetPositions(scene.plant_context, q_hold)
    scene.set_box_pose(plan.hold_m, 0.0)  # the hold is the subject's, whatever the walk's length
    com0 = scene.plant.CalcCenterOfMassPositionInWorld(scene.plant_context)
    legs = {"thigh_m": g.segments["thigh"].length_m, "shank_m": g.segments["shank"].length_m,
            "hip_half_width_m": g.hip_half_width_m}
    return _Hold(q_hold, p_pelvis0, com0, com0 - p_pelvis0, legs)


def _solve_walk(ik: FrameIK, body, task: Task, options: TrajoptOptions, plan: WalkingTaskPlan, lift: TrajoptResult,
                hold: _Hold, standing) -> _SolvedWalk:
    """The walk of ``plan`` from ``hold``, balanced by the corrections of the module doc: the CoP
    rows of the CoM program at the frames first, on its own grid where that falls short."""
    scene = ik.scene
    t = plan.time_s
    t0 = time.perf_counter()
    lift_cols = _columns_at(lift.motion, t[plan.phase == "lift"])
    walk = plan_walk(plan.footsteps, standing, hold.p_pelvis_m, **hold.legs)

    def height(tk):
        return walk.pelvis_position(tk)[0, 2] + hold.offset_m[2]

    def reference(tk):  # the gait plan's pelvis path carried to the CoM
        return walk.pelvis_position(tk)[0, :2] + hold.offset_m[:2]

    walk_frames = np.flatnonzero(plan.phase == "walk")
    t_walk = np.concatenate([t[walk_frames], [plan.t_walk_end_s]])  # and the walk's end, for the set-down
    com_end = hold.com_m[:2] + [plan.footsteps.distance_m, 0.0]
    t_lift = t[plan.phase == "lift"]

    def balance(sampling: FrameSampling | None) -> _Balanced:
        """The corrections with the CoM program's CoP rows at ``sampling``'s frames (None: on
        its own grid): the best round, or the first failed frame's report."""
        correction = extra = None
        rounds = []
        best = None
        for it in range(MAX_CORRECTIONS + 1):
            extra_xy = None if extra is None else _interpolator(t_walk, extra[:, None])
            com_path = plan_com_path(walk, height, hold.com_m[:2], com_end, reference, correction,
                                     options.cop_margin_m, extra_xy, frames=sampling)
            q_walk, reports, p_box, contact = _follow(ik, walk, com_path, t_walk, hold.q, plan.hold_m, hold.com_m,
                                                      hold.p_pelvis_m)
            failed = [r for r in reports if not r.success]
            if failed:
                frame = f"walk frame at t = {t_walk[failed[0].index]:.2f} s: {failed[0].describe()}"
                return _Balanced(best, tuple(rounds), frame)
            cop, cop_margin = _walk_cop(body, task, t_lift, lift_cols, t_walk, q_walk, scene, lift, plan, p_box,
                                        contact)
            rounds.append(float(np.min(cop_margin)))
            if best is None or rounds[-1] > best.margin_m:
                best = _WalkRound(rounds[-1], it, com_path, q_walk, reports, p_box, contact)
            if rounds[-1] >= WALK_COP_MARGIN_M:
                break
            model = com_path.point_mass_cop_at(t_walk) if sampling is None else com_path.frame_point_mass_cop_xy
            # Where the floor would have to pull (no upward force), no CoP: no correction there.
            correction = _interpolator(t_walk, np.nan_to_num(cop - model))
            # Where the whole body's CoP still came too close to the edge, keep the model's further in.
            short = np.clip(WALK_COP_MARGIN_M + MARGIN_STEP_M - cop_margin, 0.0, 5.0 * MARGIN_STEP_M)
            extra = short if extra is None else extra + short
        return _Balanced(best, tuple(rounds), "")

    sampling = _frame_sampling(scene, t_lift, lift_cols, _load_at(lift.motion, t_lift), t_walk, com_end,
                               height(t_walk[-1]))
    tried = [(WalkComModel.FRAMES, balance(sampling))]
    if tried[0][1].margin_m < WALK_COP_MARGIN_M:
        tried.append((WalkComModel.GRID, balance(None)))
    return _SolvedWalk(walk, walk_frames, time.perf_counter() - t0, tried)


def _longer(extra_m: float) -> str:
    """What a walk failure adds when the walk was the longer one (:data:`MAX_REACH_STEP_M`)."""
    return f" (walking {extra_m:.3f} m further, for the set-down to reach the platform)" if extra_m else ""


def _reach_shortfall_m(plan: WalkingTaskPlan, set_down: TrajoptResult) -> float:
    """How far (m, W x, positive: short) the set-down's last box centre is from where the
    task puts the box, in the final stance's frame."""
    return float(plan.set_down_task.end_box_position_m[0] - set_down.motion.load.p_WLoad[-1, 0])


def _phase_frames(duration_s: float) -> int:
    return max(20, int(round(PHASE_SAMPLES_PER_S * duration_s)) + 1)


def _columns_at(motion: Motion, t_s) -> np.ndarray:
    """(n, 29) the columns of a finely sampled phase motion at ``t_s`` (s, its own clock)."""
    cols = unwrap_pelvis_angles(motion.columns)
    return CubicSpline(motion.time_s, cols, axis=0)(np.clip(t_s, 0.0, motion.time_s[-1]))


def _load_at(motion: Motion, t_s) -> np.ndarray:
    return CubicSpline(motion.time_s, motion.load.p_WLoad, axis=0)(np.clip(t_s, 0.0, motion.time_s[-1]))


def _interpolator(t_s, values):
    t_s, values = np.asarray(t_s, float), np.asarray(values, float)
    return lambda tk: np.array([np.interp(tk, t_s, values[:, i]) for i in range(values.shape[1])])


def _frame_sampling(scene, t_lift, lift_cols, p_load_lift, t_walk, com_end_xy, com_end_z: float) -> FrameSampling:
    """The frames the walk's kinetics smooths together (:func:`_walk_cop`): the lift's, with
    the CoM of body and box there, the walk's, and the rest after it at the end CoM."""
    com_lift = []
    for cols, p_load in zip(lift_cols, p_load_lift):
        scene.plant.SetPositions(scene.plant_context, scene.columns.to_q(cols))
        scene.set_box_pose(p_load, 0.0)
        com_lift.append(scene.plant.CalcCenterOfMassPositionInWorld(scene.plant_context))
    pad = _rest_pad(t_walk)
    fixed = np.full((len(t_lift) + len(t_walk) + len(pad), 3), np.nan)
    fixed[:len(t_lift)] = com_lift
    fixed[len(t_lift) + len(t_walk):] = [com_end_xy[0], com_end_xy[1], com_end_z]
    return FrameSampling(np.concatenate([t_lift, t_walk, pad]), fixed)


def _rest_pad(t_walk) -> np.ndarray:
    """Frame times (s) of the rest appended after the walk (:data:`REST_PAD_S`)."""
    dt = float(np.median(np.diff(t_walk)))
    return t_walk[-1] + dt * np.arange(1, int(REST_PAD_S / dt) + 1)


def _follow(ik: FrameIK, walk: WalkPath, com_path: ComPath, t_walk, q_hold, hold_m, com0, p_pelvis0):
    """Solve the walk frames at ``t_walk`` (s): the feet where ``walk`` has them, the CoM of
    body and box on ``com_path``, the pelvis at the walk's height, the box at the hold moved
    with the CoM and :func:`_box_slack_m` further out. Returns (q (n, nq), reports, box
    centres (n, 3), contact (n, 2)), m, W."""
    qs, reports = [], []
    p_box = np.zeros((len(t_walk), 3))
    contact = np.ones((len(t_walk), 2), bool)
    for k, tk in enumerate(t_walk):
        z_pelvis = walk.pelvis_position(tk)[0, 2]
        c = com_path.position_at(tk)[0]
        on = hold_feet_on_walk(ik, walk, tk, com_target_xy=c)
        ik.set_pelvis_position([np.nan, np.nan, z_pelvis], lower_by_m=PELVIS_DROP_M)
        ik.set_com_position(c)
        p_box[k] = hold_m + np.array([c[0] - com0[0] + _box_slack_m(tk, t_walk[0], t_walk[-1]), c[1] - com0[1],
                                      z_pelvis - p_pelvis0[2]])
        guess = q_hold if k == 0 else qs[-1] if k == 1 else 2.0 * qs[-1] - qs[-2]
        # The posture cost pulls toward the frame predicted at constant joint rates (so it
        # penalizes joint accelerations, what the dynamics is made of: without it the pelvis
        # rolls by 0.1 rad in one frame where a foot leaves the floor) and, by HOLD_PULL,
        # toward the posture the lift ends with (so the walk does not drift from it).
        nominal = (1.0 - HOLD_PULL) * guess + HOLD_PULL * q_hold
        ik.use_pickup_posture(nominal)
        # Guesses near the frames around first, and on from where SNOPT stopped at its
        # iteration limit; the lift's key postures last: a walk frame solved from a stoop can
        # differ from its neighbours by 0.8 rad, and the inverse dynamics of that jump needs
        # the floor to pull.
        near = ([("frame before", qs[-1])] if k > 1 else []) + [("nominal posture", nominal)]
        q, report = ik.solve(k, p_box[k], 0.0, guess, blend=0.0, fallbacks=near)
        if _unsolved(report) and report.solver_info in SNOPT_ITERATION_LIMITS:
            q, report = ik.solve(k, p_box[k], 0.0, q, blend=0.0, fallbacks=())
            report = replace(report, guess=f"on after the iteration limit; {report.guess}")
        if _unsolved(report):
            near_q, near_report = q, report
            q, report = ik.solve(k, p_box[k], 0.0, None, blend=0.0, fallbacks=ik.key_posture_guesses())
            if _unsolved(report) and near_report.worst_violation < report.worst_violation:
                q, report = near_q, near_report  # the failure reported is the least violating one
        if report.only_solver_failed:
            # Every constraint holds by the independent check; SNOPT only stopped (an iteration
            # limit) before certifying optimality: kept, and said so, like its INFO 41.
            report = replace(report, success=True, violated=(), outcome=FrameOutcome.FEASIBLE_UNCERTIFIED,
                             guess=f"{report.guess}; {FrameOutcome.FEASIBLE_UNCERTIFIED.value}")
        qs.append(q)
        reports.append(report)
        contact[k] = on
    ik.set_com_position(None)
    ik.set_pelvis_position(None)
    return np.array(qs), reports, p_box, contact


def _box_slack_m(t_s: float, t_start_s: float, t_end_s: float) -> float:
    """How far (m) ahead of its place at the hold the box is carried at ``t_s`` (s) of a walk
    from ``t_start_s`` to ``t_end_s``: :data:`BOX_WALK_SLACK_M`, blended in and out."""
    blend = min_jerk((t_s - t_start_s) / INITIATION_S) * min_jerk((t_end_s - t_s) / TERMINATION_S)
    return BOX_WALK_SLACK_M * float(blend)


def _unsolved(report) -> bool:
    """A walk frame not solved: some row violated (not only SNOPT's certificate missing)."""
    return not report.success and not report.only_solver_failed

def _walk_cop(body, task, t_lift, lift_cols, t_walk, q_walk, scene, lift, plan, p_box, contact):
    """The whole body's needed CoP (n, 2) and its margin over the feet in contact (n,) at the
    walk frames, from the inverse dynamics of lift + walk + a rest after it."""
    pad = _rest_pad(t_walk)
    t = np.concatenate([t_lift, t_walk, pad])
    walk_cols = np.array([scene.columns.to_columns(q) for q in q_walk])
    cols = np.vstack([lift_cols, walk_cols, np.repeat(walk_cols[-1:], len(pad), axis=0)])
    p_load = np.vstack([_load_at(lift.motion, t_lift), p_box, np.repeat(p_box[-1:], len(pad), axis=0)])
    fc = np.vstack([np.ones((len(t_lift), 2), bool), contact, np.ones((len(pad), 2), bool)])
    kin = analyze_columns(body, t, cols, task.load.mass_kg, p_load, foot_contact=fc)
    w = slice(len(t_lift), len(t_lift) + len(t_walk))
    F = {s: kin.foot_forces_W[s][w, 2] for s in ("r", "l")}
    Fz = F["r"] + F["l"]
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = np.where(Fz[:, None] > 0, sum(F[s][:, None] * kin.foot_cop_W[s][w, :2] for s in F) / Fz[:, None], np.nan)
    # The margin is NaN where the floor would have to pull: that is as far outside as can be.
    return cop, np.nan_to_num(kin.table["cop_support_margin_m"].to_numpy()[w], nan=-np.inf)


def _reports(ik: FrameIK, plan: WalkingTaskPlan, walk: WalkPath, motion: Motion, walk_reports, walk_frames,
             cop_margin, lift: TrajoptResult, set_down: TrajoptResult) -> tuple[list[FrameReport], float]:
    """One report per frame: the walk frames' IK reports, and for the handling frames the
    independent check of the posture (:meth:`FrameIK.check` with the feet where they stand,
    static balance not applied); every frame fails where the needed CoP is outside the feet."""
    sc = ik.scene
    by_frame = dict(zip(walk_frames, walk_reports))
    out = []
    torsion = 0.0
    stance = None
    for k in range(motion.frames):
        if k in by_frame:
            r = replace(by_frame[k], index=k)
        else:
            phase = lift if plan.phase[k] == "lift" else set_down
            when = plan.t_lift_s if plan.phase[k] == "lift" else plan.t_walk_end_s
            if when != stance:  # the feet of each handling phase, once
                hold_feet_on_walk(ik, walk, when)
                stance = when
            sc.set_box_pose(motion.load.p_WLoad[k], 0.0)
            r = ik.check(k, motion.q[k], SolverStatus(True, phase.status.result), guess="trajopt spline")
            # The sagittal optimization holds the shoulder rotation at 0, its approximation of
            # Listing's plane: the torsion off the plane is measured, not failed.
            law = [a for n, a in r.violated if n.startswith(SHOULDER_LAW_ROWS)]
            torsion = max([torsion] + law)
            kept = tuple(v for v in r.violated if not v[0].startswith(SHOULDER_LAW_ROWS))
            r = replace(r, violated=kept, success=not kept, outcome=FrameOutcome.SOLVED if not kept else FrameOutcome.FAILED)
        if cop_margin[k] < 0:
            r = replace(r, success=False, violated=r.violated + (("cop_support", float(-cop_margin[k])),),
                        outcome=FrameOutcome.FAILED)
        out.append(r)
    return out, torsion


def _sampled_path(task: Task, t, p_box, duration_s: float) -> SampledBoxPath:
    """The box path at the frames (yaw 0 throughout), rates by the kinetics' smoothing."""
    _, v, a = smooth_derivatives(t, p_box)
    zeros = np.zeros(len(t))
    handles = [handle_positions_W(task.load, p, 0.0) for p in p_box]
    return SampledBoxPath(t, p_box, v, a, zeros, zeros, zeros, np.array([h[0] for h in handles]),
                          np.array([h[1] for h in handles]), duration_s)


def _failed(task, options, solver, lift, failure: str, t_start: float, walk_s: float = 0.0, margins=(),
            com_path=None) -> WalkingTrajoptResult:
    return WalkingTrajoptResult(task, options, solver, lift, None, None, com_path, len(margins), margins, None, None,
                                None, float("nan"),
                                {}, float("nan"), float("nan"), walk_s, time.perf_counter() - t_start, failure)


def walking_simulation_result(result: WalkingTrajoptResult) -> TrajoptSimulationResult:
    """The :class:`TrajoptSimulationResult` of a solved step or carry task: its frames' reports
    (:func:`mmh_drake.trajopt.walking.solve_walking_trajopt` checked every frame), the walk,
    velocities by the kinetics' smoothing; ``ik_ms`` spreads the solve time over the frames."""
    if not result.success:
        raise SolverError(result.describe_failure())
    w = result.walking
    task = result.task
    n = result.motion.frames
    return TrajoptSimulationResult(task, result.motion, SceneDescription.of_task(task, result.motion.body),
                                   result.v_columns, w.path, w.reports, np.full(n, 1e3 * result.solve_s / n), 0.0,
                                   result.wall_time_s, result.solver.value, w, trajopt=result)
