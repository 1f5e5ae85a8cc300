"""The gait parameters and footstep plan (mmh_drake.planning.gait) and footprints.csv."""

import numpy as np
import pytest

from mmh_drake.errors import InputError
from mmh_drake.io.footprints_files import FOOTPRINTS_FILE, footprint_array, read_footprints, write_footprints
from mmh_drake.planning.gait import (DEFAULT_SPEED_M_PER_S, DOUBLE_SUPPORT_FRACTION, feet_in_contact,
                                     footprints_in_contact, gait_parameters, plan_footsteps, support_sides)

W = 0.084  # half the foot spacing of a 1.75 m subject (hip joints at +-0.048 H)
# Distances: shorter than one step (the step task), a whole number of steps, a carry.
CASES = [(0.5, 1.75, DEFAULT_SPEED_M_PER_S), (3 * 0.7483314773547883, 1.75, 80 / 60), (3.0, 1.75, 1.3),
         (7.3, 1.55, 0.9), (4.0, 1.95, 1.8)]


def _plans():
    return [plan_footsteps(d, h, v, start_time_s=0.4, half_step_width_m=W) for d, h, v in CASES]


def test_bruderlin_calvert_step_length():
    g = gait_parameters(80 / 60, 1.75)
    assert abs(g.step_length_m - 0.748) < 1e-3
    assert g.step_frequency_per_min == pytest.approx(80 / g.step_length_m)
    # Steady walking at that step length and frequency is the speed.
    assert g.step_length_m / g.step_period_s == pytest.approx(80 / 60)


@pytest.mark.parametrize("plan", _plans(), ids=[f"{d:.2f}m" for d, _, _ in CASES])
def test_plan_geometry(plan):
    steps = plan.steps_taken
    feet = [f.foot for f in steps]
    assert feet == ["r" if k % 2 == 0 else "l" for k in range(len(steps))]
    start = [f for f in plan.footsteps if f.step == 0]
    assert [(f.foot, f.x_m, f.y_m) for f in start] == [("r", 0.0, -W), ("l", 0.0, W)]
    for f in plan.footsteps:
        assert f.y_m == (-W if f.foot == "r" else W) and f.yaw_rad == 0.0
    # Both feet side by side at the destination at the end.
    assert {f.foot for f in steps[-2:]} == {"r", "l"}
    assert all(f.x_m == plan.distance_m for f in steps[-2:])
    # Heel-to-heel step lengths never exceed the planned one; only the last two are not equal to it.
    x = np.array([0.0] + [f.x_m for f in steps])
    lengths = np.diff(x)
    L = plan.gait.step_length_m
    assert np.all(lengths <= L + 1e-12) and np.all(lengths[:-1] > 0)
    assert lengths[-1] == 0.0
    full = lengths[:-2]
    if len(full) and not np.isclose(full[-1], L):
        # A remainder under half a step is shared equally by the last two steps.
        assert lengths[-2] == pytest.approx(full[-1]) and lengths[-2] >= 0.5 * L
        full = full[:-1]
    assert np.allclose(full, L)
    assert lengths[-2] >= 0.5 * L or len(steps) == 2  # a short walk may be one short step


@pytest.mark.parametrize("plan", _plans(), ids=[f"{d:.2f}m" for d, _, _ in CASES])
def test_plan_timing(plan):
    t_on = np.array([f.time_on_s for f in plan.steps_taken])
    assert np.all(np.diff(t_on) > 0) and t_on[0] > plan.start_time_s and plan.end_time_s > t_on[-1]
    assert all(f.time_off_s > f.time_on_s for f in plan.footsteps)
    assert plan.gait.double_support_fraction == DOUBLE_SUPPORT_FRACTION
    # Each full gait cycle (heel strike to heel strike of one foot) has double support DS.
    ds = plan.double_support_intervals_s()
    cycles = [(a, b) for a, b in zip(t_on[:-2], t_on[2:])]
    assert cycles or len(t_on) == 2
    for a, b in cycles:
        overlap = np.clip(np.minimum(ds[:, 1], b) - np.maximum(ds[:, 0], a), 0.0, None).sum()
        assert abs(overlap / (b - a) - DOUBLE_SUPPORT_FRACTION) < 1e-9
    # Exactly one foot (the stance foot) in contact during each swing, two in double support.
    swings = plan.swing_intervals_s()
    for (a, b), step in zip(swings, plan.steps_taken):
        t = np.linspace(a, b, 9)[1:-1]
        c = feet_in_contact(plan, t)
        assert np.all(c.sum(axis=1) == 1)
        stance = "l" if step.foot == "r" else "r"
        assert set(support_sides(plan, t)) == {(stance,)}
        assert [f.foot for f in footprints_in_contact(plan, 0.5 * (a + b))] == [stance]
    mid_ds = ds.mean(axis=1)
    assert np.all(feet_in_contact(plan, mid_ds))
    assert set(support_sides(plan, mid_ds)) == {("r", "l")}
    # Standing before and after.
    assert np.all(feet_in_contact(plan, [plan.start_time_s - 1.0, plan.end_time_s + 1.0]))
    end = footprints_in_contact(plan, plan.end_time_s)
    assert [f.x_m for f in end] == [plan.distance_m, plan.distance_m]


