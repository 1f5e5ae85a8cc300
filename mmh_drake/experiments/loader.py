"""Experiment files (TOML) -> validated :class:`~mmh_drake.experiments.schema.Experiment`.

Form (``mmh_drake/data/tasks/experiment_original.toml`` is the commented example)::

    name = "original"
    task = "{range}_{speed}_{weight}"      # a task name (or file, relative to this file) per condition
    subjects = [1, 2, 3]                    # ids of the subjects table, or "all"
    replications = 3
    method = "frame-ik"                     # frame-ik | trajopt
    out = "results/experiment_original"     # default output folder of mmh-drake batch
    [factors]                               # factor = its levels, in this order in the table
    range = ["lift", "twist", "step"]
    [variation]                             # what differs between replications (schema.ReplicationVariation)
    seed = 2026
    duration_sd = 0.05
    start_forward_sd_m = 0.01

Every problem is one :class:`~mmh_drake.experiments.schema.ExperimentFileError` naming the
field, the value and what is allowed, raised before anything is simulated: unknown keys,
numbers out of range, a pattern that does not use exactly the factors, a condition whose
task file does not exist, an unknown subject.
"""

from __future__ import annotations

import string
import tomllib
from pathlib import Path

from ..body.subjects import load_subjects
from ..errors import InputError
from ..resources import TASK_SUFFIX, find_experiment, find_task, list_experiments, list_tasks
from ..tasks.schema import FRAMES_RANGE, Method
from .schema import (DURATION_SD_RANGE, REPLICATIONS_RANGE, START_FORWARD_SD_RANGE_M, Experiment,
                     ExperimentFileError, ReplicationVariation)

TOP_KEYS = ("name", "description", "task", "subjects", "replications", "method", "out", "frames", "factors",
            "variation")
VARIATION_KEYS = ("seed", "duration_sd", "start_forward_sd_m")


def experiment_file(path) -> Path:
    """The experiment file ``path`` (a file, or the name of a packaged experiment)."""
    p = Path(path)
    if p.is_file():
        return p
    packaged = find_experiment(p.name) if len(p.parts) == 1 else None
    if packaged is None:
        raise ExperimentFileError("EXPERIMENT", f"no experiment file {str(path)!r}",
                                  "a TOML file, or a packaged experiment: " + ", ".join(list_experiments()))
    return packaged


def load_experiment(path) -> Experiment:
    """Read and validate an experiment file (see the module docstring)."""
    p = experiment_file(path)
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ExperimentFileError(str(p), f"is not valid TOML ({e})") from None
    return parse_experiment(data, p)


def _fail(field: str, message: str, allowed: str | None = None):
    raise ExperimentFileError(field, message, allowed)


def _check_keys(table: dict, allowed: tuple[str, ...], prefix: str) -> None:
    for key in table:
        if key not in allowed:
            _fail(f"{prefix}{key}", "unknown key", ", ".join(allowed))


def _integer(data: dict, key: str, low: int, high: int, default=None) -> int:
    value = data.get(key, default)
    if value is None:
        _fail(key, "missing", f"an integer from {low} to {high}")
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        _fail(key, f"{value!r} is not in range", f"an integer from {low} to {high}")
    return value


def _number(data: dict, key: str, low: float, high: float, field: str) -> float:
    value = data.get(key)
    allowed = f"a number from {low:g} to {high:g}"
    if value is None:
        _fail(field, "missing", allowed)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        _fail(field, f"{value!r} is not in range", allowed)
    return float(value)


def _string(data: dict, key: str, default=None) -> str:
    value = data.get(key, default)
    if not isinstance(value, str) or not value.strip():
        _fail(key, "missing" if value is None else f"{value!r} is not a non-empty string", "a non-empty string")
    return value


