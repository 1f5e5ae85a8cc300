"""Joint coordination of one trial: phase portraits of the nine sagittal joints and the PCA
of their phase angles (the original's section 4.3; :mod:`.phase`, :mod:`.pca`).

Input: joint-centre positions (``frame_positions.csv`` of a simulate, batch or fit-markers
folder) -> the original's sagittal angles (:func:`mmh_drake.analysis.validation.sagittal_angles`)
-> the nine coordination angles -> phase angles. The PCA is of the phase angles unwrapped
in time (a phase that crosses +-pi is one continuous motion, not a jump of 2 pi).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pca import PcaResult, pca
from .phase import COORDINATION_JOINTS, PhasePortrait, coordination_angles, phase_portrait
from .validation import sagittal_angles


@dataclass(frozen=True)
class Coordination:
    portrait: PhasePortrait
    pca: PcaResult


def coordination(time_s, p_W: dict[str, np.ndarray]) -> Coordination:
    """Phase portraits and phase-angle PCA of a motion given by its joint-centre positions
    ``p_W`` (name -> (N, 3), m, W) at ``time_s`` (N,)."""
    angles = coordination_angles(sagittal_angles(p_W))
    portrait = phase_portrait(time_s, angles, COORDINATION_JOINTS)
    return Coordination(portrait, pca(portrait.phase_unwrapped_rad, COORDINATION_JOINTS))
