"""Reading task files: TOML (merged with the files it ``extends``, see
:mod:`~mmh_drake.tasks.extends`) -> validated :class:`~mmh_drake.tasks.schema.Task`.

Every problem is a :class:`~mmh_drake.errors.TaskFileError` naming the dotted field
(``load.mass``, ``start_box_position_m``) and what would have been accepted, raised before
any solving.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..body.anthropometry import AGE_RANGE_Y, BODY_MASS_RANGE_KG, DEFAULT_SUBJECT, STATURE_RANGE_M, Subject, Table
from ..body.subjects import subject_by_id
from ..errors import InputError, TaskFileError
from ..resources import find_task, list_tasks, tasks_dir
from .extends import read_task_file
from .schema import (BALANCE_MARGIN_RANGE_M, BOX_SIZE_RANGE_M, CLEARANCE_RANGE_M, CONTACT_TOL_M, DEFAULT_FRAMES,
                     DURATION_RANGE_S, FRAMES_RANGE, HANDLE_OUTSIDE_BOX_M, KINDS, LB_TO_KG, LOAD_MASS_RANGE_KG,
                     NIOSH_FREQUENCY_RANGE_LIFTS_PER_MIN, POSITION_RANGE_M, SHOULDER_ANGLES, SOLVERS,
                     TASK_LIFTING_CONDITIONS, TWIST_RANGE_DEG, Coupling, DondersSurface, LiftingConditions,
                     LiftingDuration, ListingLaw, Load, Method, Platform, ShoulderLawForm, SolverOptions, Task,
                     Technique, Vec3, Workstation)
from .validation import check_layout
from .walk import WALK_DISTANCE_RANGE_M, WALK_SPEED_RANGE_M_PER_S, WALKING_KINDS, Walk

#: The packaged task files (``mmh_drake/data/tasks``); :func:`load_task` takes their names.
TASKS_DIR = tasks_dir()

_MISSING = object()


class _Section:
    """A TOML table being consumed: typed getters raising TaskFileError with dotted field
    names (a missing key returns ``default`` if one is given), and :meth:`finish`, which
    rejects keys nobody asked for (typos)."""

    def __init__(self, data, prefix: str):
        name = prefix.rstrip(".")
        if not isinstance(data, dict):
            raise TaskFileError(name, f"must be a table, got {data!r}", f"a [{name}] section")
        self.data, self.prefix, self.used = dict(data), prefix, set()

    def name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def get(self, key: str, default, allowed: str | None):
        """(present, value); raises if missing without a default."""
        self.used.add(key)
        if key in self.data:
            return True, self.data[key]
        if default is _MISSING:
            raise TaskFileError(self.name(key), "missing", allowed)
        return False, default

    def number(self, key, low, high, unit="", default=_MISSING) -> float:
        suffix = f" {unit}" if unit else ""
        allowed = f"a number from {low:g} to {high:g}{suffix}"
        present, value = self.get(key, default, allowed)
        return _number(self.name(key), value, low, high, suffix, allowed) if present else value

    def integer(self, key, low, high, default=_MISSING) -> int:
        allowed = f"an integer from {low} to {high}"
        present, value = self.get(key, default, allowed)
        if present and (isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high):
            raise TaskFileError(self.name(key), f"{value!r} is not in range", allowed)
        return value

    def string(self, key, choices=None, default=_MISSING) -> str:
        allowed = ", ".join(choices) if choices else "a string"
        present, value = self.get(key, default, allowed)
        if present and (not isinstance(value, str) or (choices and value not in choices)):
            raise TaskFileError(self.name(key), f"unknown value {value!r}", allowed)
        return value

    def boolean(self, key, default=_MISSING) -> bool:
        present, value = self.get(key, default, "true or false")
        if present and not isinstance(value, bool):
            raise TaskFileError(self.name(key), f"{value!r} is not a boolean", "true or false")
        return value

    def vec3(self, key, low, high, default=_MISSING) -> Vec3:
        allowed = f"3 numbers [x, y, z] in m, each from {low:g} to {high:g}"
        present, value = self.get(key, default, allowed)
        if not present:
            return value
        if not isinstance(value, list) or len(value) != 3:
            raise TaskFileError(self.name(key), f"{value!r} is not a list of 3 numbers", allowed)
        return tuple(_number(f"{self.name(key)}[{i}]", v, low, high, " m", allowed) for i, v in enumerate(value))

    def section(self, key: str, required: bool = True) -> "_Section | None":
        present, value = self.get(key, _MISSING if required else None, f"a [{self.name(key)}] section")
        return _Section(value, f"{self.name(key)}.") if present else None

    def finish(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise TaskFileError(self.name(unknown[0]), "unknown key (a typo?)", ", ".join(sorted(self.used)))


def _number(name: str, value, low: float, high: float, suffix: str, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskFileError(name, f"{value!r} is not a number", allowed)
    x = float(value)
    if not math.isfinite(x):
        raise TaskFileError(name, f"{value!r} is not finite", allowed)
    if not low <= x <= high:
        raise TaskFileError(name, f"{x:g}{suffix} is out of range", allowed)
    return x


def _message(e: InputError) -> str:
    """The message part of an InputError's text (without 'field: ' and '(allowed: ...)')."""
    text = str(e)[len(e.field) + 2:]
    tail = f" (allowed: {e.allowed})" if e.allowed else ""
    return text[:len(text) - len(tail)] if tail and text.endswith(tail) else text


