"""Maximal joint torques (strength limits) by sex, scaled by body size: a table with its sources.

Each row of :data:`STRENGTH_TABLE` gives, for one joint and one sex, the maximal isometric
torque in the joint's positive direction (flexion, abduction, dorsiflexion) and in its
negative direction (extension, adduction, plantarflexion), normalised as its source
normalises it (:class:`Normalisation`: per kg body mass, or per body weight x stature),
with its source, population, statistic and how far it is verified (:class:`Verification`).

Sources, statistic and why
--------------------------
* Knee, VERIFIED: Šarabon, Kozinc & Perman 2021, "Establishing reference values for
  isometric knee extension and flexion strength", *Front. Physiol.* 12:767941
  (doi:10.3389/fphys.2021.767941; meta-analysis, 13,893 participants, 411 studies), the
  numbers of its abstract: adult healthy men, mid-range knee angle, pooled 95 % CI of the
  mean extension 2.92-3.45 N m/kg, flexion 1.15-1.62 N m/kg; adult women, mid-range,
  extension 2.08-2.74 N m/kg. Statistic: the lower end of the CI of the mean (a strength
  the average adult of that sex certainly has; not a low percentile: the table states a
  typical worker's capacity, not a weak one's). Mid-range: the knee angles of a lift.
* Knee flexion of women, DERIVED: the abstract gives no mid-range CI for women's flexion;
  men's lower end times :data:`FEMALE_RATIO`.
* Hip flexion/extension and ankle dorsi-/plantarflexion, VERIFIED: Anderson, Madigan &
  Nussbaum 2007, "Maximum voluntary joint torque as a function of joint angle and angular
  velocity: model development and application to the lower limb", *J. Biomech.*
  40:3105-3113, Table 3, young group (18-25 years), by sex: the peak isometric torque c1
  (mean), normalised by body weight x stature (N m / (kg g m)), read as transcribed in the
  RBDL source (``addons/muscle/Millard2016TorqueMuscle.cc``, array
  ``Anderson2007Table3Mean``, which RBDL scales by ``height * mass * 9.81`` as the paper
  does); the men's values agree with a second, independent transcription. As normalised
  there, the women's hip and plantarflexion values are a little above the men's (their
  absolute torques are lower through body weight and stature). The paper's knee values
  agree with Šarabon et al.'s to about 5 % (0.163 x 9.81 x 1.75 m = 2.80 N m/kg for men
  against the CI's 2.92); the knee row keeps the meta-analysis.
* Shoulder, elbow, PROVISIONAL: Harbo, Brincks & Andersen 2012, *Eur. J. Appl.
  Physiol.* 112:267-275 (93 men, 85 women, 15-83 years; regressions of isometric and
  isokinetic Biodex peak torque on age, height and body mass) is the intended source,
  but its tables could not be read (only its abstract was found); the values are round
  figures of the order of that literature, not read from a source, rounded down. Women:
  men's value times :data:`FEMALE_RATIO` (assumption: the knee's ratio holds elsewhere).
* Lumbar (trunk) flexion/extension, PROVISIONAL: no trunk-torque source with numbers in
  N m or N m/kg was found (the trunk studies found report forces, or their abstracts give
  no values); round figures (extension 1.5 x flexion), to be replaced.
* Shoulder abduction/adduction: assumed equal to shoulder flexion/extension (no source).
* Age: not applied. Šarabon et al. give lower values for older adults (mid-range
  extension CI 1.74-2.16 N m/kg men, 1.40-1.64 women) but the age bound of that group was
  not verified; the packaged subjects are 21-29 years old.

* Lumbar bending and rotation, hip adduction and rotation, ankle inversion, shoulder
  rotation, PROVISIONAL: round figures of the same kind (the whole-body problem needs a
  limit for every joint); the trunk's lateral and axial strengths are set well below its
  flexion, as the trunk literature's order of magnitude has them.

Left-side joints use the right side's row (:func:`strength_row` maps ``_l_`` to ``_r_``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from .anthropometry import Sex, Subject
from ..errors import InputError

SARABON_2021 = "Sarabon, Kozinc & Perman 2021, Front. Physiol. 12:767941"
ANDERSON_2007 = ("Anderson, Madigan & Nussbaum 2007, J. Biomech. 40:3105, Table 3 (as transcribed in RBDL, "
                 "Millard2016TorqueMuscle.cc)")
#: g of Anderson et al.'s normalisation (m/s^2), as RBDL applies it.
STANDARD_GRAVITY_M_S2 = 9.81
HARBO_2012 = "Harbo, Brincks & Andersen 2012, Eur. J. Appl. Physiol. 112:267"

#: Women's strength over men's for joints without a women's value: the ratio of the
#: midpoints of the mid-range knee-extension CIs (Šarabon et al. 2021: women 2.08-2.74,
#: men 2.92-3.45 N m/kg), the best estimate of the sex ratio of the means.
FEMALE_RATIO = (2.08 + 2.74) / (2.92 + 3.45)


class Normalisation(Enum):
    """How a row's values scale to a subject: N m per kg body mass (BODY_MASS), or per body
    weight times stature, N m / (kg x 9.81 m/s^2 x m) (BODY_WEIGHT_STATURE, Anderson et al.
    2007)."""

    BODY_MASS = "N m/kg"
    BODY_WEIGHT_STATURE = "N m/(kg g m)"

    def scale(self, subject: Subject) -> float:
        """N m per unit of the row's values for ``subject``."""
        if self is Normalisation.BODY_MASS:
            return subject.body_mass_kg
        return subject.body_mass_kg * STANDARD_GRAVITY_M_S2 * subject.stature_m


