"""Locomotion parameters and the footstep plan of a straight walk (pure numpy, no Drake).

Frames and units: W is the world frame (x forward along the line of progression, y left,
z up, origin on the floor midway between the heels at the start). Lengths in m, times in
s, angles in rad, except where a name says otherwise (``..._per_min``, ``V`` in m/min in
the Bruderlin & Calvert formula).

Sources and model choices:

* Step length from speed and stature (Bruderlin, A. & Calvert, T. W. (1989). Goal-directed,
  dynamic animation of human walking. *Computer Graphics (SIGGRAPH '89)* 23(3), 233-242):
  ``step length = sqrt(0.004 V H)``, V in m/min, H in m; step frequency = V / step length
  (steps/min), the relation the original model used (issue 12); check: V = 80 m/min,
  H = 1.75 m gives 0.748 m.
* Default speed :data:`DEFAULT_SPEED_M_PER_S` = 1.3 m/s (78 m/min). Self-selected
  ("comfortable") walking speed of healthy adults under about 60 years is roughly 1.3 to
  1.45 m/s (Bohannon, R. W. (1997). Comfortable and maximum walking speed of adults aged
  20-79 years. *Age and Ageing* 26(1), 15-19; Bohannon, R. W. & Andrews, A. W. (2011).
  Normal walking speed: a descriptive meta-analysis. *Physiotherapy* 97(3), 182-189).
  Taking the low end of that band for a person carrying a box is a model choice: no
  source is used here for the speed of carrying.
* Double support :data:`DOUBLE_SUPPORT_FRACTION` = 0.20 of the gait cycle: two periods of
  about 10 % each at customary speed, stance about 60 % and swing about 40 % of the cycle
  (Perry, J. (1992). *Gait Analysis: Normal and Pathological Function*, SLACK; Perry &
  Burnfield 2nd ed. 2010). Using the same fraction at every speed is a model choice
  (double support shortens as speed rises).

The plan's timing (model choice): both feet stand at the start; every step takes one step
period ``T = 60 / f`` s, made of one double-support period ``DS T`` followed by the swing
``(1 - DS) T`` of the moving foot, so each full gait cycle (two steps, heel strike to heel
strike of one foot) has double support ``DS`` of its duration. The first step (from
standing), the shortened last step and the closing step keep that timing.

Gait initiation and termination (``initiation_s``, ``termination_s`` of
:func:`plan_footsteps`; 0 unless asked for): a walk that must be dynamically balanced cannot
leave one foot 0.1 s after standing still, since the body's weight has to be shifted over the
other foot first, nor stop dead at the closing step's heel strike. Standing before the first
toe off lasts that much longer, and so does the double support after the last heel strike.
People take about 0.5-0.6 s from the first postural adjustment to the first toe off (Jian, Y.,
Winter, D. A., Ishac, M. G. & Gilchrist, L. (1993). Trajectory of the body COG and COP during
initiation and termination of gait. *Gait & Posture* 1(1), 9-22); the defaults of the
trajectory optimization's walk (:data:`INITIATION_S`, :data:`TERMINATION_S`) are model choices
in that range.

Speeding up (``start_step_fractions`` of :func:`plan_footsteps`; none unless asked for): people
reach their steady walking speed within two or three steps from standing (Mann, R. A., Hagy,
J. L., White, V. & Liddell, D. (1979). The initiation of gait. *J Bone Joint Surg Am* 61(2),
232-239; Miller, C. A. & Verstraete, M. C. (1996). Determination of the step duration of gait
initiation using a mechanical energy analysis. *J Biomech* 29(9), 1195-1199). A walk long
enough for that takes its first steps at these fractions of the step length, at the same
step period, and the steady step length after them; a shorter walk (a single step) is
planned as without them. The trajectory optimization's walk uses
:data:`START_STEP_FRACTIONS`, a model choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..body.anthropometry import STATURE_RANGE_M
from ..errors import InputError, check_range

# Bruderlin & Calvert (1989): step length (m) = sqrt(BRUDERLIN_CALVERT_COEFF * V[m/min] * H[m]).
BRUDERLIN_CALVERT_COEFF = 0.004
# Self-selected adult walking speed, low end of ~1.3-1.45 m/s (Bohannon 1997; Bohannon & Andrews 2011).
DEFAULT_SPEED_M_PER_S = 1.3
# Perry (1992): two double-support periods of ~10 % each of the gait cycle at customary speed.
DOUBLE_SUPPORT_FRACTION = 0.20
# Model choices: walking (not running, not shuffling); a carry in a lab or workplace.
SPEED_RANGE_M_PER_S = (0.3, 2.5)
DISTANCE_RANGE_M = (0.05, 100.0)
#: A last step shorter than this fraction of the step length is merged with the one before
#: (model choice: both become equal, between half a step and a step).
MIN_LAST_STEP_FRACTION = 0.5
HALF_STEP_WIDTH_RANGE_M = (0.0, 0.3)
FEET = ("r", "l")  # the order of the columns of feet_in_contact
#: Extra standing before the first toe off and after the last heel strike (s) of a walk that is
#: dynamically balanced (the trajectory optimization's); see the module doc (Jian et al. 1993).
INITIATION_S = 0.5
TERMINATION_S = 0.5
#: Lengths of the first steps of a long enough walk that is dynamically balanced, as fractions
#: of the step length (model choice: steady speed by the third step; see the module doc).
START_STEP_FRACTIONS = (0.6, 0.85)


@dataclass(frozen=True)
class GaitParameters:
    """Locomotion parameters of steady walking at one speed for one stature (SI unless named)."""

    speed_m_per_s: float
    stature_m: float
    step_length_m: float            # heel-to-heel distance along x between successive footprints
    step_frequency_per_min: float   # steps per minute (cadence)
    double_support_fraction: float  # of the gait cycle (two steps), both periods together

    @property
    def step_period_s(self) -> float:
        """Duration of one step (s): one double-support period and one swing."""
        return 60.0 / self.step_frequency_per_min

    @property
    def cycle_duration_s(self) -> float:
        """Duration of one gait cycle (stride, two steps) (s)."""
        return 2.0 * self.step_period_s

    @property
    def double_support_duration_s(self) -> float:
        """Duration of one double-support period (s), half the cycle's double support."""
        return 0.5 * self.double_support_fraction * self.cycle_duration_s

    @property
    def swing_duration_s(self) -> float:
        """Duration of one foot's swing, i.e. the other foot's single support (s)."""
        return self.step_period_s - self.double_support_duration_s