def _subject_by_id(field_name: str, sid) -> Subject:
    if isinstance(sid, bool) or not isinstance(sid, (int, str)):
        raise TaskFileError(field_name, f"{sid!r} is not an id", "'default' or an id of the packaged subjects table")
    if str(sid).strip().lower() == "default":
        return DEFAULT_SUBJECT
    try:
        return subject_by_id(sid)
    except InputError as e:
        raise TaskFileError(field_name, _message(e), e.allowed) from None


def _parse_subject(sec: _Section) -> tuple[Subject, Table]:
    table = Table.parse(sec.string("table", tuple(t.value for t in Table), default=Table.WINTER_1990.value))
    if "id" in sec.data:
        subject = _subject_by_id(sec.name("id"), sec.get("id", _MISSING, None)[1])
        inline = sorted(set(sec.data) - {"id", "table"})
        if inline:
            raise TaskFileError(sec.name(inline[0]), "give either an id or inline values, not both",
                                "id (+ table), or sex + stature_m + body_mass_kg (+ age_y, name, table)")
        return subject, table
    sex = sec.string("sex", ("male", "female"))
    stature = sec.number("stature_m", *STATURE_RANGE_M, "m")
    mass = sec.number("body_mass_kg", *BODY_MASS_RANGE_KG, "kg")
    age = sec.number("age_y", *AGE_RANGE_Y, "years", default=None)
    name = sec.string("name", default=f"inline {sex} {stature:g} m {mass:g} kg")
    sec.finish()
    try:
        return Subject(name, sex, stature, mass, age), table
    except InputError as e:
        raise TaskFileError(sec.name(e.field), _message(e), e.allowed) from None


def _parse_load(sec: _Section) -> Load:
    unit = sec.string("unit", ("kg", "lb"))
    scale = 1.0 if unit == "kg" else LB_TO_KG
    mass = sec.number("mass", LOAD_MASS_RANGE_KG[0] / scale, LOAD_MASS_RANGE_KG[1] / scale, unit)
    size = sec.vec3("size_m", *BOX_SIZE_RANGE_M)
    half = 0.5 * np.asarray(size) + HANDLE_OUTSIDE_BOX_M
    handles = []
    for key, side in (("p_BoxHandleR", -1.0), ("p_BoxHandleL", 1.0)):
        p = sec.vec3(key, -2.0, 2.0)
        if np.any(np.abs(p) > half):
            raise TaskFileError(sec.name(key), f"{list(p)} is outside the box",
                                f"within the box half-size + {HANDLE_OUTSIDE_BOX_M:g} m: {np.round(half, 4).tolist()}")
        if side * p[1] <= 0.0:
            raise TaskFileError(sec.name(key), f"y = {p[1]:g} m is on the wrong side",
                                "y < 0 for the right handle, y > 0 for the left (box y: to the worker's left)")
        handles.append(p)
    sec.finish()
    return Load(mass * scale, size, *handles)


