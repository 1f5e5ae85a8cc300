"""Typed results of a trajectory optimization (either formulation): per-knot reports and the solve's outcome."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..dynamics.result import KineticsResult
from ..ik.report import FrameOutcome
from ..ik.solvers import SolverStatus
from ..motion.motion import Motion
from ..simulation.simulate import SimulationResult
from ..tasks.schema import Task
from .dense_check import DenseCheck
from .problem import TrajoptOptions


class TrajoptSolver(Enum):
    SNOPT = "snopt"
    IPOPT = "ipopt"


@dataclass(frozen=True)
class KnotReport:
    """One knot after the solve: ``violated`` (constraint row, amount in its unit) beyond
    the formulation's row tolerances, worst first; ``torque_ratio`` |tau| / strength at the
    formulation's torque joints; ``cop_margin_m`` the CoP's distance
    inside the heel/toe edges; ``min_clearance_m`` the smallest box-body distance. The
    whole-body formulation adds the program's values: ``torque_Nm`` (23,) in
    :data:`~mmh_drake.body.joints.JOINT_NAMES` order and ``foot_wrenches`` (2, 6) each foot's
    wrench (f (N), tau about the sole centre (N m)) in its contact frame
    (:class:`~mmh_drake.dynamics.contact_cone.FootContact`), right foot first."""

    index: int
    time_s: float
    violated: tuple[tuple[str, float], ...]
    torque_ratio: np.ndarray
    cop_margin_m: float
    min_clearance_m: float
    torque_Nm: np.ndarray | None = None
    foot_wrenches: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return not self.violated


def violated_rows(violated) -> list[dict]:
    """``summary.json``'s form of (knot, constraint row, amount) triples."""
    return [{"knot": k, "constraint": n, "amount": a} for k, n, a in violated]


#: How far a failed solve's strength limits are lifted to see whether strength is what fails it
#: (times the table's strength; far above any human need, finite for the rows' scaling).
STRENGTH_LIFTED_FRACTION = 10.0


@dataclass(frozen=True)
class StrengthCheck:
    """A failed solve solved again from the same warm start with the strength limits lifted
    (to :data:`STRENGTH_LIFTED_FRACTION` x strength): ``solved`` whether every row then holds;
    ``peak_torque_ratio`` {joint: peak |tau| / strength} of that motion by its independent
    inverse dynamics; ``violated`` its worst rows when it failed too; ``solve_s`` its time.

    Solved, it shows the task is possible for this body only beyond its strength: the motion
    found is a witness, not the least strength the task needs (the re-solve minimises the
    same effort cost, not the peak)."""

    solved: bool
    peak_torque_ratio: dict
    violated: tuple[tuple[int, str, float], ...]
    solve_s: float

    def describe(self) -> str:
        if not self.solved:
            k, name, amount = self.violated[0] if self.violated else (None, "the solver's verdict", 0.0)
            where = f", worst {name} at knot {k} by {amount:.3g}" if k is not None else ""
            return f"it fails with the strength limits lifted too: not for strength{where}"
        over = sorted(((j, r) for j, r in self.peak_torque_ratio.items() if r > 1.0), key=lambda jr: -jr[1])
        needs = ", ".join(f"{j.replace('_r_', '_')} {r:.2f}" for j, r in over[:3]) or "no joint above 1.00"
        return ("with the strength limits lifted it solves: the task needs more than this subject's strength "
                f"(that motion, x strength: {needs})")

    def summary(self) -> dict:
        return {"solved_with_strength_lifted": self.solved, "peak_torque_ratio": self.peak_torque_ratio,
                "violated_knot_rows": violated_rows(self.violated),
                "solve_s": self.solve_s}


@dataclass(frozen=True)
class KnotFallback:
    """A whole-body solve at the requested ``knots`` that failed, after which the lift was
    solved again at more knots from the same warm start
    (:data:`~mmh_drake.trajopt.whole_body_solve.FALLBACK_KNOTS_ADDED`): its solver verdict
    ``solution_result``, its worst violated rows ``violated`` (point, row, amount) and its
    time ``solve_s`` (s)."""

    knots: int
    solution_result: str
    violated: tuple[tuple[int, str, float], ...]
    solve_s: float

    @classmethod
    def of(cls, failed: "TrajoptResult", worst: int = 3) -> "KnotFallback":
        return cls(failed.knots_used, failed.status.describe(), tuple(failed.violated[:worst]), failed.solve_s)

    def describe(self) -> str:
        k, name, amount = self.violated[0] if self.violated else (None, "", 0.0)
        where = f", worst {name} at point {k} by {amount:.3g}" if k is not None else ""
        return f"at {self.knots} knots it failed in {self.solve_s:.1f} s ({self.solution_result}{where})"

    def summary(self) -> dict:
        return {"knots": self.knots, "solution_result": self.solution_result,
                "violated_knot_rows": violated_rows(self.violated),
                "solve_s": self.solve_s}


