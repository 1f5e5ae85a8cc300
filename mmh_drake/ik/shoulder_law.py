"""Listing's law at the shoulders: a constraint builder for any program, and its residuals.

Three forms (dissertation section 3.1.2.4 and eq. 2.1; parameters in the task's
``[listing_law]`` section, :class:`mmh_drake.tasks.schema.ListingLaw`):

* **Listing's plane** (the default): the Donders surface below with all coefficients
  zero, r_x = 0: no torsion about the hanging arm's long axis.
* **Linear law** (the original's eq. 3.7): ``dependent = slope * independent + intercept``
  between two of one shoulder's joint angles (rad), e.g. axial rotation against flexion.
  A linear equality on q, one per shoulder.
* **Donders surface**: the rotation vector
  r = angle * unit axis (rad) of the upper arm relative to the trunk, measured from the
  arm hanging (all shoulder angles zero), satisfies
  ``r_x = a + b r_y + c r_z + d r_y^2 + e r_y r_z + f r_z^2``.

Components of r (model choice, stated because the reference posture differs from the
pointing posture of Hore et al. 1992): expressed in the trunk frame T (x forward, y left,
z up, world-aligned when standing) and mirrored for the left arm so both sides read the
same way: r_x is the torsional component about the hanging arm's long axis (positive =
internal rotation), r_y the component about the lateral axis (positive = flexion, the
arm swings forward), r_z the component about the forward axis (positive = abduction).
With all coefficients zero the surface is Listing's plane through the reference.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue
from scipy.spatial.transform import Rotation

from ..body.joints import SIDES
from ..tasks.schema import ShoulderLawForm


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit coordinate axis (Rodrigues; floats or AutoDiffXd)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def shoulder_axes(side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flexion, abduction and rotation joint axes of one shoulder in T (see :mod:`mmh_drake.body.urdf`)."""
    m = 1.0 if side == "r" else -1.0  # the model's side factor for mirrored axes
    return np.array([0.0, -1.0, 0.0]), np.array([-m, 0.0, 0.0]), np.array([0.0, 0.0, m])


def upper_arm_rotation_vector(side: str, flexion: float, abduction: float, rotation: float) -> np.ndarray:
    """(r_x, r_y, r_z) of the upper arm relative to the hanging reference (rad), for the
    shoulder joint angles (rad). Component order and signs: see the module docstring."""
    a_f, a_a, a_r = shoulder_axes(side)
    R_TU = _axis_rotation(a_f, flexion) @ _axis_rotation(a_a, abduction) @ _axis_rotation(a_r, rotation)
    r_T = Rotation.from_matrix(R_TU).as_rotvec()
    # Project on the anatomical axes of this side: torsion about the arm's long axis
    # (internal positive), flexion about -y, abduction about the side's abduction axis.
    return np.array([r_T @ a_r, r_T @ a_f, r_T @ a_a])


def donders_residual(coefficients, r: np.ndarray) -> float:
    """r_x - (a + b r_y + c r_z + d r_y^2 + e r_y r_z + f r_z^2) (rad); zero on the surface."""
    a, b, c, d, e, f = coefficients
    rx, ry, rz = r
    return float(rx - (a + b * ry + c * rz + d * ry * ry + e * ry * rz + f * rz * rz))


class DondersConstraintFunction:
    """Callable for ``MathematicalProgram.AddConstraint(func, lb, ub, vars)`` over one
    shoulder's (flexion, abduction, rotation): returns the Donders residual.

    The residual is a composition of a rotation log map, so it is evaluated in float and
    differentiated by central differences (3 variables, step 1e-6 rad); for AutoDiffXd
    input the chain rule is applied to the incoming derivatives.
    """

    _STEP = 1e-6

    def __init__(self, side: str, coefficients):
        self.side = side
        self.coefficients = tuple(float(c) for c in coefficients)

    def value(self, x) -> float:
        return donders_residual(self.coefficients, upper_arm_rotation_vector(self.side, *x))

    def gradient(self, x) -> np.ndarray:
        x = np.asarray(x, float)
        g = np.empty(3)
        for i in range(3):
            dx = np.zeros(3)
            dx[i] = self._STEP
            g[i] = (self.value(x + dx) - self.value(x - dx)) / (2 * self._STEP)
        return g

    def __call__(self, x):
        if x.dtype == float:
            return np.array([self.value(x)])
        xv = ExtractValue(x).ravel()
        dx = ExtractGradient(x)  # 3 x n derivatives of the inputs
        return np.array([AutoDiffXd(self.value(xv), self.gradient(xv) @ dx)])