def _parse_workstation(sec: _Section | None) -> Workstation:
    if sec is None:
        return Workstation()
    floor = sec.number("floor_height_m", -1.0, 1.0, "m", default=0.0)
    psec = sec.section("platform", required=False)
    sec.finish()
    if psec is None:
        return Workstation(floor)
    top = psec.vec3("top_centre_m", *POSITION_RANGE_M)
    size = psec.vec3("size_m", 0.01, 5.0)
    yaw = psec.number("yaw_deg", -180.0, 180.0, "deg", default=0.0)
    psec.finish()
    if top[2] - size[2] < floor - CONTACT_TOL_M:
        raise TaskFileError(psec.name("size_m"), f"the platform reaches {top[2] - size[2]:g} m, below the floor",
                            f"thickness <= top height above the floor ({top[2] - floor:g} m)")
    return Workstation(floor, Platform(top, size, yaw))


def _parse_listing(sec: _Section | None) -> ListingLaw:
    if sec is None:
        return ListingLaw()
    linear_keys = [k for k in ("slope", "intercept_deg") if k in sec.data]
    if "form" in sec.data:
        form = ShoulderLawForm(sec.string("form", [f.value for f in ShoulderLawForm]))
    else:  # inferred from what is given: a surface, a line, or neither (Listing's plane)
        form = (ShoulderLawForm.DONDERS if "donders" in sec.data else
                ShoulderLawForm.LINEAR if linear_keys else ShoulderLawForm.LISTING_PLANE)
    if form is not ShoulderLawForm.LINEAR and linear_keys:
        raise TaskFileError(sec.name(linear_keys[0]), f"is a parameter of the linear law, not of {form.value}",
                            "slope and intercept_deg only with form = \"linear\"")
    if form is not ShoulderLawForm.DONDERS and "donders" in sec.data:
        raise TaskFileError(sec.name("donders"), f"is the surface of the donders law, not of {form.value}",
                            "[listing_law.donders] only with form = \"donders\"")
    dep = sec.string("dependent", SHOULDER_ANGLES, default="shoulder_rotation")
    ind = sec.string("independent", SHOULDER_ANGLES, default="shoulder_flexion")
    if dep == ind:
        raise TaskFileError(sec.name("independent"), "must differ from listing_law.dependent",
                            ", ".join(a for a in SHOULDER_ANGLES if a != dep))
    law = dict(slope=sec.number("slope", -5.0, 5.0, default=0.0),
               intercept_deg=sec.number("intercept_deg", -90.0, 90.0, "deg", default=0.0),
               enabled=sec.boolean("enabled", default=True))
    dsec = sec.section("donders", required=form is ShoulderLawForm.DONDERS)
    sec.finish()
    donders = None
    if dsec is not None:
        donders = DondersSurface(*(dsec.number(k, -10.0, 10.0, default=0.0) for k in "abcdef"))
        dsec.finish()
    return ListingLaw(dep, ind, donders=donders, form=form, **law)


def _parse_solver(sec: _Section | None) -> SolverOptions:
    d = SolverOptions()
    if sec is None:
        return d
    tol = (1e-12, 1e-2)
    out = SolverOptions(sec.string("name", SOLVERS, d.name),
                        sec.number("feasibility_tolerance", *tol, default=d.feasibility_tolerance),
                        sec.number("optimality_tolerance", *tol, default=d.optimality_tolerance),
                        sec.integer("max_iterations", 1, 100_000, d.max_iterations),
                        sec.integer("max_retries", 0, 20, d.max_retries), sec.boolean("keep_going", d.keep_going),
                        method=Method(sec.string("method", [m.value for m in Method], d.method.value)),
                        technique=Technique(sec.string("technique", [t.value for t in Technique], d.technique.value)))
    sec.finish()
    return out


def _parse_niosh(sec: _Section | None) -> LiftingConditions:
    """``[niosh]``: frequency, duration and coupling of the lift for the NIOSH lifting
    equation; each missing key takes TASK_LIFTING_CONDITIONS' value."""
    d = TASK_LIFTING_CONDITIONS
    if sec is None:
        return d
    out = LiftingConditions(
        sec.number("frequency_lifts_per_min", *NIOSH_FREQUENCY_RANGE_LIFTS_PER_MIN, "lifts/min",
                   default=d.frequency_lifts_per_min),
        LiftingDuration(sec.string("duration", [x.value for x in LiftingDuration], d.duration.value)),
        Coupling(sec.string("coupling", [x.value for x in Coupling], d.coupling.value)))
    sec.finish()
    return out


