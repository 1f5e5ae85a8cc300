"""Task files: the nine bundled files load, files build on others with ``extends``, every
kind of bad file is refused with one TaskFileError naming the field before any solving, and
programmatic variants are validated the same way."""

import dataclasses
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mmh_drake.body.anthropometry import DEFAULT_SUBJECT, Subject, Table
from mmh_drake.body.joints import FLOATING_JOINT
from mmh_drake.body.model import make_whole_body
from mmh_drake.body.subjects import subject_by_id
from mmh_drake.errors import InputError, TaskFileError
from mmh_drake.planning.reach import reach_model
from mmh_drake.resources import list_task_bases, list_tasks, task_path, tasks_dir
from mmh_drake.tasks.extends import merge_tables
from mmh_drake.tasks.loader import load_task, parse_task
from mmh_drake.tasks.schema import Load, Platform, Workstation
from mmh_drake.tasks.variants import task_to_data, vary_task

CONDITIONS = [f"{k}_{s}_{w}lb" for k in ("lift", "twist") for s in ("fast", "slow") for w in (10, 20)]
#: The default task written out in full (no extends), as it was before the split into bases.
FLAT_DEFAULT = Path(__file__).resolve().parent / "data" / "tasks" / "default_flat.toml"
DEFAULT_TEXT = FLAT_DEFAULT.read_text()


def test_the_nine_task_files_are_bundled():
    assert set(CONDITIONS) | {"default"} <= set(list_tasks())


@pytest.mark.parametrize("name", ["default", *CONDITIONS])
def test_bundled_task_loads_with_the_experiment_conditions(name):
    task = load_task(name)
    assert task.name == name
    # The experiment's conditions are encoded in the file name (dissertation 3.4.1).
    kind, speed, weight = ("lift", "slow", "20lb") if name == "default" else name.split("_")
    assert task.kind == kind
    # 10 or 20 lb, 1 lb = 0.45359237 kg exactly.
    assert task.load.mass_kg == pytest.approx(int(weight[:-2]) * 0.45359237, rel=1e-12)
    # 11 x 13 x 18 in box, 1 in = 0.0254 m exactly; handles 18 in apart on the short sides.
    assert sorted(task.load.size_m) == pytest.approx(sorted(np.array([11, 13, 18]) * 0.0254), abs=1e-9)
    hr, hl = np.array(task.load.p_BoxHandleR), np.array(task.load.p_BoxHandleL)
    assert abs(hl[1] - hr[1]) == pytest.approx(18 * 0.0254, abs=1e-9)
    assert task.twist_deg == (45.0 if kind == "twist" else 0.0)
    # Frames default to the original normalisation: 50 for a lift, 100 for a twist.
    assert task.frames == task.default_frames == (100 if kind == "twist" else 50)
    # The box starts resting on the floor and ends resting on the platform top.
    half_h = task.load.size_m[2] / 2
    assert task.start_box_position_m[2] - half_h == pytest.approx(task.workstation.floor_height_m, abs=1e-9)
    assert task.end_box_position_m[2] - half_h == pytest.approx(task.workstation.platform.top_z_m, abs=1e-9)
    # The twist's end lies 45 deg to the left of the start about the vertical.
    heading = math.degrees(math.atan2(task.end_box_position_m[1], task.end_box_position_m[0]))
    assert heading == pytest.approx(task.twist_deg, abs=1e-3)


def test_fast_is_faster_than_slow_and_load_does_not_change_duration():
    for kind in ("lift", "twist"):
        d = {(s, w): load_task(f"{kind}_{s}_{w}lb").duration_s for s in ("fast", "slow") for w in (10, 20)}
        assert d["fast", 10] == d["fast", 20] < d["slow", 10] == d["slow", 20]
        # Durations = straight-line travel / mean speed (0.64 fast, 0.44 medium m/s), per the comments.
        t = load_task(f"{kind}_fast_10lb")
        travel = math.dist(t.start_box_position_m, t.end_box_position_m)
        assert d["fast", 10] == pytest.approx(travel / 0.64, abs=0.006)
        assert d["slow", 10] == pytest.approx(travel / 0.44, abs=0.006)


