"""The trials of an experiment: every (subject, condition, replication), with its varied task.

Order (the table's): subjects as listed, then conditions with the first factor varying
slowest, then replications. Each trial's task is the condition's task file for that
subject, varied by the replication's seeded draw (:class:`~.schema.ReplicationVariation`)
through :func:`~mmh_drake.tasks.variants.vary_task`, so every variant is validated like a
file before anything is simulated.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..tasks.loader import load_task
from ..tasks.schema import Method, Task
from ..tasks.variants import vary_task
from .loader import condition_levels, task_file
from .schema import CLIP_SDS, Experiment, ExperimentFileError


@dataclass(frozen=True)
class Trial:
    """One trial. ``condition`` {factor: level}; ``replication`` from 1; ``duration_scale``
    and ``start_forward_offset_m`` the replication's draw (1 and 0 without variation);
    ``task`` the varied task (subject set); ``trial_id`` names its folder."""

    index: int
    trial_id: str
    subject: str
    condition: tuple[tuple[str, str], ...]
    replication: int
    duration_scale: float
    start_forward_offset_m: float
    task: Task
    method: Method
    frames: int | None

    @property
    def levels(self) -> dict[str, str]:
        return dict(self.condition)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what the trial computes: id, method, frames and the full task (its
        source path left out). A finished trial whose fingerprint differs (a task file was
        edited) is run again."""
        task = dataclasses.replace(self.task, source="")
        return hashlib.sha256(repr((self.trial_id, self.method.value, self.frames, task)).encode()).hexdigest()


def design_key(name: str, trials: list["Trial"]) -> str:
    """SHA-256 of an experiment's name and trial ids: the identity of a batch folder."""
    return hashlib.sha256(repr((name, [t.trial_id for t in trials])).encode()).hexdigest()


def replication_draw(experiment: Experiment, subject_index: int, condition_index: int,
                     replication: int) -> tuple[float, float]:
    """(duration scale, start forward offset m) of one trial: two standard normal draws of
    ``default_rng([seed, subject_index, condition_index, replication])`` clipped at
    +-CLIP_SDS, times the SDs."""
    v = experiment.variation
    z = np.clip(np.random.default_rng([v.seed, subject_index, condition_index, replication]).standard_normal(2),
                -CLIP_SDS, CLIP_SDS)
    return 1.0 + v.duration_sd * float(z[0]), v.start_forward_sd_m * float(z[1])


def trial_id(subject: str, condition: dict[str, str], replication: int) -> str:
    return "_".join([f"s{subject}", *condition.values(), f"r{replication}"])


def design_trials(experiment: Experiment) -> list[Trial]:
    """Every trial of ``experiment`` with its validated task (ExperimentFileError naming the
    trial if a variant is not a valid task, e.g. out of the subject's reach)."""
    trials: list[Trial] = []
    conditions = condition_levels(experiment)
    files = [task_file(experiment, c) for c in conditions]
    for si, subject in enumerate(experiment.subjects):
        for ci, (condition, path) in enumerate(zip(conditions, files)):
            base = load_task(path, subject)
            for rep in range(1, experiment.replications + 1):
                scale, dx = replication_draw(experiment, si, ci, rep)
                tid = trial_id(subject, condition, rep)
                start = base.start_box_position_m
                try:
                    task = vary_task(base, duration_s=base.duration_s * scale,
                                     start_box_position_m=(start[0] + dx, start[1], start[2]))
                except InputError as e:
                    raise ExperimentFileError(f"trial {tid}", f"its varied task is not valid (smaller "
                                              f"[variation] SDs may fit): {e}") from None
                trials.append(Trial(len(trials), tid, subject, tuple(condition.items()), rep, scale, dx, task,
                                    experiment.method, experiment.frames))
    return trials
