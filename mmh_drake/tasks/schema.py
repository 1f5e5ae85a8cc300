"""The typed task: frozen dataclasses of one manual-material-handling job, and their ranges.

A task says who (subject), what (load), where from and to (box positions, workstation)
and how fast (duration, frames). Task files (packaged ones in ``mmh_drake/data/tasks/``)
are read and validated by :mod:`mmh_drake.tasks.loader`; programmatic variants go through
the same validation (:mod:`mmh_drake.tasks.variants`).

Frames and conventions
----------------------
World W: x forward, y left, z up, origin on the floor midway between the heels; the feet
stay fixed. Box positions are the box's geometric centre in W (m). The box frame B has
its origin at that centre, x along the box depth (away from the worker), y along the
width (to the worker's left, the handle-to-handle direction), z up. At the start the box
is aligned with W (yaw 0); it ends yawed by ``twist_deg`` about the vertical (positive
to the worker's left, counter-clockwise seen from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..body.anthropometry import Subject, Table
from ..choices import Choice
from ..errors import check_range
from .walk import WALKING_KINDS, Walk

KINDS = ("lift", "twist") + WALKING_KINDS
#: Original normalisation of the trial time (dissertation, section 4.1.1); 100 for the
#: lift with a step (and a carry) as for the twist.
DEFAULT_FRAMES = {"lift": 50, "twist": 100, "step": 100, "carry": 100}
FRAMES_RANGE = (10, 2000)
DURATION_RANGE_S = (0.2, 20.0)
TWIST_RANGE_DEG = (-90.0, 90.0)
LOAD_MASS_RANGE_KG = (0.01, 100.0)
BOX_SIZE_RANGE_M = (0.02, 2.0)
CLEARANCE_RANGE_M = (0.0, 0.5)
BALANCE_MARGIN_RANGE_M = (0.0, 0.2)
POSITION_RANGE_M = (-5.0, 5.0)
LB_TO_KG = 0.45359237  # exact, international avoirdupois pound
SHOULDER_ANGLES = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation")
SOLVERS = ("snopt", "ipopt")
#: Geometric slack (m) when deciding whether a box touches (allowed) or penetrates.
CONTACT_TOL_M = 1e-3
#: A handle may stick out of the box by this much (m) beyond its faces.
HANDLE_OUTSIDE_BOX_M = 0.05
#: Start and end box centres must be at least this far apart (m).
MIN_TRAVEL_M = 0.01

#: Lifting frequency a task may give (lifts/min): the range of the revised NIOSH lifting
#: equation's frequency table (Applications Manual Table 5, p. 15), whose first row is
#: "<= 0.2" and whose every cell above 15 lifts/min is 0.00.
NIOSH_FREQUENCY_RANGE_LIFTS_PER_MIN = (0.0, 15.0)
#: What the equation's functions accept (physical plausibility; above the table they give FM = 0).
LIFTING_FREQUENCY_RANGE_LIFTS_PER_MIN = (0.0, 60.0)

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Load:
    """The box: mass (kg), size (m) as (depth_x, width_y, height_z) in the box frame B,
    and the two grip points (hand centres of mass on the handles) in B (m)."""

    mass_kg: float
    size_m: Vec3
    p_BoxHandleR: Vec3
    p_BoxHandleL: Vec3


@dataclass(frozen=True)
class Platform:
    """A platform or shelf top: a solid block of size (depth_x, width_y, thickness_z) (m)
    in its own frame P, yawed by ``yaw_deg`` about the vertical, whose top-surface centre
    is ``top_centre_m`` in W. A platform standing on the floor has thickness = top height;
    a table or shelf top is a thin slab (its legs or brackets are not modelled)."""

    top_centre_m: Vec3
    size_m: Vec3
    yaw_deg: float = 0.0

    @property
    def top_z_m(self) -> float:
        return self.top_centre_m[2]

    @property
    def centre_m(self) -> np.ndarray:
        """Geometric centre of the block in W (m)."""
        return np.asarray(self.top_centre_m) - [0.0, 0.0, 0.5 * self.size_m[2]]

    @property
    def facing_W(self) -> np.ndarray:
        """Unit horizontal vector of P's x axis in W (from the near edge into the platform)."""
        psi = math.radians(self.yaw_deg)
        return np.array([math.cos(psi), math.sin(psi), 0.0])

    @property
    def p_WEdge(self) -> np.ndarray:
        """Midpoint of the near top edge (the edge a box is lifted over) in W (m)."""
        return np.asarray(self.top_centre_m) - 0.5 * self.size_m[0] * self.facing_W

    @property
    def edge_x_m(self) -> float:
        """Distance of the near edge from the W origin along the facing direction (m)."""
        return float(self.p_WEdge @ self.facing_W)

    edge_z_m = top_z_m  # the near edge is at the top surface