def test_default_is_the_slow_20lb_lift_for_the_default_subject():
    a, b = load_task("default"), load_task("lift_slow_20lb")
    assert a.subject == DEFAULT_SUBJECT
    assert (a.load, a.start_box_position_m, a.end_box_position_m, a.duration_s, a.workstation) == \
        (b.load, b.start_box_position_m, b.end_box_position_m, b.duration_s, b.workstation)


def test_subject_override_by_id_and_by_subject():
    assert load_task("default", subject_override=4).subject == subject_by_id(4)
    s = Subject("tall", "male", 1.95, 90.0)
    assert load_task("default", subject_override=s).subject is s


def _write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _replace(old, new, text=DEFAULT_TEXT):
    assert re.search(old, text, flags=re.M), old
    return re.sub(old, new, text, count=1, flags=re.M)


def test_inline_subject_and_kg_unit(tmp_path):
    text = _replace(r'^id = "default"$', 'sex = "female"\nstature_m = 1.60\nbody_mass_kg = 55.0')
    text = _replace(r'^mass = 20.0\nunit = "lb"$', 'mass = 9.0718474\nunit = "kg"', text)
    task = load_task(_write(tmp_path, text))
    assert (task.subject.stature_m, task.subject.body_mass_kg, task.subject.sex.value) == (1.60, 55.0, "female")
    assert task.load.mass_kg == pytest.approx(load_task("default").load.mass_kg, rel=1e-8)


def test_frames_given_override_the_default(tmp_path):
    text = _replace(r"^duration_s = 1.91$", "duration_s = 1.91\nframes = 80")
    assert load_task(_write(tmp_path, text)).frames == 80


