"""Package data (``mmh_drake/data/``), found with :mod:`importlib.resources`.

The one place that knows where bundled files live, so a regular ``pip install .``
(not only an editable one) finds them::

    data/tasks/*.toml        task files, one per name (``list_tasks()``)
    data/tasks/base/*.toml   partial files the tasks ``extends`` (not tasks themselves)
    data/tasks/experiment_*.toml  experiment files (``mmh-drake batch``), not tasks
    data/subjects.csv        the original experiment's ten subjects
    data/models/*.urdf       committed models (default worker, two-link body)
    data/marker_sets/*       marker sets for measured motion (none shipped yet)

Every function returns a real :class:`~pathlib.Path`: Drake's parsers and ``open`` need
files on disk, so an installation that keeps the package inside a zip archive is refused
with one clear error instead of failing later in a parser.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path, PurePosixPath

from .errors import InputError, MmhError, TaskFileError

TASK_SUFFIX = ".toml"
MODEL_SUFFIX = ".urdf"
#: Sub-folder of the tasks folder holding partial files (bases), not tasks themselves.
BASES_FOLDER = "base"
#: Packaged files named so are experiments (factorial designs over tasks), not tasks.
EXPERIMENT_PREFIX = "experiment_"


def data_dir() -> Path:
    """The installed ``mmh_drake/data`` folder."""
    root = files("mmh_drake") / "data"
    if not isinstance(root, Path) or not root.is_dir():
        raise MmhError(f"mmh_drake's package data is not a folder on disk ({root}); "
                       "install mmh-drake from a wheel or source tree, not as a zip archive")
    return root


def tasks_dir() -> Path:
    """The folder of the packaged task files."""
    return data_dir() / "tasks"


def list_tasks() -> list[str]:
    """Names of the packaged tasks (file names without ``.toml``), sorted; the partial
    files under ``tasks/base/`` and the experiment files are not tasks and are not listed."""
    return sorted(p.stem for p in tasks_dir().glob(f"*{TASK_SUFFIX}") if not p.stem.startswith(EXPERIMENT_PREFIX))


def list_experiments() -> list[str]:
    """Names of the packaged experiment files (``experiment_original``), sorted."""
    return sorted(p.stem for p in tasks_dir().glob(f"{EXPERIMENT_PREFIX}*{TASK_SUFFIX}"))


def find_experiment(name: str) -> Path | None:
    """The packaged experiment file called ``name`` (``"experiment_original"``, with or
    without ``.toml``), or None."""
    stem = str(name)[:-len(TASK_SUFFIX)] if str(name).endswith(TASK_SUFFIX) else str(name)
    return tasks_dir() / f"{stem}{TASK_SUFFIX}" if stem in list_experiments() else None


def list_task_bases() -> list[str]:
    """Names of the packaged partial files tasks extend (``"base/original"``), sorted."""
    return sorted(f"{BASES_FOLDER}/{p.stem}" for p in (tasks_dir() / BASES_FOLDER).glob(f"*{TASK_SUFFIX}"))


def find_task(name: str) -> Path | None:
    """The packaged task file called ``name`` (``"default"``, ``"twist_fast_20lb.toml"``,
    or a base such as ``"base/original"``), or None if there is none."""
    rel = PurePosixPath(str(name).replace("\\", "/"))
    if rel.is_absolute() or ".." in rel.parts or not rel.parts or rel.name.startswith(EXPERIMENT_PREFIX):
        return None  # only task names inside the packaged tasks folder
    if rel.suffix != TASK_SUFFIX:
        rel = rel.with_name(rel.name + TASK_SUFFIX)
    p = tasks_dir().joinpath(*rel.parts)
    return p if p.is_file() else None


def task_path(name: str) -> Path:
    """Like :func:`find_task`, but a name that is not packaged is a TaskFileError."""
    p = find_task(name)
    if p is None:
        raise TaskFileError("task", f"no packaged task {str(name)!r}", ", ".join(list_tasks()))
    return p


def subjects_csv() -> Path:
    """The packaged subjects table (columns id, sex, age, stature_m, body_mass_kg)."""
    return data_dir() / "subjects.csv"


def list_models() -> list[str]:
    """File names of the packaged models, sorted."""
    return _list(data_dir() / "models")


def model_path(name: str) -> Path:
    """A packaged model by file name (``"worker_default.urdf"``; ``.urdf`` may be left off)."""
    return _find("model", data_dir() / "models", name, MODEL_SUFFIX)


def list_marker_sets() -> list[str]:
    """File names of the packaged marker sets, sorted (empty while none is shipped)."""
    return _list(data_dir() / "marker_sets")


def marker_set_path(name: str) -> Path:
    """A packaged marker set by file name, or by its name without the extension."""
    return _find("marker_set", data_dir() / "marker_sets", name, None)


def _list(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []


def _find(kind: str, folder: Path, name: str, suffix: str | None) -> Path:
    """The file ``name`` in ``folder``; without an extension, ``name + suffix`` or (suffix
    None) the one file of that stem."""
    names = _list(folder)
    text = str(name)
    if text in names:
        return folder / text
    stem_matches = [n for n in names if (n == text + suffix if suffix else Path(n).stem == text)]
    if len(stem_matches) == 1:
        return folder / stem_matches[0]
    allowed = ", ".join(names) if names else f"none packaged (mmh_drake/data/{folder.name}/ is empty)"
    reason = "is ambiguous" if stem_matches else "is not packaged"
    raise InputError(kind, f"{text!r} {reason}", allowed)