@dataclass(frozen=True)
class Workstation:
    """The floor height (m, in W) and an optional platform/shelf the box goes to."""

    floor_height_m: float = 0.0
    platform: Platform | None = None


@dataclass(frozen=True)
class DondersSurface:
    """Second-order Donders surface of the upper-arm rotation vector (Hore et al. 1992,
    as used in the dissertation's eq. 2.1): r_x = a + b r_y + c r_z + d r_y^2 + e r_y r_z
    + f r_z^2, with r = angle * unit axis (rad) relative to the arm hanging; r_x torsional,
    r_y vertical, r_z horizontal component. ``e`` is the twist score."""

    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0
    e: float = 0.0
    f: float = 0.0


class ShoulderLawForm(Choice, field="listing_law.form", noun="shoulder law"):
    """Which law ties each shoulder's axial rotation to its other two angles."""

    LISTING_PLANE = "listing-plane"  # no torsion: the rotation vector lies in Listing's plane
    LINEAR = "linear"  # the original's eq. 3.7 as implemented: dependent = slope * independent + intercept
    DONDERS = "donders"  # the quadratic Donders surface of :class:`DondersSurface`


@dataclass(frozen=True)
class ListingLaw:
    """The shoulder law of both arms (task section ``[listing_law]``).

    Default, ``LISTING_PLANE``: Listing's law as the original states it (dissertation
    section 2.1.1.2 and eq. 3.7's text: rotation vectors that describe arm positions
    relative to a reference position are confined to a plane, Tweed & Vilis 1990): the
    upper arm's rotation vector relative to the hanging arm has no component about the
    hanging arm's long axis, i.e. the Donders surface with all coefficients zero. The
    earlier default, ``rotation = 0 * flexion + 0``, is not that plane: flexion combined
    with abduction then carries a torsion off the plane (13.6 degrees on
    ``twist_fast_10lb``). ``LINEAR``: ``dependent = slope * independent + intercept``
    (angles in rad, intercept given in deg; the dissertation fitted slope and intercept but
    reports no values). ``DONDERS``: the surface ``donders``.
    """

    dependent: str = "shoulder_rotation"
    independent: str = "shoulder_flexion"
    slope: float = 0.0
    intercept_deg: float = 0.0
    enabled: bool = True
    donders: DondersSurface | None = None
    form: ShoulderLawForm = ShoulderLawForm.LISTING_PLANE

    @property
    def intercept_rad(self) -> float:
        return math.radians(self.intercept_deg)

    @property
    def surface(self) -> DondersSurface | None:
        """The Donders surface the law imposes (all zeros for Listing's plane), or None for
        the linear law."""
        if self.form is ShoulderLawForm.LINEAR:
            return None
        return self.donders if self.form is ShoulderLawForm.DONDERS else DondersSurface()


class Method(Choice, field="solver.method", noun="method"):
    """How a task's motion is predicted (task ``[solver] method``)."""

    FRAME_IK = "frame-ik"  # the original's per-frame inverse kinematics along a planned box path
    TRAJOPT = "trajopt"  # the whole lift as one optimal control problem (mmh_drake.trajopt)


class Technique(Choice, field="solver.technique", noun="technique"):
    """Lifting technique (task ``[solver] technique``; used by trajopt): ``free`` lets the
    optimisation choose; ``squat`` and ``stoop`` constrain the pickup posture region."""

    FREE = "free"
    SQUAT = "squat"
    STOOP = "stoop"


