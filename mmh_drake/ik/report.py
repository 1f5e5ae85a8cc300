"""What a solved (or failed) IK frame reports, checked independently of the solver."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from ..errors import SolverError


class FrameOutcome(Enum):
    """How a frame ended."""

    SOLVED = "solved"  # the solver succeeded and every independent check passed
    #: Every independent check passed, but SNOPT could not certify optimality at the
    #: precision of the distances, even after a restart: kept, and labelled.
    FEASIBLE_UNCERTIFIED = "accepted feasible, optimality not certified"
    FAILED = "failed"


@dataclass(frozen=True)
class FrameReport:
    """Outcome of one frame: lengths in m, angles in rad, times in ms.

    ``violated`` lists (constraint name, amount) with the amount in the constraint's unit
    (m for grips, feet, clearance and balance; rad for joint limits and Listing's law).
    ``active`` names the inequality constraints within 1 mm / 1 mrad of their bound;
    ``attempts`` counts the solves tried, ``solve_ms`` sums their time, ``guess`` names the
    initial guess of the reported (accepted or least violating) attempt; ``solver_info`` is
    SNOPT's INFO code of a solver failure (None otherwise)."""

    index: int
    success: bool
    solution_result: str
    hand_error_m: float
    min_clearance_m: float
    closest_pair: str
    com_margin_m: float
    box_platform_m: float
    active: tuple[str, ...] = ()
    violated: tuple[tuple[str, float], ...] = ()
    solve_ms: float = 0.0
    attempts: int = 1
    guess: str = "warm start"
    outcome: FrameOutcome = FrameOutcome.SOLVED
    solver_info: int | None = None

    def describe(self) -> str:
        if self.success:
            return f"frame {self.index}: ok"
        viol = ", ".join(f"{n} by {a:.3g}" for n, a in self.violated) or "none reported"
        return f"frame {self.index}: IK failed ({self.solution_result}); violated: {viol}"

    @property
    def worst_violation(self) -> float:
        """The largest finite violated amount (-1 where nothing is violated): of two attempts
        at a frame, the one with the smaller violates least."""
        return max((a for _, a in self.violated if math.isfinite(a)), default=0.0) + (0 if self.violated else -1)

    @property
    def only_solver_failed(self) -> bool:
        """Every independent check passed; only the solver did not report success."""
        return [n for n, _ in self.violated] == ["solver"]


class IKFrameError(SolverError):
    """A frame could not be solved: ``frame`` index, worst ``constraint`` and ``amount``."""

    def __init__(self, report: FrameReport):
        self.report = report
        self.frame = report.index
        self.constraint, self.amount = report.violated[0] if report.violated else ("unknown", float("nan"))
        super().__init__(report.describe() + f" after {report.attempts} attempt(s)")