@dataclass(frozen=True)
class PointRefinement:
    """A whole-body solve accepted at its points whose motion failed the acceptance between
    them, solved again with program points added at the failing instants
    (:data:`~mmh_drake.trajopt.whole_body_solve.REFINEMENT_ROUNDS`): ``points_s`` the
    points (s) the returned motion's program has beyond its knots and midpoints (none when
    no refined solve was kept), ``solves`` each refined solve's verdict in order,
    ``unrefined`` the first accepted solve's dense check, ``other_solve_s`` the seconds of
    the solves not returned (the superseded and the failed ones)."""

    points_s: tuple[float, ...]
    solves: tuple[str, ...]
    unrefined: DenseCheck
    other_solve_s: float

    def describe(self) -> str:
        before = self.unrefined
        head = (f"refined ({len(self.solves)} solve(s)) after failing between its points "
                f"(CoP margin {before.min_cop_support_margin_m:.3f} m, "
                f"peak torque/strength {before.peak_torque_ratio[before.worst_joint]:.2f})")
        if not self.points_s:
            return head + f"; the refined solve failed ({self.solves[-1]}), the unrefined motion kept"
        return head + f": {len(self.points_s)} point(s) added at t = " + ", ".join(f"{t:.3f}" for t in self.points_s) + " s"

    def summary(self) -> dict:
        return {"points_s": list(self.points_s), "solution_results": list(self.solves),
                "unrefined_dense_check": self.unrefined.summary(), "other_solve_s": self.other_solve_s}