def _parse_walk(sec: _Section | None, kind: str) -> Walk | None:
    """``[walk]``: required for the kinds that walk (step, carry), refused for the others."""
    if kind not in WALKING_KINDS:
        if sec is not None:
            raise TaskFileError("walk", f"a {kind} task does not walk", f"[walk] only for kind {' or '.join(WALKING_KINDS)}")
        return None
    if sec is None:
        raise TaskFileError("walk", f"a {kind} task needs a [walk] section",
                            "[walk] with distance_m (and optionally speed_m_per_s, lead_foot)")
    d = Walk(0.0)
    out = Walk(sec.number("distance_m", *WALK_DISTANCE_RANGE_M, "m"),
               sec.number("speed_m_per_s", *WALK_SPEED_RANGE_M_PER_S, "m/s", default=d.speed_m_per_s),
               sec.string("lead_foot", ["r", "l"], d.lead_foot))
    sec.finish()
    return out


def parse_task(data: dict, subject_override: Subject | int | str | None = None, source: str = "") -> Task:
    """Build and validate a :class:`Task` from a TOML-like dict (see :func:`load_task`)."""
    top = _Section(data, "")
    name = top.string("name")
    if not name.strip():
        raise TaskFileError("name", "must not be empty", "a non-empty string")
    kind = top.string("kind", KINDS)
    twist = top.number("twist_deg", *TWIST_RANGE_DEG, "deg", default=0.0)
    if (kind == "twist") == (twist == 0.0):
        raise TaskFileError("twist_deg", f"{twist:g} deg does not fit kind {kind!r}",
                            "0 for a lift, step or carry; non-zero, -90 to 90 deg, for a twist")
    fields = dict(
        name=name, kind=kind, twist_deg=twist,
        description=top.string("description", default=""),
        duration_s=top.number("duration_s", *DURATION_RANGE_S, "s"),
        frames=top.integer("frames", *FRAMES_RANGE, default=DEFAULT_FRAMES[kind]),
        clearance_m=top.number("clearance_m", *CLEARANCE_RANGE_M, "m", default=0.05),
        balance_margin_m=top.number("balance_margin_m", *BALANCE_MARGIN_RANGE_M, "m", default=0.02),
        start_box_position_m=top.vec3("start_box_position_m", *POSITION_RANGE_M),
        end_box_position_m=top.vec3("end_box_position_m", *POSITION_RANGE_M))
    subject, table = _parse_subject(top.section("subject"))
    if subject_override is not None:
        subject = (subject_override if isinstance(subject_override, Subject)
                   else _subject_by_id("subject", subject_override))
    task = Task(subject=subject, table=table, load=_parse_load(top.section("load")),
                workstation=_parse_workstation(top.section("workstation", required=False)),
                listing_law=_parse_listing(top.section("listing_law", required=False)),
                solver=_parse_solver(top.section("solver", required=False)),
                niosh=_parse_niosh(top.section("niosh", required=False)),
                walk=_parse_walk(top.section("walk", required=False), kind), source=source, **fields)
    top.finish()
    check_layout(task)
    return task


def load_task(path: str | Path, subject_override: Subject | int | str | None = None) -> Task:
    """Read and validate a task file, merged with the files it ``extends``. ``path`` is a
    file path or the name of a packaged task (``"default"``, ``"twist_fast_20lb.toml"``; an
    existing file of that name wins). ``subject_override`` (a Subject or a subjects-table id)
    replaces the file's subject; reach is checked for that subject."""
    p = Path(path)
    if not p.is_file() and len(p.parts) == 1:
        p = find_task(p.name) or p
    if not p.is_file():
        raise TaskFileError("task", f"no task file {str(path)!r}", ", ".join(list_tasks()))
    merged = read_task_file(p)
    try:
        return parse_task(merged.data, subject_override, source=str(p))
    except TaskFileError as e:
        raise with_location(e, merged.where(e.field)) from None


def with_location(e: InputError, where: str) -> TaskFileError:
    """``e`` (a TaskFileError, or an InputError of a dataclass's own checks) as a
    TaskFileError with ``[in WHERE]`` (a file, or what a variant was made from) after its message."""
    return TaskFileError(e.field, f"{_message(e)} [in {where}]", e.allowed)
