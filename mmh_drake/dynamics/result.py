"""The result of a motion's kinetics: :class:`KineticsResult` and the kinetics.csv layout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..analysis.niosh import niosh_level
from ..body.joints import JOINT_NAMES, SEGMENT_BODIES
from ..errors import InputError
from .ground_split import GroundSplit


#: Column layout of kinetics.csv (``KineticsResult.table``): time, the ID joint moments
#: (N m, positive in the joint's positive direction), L5/S1 compression and anterior shear
#: (N) dynamic and static, the sagittal extension moment (N m), the L5/S1 reaction wrench
#: on the body above L5/S1 (force in W, moment about L5/S1 in W), the magnitudes of the
#: pelvis residual force and moment left after the ground forces, the signed distance of the
#: feet's total CoP from the edges of their support polygon (m, negative outside: a motion
#: the floor cannot support; NaN without ground push), and ``niosh_level``: 0 at or below
#: 3400 N, 1 above the action limit, 2 above the 6400 N maximum permissible limit.
KINETICS_COLUMNS: tuple[str, ...] = (("time_s",) + tuple(f"{j}_moment_Nm" for j in JOINT_NAMES) + (
    "l5s1_compression_N", "l5s1_shear_N", "l5s1_compression_static_N", "l5s1_shear_static_N",
    "l5s1_extension_moment_Nm", "l5s1_extension_moment_static_Nm")
    + tuple(f"l5s1_force_{c}_N" for c in "xyz") + tuple(f"l5s1_moment_{c}_Nm" for c in "xyz")
    + ("residual_force_N", "residual_moment_Nm", "cop_support_margin_m", "niosh_level"))


def kinetics_table(time_s, joint_moments, l5s1_wrench, low_back, low_back_static, residual, cop_margin_m):
    """The kinetics.csv table (pandas DataFrame in ``KINETICS_COLUMNS``) from the pieces of
    :func:`mmh_drake.dynamics.analyze.analyze_motion`."""
    F5, M5 = l5s1_wrench
    c = {"time_s": time_s}
    c.update({f"{j}_moment_Nm": joint_moments[:, i] for i, j in enumerate(JOINT_NAMES)})
    c.update({"l5s1_compression_N": low_back.compression_N, "l5s1_shear_N": low_back.shear_N,
              "l5s1_compression_static_N": low_back_static.compression_N,
              "l5s1_shear_static_N": low_back_static.shear_N,
              "l5s1_extension_moment_Nm": low_back.extension_moment_Nm,
              "l5s1_extension_moment_static_Nm": low_back_static.extension_moment_Nm})
    c.update({f"l5s1_force_{x}_N": F5[:, i] for i, x in enumerate("xyz")})
    c.update({f"l5s1_moment_{x}_Nm": M5[:, i] for i, x in enumerate("xyz")})
    c.update({"residual_force_N": np.linalg.norm(residual[:, 3:], axis=1),
              "residual_moment_Nm": np.linalg.norm(residual[:, :3], axis=1),
              "cop_support_margin_m": cop_margin_m,
              "niosh_level": niosh_level(low_back.compression_N)})
    return pd.DataFrame(c, columns=list(KINETICS_COLUMNS))


@dataclass
class KineticsResult:
    """Kinetics of one trajectory. Arrays have the frame count N first.

    ``reactions[name] = (F_W (N, 3), M_W (N, 3))`` and ``reactions_static`` for the joint
    centres of ``REACTION_JOINTS``; ``joint_moments_static`` (N, 23) in ``JOINT_NAMES``
    order; ``angular_velocity_W`` / ``angular_velocity_B`` (N, len(SEGMENT_BODIES), 3): segment
    angular velocities (rad/s) in W and in the segment's own frame; ``foot_forces_W`` and
    ``foot_cop_W``: side -> (N, 3) ground force on each foot and its centre of pressure
    (zeros when unloaded), ``foot_free_moment_Nm``: side -> (N,) free moment about z; ``hand_force_W`` (N, 3): total force of the load on the hands;
    ``residual`` (N, 6) pelvis generalized forces left over (moment, force);
    ``l5s1_bottom_up`` (F_W, M_W) the L5/S1 wrench of ``reactions["l5s1"]`` found from
    below (pelvis, legs and ground instead of trunk, arms and load), ``low_back_bottom_up``
    its low-back loads; ``ground_split`` the double-support rule
    (:class:`~mmh_drake.dynamics.ground_split.GroundSplit`; None when measured plates gave
    the feet's forces), ``lever_rule_frames`` the frames where least effort was asked for
    but the soles could not supply the needed wrench, so the lever rule shared it.
    """

    time_s: np.ndarray
    table: object  # pandas.DataFrame in kinetics_report.KINETICS_COLUMNS
    reactions: dict
    reactions_static: dict
    joint_moments_static: np.ndarray
    low_back: object
    low_back_static: object
    angular_velocity_W: np.ndarray
    angular_velocity_B: np.ndarray
    foot_forces_W: dict
    foot_cop_W: dict
    foot_free_moment_Nm: dict
    hand_force_W: np.ndarray
    residual: np.ndarray
    l5s1_bottom_up: tuple | None = None
    low_back_bottom_up: object = None
    ground_split: GroundSplit | None = None
    lever_rule_frames: tuple[int, ...] = ()

    def segment_angular_velocity(self, segment: str, expressed_in: str = "world") -> np.ndarray:
        """(N, 3) angular velocity of ``segment`` in W, expressed in W or in the segment frame."""
        if segment not in SEGMENT_BODIES:
            raise InputError("segment", f"unknown segment {segment!r}", ", ".join(SEGMENT_BODIES))
        if expressed_in not in ("world", "segment"):
            raise InputError("expressed_in", f"{expressed_in!r}", "world, segment")
        arr = self.angular_velocity_W if expressed_in == "world" else self.angular_velocity_B
        return arr[:, SEGMENT_BODIES.index(segment)]