class Verification(Enum):
    """How a table value is known: read in the cited source (VERIFIED), computed from
    verified values by a stated rule (DERIVED), or not verified (PROVISIONAL)."""

    VERIFIED = "verified"
    DERIVED = "derived"
    PROVISIONAL = "provisional"


@dataclass(frozen=True)
class StrengthRow:
    """One joint's maximal torques for one sex in units of ``normalisation``, with provenance."""

    joint: str
    sex: Sex
    positive: float
    negative: float
    verification: Verification
    source: str
    statistic: str
    normalisation: Normalisation = Normalisation.BODY_MASS


#: Anderson et al. 2007, Table 3, 18-25 years, c1 (mean; body weight x stature): joint:
#: {sex: (positive, negative)}.
_ANDERSON_2007_YOUNG = {
    "hip_r_flexion": {Sex.MALE: (0.113, 0.161), Sex.FEMALE: (0.127, 0.181)},  # flexion / extension
    "ankle_r_dorsiflexion": {Sex.MALE: (0.033, 0.095), Sex.FEMALE: (0.027, 0.104)},  # dorsi- / plantarflexion
}
_MALE_PROVISIONAL = {  # joint: (positive, negative) N m/kg, see the module docstring
    "lumbar_flexion": (2.0, 3.0),  # flexion / extension
    "shoulder_r_flexion": (0.8, 1.0),  # flexion / extension
    "shoulder_r_abduction": (0.8, 1.0),  # = shoulder flexion / extension (assumed)
    "elbow_r_flexion": (0.85, 0.6),  # flexion / extension
    # Lateral and axial joints (the whole-body problem; a symmetric lift hardly loads them):
    "lumbar_bending": (1.3, 1.3),  # lateral bending right / left
    "lumbar_rotation": (0.8, 0.8),  # axial rotation
    "hip_r_adduction": (1.3, 1.3),  # adduction / abduction
    "hip_r_rotation": (0.6, 0.6),  # internal / external rotation
    "ankle_r_inversion": (0.35, 0.3),  # inversion / eversion
    "shoulder_r_rotation": (0.45, 0.45),  # internal / external rotation
}
_LOWER_CI = "lower end of the pooled 95 % CI of the mean, mid-range knee angle, healthy adults"


