"""Programmatic task variants, validated exactly like a task file.

``dataclasses.replace`` on a :class:`Task` would skip every check (ranges, handle sides,
reach, the box clear of the platform). :func:`vary_task` instead writes the changed task
back into the task-file form (:func:`task_to_data`) and parses that with the same
:func:`~mmh_drake.tasks.loader.parse_task` a file goes through, ``check_layout`` included,
so a variant is valid by the same rules as a file or it is a
:class:`~mmh_drake.errors.TaskFileError`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from enum import Enum

import numpy as np

from ..errors import InputError, TaskFileError
from .loader import parse_task, with_location
from .schema import ShoulderLawForm, Task

TASK_FIELDS = tuple(f.name for f in dataclasses.fields(Task))


def vary_task(task: Task, **changes) -> Task:
    """``task`` with some fields changed, fully validated.

    Values are what the Task fields hold (``duration_s=2.0``, ``load=Load(...)``); for a
    field holding a dataclass, a mapping changes only the named fields inside it
    (``load={"mass_kg": 15.0}``, ``solver={"max_retries": 0}``, nested as deep as needed).
    ``subject`` may also be a subjects-file id (``subject=3``), as in ``load_task``."""
    unknown = sorted(set(changes) - set(TASK_FIELDS))
    if unknown:
        raise TaskFileError(unknown[0], "is not a Task field", ", ".join(TASK_FIELDS))
    subject = changes.pop("subject", None)
    try:
        fields = {name: _changed(name, getattr(task, name), value) for name, value in changes.items()}
        # not returned: only the form parse_task validates. A dataclass with its own checks
        # (LiftingConditions) may refuse a value already here: the same one-line error.
        candidate = dataclasses.replace(task, **fields)
    except InputError as e:
        raise with_location(e, f"a variant of {task.name!r}") from None
    try:
        return parse_task(task_to_data(candidate), subject_override=subject, source=candidate.source)
    except TaskFileError as e:
        raise with_location(e, f"a variant of {task.name!r}") from None


def task_to_data(task: Task) -> dict:
    """The task-file form of ``task`` (the dict ``tomllib`` would give): parsed again it
    gives an equal Task. The subject is written inline, the load in kg."""
    s, load, ws, law, solver = task.subject, task.load, task.workstation, task.listing_law, task.solver
    subject = {"name": s.name, "sex": s.sex.value, "stature_m": s.stature_m, "body_mass_kg": s.body_mass_kg,
               "table": task.table.value}
    if s.age_y is not None:
        subject["age_y"] = s.age_y
    workstation: dict = {"floor_height_m": ws.floor_height_m}
    if ws.platform is not None:
        workstation["platform"] = _fields(ws.platform)
    # The form and the parameters it uses; another form's parameters only when they were
    # changed from their defaults, so that the parser refuses the mix (a variant giving a
    # slope to a Listing's-plane task must say form="linear", never lose the slope).
    listing = {"form": law.form, "dependent": law.dependent, "independent": law.independent, "enabled": law.enabled}
    if law.form is ShoulderLawForm.LINEAR or law.slope != 0.0 or law.intercept_deg != 0.0:
        listing.update(slope=law.slope, intercept_deg=law.intercept_deg)
    if law.donders is not None:
        listing["donders"] = _fields(law.donders)
    data = {
        "name": task.name, "kind": task.kind, "description": task.description, "twist_deg": task.twist_deg,
        "duration_s": task.duration_s, "frames": task.frames, "clearance_m": task.clearance_m,
        "balance_margin_m": task.balance_margin_m, "start_box_position_m": task.start_box_position_m,
        "end_box_position_m": task.end_box_position_m, "subject": subject,
        "load": {"unit": "kg", "mass": load.mass_kg, "size_m": load.size_m,
                 "p_BoxHandleR": load.p_BoxHandleR, "p_BoxHandleL": load.p_BoxHandleL},
        "workstation": workstation, "listing_law": listing, "solver": _fields(solver),
        "niosh": _fields(task.niosh),
        **({} if task.walk is None else {"walk": _fields(task.walk)}),
    }
    return _plain(data)


def _changed(name: str, current, value):
    """``value``, or for a mapping onto a dataclass, ``current`` with those fields replaced."""
    if not (isinstance(value, Mapping) and dataclasses.is_dataclass(current)):
        return value
    names = [f.name for f in dataclasses.fields(current)]
    unknown = sorted(set(value) - set(names))
    if unknown:
        raise TaskFileError(f"{name}.{unknown[0]}", f"is not a field of {type(current).__name__}", ", ".join(names))
    return dataclasses.replace(current, **{k: _changed(f"{name}.{k}", getattr(current, k), v) for k, v in value.items()})


def _fields(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}


def _plain(value):
    """TOML's types: tuples and arrays as lists, NumPy scalars as Python numbers. Anything
    else is left as it is, for the parser to reject with the field's name."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Enum):  # Method, Technique, LiftingDuration, Coupling: task-file strings
        return value.value
    return value