@dataclass(frozen=True)
class Footstep:
    """One footprint: where a foot stands flat and when (heel strike to toe off).

    ``x_m, y_m`` is the heel point on the floor in W, ``yaw_rad`` the foot's long axis about
    W's z (0 = along x). ``step`` 0 is the standing start (both feet); step k >= 1 is the
    k-th step taken.
    """

    step: int
    foot: str  # 'r' or 'l'
    x_m: float
    y_m: float
    yaw_rad: float
    time_on_s: float   # heel strike (plan start for the standing footprints)
    time_off_s: float  # toe off (plan end for the final footprints)

    @property
    def p_WHeel_m(self) -> np.ndarray:
        """Heel point on the floor (3,) in W (m)."""
        return np.array([self.x_m, self.y_m, 0.0])


@dataclass(frozen=True)
class FootstepPlan:
    """A straight walk of ``distance_m`` along W's x, from standing to standing.

    ``footsteps`` are in order of ``time_on_s`` (the two standing footprints first, right
    then left); the walk ends with both feet side by side at x = ``distance_m``.
    """

    gait: GaitParameters
    distance_m: float
    half_step_width_m: float
    start_time_s: float
    end_time_s: float
    footsteps: tuple[Footstep, ...]

    @property
    def steps_taken(self) -> tuple[Footstep, ...]:
        """The footprints of steps 1, 2, ... (without the standing start)."""
        return tuple(f for f in self.footsteps if f.step > 0)

    @property
    def heel_strike_times_s(self) -> np.ndarray:
        """Heel-strike times (s) of steps 1, 2, ..."""
        return np.array([f.time_on_s for f in self.steps_taken])

    def double_support_intervals_s(self) -> np.ndarray:
        """(k, 2) start and end times (s) of the periods when both feet are in contact."""
        return _double_support_intervals(self)

    def swing_intervals_s(self) -> np.ndarray:
        """(k, 2) toe-off and heel-strike times (s) of each step's swing (single support)."""
        return np.array([[self._toe_off_before(f), f.time_on_s] for f in self.steps_taken])

    def _toe_off_before(self, f: Footstep) -> float:
        # The moving foot left its previous footprint (the same foot's, one row earlier).
        prev = [g for g in self.footsteps if g.foot == f.foot and g.time_on_s < f.time_on_s]
        return prev[-1].time_off_s