@dataclass(frozen=True)
class SolverOptions:
    """Options of the solve: ``method`` and ``technique`` choose how the motion is made;
    the rest are the per-frame inverse-kinematics solver's settings."""

    name: str = "snopt"
    feasibility_tolerance: float = 1e-6
    optimality_tolerance: float = 1e-6
    max_iterations: int = 1000
    max_retries: int = 3
    keep_going: bool = False
    method: Method = Method.FRAME_IK
    technique: Technique = Technique.FREE


class LiftingDuration(Choice, field="niosh.duration", noun="lifting duration"):
    """Duration category of continuous lifting (Applications Manual section 1.3.5.2, pp. 13-14)."""

    SHORT = "short"  # <= 1 h, then recovery >= 1.0 x work time
    MODERATE = "moderate"  # > 1 h and <= 2 h, then recovery >= 0.3 x work time
    LONG = "long"  # > 2 h and <= 8 h with standard rest allowances


class Coupling(Choice, field="niosh.coupling", noun="coupling"):
    """Hand-to-object coupling classification (Applications Manual Table 6, p. 17)."""

    GOOD = "good"
    FAIR = "fair"
    POOR = "poor"


@dataclass(frozen=True)
class LiftingConditions:
    """How often, how long and with what grip a lift is done, for the revised NIOSH lifting
    equation (:mod:`mmh_drake.analysis.niosh_lifting_equation`): frequency (lifts/min, the
    average over 15 min), duration category and coupling (strings are parsed). Here, not in
    the analysis package, because a task (``[niosh]``) holds them."""

    frequency_lifts_per_min: float
    duration: LiftingDuration = LiftingDuration.SHORT
    coupling: Coupling = Coupling.FAIR

    def __post_init__(self):
        object.__setattr__(self, "frequency_lifts_per_min",
                           check_range("niosh.frequency_lifts_per_min", self.frequency_lifts_per_min,
                                       *LIFTING_FREQUENCY_RANGE_LIFTS_PER_MIN, "lifts/min"))
        object.__setattr__(self, "duration", LiftingDuration.parse(self.duration))
        object.__setattr__(self, "coupling", Coupling.parse(self.coupling))


#: A task's ``[niosh]`` when the file gives none (or a key of it): the original experiment's
#: lifts -- single lifts, a few per session, of a box with handles (see the comments of
#: ``mmh_drake/data/tasks/base/original.toml``, which states them with their sources).
#: - frequency 0.2 lifts/min: "for lifting less frequently than once per 5 minutes, set
#:   F = .2 lifts/minute" (Applications Manual section 1.3.5.3, p. 14);
#: - duration short: a session of a few lifts is well under 1 h of lifting (section 1.3.5.2);
#: - coupling good: a container with handles (Table 6, p. 17; the handles' dimensions are not
#:   reported, so "of optimal design" is an assumption).
#: With these, FM = CM = 1: the RWL is limited by the geometry alone.
TASK_LIFTING_CONDITIONS = LiftingConditions(0.2, LiftingDuration.SHORT, Coupling.GOOD)


@dataclass(frozen=True)
class Task:
    """One validated task. Lengths in m, angles in deg, times in s, in W (see module doc)."""

    name: str
    kind: str
    subject: Subject
    table: Table
    load: Load
    start_box_position_m: Vec3
    end_box_position_m: Vec3
    duration_s: float
    frames: int
    twist_deg: float = 0.0
    workstation: Workstation = field(default_factory=Workstation)
    clearance_m: float = 0.05
    balance_margin_m: float = 0.02
    listing_law: ListingLaw = field(default_factory=ListingLaw)
    solver: SolverOptions = field(default_factory=SolverOptions)
    niosh: LiftingConditions = TASK_LIFTING_CONDITIONS
    description: str = ""
    source: str = ""
    #: The walk between lift and set-down of a step or carry task (None for lift and twist).
    #: Then ``duration_s`` is the time of the two handling phases together (lift to the
    #: carrying hold, and set-down from it); the walk takes the gait plan's time.
    walk: Walk | None = None

    @property
    def walks(self) -> bool:
        """Whether the task walks (kind step or carry)."""
        return self.kind in WALKING_KINDS

    @property
    def default_frames(self) -> int:
        """The original normalisation: 50 frames for a lift, 100 for a twist."""
        return DEFAULT_FRAMES[self.kind]

    @property
    def twist_rad(self) -> float:
        return math.radians(self.twist_deg)


