"""The revised NIOSH lifting equation: recommended weight limit and lifting index of a lift.

    RWL = LC x HM x VM x DM x AM x FM x CM,        LI = load / RWL

Sources
-------
- Waters TR, Putz-Anderson V, Garg A, Fine LJ (1993). Revised NIOSH equation for the design
  and evaluation of manual lifting tasks. *Ergonomics* 36(7):749-776.
- Waters TR, Putz-Anderson V, Garg A (1994). *Applications Manual for the Revised NIOSH
  Lifting Equation*. DHHS (NIOSH) Publication No. 94-110 (revised 9/2021, whose foreword
  states the formulas, multipliers and limitations are identical to the 1994 manual). Page
  numbers below are the printed pages of the 2021 revision.

  * multiplier formulas and load constant: the table under section 1.3 (p. 7);
  * limits of H, V, D, A and F: sections 1.3.1.2 to 1.3.5.4 (pp. 8-15);
  * frequency multiplier: Table 5 (p. 15); coupling multiplier: Table 7 (p. 17).

The cells of Tables 5 and 7 below were checked against a double-transcribed, reconciled copy
of the tables (the nbarr1/ErgonomicTool repository, ``methods/rnle/transcription/``) and
agree with several independent implementations; they were not read off a scan of the printed
page in this project.

Units
-----
Inputs are SI (m, deg, kg, lifts/min). The equation's own unit is the centimetre: lengths are
converted to cm inside and every cm quantity is named so. :data:`US_CUSTOMARY` (inches,
pounds) exists only to check the Applications Manual's worked examples, which are printed in
US units; the metric and US constants are not exact conversions of each other (23 kg against
51 lb = 23.13 kg), so the two systems give slightly different limits for one task.

Interpretations where the source leaves room (stated so a reader can disagree):
- FM is read with V at the *origin* for both ends (p. 15: "the vertical location (V) of the
  hands at the origin"); CM with V at the end being evaluated (Example 4's worksheet).
- F between table rows is interpolated linearly (p. 7); F < 0.2 lifts/min is set to 0.2
  (p. 14); F above the last non-zero row of its column gives FM = 0 ("lifting above the
  maximum frequency results in a RWL of 0.0", p. 15) -- no ramp into the 0.00 cells.
- Multipliers are computed from the formulas, unrounded ("each multiplier should be computed
  from the appropriate formula", p. 7); the manual's worksheets round them to two decimals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..body.geometry import body_geometry
from ..choices import Choice
from ..errors import InputError, check_range
# The conditions live with the task (a task file's [niosh]); re-exported here with the equation.
from ..tasks.schema import Coupling, LiftingConditions, LiftingDuration, Task

M_TO_CM = 100.0


class LiftEnd(Choice, field="niosh.end", noun="end of the lift"):
    """Which end of the lift an RWL belongs to."""

    ORIGIN = "origin"
    DESTINATION = "destination"


@dataclass(frozen=True)
class EquationUnits:
    """Constants and limits of the equation in one unit system (Applications Manual p. 7 and
    sections 1.3.1-1.3.4). Lengths in ``length_unit``, the load constant in ``mass_unit``."""

    name: str
    length_unit: str
    mass_unit: str
    load_constant: float  # LC
    h_min: float  # HM = h_min / H; H below it counts as h_min (HM = 1)
    h_max: float  # H above it: HM = 0
    v_optimum: float  # VM = 1 - vm_slope |V - v_optimum|
    vm_slope: float
    v_max: float  # V above it (upper limit of vertical reach): VM = 0
    d_min: float  # DM = 0.82 + dm_coefficient / D; D below it counts as d_min
    d_max: float  # D above it: DM = 0
    dm_coefficient: float
    v_table_split: float  # Tables 5 and 7: columns V < split and V >= split


#: Metric form (cm, kg), the one :func:`niosh_lifting_equation` uses.
METRIC = EquationUnits(name="metric", length_unit="cm", mass_unit="kg", load_constant=23.0,
                       h_min=25.0, h_max=63.0, v_optimum=75.0, vm_slope=0.003, v_max=175.0,
                       d_min=25.0, d_max=175.0, dm_coefficient=4.5, v_table_split=75.0)
#: US customary form (in, lb); only for checking the manual's worked examples.
US_CUSTOMARY = EquationUnits(name="US customary", length_unit="in", mass_unit="lb",
                             load_constant=51.0, h_min=10.0, h_max=25.0, v_optimum=30.0,
                             vm_slope=0.0075, v_max=70.0, d_min=10.0, d_max=70.0,
                             dm_coefficient=1.8, v_table_split=30.0)

#: AM = 1 - AM_SLOPE_PER_DEG x A for 0 <= A <= 135 deg, 0 above (p. 7; section 1.3.4.2).
AM_SLOPE_PER_DEG = 0.0032
A_MAX_DEG = 135.0
#: Frequencies below this are set to it (section 1.3.5.3, p. 14; Table 5 footnote).
F_MIN_LIFTS_PER_MIN = 0.2

#: Applications Manual Table 5 (p. 15), frequency multiplier. Rows: lifts/min (the first row
#: is "<= 0.2"; above 15 every cell is 0.00). Columns: (duration, V below the split?).
FM_TABLE_FREQUENCIES_PER_MIN = np.array([0.2, 0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15],
                                        dtype=float)
FM_TABLE = {
    (LiftingDuration.SHORT, True): (1.00, .97, .94, .91, .88, .84, .80, .75, .70, .60, .52, .45, .41,
                                    .37, .00, .00, .00),
    (LiftingDuration.SHORT, False): (1.00, .97, .94, .91, .88, .84, .80, .75, .70, .60, .52, .45, .41,
                                     .37, .34, .31, .28),
    (LiftingDuration.MODERATE, True): (.95, .92, .88, .84, .79, .72, .60, .50, .42, .35, .30, .26, .00,
                                       .00, .00, .00, .00),
    (LiftingDuration.MODERATE, False): (.95, .92, .88, .84, .79, .72, .60, .50, .42, .35, .30, .26, .23,
                                        .21, .00, .00, .00),
    (LiftingDuration.LONG, True): (.85, .81, .75, .65, .55, .45, .35, .27, .22, .18, .00, .00, .00, .00,
                                   .00, .00, .00),
    (LiftingDuration.LONG, False): (.85, .81, .75, .65, .55, .45, .35, .27, .22, .18, .15, .13, .00, .00,
                                    .00, .00, .00),
}
#: Applications Manual Table 7 (p. 17), coupling multiplier: (V below the split, V at or above).
CM_TABLE = {Coupling.GOOD: (1.00, 1.00), Coupling.FAIR: (0.95, 1.00), Coupling.POOR: (0.90, 0.90)}

#: Input ranges (physical plausibility, not the equation's limits, which give zeros instead).
LENGTH_RANGE_M = (0.0, 10.0)
ANGLE_RANGE_DEG = (0.0, 180.0)
LOAD_RANGE_KG = (0.0, 1000.0)
#: Below this horizontal reach (m) the asymmetry angle is undefined and taken as 0.
MIN_REACH_FOR_ANGLE_M = 1e-6


@dataclass(frozen=True)
class LiftGeometry:
    """Where the hands are at the origin and destination of a lift (SI).

    ``horizontal_*_m`` is H: the horizontal distance from the midpoint between the inner ankle
    bones to the grip midpoint; ``vertical_*_m`` is V: the grip midpoint's height above the
    floor; ``asymmetry_*_deg`` is A: the angle of that horizontal line from the mid-sagittal
    plane. The vertical travel D is |V_destination - V_origin| (section 1.3.3.1)."""

    horizontal_origin_m: float
    vertical_origin_m: float
    horizontal_destination_m: float
    vertical_destination_m: float
    asymmetry_origin_deg: float = 0.0
    asymmetry_destination_deg: float = 0.0

    def __post_init__(self):
        for name in ("horizontal_origin_m", "vertical_origin_m", "horizontal_destination_m",
                     "vertical_destination_m"):
            object.__setattr__(self, name, check_range(f"niosh.{name}", getattr(self, name),
                                                       *LENGTH_RANGE_M, "m"))
        for name in ("asymmetry_origin_deg", "asymmetry_destination_deg"):
            object.__setattr__(self, name, check_range(f"niosh.{name}", getattr(self, name),
                                                       *ANGLE_RANGE_DEG, "deg"))

    @property
    def vertical_travel_m(self) -> float:
        """D (m): vertical distance the hands travel between origin and destination."""
        return abs(self.vertical_destination_m - self.vertical_origin_m)


@dataclass(frozen=True)
class NioshMultipliers:
    """The six multipliers (dimensionless) at one end of the lift."""

    horizontal: float  # HM
    vertical: float  # VM
    distance: float  # DM
    asymmetric: float  # AM
    frequency: float  # FM
    coupling: float  # CM

    @property
    def product(self) -> float:
        return (self.horizontal * self.vertical * self.distance * self.asymmetric * self.frequency
                * self.coupling)


@dataclass(frozen=True)
class NioshLiftingResult:
    """RWL (kg) and LI at both ends of a lift; ``governing`` is the end with the lower RWL
    (the one that assesses the lift when control is needed at the destination, p. 21).
    An LI is ``inf`` where the RWL is 0 (some variable outside the equation's limits)."""

    load_kg: float
    geometry: LiftGeometry
    conditions: LiftingConditions
    origin: NioshMultipliers
    destination: NioshMultipliers
    rwl_origin_kg: float
    rwl_destination_kg: float
    lifting_index_origin: float
    lifting_index_destination: float
    governing: LiftEnd

    @property
    def rwl_kg(self) -> float:
        """The governing (lower) recommended weight limit (kg)."""
        return min(self.rwl_origin_kg, self.rwl_destination_kg)

    @property
    def lifting_index(self) -> float:
        """The governing (higher) lifting index."""
        return max(self.lifting_index_origin, self.lifting_index_destination)

    def rwl_at(self, end: LiftEnd) -> float:
        return self.rwl_origin_kg if end is LiftEnd.ORIGIN else self.rwl_destination_kg

    def lifting_index_at(self, end: LiftEnd) -> float:
        return self.lifting_index_origin if end is LiftEnd.ORIGIN else self.lifting_index_destination

    def zero_multipliers(self, end: LiftEnd) -> tuple[str, ...]:
        """Why the RWL at ``end`` is 0: each zero multiplier with the variable beyond its
        limit, e.g. ``"HM = 0: H 76 cm > 63 cm"`` (metric limits, lengths in cm)."""
        g, c, u = self.geometry, self.conditions, METRIC
        origin = end is LiftEnd.ORIGIN
        m = self.origin if origin else self.destination
        h_cm = M_TO_CM * (g.horizontal_origin_m if origin else g.horizontal_destination_m)
        v_cm = M_TO_CM * (g.vertical_origin_m if origin else g.vertical_destination_m)
        a_deg = g.asymmetry_origin_deg if origin else g.asymmetry_destination_deg
        v_origin_cm = M_TO_CM * g.vertical_origin_m
        reasons = []
        if m.horizontal == 0.0:
            reasons.append(f"HM = 0: H {h_cm:.0f} cm > {u.h_max:g} cm")
        if m.vertical == 0.0:
            reasons.append(f"VM = 0: V {v_cm:.0f} cm > {u.v_max:g} cm")
        if m.distance == 0.0:
            reasons.append(f"DM = 0: D {M_TO_CM * g.vertical_travel_m:.0f} cm > {u.d_max:g} cm")
        if m.asymmetric == 0.0:
            reasons.append(f"AM = 0: A {a_deg:.0f} deg > {A_MAX_DEG:g} deg")
        if m.frequency == 0.0:
            side = "<" if v_origin_cm < u.v_table_split else ">="
            reasons.append(f"FM = 0: F {c.frequency_lifts_per_min:g} lifts/min > "
                           f"{max_frequency_lifts_per_min(c.duration, v_origin_cm):g} lifts/min for "
                           f"{c.duration.value} duration, V origin {side} {u.v_table_split:g} cm")
        return tuple(reasons)

    def describe(self) -> str:
        """One line for the console: the governing RWL and LI, or, where an RWL is 0, which
        multiplier is zero and why (the LI is then undefined, never printed as inf)."""
        zero = [end for end in LiftEnd if self.rwl_at(end) == 0.0]
        if not zero:
            return (f"NIOSH lifting equation: RWL {self.rwl_kg:.1f} kg ({self.governing.value} governs), "
                    f"LI {self.lifting_index:.2f}")
        why = " and ".join(f"the {end.value} ({', '.join(self.zero_multipliers(end))})" for end in zero)
        rest = "".join(f"; {end.value}: RWL {self.rwl_at(end):.1f} kg, LI {self.lifting_index_at(end):.2f}"
                       for end in LiftEnd if end not in zero)
        return f"NIOSH lifting equation: RWL 0 kg at {why}, beyond the equation's limits: LI undefined{rest}"

    def to_dict(self) -> dict:
        """JSON-ready dict (enums as their values, infinite LIs as None, ``zero_multipliers``
        as :meth:`zero_multipliers` per end)."""
        def finite(x):
            return x if math.isfinite(x) else None
        return {
            "load_kg": self.load_kg,
            "geometry": {**asdict(self.geometry), "vertical_travel_m": self.geometry.vertical_travel_m},
            "conditions": {"frequency_lifts_per_min": self.conditions.frequency_lifts_per_min,
                           "duration": self.conditions.duration.value,
                           "coupling": self.conditions.coupling.value},
            "multipliers_origin": asdict(self.origin),
            "multipliers_destination": asdict(self.destination),
            "rwl_origin_kg": self.rwl_origin_kg,
            "rwl_destination_kg": self.rwl_destination_kg,
            "lifting_index_origin": finite(self.lifting_index_origin),
            "lifting_index_destination": finite(self.lifting_index_destination),
            "rwl_kg": self.rwl_kg,
            "lifting_index": finite(self.lifting_index),
            "governing": self.governing.value,
            "zero_multipliers": {end.value: list(self.zero_multipliers(end)) for end in LiftEnd},
        }


# --- multipliers (lengths in the unit system's own unit, cm for METRIC) -----------------------

def horizontal_multiplier(h: float, units: EquationUnits = METRIC) -> float:
    """HM = h_min / H (25/H, H in cm); 1 for H below 25 cm, 0 above 63 cm."""
    if h > units.h_max:
        return 0.0
    return units.h_min / max(h, units.h_min)


def vertical_multiplier(v: float, units: EquationUnits = METRIC) -> float:
    """VM = 1 - 0.003 |V - 75| (V in cm, floor to 175 cm); 0 above 175 cm."""
    if v > units.v_max:
        return 0.0
    return 1.0 - units.vm_slope * abs(v - units.v_optimum)


def distance_multiplier(d: float, units: EquationUnits = METRIC) -> float:
    """DM = 0.82 + 4.5/D (D in cm); D below 25 cm counts as 25 (DM = 1), 0 above 175 cm."""
    if d > units.d_max:
        return 0.0
    return 0.82 + units.dm_coefficient / max(d, units.d_min)


def asymmetric_multiplier(a_deg: float) -> float:
    """AM = 1 - 0.0032 A (A in deg, 0 to 135); 0 above 135 deg."""
    if a_deg > A_MAX_DEG:
        return 0.0
    return 1.0 - AM_SLOPE_PER_DEG * a_deg


def max_frequency_lifts_per_min(duration: LiftingDuration | str, v_origin: float,
                                units: EquationUnits = METRIC) -> float:
    """The highest frequency (lifts/min) of Table 5 with FM > 0 for the duration and the
    origin's V (cm for METRIC): the last non-zero row of its column."""
    column = np.asarray(FM_TABLE[(LiftingDuration.parse(duration), v_origin < units.v_table_split)])
    return float(FM_TABLE_FREQUENCIES_PER_MIN[column > 0.0][-1])


def frequency_multiplier(frequency_lifts_per_min: float, duration: LiftingDuration | str, v_origin: float,
                         units: EquationUnits = METRIC) -> float:
    """FM from Table 5, linear between rows; ``v_origin`` (cm for METRIC) picks the column."""
    column = np.asarray(FM_TABLE[(LiftingDuration.parse(duration), v_origin < units.v_table_split)])
    nonzero = column > 0.0
    f = max(frequency_lifts_per_min, F_MIN_LIFTS_PER_MIN)
    if f > max_frequency_lifts_per_min(duration, v_origin, units):
        return 0.0  # above the column's maximum frequency (p. 15): no ramp into the 0.00 cells
    return float(np.interp(f, FM_TABLE_FREQUENCIES_PER_MIN[nonzero], column[nonzero]))


def coupling_multiplier(coupling: Coupling | str, v: float, units: EquationUnits = METRIC) -> float:
    """CM from Table 7 for the coupling class and the hands' height V (cm for METRIC)."""
    below, above = CM_TABLE[Coupling.parse(coupling)]
    return below if v < units.v_table_split else above


def multipliers_at(h: float, v: float, v_origin: float, d: float, a_deg: float,
                   conditions: LiftingConditions, units: EquationUnits = METRIC) -> NioshMultipliers:
    """The six multipliers at one end of a lift; lengths in ``units.length_unit``."""
    return NioshMultipliers(
        horizontal=horizontal_multiplier(h, units), vertical=vertical_multiplier(v, units),
        distance=distance_multiplier(d, units), asymmetric=asymmetric_multiplier(a_deg),
        frequency=frequency_multiplier(conditions.frequency_lifts_per_min, conditions.duration, v_origin, units),
        coupling=coupling_multiplier(conditions.coupling, v, units))


def recommended_weight_limit(multipliers: NioshMultipliers, units: EquationUnits = METRIC) -> float:
    """RWL = LC x (product of the multipliers), in ``units.mass_unit`` (kg for METRIC)."""
    return units.load_constant * multipliers.product


def niosh_lifting_equation(geometry: LiftGeometry, conditions: LiftingConditions,
                           load_kg: float) -> NioshLiftingResult:
    """RWL (kg) and LI at the origin and destination of a lift (metric equation)."""
    load_kg = check_range("niosh.load_kg", load_kg, *LOAD_RANGE_KG, "kg")
    v_origin_cm = geometry.vertical_origin_m * M_TO_CM
    d_cm = geometry.vertical_travel_m * M_TO_CM
    ends = {}
    for end, h_m, v_m, a_deg in (
            (LiftEnd.ORIGIN, geometry.horizontal_origin_m, geometry.vertical_origin_m,
             geometry.asymmetry_origin_deg),
            (LiftEnd.DESTINATION, geometry.horizontal_destination_m, geometry.vertical_destination_m,
             geometry.asymmetry_destination_deg)):
        m = multipliers_at(h_m * M_TO_CM, v_m * M_TO_CM, v_origin_cm, d_cm, a_deg, conditions)
        rwl = recommended_weight_limit(m)
        ends[end] = (m, rwl, load_kg / rwl if rwl > 0.0 else math.inf)
    (m_o, rwl_o, li_o), (m_d, rwl_d, li_d) = ends[LiftEnd.ORIGIN], ends[LiftEnd.DESTINATION]
    return NioshLiftingResult(
        load_kg=load_kg, geometry=geometry, conditions=conditions, origin=m_o, destination=m_d,
        rwl_origin_kg=rwl_o, rwl_destination_kg=rwl_d, lifting_index_origin=li_o,
        lifting_index_destination=li_d,
        governing=LiftEnd.ORIGIN if rwl_o <= rwl_d else LiftEnd.DESTINATION)


# --- geometry of a task ---------------------------------------------------------------------

def _grip_midpoint_W(task: Task, box_position_m, yaw_deg: float) -> np.ndarray:
    """Midpoint of the two grips in W (m) for the box centre at ``box_position_m`` yawed by
    ``yaw_deg`` about the vertical."""
    p_BoxGrip = 0.5 * (np.asarray(task.load.p_BoxHandleR, float) + np.asarray(task.load.p_BoxHandleL, float))
    psi = math.radians(yaw_deg)
    R_WB = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0],
                     [0.0, 0.0, 1.0]])
    return np.asarray(box_position_m, float) + R_WB @ p_BoxGrip