BAD = {
    # case: (regex to replace, replacement, field named by the error, word in the message)
    "missing duration": (r"^duration_s = .*$", "", "duration_s", "missing"),
    "missing load mass": (r"^mass = 20.0$", "", "load.mass", "missing"),
    "missing subject section": (r"^\[subject\]$", "[person]", "subject", "missing"),
    "wrong mass unit": (r'^unit = "lb"$', 'unit = "lbs"', "load.unit", "lbs"),
    "mass unit grams": (r'^unit = "lb"$', 'unit = "g"', "load.unit", "'g'"),
    "negative mass": (r"^mass = 20.0$", "mass = -20.0", "load.mass", "out of range"),
    "zero mass": (r"^mass = 20.0$", "mass = 0", "load.mass", "out of range"),
    "NaN mass": (r"^mass = 20.0$", "mass = nan", "load.mass", "not finite"),
    "NaN duration": (r"^duration_s = 1.91$", "duration_s = nan", "duration_s", "not finite"),
    "NaN position": (r"^start_box_position_m = .*$", "start_box_position_m = [0.47, nan, 0.1397]",
                     "start_box_position_m[1]", "not finite"),
    "infinite clearance": (r"^clearance_m = 0.05$", "clearance_m = inf", "clearance_m", "not finite"),
    "duration too short": (r"^duration_s = 1.91$", "duration_s = 0.05", "duration_s", "out of range"),
    "duration as text": (r"^duration_s = 1.91$", 'duration_s = "2 s"', "duration_s", "not a number"),
    "too few frames": (r"^duration_s = 1.91$", "duration_s = 1.91\nframes = 3", "frames", "not in range"),
    "fractional frames": (r"^duration_s = 1.91$", "duration_s = 1.91\nframes = 50.5", "frames", "not in range"),
    "unknown kind": (r'^kind = "lift"$', 'kind = "crawl"', "kind", "crawl"),
    "twist on a lift": (r"^twist_deg = 0.0$", "twist_deg = 30.0", "twist_deg", "does not fit"),
    "twist out of range": (r"^twist_deg = 0.0$", "twist_deg = 120.0", "twist_deg", "out of range"),
    "typo in a key": (r"^clearance_m = 0.05$", "clearence_m = 0.05", "clearence_m", "unknown key"),
    "typo in a section key": (r'^unit = "lb"$', 'unit = "lb"\nweight = 3', "load.weight", "unknown key"),
    "position of 2 numbers": (r"^start_box_position_m = .*$", "start_box_position_m = [0.47, 0.0]",
                              "start_box_position_m", "3 numbers"),
    "no such subject": (r'^id = "default"$', "id = 99", "subject.id", "99"),
    "id and inline subject": (r'^id = "default"$', 'id = 3\nstature_m = 1.7', "subject.stature_m", "not both"),
    "inline stature out of range": (r'^id = "default"$', 'sex = "male"\nstature_m = 3.1\nbody_mass_kg = 70',
                                    "subject.stature_m", "out of range"),
    "unknown table": (r'^table = "winter1990"$', 'table = "dempster"', "subject.table", "dempster"),
    "unknown solver": (r'^name = "snopt"$', 'name = "gurobi"', "solver.name", "gurobi"),
    "handle outside the box": (r"^p_BoxHandleR = .*$", "p_BoxHandleR = [0.0, -0.9, 0.0889]",
                               "load.p_BoxHandleR", "outside the box"),
    "handles swapped": (r"^p_BoxHandleR = .*$", "p_BoxHandleR = [0.0, 0.2286, 0.0889]",
                        "load.p_BoxHandleR", "wrong side"),
    "box start inside the platform": (r"^start_box_position_m = .*$", "start_box_position_m = [0.95, 0.0, 0.5]",
                                      "start_box_position_m", "inside the platform"),
    "box end sunk into the platform": (r"^end_box_position_m = .*$", "end_box_position_m = [0.825, 0.0, 0.85]",
                                       "end_box_position_m", "inside the platform"),
    "box start below the floor": (r"^start_box_position_m = .*$", "start_box_position_m = [0.47, 0.0, 0.05]",
                                  "start_box_position_m", "below the floor"),
    "target out of reach": (r"^end_box_position_m = .*$", "end_box_position_m = [2.5, 0.0, 0.9017]",
                            "end_box_position_m", "out of reach"),
    "start out of reach": (r"^start_box_position_m = .*$", "start_box_position_m = [0.0, 1.6, 0.1397]",
                           "start_box_position_m", "out of reach"),
    "start equals end": (r"^end_box_position_m = .*$", "end_box_position_m = [0.47, 0.0, 0.1397]",
                         "end_box_position_m", "ends where it starts"),
    "platform below the floor": (r"^size_m = \[0.6, 1.0, 0.762\]$", "size_m = [0.6, 1.0, 1.5]",
                                 "workstation.platform.size_m", "below the floor"),
    "listing law on one angle": (r'^form = "listing-plane"$', 'form = "linear"\nindependent = "shoulder_rotation"',
                                 "listing_law.independent", "must differ"),
    "slope of another law": (r'^form = "listing-plane"$', 'form = "listing-plane"\nslope = 0.5',
                             "listing_law.slope", "linear law"),
    "unknown shoulder law": (r'^form = "listing-plane"$', 'form = "listing"', "listing_law.form", "unknown"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_task_file_gets_one_clear_error(tmp_path, case):
    old, new, field, word = BAD[case]
    path = _write(tmp_path, _replace(old, new))
    with pytest.raises(TaskFileError) as info:
        load_task(path)
    e = info.value
    assert isinstance(e, InputError)
    assert e.field == field, str(e)
    assert word in str(e)
    assert str(e).startswith(field + ": ") and "bad.toml" in str(e)


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(TaskFileError, match="not valid TOML"):
        load_task(_write(tmp_path, "name = [unclosed\n"))
    with pytest.raises(TaskFileError, match="no task file") as info:
        load_task(tmp_path / "nope.toml")
    assert "default" in info.value.allowed  # lists the bundled tasks


def test_reach_depends_on_the_subject():
    # The default layout is fine for every subject of the experiment...
    for sid in range(1, 11):
        load_task("default", subject_override=sid)
    # ...but the platform is out of reach of a 1.0 m child-sized worker.
    with pytest.raises(TaskFileError) as info:
        load_task("default", subject_override=Subject("small", "female", 1.0, 20.0))
    assert info.value.field == "end_box_position_m" and "out of reach" in str(info.value)


def test_reach_envelope_contains_every_grip_position_of_the_model():
    """Independent check of the reach envelope with the Drake model: for random joint
    angles within their limits and random hip heights on the envelope's segment, the grip
    frames never leave the envelope, and the farthest ones come close to its radius."""
    m = make_whole_body(DEFAULT_SUBJECT)
    plant = m.plant
    ctx = plant.CreateDefaultContext()
    reach = reach_model(DEFAULT_SUBJECT)
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    floating = plant.GetJointByName(FLOATING_JOINT)
    rng = np.random.default_rng(1)
    grip_frames = [plant.GetFrameByName(f"grip_{s}") for s in ("r", "l")]
    farthest = 0.0
    for _ in range(400):
        q = rng.uniform(np.where(np.isfinite(lo), lo, 0.0), np.where(np.isfinite(hi), hi, 0.0))
        plant.SetPositions(ctx, q)
        floating.SetTranslation(ctx, [reach.x_m, 0.0, rng.uniform(reach.z_low_m, reach.z_high_m)])
        floating.set_angles(ctx, [0.0, 0.0, 0.0])
        for f in grip_frames:
            p = f.CalcPoseInWorld(ctx).translation()
            d = reach.distance_m(p)
            assert d <= reach.radius_m + 1e-9
            farthest = max(farthest, d)
    # Random postures are seldom fully stretched; 400 of them reach about 0.92 of the radius.
    assert farthest > 0.85 * reach.radius_m


def _without_source(task):
    """A task's fields except ``source`` (the file it was read from)."""
    return {f.name: getattr(task, f.name) for f in dataclasses.fields(task) if f.name != "source"}


# --- Packaged files built with extends ---------------------------------------------------

def test_packaged_default_built_by_extends_equals_the_flat_file():
    # default -> lift_slow_20lb -> base/original: two levels of extends give the same Task
    # as the self-contained file it replaced.
    assert _without_source(load_task("default")) == _without_source(load_task(FLAT_DEFAULT))


def test_condition_files_hold_only_their_differences():
    for name in CONDITIONS:
        data = tomllib.loads(task_path(name).read_text())
        assert set(data) == {"extends", "name", "description", "duration_s", "load"}, name
        assert set(data["load"]) == {"mass"}, name
    assert set(tomllib.loads(task_path("default").read_text())) == {"extends", "name"}


def test_bases_are_not_listed_as_tasks_and_do_not_load_alone():
    assert {"base/original", "base/original_twist"} <= set(list_task_bases())
    assert not set(list_tasks()) & set(list_task_bases())
    assert not any("base" in name for name in list_tasks())
    with pytest.raises(TaskFileError) as info:
        load_task(tasks_dir() / "base" / "original.toml")
    assert info.value.field == "name" and "missing" in str(info.value) and "original.toml" in str(info.value)


# --- extends in user files -----------------------------------------------------------------

#: A partial base: the flat default without name and duration (not a task by itself).
BASE_TEXT = _replace(r"^duration_s = 1.91$", "", _replace(r'^name = "default"$', ""))


def _child(tmp_path, body, base=BASE_TEXT, name="child.toml"):
    _write(tmp_path, base, "base.toml")
    return _write(tmp_path, f'extends = "base.toml"\nname = "child"\nduration_s = 2.5\n{body}', name)


def test_extends_merges_tables_and_overrides_values(tmp_path):
    path = _child(tmp_path, "end_box_position_m = [0.80, 0.0, 0.9017]\n"
                            "[workstation.platform]\nsize_m = [0.6, 1.2, 0.762]\n"
                            "[solver]\nmax_retries = 0\n")
    task, default = load_task(path), load_task(FLAT_DEFAULT)
    # Set by the child:
    assert (task.name, task.duration_s, task.end_box_position_m) == ("child", 2.5, (0.80, 0.0, 0.9017))
    assert task.solver.max_retries == 0
    # A table set in both is merged key by key: the rest of [solver] and of the platform
    # comes from the base (values as written in default_flat.toml).
    assert task.solver.optimality_tolerance == 1e-4 and task.solver.max_iterations == 1000
    assert task.workstation.platform == Platform((0.95, 0.0, 0.762), (0.6, 1.2, 0.762), 0.0)
    # Everything the child does not mention is the base's.
    assert (task.load, task.subject, task.start_box_position_m) == \
        (default.load, default.subject, default.start_box_position_m)
    assert task.source == str(path)


def test_merge_tables_replaces_arrays_whole_and_keeps_inputs():
    base = {"a": 1, "t": {"x": 1, "y": [1, 2], "u": {"p": 1, "q": 2}}}
    over = {"t": {"y": [3], "u": {"q": 5}}, "b": 2}
    assert merge_tables(base, over) == {"a": 1, "t": {"x": 1, "y": [3], "u": {"p": 1, "q": 5}}, "b": 2}
    assert base == {"a": 1, "t": {"x": 1, "y": [1, 2], "u": {"p": 1, "q": 2}}} and over["t"] == {"y": [3], "u": {"q": 5}}


def test_extends_a_packaged_task_by_name(tmp_path):
    path = _write(tmp_path, 'extends = "lift_slow_20lb"\nname = "mine"\n[load]\nmass = 15.0\n', "mine.toml")
    task, packaged = load_task(path), load_task("lift_slow_20lb")
    assert task.name == "mine" and task.load.mass_kg == pytest.approx(15 * 0.45359237, rel=1e-12)
    same = {k: v for k, v in _without_source(task).items() if k not in ("name", "load")}
    assert same == {k: v for k, v in _without_source(packaged).items() if k not in ("name", "load")}
    assert task.load.size_m == packaged.load.size_m


def test_extends_with_an_inline_subject_replaces_the_base_id(tmp_path):
    path = _write(tmp_path, 'extends = "default"\nname = "her"\n'
                            '[subject]\nsex = "female"\nstature_m = 1.60\nbody_mass_kg = 55.0\n', "her.toml")
    task = load_task(path)
    assert (task.subject.sex.value, task.subject.stature_m, task.subject.body_mass_kg) == ("female", 1.60, 55.0)
    assert task.table is Table.WINTER_1990  # table, not part of the subject's identity, is inherited
    back = _write(tmp_path, 'extends = "her.toml"\nname = "back"\n[subject]\nid = 3\n', "back.toml")
    assert load_task(back).subject == subject_by_id(3)


def test_validation_runs_after_merging(tmp_path):
    # The base alone is not a task (no name), the merged file is.
    with pytest.raises(TaskFileError, match="missing"):
        load_task(_write(tmp_path, BASE_TEXT, "base.toml"))
    assert load_task(_child(tmp_path, "")).duration_s == 2.5
    # Values that are each fine but do not fit together are refused after the merge: a
    # deeper platform (child) swallows the start box (base).
    with pytest.raises(TaskFileError) as info:
        load_task(_child(tmp_path, "[workstation.platform]\nsize_m = [0.7, 1.0, 0.762]\n"))
    assert info.value.field == "start_box_position_m" and "inside the platform" in str(info.value)
    assert "[in base.toml, extended by child.toml]" in str(info.value)
    with pytest.raises(TaskFileError) as info:
        load_task(_child(tmp_path, 'kind = "twist"\n'))
    assert info.value.field == "twist_deg" and "does not fit" in str(info.value)


def test_a_bad_value_names_the_file_that_set_it(tmp_path):
    with pytest.raises(TaskFileError) as info:
        load_task(_child(tmp_path, "[load]\nmass = -3.0\n"))
    assert info.value.field == "load.mass" and str(info.value).count("[in child.toml]") == 1
    with pytest.raises(TaskFileError) as info:
        load_task(_child(tmp_path, "", base=_replace(r"^clearance_m = 0.05$", "clearance_m = inf", BASE_TEXT)))
    assert info.value.field == "clearance_m" and "[in base.toml, extended by child.toml]" in str(info.value)


def test_extends_cycle_is_one_error_naming_the_files(tmp_path):
    _write(tmp_path, 'extends = "b.toml"\nname = "a"\n', "a.toml")
    _write(tmp_path, 'extends = "a.toml"\n', "b.toml")
    with pytest.raises(TaskFileError) as info:
        load_task(tmp_path / "a.toml")
    e = info.value
    assert e.field == "extends" and "a.toml -> b.toml -> a.toml is a cycle" in str(e) and "[in b.toml]" in str(e)
    with pytest.raises(TaskFileError, match=r"self.toml -> self.toml is a cycle \[in self.toml\]"):
        load_task(_write(tmp_path, 'extends = "self.toml"\nname = "s"\n', "self.toml"))


def test_extends_missing_or_malformed_base_is_one_error_naming_the_file(tmp_path):
    with pytest.raises(TaskFileError) as info:
        load_task(_write(tmp_path, 'extends = "nope.toml"\nname = "x"\n', "child.toml"))
    e = info.value
    assert e.field == "extends" and "no base file 'nope.toml'" in str(e) and "[in child.toml]" in str(e)
    assert "lift_slow_20lb" in e.allowed and "base/original" in e.allowed
    with pytest.raises(TaskFileError) as info:
        load_task(_write(tmp_path, 'extends = 3\nname = "x"\n', "child.toml"))
    assert info.value.field == "extends" and "not a file name" in str(info.value)
    _write(tmp_path, "name = [unclosed\n", "broken.toml")
    with pytest.raises(TaskFileError) as info:
        load_task(_write(tmp_path, 'extends = "broken.toml"\nname = "x"\n', "child.toml"))
    assert info.value.field == "extends" and "broken.toml is not valid TOML" in str(info.value)


# --- Programmatic variants -----------------------------------------------------------------

@pytest.mark.parametrize("name", ["default", *CONDITIONS])
def test_task_to_data_parses_back_to_the_same_task(name):
    task = load_task(name)
    assert parse_task(task_to_data(task), source=task.source) == task


def test_valid_variants_equal_the_plain_dataclass_change():
    t = load_task("default")
    # What dataclasses.replace would give, but validated on the way.
    assert vary_task(t, duration_s=2.0) == dataclasses.replace(t, duration_s=2.0)
    expected = dataclasses.replace(t, load=dataclasses.replace(t.load, mass_kg=15.0),
                                   end_box_position_m=(0.90, 0.0, 0.9017))
    assert vary_task(t, load={"mass_kg": 15.0}, end_box_position_m=np.array([0.90, 0.0, 0.9017])) == expected
    assert vary_task(t, load=Load(15.0, t.load.size_m, t.load.p_BoxHandleR, t.load.p_BoxHandleL),
                     end_box_position_m=(0.90, 0.0, 0.9017)) == expected
    assert vary_task(t, solver={"max_retries": 0}).solver.max_retries == 0
    assert vary_task(t, subject=3).subject == subject_by_id(3)
    assert vary_task(t, table=Table.DE_LEVA_1996).table is Table.DE_LEVA_1996


VARIANT_BAD = {
    # case: (changes, field named by the error, word in the message)
    "out of reach": (dict(end_box_position_m=(2.5, 0.0, 0.9017)), "end_box_position_m", "out of reach"),
    "no mass": (dict(load={"mass_kg": 0.0}), "load.mass", "out of range"),
    "twist on a lift": (dict(twist_deg=30.0), "twist_deg", "does not fit"),
    "too few frames": (dict(frames=3), "frames", "not in range"),
    "NaN duration": (dict(duration_s=float("nan")), "duration_s", "not finite"),
    "handles swapped": (dict(load={"p_BoxHandleR": (0.0, 0.2286, 0.0889)}), "load.p_BoxHandleR", "wrong side"),
    "platform swallows the box": (dict(workstation=Workstation(0.0, Platform((0.95, 0.0, 0.762), (0.7, 1.0, 0.762)))),
                                  "start_box_position_m", "inside the platform"),
    "small subject": (dict(subject=Subject("small", "female", 1.0, 20.0)), "end_box_position_m", "out of reach"),
    "no such subject": (dict(subject=99), "subject", "99"),
    "not a field": (dict(weight=3.0), "weight", "not a Task field"),
    "not a load field": (dict(load={"weight": 3.0}), "load.weight", "not a field of Load"),
}


@pytest.mark.parametrize("case", sorted(VARIANT_BAD))
def test_bad_variant_gets_the_same_one_clear_error(case):
    changes, field, word = VARIANT_BAD[case]
    with pytest.raises(TaskFileError) as info:
        vary_task(load_task("default"), **changes)
    assert info.value.field == field, str(info.value)
    assert word in str(info.value) and str(info.value).startswith(field + ": ")