def _check_foot(field: str, foot: str) -> str:
    if foot not in FEET:
        raise InputError(field, f"{foot!r} is not a foot", "'r' or 'l'")
    return foot


def gait_parameters(speed_m_per_s: float, stature_m: float,
                    double_support_fraction: float = DOUBLE_SUPPORT_FRACTION) -> GaitParameters:
    """Step length (m) and frequency (steps/min) at ``speed_m_per_s`` for ``stature_m``
    (Bruderlin & Calvert 1989); raises InputError for a value out of range."""
    v = check_range("speed_m_per_s", speed_m_per_s, *SPEED_RANGE_M_PER_S, "m/s")
    h = check_range("stature_m", stature_m, *STATURE_RANGE_M, "m")
    ds = check_range("double_support_fraction", double_support_fraction, 0.0, 0.5)
    v_m_per_min = 60.0 * v
    step = math.sqrt(BRUDERLIN_CALVERT_COEFF * v_m_per_min * h)
    return GaitParameters(v, h, step, v_m_per_min / step, ds)


def plan_footsteps(distance_m: float, stature_m: float, speed_m_per_s: float = DEFAULT_SPEED_M_PER_S,
                   start_time_s: float = 0.0, *, half_step_width_m: float, lead_foot: str = "r",
                   double_support_fraction: float = DOUBLE_SUPPORT_FRACTION, initiation_s: float = 0.0,
                   termination_s: float = 0.0, start_step_fractions: tuple[float, ...] = ()) -> FootstepPlan:
    """Footprints and their timing for walking ``distance_m`` straight ahead (W's +x).

    The feet start side by side at y = +-``half_step_width_m`` (pass the model's foot
    spacing, e.g. ``BodyGeometry.hip_half_width_m``), heels at x = 0. ``lead_foot`` steps
    first; footprints alternate at the planned step length, the last one shortened to land
    at ``distance_m`` (when that would leave less than half a step, the last two share the
    remainder equally), and a closing step brings the other foot beside it. Heel strikes
    follow one another every step period from ``start_time_s`` (s) plus ``initiation_s``,
    and the walk ends ``termination_s`` after the last double support (both s, 0 to 5); see
    the module docstring for the timing. ``start_step_fractions`` (each in (0, 1]) shorten
    the first steps of a walk of at least one steady step after them (module doc).
    """
    d = check_range("distance_m", distance_m, *DISTANCE_RANGE_M, "m")
    w = check_range("half_step_width_m", half_step_width_m, *HALF_STEP_WIDTH_RANGE_M, "m")
    t0 = check_range("start_time_s", start_time_s, 0.0, 1e6, "s")
    _check_foot("lead_foot", lead_foot)
    t_init = check_range("initiation_s", initiation_s, 0.0, 5.0, "s")
    t_term = check_range("termination_s", termination_s, 0.0, 5.0, "s")
    fractions = tuple(check_range(f"start_step_fractions[{i}]", f, 1e-3, 1.0, "") for i, f in
                      enumerate(start_step_fractions))
    gait = gait_parameters(speed_m_per_s, stature_m, double_support_fraction)
    L, T, t_ds = gait.step_length_m, gait.step_period_s, gait.double_support_duration_s
    lengths = [f * L for f in fractions]
    if sum(lengths) + L > d:  # too short a walk to speed up over them
        lengths = []
    # The steps after the first ones at the step length; a small tolerance so that a distance
    # of exactly k step lengths takes k steps, not k + 1.
    left = d - sum(lengths)
    m = max(1, math.ceil(left / L - 1e-9))
    lengths += [L] * (m - 1) + [left - (m - 1) * L]
    n = len(lengths)
    if n >= 2 and lengths[-1] < MIN_LAST_STEP_FRACTION * L:
        # A remainder shorter than half a step is shared by the last two steps (a 4 cm step
        # is a shuffle, not a step).
        lengths[-2:] = [0.5 * (lengths[-2] + lengths[-1])] * 2
    x_steps = list(np.cumsum(lengths)) + [d]  # n steps, then the closing step
    x_steps[n - 1] = d
    other = FEET[1 - FEET.index(lead_foot)]
    feet = [lead_foot if k % 2 == 0 else other for k in range(n + 1)]
    y_of = {"r": -w, "l": w}
    heel_strike = [t0 + t_init + k * T for k in range(1, n + 2)]
    # Final double support as long as the others, so the walk ends standing on both feet.
    t_end = heel_strike[-1] + t_ds + t_term
    # Footprints as [step, foot, x, y, time_on]; the standing start first, right then left.
    rows: list[list] = [[0, "r", 0.0, -w, t0], [0, "l", 0.0, w, t0]]
    # Step k's foot leaves its current footprint (toe off) one double support after the
    # previous heel strike (or after the start); a footprint never left lasts to the end.
    toe_off: dict[int, float] = {}
    current = {"r": 0, "l": 1}  # row index of the footprint each foot stands on
    for k, (foot, x, t_on) in enumerate(zip(feet, x_steps, heel_strike), start=1):
        toe_off[current[foot]] = t0 + t_init + (k - 1) * T + t_ds
        current[foot] = len(rows)
        rows.append([k, foot, x, y_of[foot], t_on])
    steps = tuple(Footstep(r[0], r[1], float(r[2]), float(r[3]), 0.0, float(r[4]), toe_off.get(i, t_end))
                  for i, r in enumerate(rows))
    return FootstepPlan(gait, d, w, t0, t_end, steps)


