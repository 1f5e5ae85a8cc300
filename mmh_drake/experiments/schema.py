"""The typed experiment: factors and levels, subjects, replications and their variation, method.

An :class:`Experiment` is a full factorial design over packaged (or given) task files: every
combination of factor levels names a task through ``task_pattern`` (``"{range}_{speed}_{weight}"``
-> ``lift_fast_10lb``), and every (subject, combination, replication) is one trial.
Replications differ by :class:`ReplicationVariation`, a seeded perturbation of the task, so
that the statistics are not of identical copies of one deterministic simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..tasks.schema import Method


class ExperimentFileError(InputError):
    """An experiment file cannot be read or fails validation (one line: field, value, allowed)."""


#: Ranges of the numbers of an experiment file.
REPLICATIONS_RANGE = (1, 100)
#: Relative SD of the duration between replications, and of the box start's forward position (m).
DURATION_SD_RANGE = (0.0, 0.2)
START_FORWARD_SD_RANGE_M = (0.0, 0.05)
#: Perturbations are clipped at this many SDs, so no replication is an outlier of the model's making.
CLIP_SDS = 2.0


@dataclass(frozen=True)
class ReplicationVariation:
    """What differs between replications of one (subject, condition), drawn per trial from
    ``numpy.random.default_rng`` seeded by (``seed``, subject index, condition index,
    replication): the same trial gets the same numbers in any order, on any worker.

    ``duration_sd``: relative SD of the task duration (self-selected speed varies from trial
    to trial); ``start_forward_sd_m``: SD (m) of the box start's forward (x) position (where
    the worker stands relative to the box). Both normal, clipped at +-:data:`CLIP_SDS` SDs.
    Zero SDs make replications identical (deterministic simulation)."""

    seed: int
    duration_sd: float
    start_forward_sd_m: float


@dataclass(frozen=True)
class Experiment:
    """A validated experiment file. ``factors``: (name, levels) in file order; the task of a
    condition is ``task_pattern`` formatted with one level per factor; ``subjects`` ids of the
    packaged subjects table (or of ``subjects_file``); ``method`` frame-ik or trajopt; ``out``
    the default output folder (relative paths: to the working directory)."""

    name: str
    description: str
    factors: tuple[tuple[str, tuple[str, ...]], ...]
    task_pattern: str
    subjects: tuple[str, ...]
    replications: int
    variation: ReplicationVariation
    method: Method
    out: Path
    frames: int | None = None
    source: str = ""

    @property
    def factor_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.factors)

    @property
    def conditions(self) -> int:
        n = 1
        for _, levels in self.factors:
            n *= len(levels)
        return n

    @property
    def trials(self) -> int:
        return len(self.subjects) * self.conditions * self.replications
