"""Package data is found through mmh_drake.resources, inside the package, and nowhere else."""

from pathlib import Path

import pytest

from mmh_drake.body.subjects import load_subjects
from mmh_drake.errors import InputError, TaskFileError
from mmh_drake.resources import (data_dir, find_task, list_marker_sets, list_models, list_tasks, marker_set_path,
                                 model_path, subjects_csv, task_path, tasks_dir)

PACKAGE = Path(__file__).resolve().parent.parent / "mmh_drake"


def test_data_lives_inside_the_package():
    assert data_dir().resolve() == (PACKAGE / "data").resolve()
    for p in (tasks_dir(), task_path("default"), subjects_csv(), model_path("worker_default.urdf")):
        assert p.resolve().is_relative_to(data_dir().resolve()) and p.exists(), p


def test_task_names_with_or_without_suffix_and_nothing_outside_the_folder():
    assert task_path("default") == task_path("default.toml") == tasks_dir() / "default.toml"
    assert find_task("base/original") == tasks_dir() / "base" / "original.toml"
    for outside in ("../subjects.csv", "../../pyproject", "/etc/hostname", "", "nope"):
        assert find_task(outside) is None, outside
    with pytest.raises(TaskFileError) as info:
        task_path("nope")
    assert info.value.field == "task" and "default" in info.value.allowed
    assert list_tasks() == sorted(p.stem for p in (PACKAGE / "data" / "tasks").glob("*.toml")
                                  if not p.stem.startswith("experiment_"))  # experiments are not tasks


def test_subjects_table_is_the_packaged_csv():
    assert subjects_csv().read_text().splitlines()[0] == "id,sex,age,stature_m,body_mass_kg"
    # The original experiment had ten subjects (README, Body model).
    assert list(load_subjects()) == [str(i) for i in range(1, 11)]


def test_models_by_name_and_a_clear_error_otherwise():
    assert {"worker_default.urdf", "two_link.urdf"} <= set(list_models())
    assert model_path("worker_default") == model_path("worker_default.urdf")
    assert "<robot" in model_path("worker_default").read_text()
    with pytest.raises(InputError) as info:
        model_path("worker_female")
    assert info.value.field == "model" and "worker_default.urdf" in info.value.allowed


def test_marker_sets_folder_may_be_empty():
    with pytest.raises(InputError) as info:
        marker_set_path("plug_in_gait")
    assert info.value.field == "marker_set"
    assert ("none packaged" in info.value.allowed) == (list_marker_sets() == [])


def test_no_module_locates_files_relative_to_its_source():
    # Paths built from __file__ break in a regular install; resources is the one way in.
    offenders = [p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py") if "__file__" in p.read_text()]
    assert offenders == []