def test_footprints_csv_round_trip(tmp_path):
    plan = _plans()[2]
    path = write_footprints(plan, tmp_path)
    assert path.name == FOOTPRINTS_FILE
    assert path.read_text().splitlines()[0] == "step,foot,x_m,y_m,yaw_rad,time_on_s,time_off_s"
    back = read_footprints(path)
    assert [(f.step, f.foot) for f in back] == [(f.step, f.foot) for f in plan.footsteps]
    assert np.allclose(footprint_array(back), footprint_array(plan.footsteps), atol=1e-8)


@pytest.mark.parametrize("text, where", [
    ("step,foot,x_m,y_m,yaw_rad,time_on_s\n0,r,0,0,0,0\n", "lacks column(s) time_off_s"),
    ("step,foot,x_m,y_m,yaw_rad,time_on_s,time_off_s\n0,r,0,0,0,0,1\n1,r,abc,0,0,1,2\n", "line 3, column x_m"),
    ("step,foot,x_m,y_m,yaw_rad,time_on_s,time_off_s\n0,x,0,0,0,0,1\n", "line 2, column foot"),
    ("step,foot,x_m,y_m,yaw_rad,time_on_s,time_off_s\n0.5,r,0,0,0,0,1\n", "line 2, column step"),
    ("step,foot,x_m,y_m,yaw_rad,time_on_s,time_off_s\n0,r,0,0,0,1,1\n", "line 2, column time_off_s"),
])
def test_footprints_csv_errors(tmp_path, text, where):
    path = tmp_path / FOOTPRINTS_FILE
    path.write_text(text)
    with pytest.raises(InputError, match=where.replace("(", r"\(").replace(")", r"\)")):
        read_footprints(path)


@pytest.mark.parametrize("kwargs, field", [
    (dict(speed_m_per_s=0.0), "speed_m_per_s"), (dict(speed_m_per_s=5.0), "speed_m_per_s"),
    (dict(speed_m_per_s=float("nan")), "speed_m_per_s"), (dict(stature_m=0.5), "stature_m"),
    (dict(stature_m="tall"), "stature_m"), (dict(distance_m=-1.0), "distance_m"),
    (dict(distance_m=1e4), "distance_m"), (dict(half_step_width_m=-0.1), "half_step_width_m"),
    (dict(start_time_s=-1.0), "start_time_s"), (dict(lead_foot="x"), "lead_foot"),
])
def test_bad_input(kwargs, field):
    args = dict(distance_m=3.0, stature_m=1.75, half_step_width_m=W) | kwargs
    with pytest.raises(InputError) as e:
        plan_footsteps(**args)
    assert e.value.field == field and e.value.allowed and field in str(e.value)


def test_lead_foot_left():
    plan = plan_footsteps(2.0, 1.75, lead_foot="l", half_step_width_m=W)
    assert [f.foot for f in plan.steps_taken][:2] == ["l", "r"]
    assert plan.steps_taken[0].y_m == W


@pytest.mark.parametrize("d, h, v", CASES[2:], ids=[f"{d:.2f}m" for d, _, _ in CASES[2:]])
def test_start_steps_speed_up(d, h, v):
    """A walk long enough speeds up over its first steps: those at the given fractions of the
    step length, then full steps, at the same step period; it still ends side by side at the
    destination, with no step under half a step except the closing one."""
    fractions = (0.6, 0.85)
    plan = plan_footsteps(d, h, v, start_time_s=0.4, half_step_width_m=W, start_step_fractions=fractions)
    L = plan.gait.step_length_m
    lengths = np.diff([0.0] + [f.x_m for f in plan.steps_taken])
    np.testing.assert_allclose(lengths[:2], np.multiply(fractions, L), atol=1e-12)
    assert np.all(lengths[:-1] >= 0.5 * L - 1e-12) and np.all(lengths <= L + 1e-12) and lengths[-1] == 0.0
    assert sum(lengths) == pytest.approx(d, abs=1e-12)
    assert np.allclose(np.diff(plan.heel_strike_times_s), plan.gait.step_period_s)


def test_start_steps_leave_a_short_walk_alone():
    """A walk too short to speed up over them (the step task's one step) is planned as without."""
    a = plan_footsteps(0.5, 1.75, half_step_width_m=W)
    b = plan_footsteps(0.5, 1.75, half_step_width_m=W, start_step_fractions=(0.6, 0.85))
    assert [(f.x_m, f.time_on_s, f.time_off_s) for f in a.footsteps] == \
        [(f.x_m, f.time_on_s, f.time_off_s) for f in b.footsteps]
    with pytest.raises(InputError, match=r"start_step_fractions\[1\]"):
        plan_footsteps(3.0, 1.75, half_step_width_m=W, start_step_fractions=(0.6, 1.5))