def parse_experiment(data: dict, path: Path) -> Experiment:
    """Validate the dict of an experiment file read from ``path``."""
    _check_keys(data, TOP_KEYS, "")
    name = _string(data, "name")
    pattern = _string(data, "task")
    factors_data = data.get("factors")
    if not isinstance(factors_data, dict) or not factors_data:
        _fail("factors", "missing or empty", "a [factors] table: factor = [levels]")
    factors = []
    for factor, levels in factors_data.items():
        if not factor.isidentifier():
            _fail(f"factors.{factor}", "is not a name", "letters, digits and _")
        if (not isinstance(levels, list) or not levels or not all(isinstance(x, str) and x for x in levels)
                or len(set(levels)) != len(levels)):
            _fail(f"factors.{factor}", f"{levels!r}", "a list of distinct, non-empty level names")
        factors.append((factor, tuple(levels)))
    used = {f for _, f, _, _ in string.Formatter().parse(pattern) if f is not None}
    names = {f for f, _ in factors}
    if used != names:
        _fail("task", f"{pattern!r} uses {sorted(used)}", "a pattern with one {field} per factor: "
              + ", ".join(sorted(names)))
    experiment = Experiment(
        name=name, description=str(data.get("description", "")), factors=tuple(factors), task_pattern=pattern,
        subjects=_subjects(data.get("subjects")),
        replications=_integer(data, "replications", *REPLICATIONS_RANGE),
        variation=_variation(data.get("variation")), method=_method(data.get("method", Method.FRAME_IK.value)),
        out=Path(_string(data, "out", f"results/{path.stem}")),
        frames=_integer(data, "frames", *FRAMES_RANGE) if "frames" in data else None, source=str(path))
    for condition in condition_levels(experiment):
        task_file(experiment, condition)  # every condition's task exists
    return experiment


def _subjects(value) -> tuple[str, ...]:
    known = load_subjects()
    if value == "all":
        return tuple(known)
    if not isinstance(value, list) or not value:
        _fail("subjects", "missing" if value is None else f"{value!r}", '"all" or a list of subject ids')
    ids = tuple(str(v).strip() for v in value)
    for sid in ids:
        if sid not in known:
            _fail("subjects", f"no subject with id {sid!r}", ", ".join(known))
    if len(set(ids)) != len(ids):
        _fail("subjects", f"{value!r} repeats a subject", "distinct subject ids")
    return ids


def _variation(value) -> ReplicationVariation:
    if not isinstance(value, dict):
        _fail("variation", "missing", "a [variation] table with " + ", ".join(VARIATION_KEYS))
    _check_keys(value, VARIATION_KEYS, "variation.")
    seed = value.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail("variation.seed", f"{seed!r}", "a non-negative integer")
    return ReplicationVariation(seed, _number(value, "duration_sd", *DURATION_SD_RANGE, "variation.duration_sd"),
                                _number(value, "start_forward_sd_m", *START_FORWARD_SD_RANGE_M,
                                        "variation.start_forward_sd_m"))


def _method(value) -> Method:
    try:
        return Method.parse(value)
    except InputError as e:
        raise ExperimentFileError("method", f"unknown method {value!r}", e.allowed) from None


def condition_levels(experiment: Experiment) -> list[dict[str, str]]:
    """Every combination of factor levels, the first factor varying slowest."""
    combos: list[dict[str, str]] = [{}]
    for factor, levels in experiment.factors:
        combos = [{**c, factor: level} for c in combos for level in levels]
    return combos


def task_file(experiment: Experiment, condition: dict[str, str]) -> Path:
    """The task file of one condition: ``task_pattern`` formatted, as a file next to the
    experiment file, else a packaged task."""
    name = experiment.task_pattern.format(**condition)
    here = Path(experiment.source).parent / (name if name.endswith(TASK_SUFFIX) else name + TASK_SUFFIX)
    found = here if here.is_file() else find_task(name)
    if found is None:
        levels = ", ".join(f"{k}={v}" for k, v in condition.items())
        _fail("task", f"no task {name!r} for {levels}", "a task file next to the experiment file or a packaged "
              "task: " + ", ".join(list_tasks()))
    return found