def _reach(p_WGrip: np.ndarray, p_WAnkles: np.ndarray) -> tuple[float, float]:
    """H (m) and A (deg): horizontal distance and angle from the mid-sagittal (x-z) plane."""
    dx, dy = p_WGrip[0] - p_WAnkles[0], p_WGrip[1] - p_WAnkles[1]
    h = math.hypot(dx, dy)
    a = 0.0 if h < MIN_REACH_FOR_ANGLE_M else abs(math.degrees(math.atan2(dy, dx)))
    return h, a


def lift_geometry_from_task(task: Task) -> LiftGeometry:
    """H, V and A at the start (origin) and end (destination) of a task's box path.

    Approximations: the hands are at the grip midpoint of the box handles (the manual's
    "mid-point of the hand grasps"); the midpoint between the inner ankle bones is the ankle
    joints' midpoint, ``heel_behind_ankle_m`` ahead of the heels on the mid-line (y = 0) --
    the feet stay fixed and face +x, so the mid-sagittal plane is W's x-z plane (the manual's
    "neutral body posture", section 1.3.1.1); V is measured from the workstation floor. A step
    or carry task's destination is measured from the ankles where its walk ends."""
    bg = body_geometry(task.subject, task.table)
    floor_z = task.workstation.floor_height_m
    p_WAnkles = np.array([bg.heel_behind_ankle_m, 0.0, floor_z])
    grip_o = _grip_midpoint_W(task, task.start_box_position_m, 0.0)
    grip_d = _grip_midpoint_W(task, task.end_box_position_m, task.twist_deg)
    h_o, a_o = _reach(grip_o, p_WAnkles)
    # A step or carry task sets the box down where the walk ends, distance_m further along x.
    walked = np.array([0.0 if task.walk is None else task.walk.distance_m, 0.0, 0.0])
    h_d, a_d = _reach(grip_d, p_WAnkles + walked)
    v_o, v_d = grip_o[2] - floor_z, grip_d[2] - floor_z
    if v_o < 0.0 or v_d < 0.0:
        raise InputError("niosh.vertical_m", f"grip midpoint below the floor (V = {min(v_o, v_d):.3f} m)",
                         "0 m or above")
    return LiftGeometry(horizontal_origin_m=h_o, vertical_origin_m=v_o, horizontal_destination_m=h_d,
                        vertical_destination_m=v_d, asymmetry_origin_deg=a_o, asymmetry_destination_deg=a_d)


def niosh_lifting_equation_for_task(task: Task, conditions: LiftingConditions | None = None) -> NioshLiftingResult:
    """The lifting equation for a task's box path and load mass, with the task's ``[niosh]``
    frequency, duration and coupling unless ``conditions`` replaces them."""
    return niosh_lifting_equation(lift_geometry_from_task(task), task.niosh if conditions is None else conditions,
                                  task.load.mass_kg)