class ListingPlaneConstraintFunction:
    """Callable for ``MathematicalProgram.AddConstraint(func, [0], [0], vars)`` over one
    shoulder's (flexion, abduction, rotation): Listing's plane as ``w . a_r = 0`` with w the
    axial vector of R_TU - R_TU^T (= 2 sin(angle) times the unit rotation axis) and a_r the
    rotation joint's axis. Zero exactly where the rotation vector's torsional component is
    (for angles below 180 degrees), but smooth and made of a few products of sines and
    cosines, so AutoDiffXd gives its gradient directly (the Donders residual's rotation log
    needs numerical differences: the per-frame IK spent 73 % of its time there)."""

    def __init__(self, side: str):
        self.axes = shoulder_axes(side)
        self.K = [np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]) for a in self.axes]

    def value_and_gradient(self, x) -> tuple[float, np.ndarray]:
        """The residual and its gradient (3,) at floats x: dR/dx_i = R_1 .. (K_i R_i) .. R_3."""
        Rs = [_axis_rotation(a, float(v)) for a, v in zip(self.axes, x)]
        R = Rs[0] @ Rs[1] @ Rs[2]
        a = self.axes[2]

        def torsion(M):
            return float(np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) @ a)

        grad = np.empty(3)
        for i in range(3):
            factors = [self.K[i] @ Rs[j] if j == i else Rs[j] for j in range(3)]
            grad[i] = torsion(factors[0] @ factors[1] @ factors[2])
        return torsion(R), grad

    def __call__(self, x):
        if x.dtype != object:
            return np.array([self.value_and_gradient(x)[0]])
        value, grad = self.value_and_gradient(ExtractValue(x).reshape(-1))
        return np.array([AutoDiffXd(value, grad @ ExtractGradient(x))])


def add_listing_constraints(prog, q, index: dict[str, int], law) -> dict[str, object]:
    """Add the task's shoulder law for both arms to ``prog``; returns {name: binding}.

    ``q`` are the program's position variables, ``index`` maps joint name -> q index,
    ``law`` is a :class:`mmh_drake.tasks.schema.ListingLaw`. Names are ``listing_r``/``listing_l``
    (linear law) or ``donders_r``/``donders_l``; nothing is added when the law is disabled.
    """
    bindings = {}
    if not law.enabled:
        return bindings
    for side in SIDES:
        names = [f"shoulder_{side}_{a}" for a in ("flexion", "abduction", "rotation")]
        if law.form is ShoulderLawForm.LISTING_PLANE:
            b = prog.AddConstraint(ListingPlaneConstraintFunction(side), [0.0], [0.0], [q[index[n]] for n in names],
                                   description=f"donders_{side}")
            bindings[f"donders_{side}"] = b
        elif law.surface is not None:
            d = law.surface
            func = DondersConstraintFunction(side, (d.a, d.b, d.c, d.d, d.e, d.f))
            b = prog.AddConstraint(func, [0.0], [0.0], [q[index[n]] for n in names],
                                   description=f"donders_{side}")
            bindings[f"donders_{side}"] = b
        else:
            dep = q[index[law.dependent.replace("shoulder_", f"shoulder_{side}_")]]
            ind = q[index[law.independent.replace("shoulder_", f"shoulder_{side}_")]]
            b = prog.AddLinearEqualityConstraint(np.array([[1.0, -law.slope]]), [law.intercept_rad], [dep, ind])
            b.evaluator().set_description(f"listing_{side}")
            bindings[f"listing_{side}"] = b
    return bindings


def listing_residuals(q_by_name: dict[str, float], law) -> dict[str, float]:
    """Residual (rad) of the task's shoulder law per side, from joint angles by name.

    Independent of the program: used to check solutions."""
    out = {}
    if not law.enabled:
        return out
    for side in SIDES:
        angles = [q_by_name[f"shoulder_{side}_{a}"] for a in ("flexion", "abduction", "rotation")]
        if law.surface is not None:
            d = law.surface
            out[f"donders_{side}"] = donders_residual((d.a, d.b, d.c, d.d, d.e, d.f),
                                                      upper_arm_rotation_vector(side, *angles))
        else:
            dep = q_by_name[law.dependent.replace("shoulder_", f"shoulder_{side}_")]
            ind = q_by_name[law.independent.replace("shoulder_", f"shoulder_{side}_")]
            out[f"listing_{side}"] = dep - (law.slope * ind + law.intercept_rad)
    return out