@dataclass(frozen=True, eq=False)
class TrajoptResult:
    """A solved (or failed) trajectory optimization of one task.

    ``motion`` the spline resampled at the task's frames (source ``MotionSource.TRAJOPT``);
    ``status`` the solver's verdict;
    ``knots`` per-knot reports; ``cost_terms`` {name: value}; ``solve_s``, ``build_s``,
    ``warm_start_s`` times (s); ``evaluations`` how many times the knot functions were
    evaluated (SNOPT/IPOPT in Drake expose no iteration count); ``z`` the solution's
    spline values (free, 7); ``min_cop_support_margin_m`` and ``peak_torque_ratio``
    {joint: peak |tau| / strength} from the independent inverse dynamics of ``motion``."""

    task: Task
    options: TrajoptOptions
    solver: TrajoptSolver
    motion: Motion
    status: SolverStatus
    knots: tuple[KnotReport, ...]
    cost_terms: dict
    solve_s: float
    build_s: float
    warm_start_s: float
    evaluations: int
    z: np.ndarray
    min_cop_support_margin_m: float
    peak_torque_ratio: dict
    warm_start: SimulationResult
    attempts: int = 1
    #: With a given initial posture (it fixes the first knot): the start grip's distance
    #: from the task's start handle (m); None without one.
    initial_grip_offset_m: float | None = None
    #: Where the feet stand: forward offset (m, W x) of both feet from the task's stance
    #: (chosen by the optimizer with ``options.free_stance``, else 0).
    stance_offset_m: float = 0.0
    #: Column rates (frames, 29) of ``motion`` from the spline itself (rad/s, m/s).
    v_columns: np.ndarray | None = None
    #: The formulation solved: "sagittal" (symmetric lifts, reduced coordinates) or
    #: "whole-body" (:mod:`mmh_drake.trajopt.whole_body`, any lift).
    formulation: str = "sagittal"
    #: The kinetics of ``motion`` (:func:`~mmh_drake.dynamics.analyze.analyze_motion`), from
    #: which the CoP margin and the peak torque ratios come; None when not computed.
    kinetics: KineticsResult | None = None
    #: Whole-body problem: the largest change (strength units) of the torque variables when
    #: they were set to those the motion needs
    #: (:func:`~mmh_drake.trajopt.whole_body_solve.recompute_torques`); 0 for the sagittal one.
    torque_recompute_change: float = 0.0
    #: A failed symmetric lift solved again with the strength limits lifted (whether strength
    #: is what fails it); None when solved, or not checked.
    strength_check: StrengthCheck | None = None
    #: The CoP margin and peak torque/strength of the solved spline by its own accelerations,
    #: densely sampled (:mod:`~mmh_drake.trajopt.dense_check`): the motion as the body must
    #: perform it. ``min_cop_support_margin_m`` and ``peak_torque_ratio`` above are those of
    #: ``motion``'s frames with the kinetics' 6 Hz smoothing, as written with the motion.
    dense: DenseCheck | None = None
    #: Whole-body problem: the failed solve at the requested knots when this result is the
    #: solve again at more knots; None when the requested knots solved (or were not retried).
    knot_fallback: KnotFallback | None = None
    #: Whole-body problem: the point refinement of a solve that failed between its points;
    #: None when it was not needed (or not run).
    refinement: PointRefinement | None = None

    @property
    def knots_used(self) -> int:
        return self.options.whole_body_knots if self.formulation == "whole-body" else self.options.knots

    @property
    def control_points(self) -> int:
        """Control points per coordinate of the solved spline."""
        if self.formulation == "whole-body":
            return self.options.whole_body_control_points
        return self.options.control_points

    @property
    def total_solve_s(self) -> float:
        """Solver time (s) with the failed solve at fewer knots and the refinement's other
        solves, if there were any."""
        return (self.solve_s + (0.0 if self.knot_fallback is None else self.knot_fallback.solve_s)
                + (0.0 if self.refinement is None else self.refinement.other_solve_s))

    @property
    def feasible(self) -> bool:
        """Every knot row holds by the independent check (:func:`knot_report`)."""
        return all(k.success for k in self.knots)

    @property
    def success(self) -> bool:
        """Solved: every row holds by the independent check (:attr:`feasible`) and the
        solver either succeeded or SNOPT stopped at a point it could not certify
        (:attr:`~mmh_drake.ik.solvers.SolverStatus.stopped_at_point`: infeasibilities
        minimized to its own tighter tolerance, an iteration limit, numerical difficulties):
        accepted as feasible with optimality not certified, as the per-frame IK accepts
        INFO 41, and said so (:meth:`describe_failure`, ``summary.json``'s
        ``solution_result``). SNOPT's own "solution found" is no sharper a certificate of
        optimality here: the feet's wrenches at its points can need well more leg effort
        than the least the same motion allows (``tests/test_trajopt_whole_body.py``)."""
        return (self.status.success or self.status.stopped_at_point) and self.feasible

    @property
    def violated(self) -> list[tuple[int, str, float]]:
        """(knot, constraint row, amount) of every violated knot row, worst first."""
        out = [(k.index, n, a) for k in self.knots for n, a in k.violated]
        return sorted(out, key=lambda v: -v[2])

    def describe_failure(self) -> str:
        v = self.violated
        head = f"trajopt {self.task.name}: {self.status.describe()}"
        if self.success and not self.status.certified:
            return head + f"; {FrameOutcome.FEASIBLE_UNCERTIFIED.value}"
        if not v:
            return head + ("" if self.status.success else "; every knot row holds by the independent check") \
                + self._notes()
        k, name, amount = v[0]
        return head + f"; {len(v)} knot row(s) violated, worst {name} at knot {k} by {amount:.3g}" + self._notes()

    def _notes(self) -> str:
        note = "" if self.strength_check is None else f"; {self.strength_check.describe()}"
        note += "" if self.knot_fallback is None else f"; {self.knot_fallback.describe()}"
        return note + ("" if self.refinement is None else f"; {self.refinement.describe()}")

    def describe(self, worst: int = 3) -> str:
        """One line for the console: solved (or failed) in how long, at how many knots, the
        min CoP margin and the peak torque/strength; a failure lists the ``worst`` violated
        knot rows (constraint, knot, amount)."""
        o = self.options
        peak = max(self.peak_torque_ratio, key=self.peak_torque_ratio.get)
        stance = f", stance offset {self.stance_offset_m:+.3f} m" if o.free_stance else ""
        tail = (f"{self.knots_used} knots ({self.formulation}), {self.attempts} solve(s){stance}; "
                f"min CoP margin {self.min_cop_support_margin_m:.3f} m, "
                f"peak torque/strength {self.peak_torque_ratio[peak]:.2f} ({peak.replace('_r_', '_')})")
        if self.dense is not None:
            tail += f"; {self.dense.describe()}"
        if self.success:
            note = "" if self.status.certified else f" ({FrameOutcome.FEASIBLE_UNCERTIFIED.value})"
            return f"trajopt: solved in {self.total_solve_s:.1f} s{note}, {tail}{self._notes()}"
        rows = "; ".join(f"{n} at knot {k} (t = {self.knots[k].time_s:.2f} s) by {a:.3g}"
                         for k, n, a in self.violated[:worst])
        return (f"trajopt: FAILED after {self.total_solve_s:.1f} s ({self.status.describe()}), {tail}; "
                + (f"{len(self.violated)} knot row(s) violated, worst: {rows}" if rows else "no knot row violated")
                + self._notes())

    def summary(self) -> dict:
        """The trajopt numbers of ``summary.json``."""
        return {"method": "trajopt", "trajopt_formulation": self.formulation,
                "trajopt_solver": self.solver.value, "knots": self.knots_used,
                "control_points": self.control_points,
                "solve_s": self.total_solve_s, "build_s": self.build_s,
                "warm_start_s": self.warm_start_s, "evaluations": self.evaluations, "attempts": self.attempts,
                "solution_result": self.status.describe(), "cost_terms": self.cost_terms,
                "min_cop_support_margin_m": self.min_cop_support_margin_m,
                "peak_torque_ratio": self.peak_torque_ratio, "initial_grip_offset_m": self.initial_grip_offset_m,
                "free_stance": self.options.free_stance, "stance_offset_m": self.stance_offset_m,
                "violated_knot_rows": violated_rows(self.violated),
                "torque_recompute_change": self.torque_recompute_change,
                "strength_check": None if self.strength_check is None else self.strength_check.summary(),
                "dense_check": None if self.dense is None else self.dense.summary(),
                "knot_fallback": None if self.knot_fallback is None else self.knot_fallback.summary(),
                "point_refinement": None if self.refinement is None else self.refinement.summary()}