def _table() -> tuple[StrengthRow, ...]:
    P, V, D = Verification.PROVISIONAL, Verification.VERIFIED, Verification.DERIVED
    rows = [StrengthRow("knee_r_flexion", Sex.MALE, 1.15, 2.92, V, SARABON_2021, _LOWER_CI),
            StrengthRow("knee_r_flexion", Sex.FEMALE, 1.15 * FEMALE_RATIO, 2.08, D, SARABON_2021,
                        _LOWER_CI + " (extension); flexion = men's x FEMALE_RATIO")]
    for joint, by_sex in _ANDERSON_2007_YOUNG.items():
        for sex, (pos, neg) in by_sex.items():
            rows.append(StrengthRow(joint, sex, pos, neg, V, ANDERSON_2007, "mean peak isometric torque c1, 18-25 years",
                                    Normalisation.BODY_WEIGHT_STATURE))
    for joint, (pos, neg) in _MALE_PROVISIONAL.items():
        source = "none found (trunk)" if joint.startswith("lumbar") else HARBO_2012 + " (tables not read)"
        rows.append(StrengthRow(joint, Sex.MALE, pos, neg, P, source, "round figure, not read from a source"))
        rows.append(StrengthRow(joint, Sex.FEMALE, pos * FEMALE_RATIO, neg * FEMALE_RATIO, P, source,
                                "men's round figure x FEMALE_RATIO"))
    return tuple(rows)


#: The table (data): one row per (joint, sex).
STRENGTH_TABLE: tuple[StrengthRow, ...] = _table()


@dataclass(frozen=True)
class JointStrength:
    """Maximal torques of one joint (N m): ``positive_Nm`` in the joint's positive
    direction (flexion etc.), ``negative_Nm`` (> 0) in the other; ``verification`` of the
    row it came from."""

    joint: str
    positive_Nm: float
    negative_Nm: float
    verification: Verification = Verification.PROVISIONAL

    def limit_for(self, tau_Nm: float) -> float:
        """The strength that limits a torque of this sign (N m)."""
        return self.positive_Nm if tau_Nm >= 0 else self.negative_Nm


def strength_row(joint: str, sex: Sex) -> StrengthRow:
    """The table row of ``joint`` (either side's name) for ``sex``."""
    joint = joint.replace("_l_", "_r_")
    for row in STRENGTH_TABLE:
        if row.joint == joint and row.sex is sex:
            return row
    raise InputError("joint", f"{joint!r} has no strength row", ", ".join(sorted({r.joint for r in STRENGTH_TABLE})))


def joint_strengths(subject: Subject, joints) -> tuple[JointStrength, ...]:
    """Strength limits (N m) of ``joints`` for ``subject``: its sex's rows scaled by its body
    mass (and stature, for rows normalised so)."""
    out = []
    for j in joints:
        row = strength_row(j, subject.sex)
        k = row.normalisation.scale(subject)
        out.append(JointStrength(j, row.positive * k, row.negative * k, row.verification))
    return tuple(out)


def frame_torque_ratios(kinetics_table, strengths) -> np.ndarray:
    """(frames,) the largest joint moment of each frame of ``kinetics_table`` over its
    joint's strength in that moment's direction, over the joints of ``strengths``."""
    out = np.zeros(len(kinetics_table))
    for s in strengths:
        col = np.asarray(kinetics_table[f"{s.joint}_moment_Nm"], float)
        out = np.maximum(out, np.where(col >= 0.0, col / s.positive_Nm, -col / s.negative_Nm))
    return out


def peak_torque_ratios(kinetics_table, strengths) -> dict[str, float]:
    """{joint: the largest joint moment of ``kinetics_table`` (columns ``<joint>_moment_Nm``,
    N m) over the joint's strength in that moment's direction} for ``strengths``
    (:class:`JointStrength`)."""
    out = {}
    for s in strengths:
        col = np.asarray(kinetics_table[f"{s.joint}_moment_Nm"], float)
        out[s.joint] = float(max(np.max(col) / s.positive_Nm, np.max(-col) / s.negative_Nm))
    return out
