"""The per-frame IK motion either trajectory-optimization formulation starts from."""

from __future__ import annotations

import time

import numpy as np

from ..body.joints import CSV_POSITION_COLUMNS
from ..simulation.simulate import SimulationResult, simulate_task
from ..tasks.schema import Task

#: Frames of the per-frame IK run that gives the warm start (it is fitted by the splines).
WARM_START_FRAMES = 25


def warm_start_motion(task: Task, body, initial_posture: dict | None
                      ) -> tuple[SimulationResult, float, np.ndarray | None]:
    """(per-frame IK result at :data:`WARM_START_FRAMES`, its seconds, the initial posture
    ({CSV column: value}, missing columns 0) as CSV columns or None)."""
    t0 = time.perf_counter()
    warm = simulate_task(task, frames=WARM_START_FRAMES, keep_going=True, body=body, initial_posture=initial_posture)
    initial = None if initial_posture is None else np.array([float(initial_posture.get(c, 0.0))
                                                             for c in CSV_POSITION_COLUMNS])
    return warm, time.perf_counter() - t0, initial
