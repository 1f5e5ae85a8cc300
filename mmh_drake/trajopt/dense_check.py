"""Balance and strength of a trajectory-optimization motion by its own accelerations.

The kinetics written with a motion (:func:`~mmh_drake.dynamics.analyze.analyze_motion`) smooth
its joint angles at 6 Hz, as for measured markers, so that simulated and measured loads are
processed alike. That smoothing also lowers the accelerations of a spline motion, whose
positions are exact and whose accelerations are what the body must produce. The check here
samples the solved spline densely (:data:`DENSE_FRAMES`) and differentiates it with a cut-off
far above its content (:data:`DENSE_CUTOFF_HZ`): the needed centre of pressure and the peak
torque / strength of the motion as performed, between the program's points included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body.strength import frame_torque_ratios, peak_torque_ratios
from ..dynamics.analyze import analyze_motion
from ..motion.motion import Motion

#: Frames of the dense sample (over the whole motion): about 150 per second for a 2.5 s twist.
DENSE_FRAMES = 400
#: Smoothing cut-off (Hz) of the dense check: the smoothing spline then follows the samples
#: (its response is 1 / (1 + (f / f_c)^4)), so the derivatives are the spline motion's own.
DENSE_CUTOFF_HZ = 100.0
#: The issue's acceptance at every frame: the needed centre of pressure at least this far
#: inside the feet (m) ...
ACCEPTED_COP_MARGIN_M = 0.01
#: ... and no joint torque above its strength, beyond this fraction of it: a point whose
#: torque sits on its strength bound reads 1 to within the dynamics rows' 1e-4 and the
#: dense differentiation's rounding.
STRENGTH_EXCESS_TOL = 1e-3


@dataclass(frozen=True)
class DenseCheck:
    """The motion's needed CoP margin (m, inside the feet positive) and peak |tau| / strength
    per joint, by inverse dynamics of ``frames`` samples differentiated at ``cutoff_hz``."""

    min_cop_support_margin_m: float
    peak_torque_ratio: dict
    frames: int
    cutoff_hz: float
    #: The instants (s) where the motion fails the acceptance: the worst sample of each run of
    #: consecutive failing samples (:func:`failing_instants`).
    failing_s: tuple[float, ...] = ()

    @property
    def worst_joint(self) -> str:
        return max(self.peak_torque_ratio, key=self.peak_torque_ratio.get)

    @property
    def passes(self) -> bool:
        """Whether every sample meets the acceptance (:data:`ACCEPTED_COP_MARGIN_M`, strength
        within :data:`STRENGTH_EXCESS_TOL`)."""
        return not self.failing_s

    def describe(self) -> str:
        j = self.worst_joint
        return (f"by its own accelerations ({self.frames} samples): min CoP margin {self.min_cop_support_margin_m:.3f} m, "
                f"peak torque/strength {self.peak_torque_ratio[j]:.2f} ({j.replace('_r_', '_')})")

    def summary(self) -> dict:
        return {"min_cop_support_margin_m": self.min_cop_support_margin_m, "peak_torque_ratio": self.peak_torque_ratio,
                "frames": self.frames, "cutoff_hz": self.cutoff_hz, "failing_s": list(self.failing_s)}


def dense_check(dense_motion: Motion, strengths) -> DenseCheck:
    """:class:`DenseCheck` of ``dense_motion`` (the solved spline sampled at
    :data:`DENSE_FRAMES`), torque ratios against ``strengths`` (:class:`JointStrength`)."""
    kin = analyze_motion(dense_motion, cutoff_hz=DENSE_CUTOFF_HZ)
    cop = np.asarray(kin.table["cop_support_margin_m"], float)
    failing = failing_instants(dense_motion.time_s, cop, frame_torque_ratios(kin.table, strengths))
    return DenseCheck(float(np.nanmin(cop)), peak_torque_ratios(kin.table, strengths), dense_motion.frames,
                      DENSE_CUTOFF_HZ, failing)


def failing_instants(t_s: np.ndarray, cop_margin_m: np.ndarray, torque_ratio: np.ndarray) -> tuple[float, ...]:
    """The worst instant (s) of each run of consecutive samples that fail the acceptance
    (CoP margin below :data:`ACCEPTED_COP_MARGIN_M` or torque / strength above 1 +
    :data:`STRENGTH_EXCESS_TOL`), worst by the larger of the two shortfalls (m, strength
    fraction), in time order. A sample without a CoP (no vertical ground force) fails."""
    cop = np.nan_to_num(np.asarray(cop_margin_m, float), nan=-np.inf)
    shortfall = np.maximum(ACCEPTED_COP_MARGIN_M - cop, np.asarray(torque_ratio, float) - 1.0 - STRENGTH_EXCESS_TOL)
    bad = shortfall > 0.0
    # Runs of failing samples: where bad switches on and off.
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    return tuple(float(t_s[a + np.argmax(shortfall[a:b])]) for a, b in zip(edges[::2], edges[1::2]))