def feet_in_contact(plan: FootstepPlan, time_s) -> np.ndarray:
    """(N, 2) bool: whether the right and left foot (columns in :data:`FEET` order) stand
    on a footprint at each time (s). Contact includes heel strike and toe off instants;
    before the start and after the end the subject stands on both feet."""
    t = np.atleast_1d(np.asarray(time_s, float))
    t = np.clip(t, plan.start_time_s, plan.end_time_s)
    out = np.zeros((t.size, 2), bool)
    for f in plan.footsteps:
        out[:, FEET.index(f.foot)] |= (t >= f.time_on_s) & (t <= f.time_off_s)
    return out


def footprints_in_contact(plan: FootstepPlan, time_s: float) -> tuple[Footstep, ...]:
    """The footprints under the feet in contact at one time (s), right before left:
    both in double support, the stance foot's in single support."""
    t = float(np.clip(time_s, plan.start_time_s, plan.end_time_s))
    on = [f for f in plan.footsteps if f.time_on_s <= t <= f.time_off_s]
    # At a heel strike that is also the previous footprint's toe off (zero double support)
    # keep one footprint per foot: the newer one.
    by_foot = {f.foot: f for f in sorted(on, key=lambda f: f.time_on_s)}
    return tuple(by_foot[s] for s in FEET if s in by_foot)


def support_sides(plan: FootstepPlan, time_s) -> tuple[tuple[str, ...], ...]:
    """Per time (s), the feet ('r', 'l') whose soles make the support polygon: both in
    double support, the stance foot in single support (the ``sides`` argument of
    :func:`mmh_drake.scene.support.support_polygon`)."""
    c = feet_in_contact(plan, time_s)
    return tuple(tuple(s for s, on in zip(FEET, row) if on) for row in c)


def _double_support_intervals(plan: FootstepPlan) -> np.ndarray:
    # Double support: between a heel strike and the other foot's toe off that follows it,
    # plus the standing start up to the first toe off.
    out = []
    swings = plan.swing_intervals_s()
    starts = np.concatenate([[plan.start_time_s], swings[:, 1]])
    ends = np.concatenate([swings[:, 0], [plan.end_time_s]])
    for a, b in zip(starts, ends):
        if b > a:
            out.append([a, b])
    return np.array(out).reshape(-1, 2)
