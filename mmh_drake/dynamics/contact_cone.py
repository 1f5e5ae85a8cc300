"""Ground reaction of the feet in contact: the contact wrench cone of a rectangular sole.

Each foot in contact is a rectangle on the floor (its sole,
:func:`mmh_drake.scene.support.sole_corners`) of half-lengths X (along the foot) and Y
(across), shrunk by ``margin_m`` on every side. The ground may push on it at its four
corners with forces inside friction pyramids |f_x|, |f_y| <= mu_p f_z (mu_p = mu /
sqrt(2): the pyramid inscribed in the cone of coefficient mu, so every force it allows the
cone allows too). The wrench w = (f, tau) about the rectangle's centre, in the foot's
contact frame C (x along the foot, z up), is a sum of such corner forces exactly when

    |f_x| <= mu_p f_z,  |f_y| <= mu_p f_z,  |tau_x| <= Y f_z,  |tau_y| <= X f_z,
    -mu_p (X + Y) f_z + |Y f_x - mu_p tau_x| + |X f_y - mu_p tau_y| <= tau_z
    tau_z <= mu_p (X + Y) f_z - |Y f_x + mu_p tau_x| - |X f_y + mu_p tau_y|

(Caron, Pham & Nakamura 2015, "Stability of surface contacts for humanoid robots:
closed-form formulae of the contact wrench cone for rectangular support areas", ICRA; the
absolute values expand into 16 linear inequalities, :meth:`FootContact.cone`). The centre
of pressure of a wrench in the cone lies inside the shrunk rectangle, i.e. at least
``margin_m`` inside the sole. The tests check the cone against the corner forces
themselves (a linear program per wrench).

Six wrench values per foot instead of four corners x four pyramid edges: the same set of
ground reactions with 12 instead of 32 decision variables per knot, which SNOPT's
subproblems pay for with every superbasic variable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from ..scene.support import SOLE_POINTS, sole_corners
from .ground_reaction import wrench_to_cop

FRICTION_COEFFICIENT = 0.6
#: Wrench values per foot: f_x, f_y, f_z, tau_x, tau_y, tau_z in the contact frame (N, N m).
WRENCH_SIZE = 6


@dataclass(frozen=True)
class FootContact:
    """One foot's contact rectangle: ``side``, ``body`` name, centre ``p_WC`` (3,) on the
    floor and orientation ``R_WC`` (3, 3) (x along the foot, z up) in W, half-lengths
    ``half_length_m`` (X) and ``half_width_m`` (Y) after the margin, and ``mu`` the
    pyramid's coefficient mu_p."""

    side: str
    body: str
    p_WC: np.ndarray
    R_WC: np.ndarray
    half_length_m: float
    half_width_m: float
    mu: float

    def cone(self) -> np.ndarray:
        """H (16, 6) with H w <= 0 exactly for wrenches w (in C, about the centre) that
        corner forces in the friction pyramids can produce."""
        X, Y, m = self.half_length_m, self.half_width_m, self.mu
        rows = []
        for s in (1.0, -1.0):
            rows.append([s, 0, -m, 0, 0, 0])  # |f_x| <= mu f_z
            rows.append([0, s, -m, 0, 0, 0])  # |f_y| <= mu f_z
            rows.append([0, 0, -Y, s, 0, 0])  # |tau_x| <= Y f_z
            rows.append([0, 0, -X, 0, s, 0])  # |tau_y| <= X f_z
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                # tau_z >= -mu (X + Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y|
                rows.append([s1 * Y, s2 * X, -m * (X + Y), -s1 * m, -s2 * m, -1.0])
                # tau_z <= mu (X + Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|
                rows.append([s1 * Y, s2 * X, -m * (X + Y), s1 * m, s2 * m, 1.0])
        return np.array(rows, float)

    def corners_C(self) -> np.ndarray:
        """(4, 3) corners of the shrunk rectangle in C (m)."""
        X, Y = self.half_length_m, self.half_width_m
        return np.array([[X, Y, 0.0], [X, -Y, 0.0], [-X, -Y, 0.0], [-X, Y, 0.0]])

    def wrench_W(self, w) -> tuple[np.ndarray, np.ndarray]:
        """(f_W, tau_W about the centre, in W) of a wrench w (6,) in C (floats or AutoDiffXd)."""
        w = np.asarray(w)
        return self.R_WC @ w[:3], self.R_WC @ w[3:]

    def wrench_C(self, F_W, cop_W, free_moment_Nm: float) -> np.ndarray:
        """The wrench (6,: f, tau about the centre, in C) of a ground force ``F_W`` (N) at
        ``cop_W`` (m, W) with a free moment about the vertical (N m): the inverse of
        :meth:`floor_wrench`."""
        F_W = np.asarray(F_W, float)
        m_C = np.cross(np.asarray(cop_W, float) - self.p_WC, F_W) + np.array([0.0, 0.0, free_moment_Nm])
        return np.concatenate([self.R_WC.T @ F_W, self.R_WC.T @ m_C])

    def floor_wrench(self, w) -> tuple[np.ndarray, np.ndarray, float]:
        """A wrench w (6,) in C (floats) as the kinetics apply ground forces: force F_W (N),
        its centre of pressure on the sole's plane (m, W) and the free moment about the
        vertical there (N m); an unloaded foot (no vertical force) at its centre."""
        f_W, m_C_W = self.wrench_W(w)
        if f_W[2] <= 0.0:
            return f_W, self.p_WC.copy(), 0.0
        cop, free = wrench_to_cop(f_W, m_C_W + np.cross(self.p_WC, f_W), float(self.p_WC[2]))
        return f_W, cop, float(free)


def generalized_force_map(plant, plant_context, contact: FootContact) -> np.ndarray:
    """(nv, 6): the generalized forces (plant order) of a wrench w = (f, tau) in the foot's
    contact frame C about its centre, applied to the foot at the plant's posture in
    ``plant_context``, per unit of w: ``Jv(c)^T R_WC`` for f and ``Jw^T R_WC`` for tau
    (Jv, Jw the foot's translational velocity Jacobian at the centre c and its angular
    velocity Jacobian w.r.t. v, in W)."""
    W = plant.world_frame()
    frame = plant.GetBodyByName(contact.body).body_frame()
    p_BC = frame.CalcPoseInWorld(plant_context).inverse() @ contact.p_WC
    Jv = plant.CalcJacobianTranslationalVelocity(plant_context, JacobianWrtVariable.kV, frame, p_BC, W, W)
    Jw = plant.CalcJacobianAngularVelocity(plant_context, JacobianWrtVariable.kV, frame, W, W)
    return np.hstack([Jv.T @ contact.R_WC, Jw.T @ contact.R_WC])


def foot_contacts(plant, plant_context, sides, margin_m: float, mu: float = FRICTION_COEFFICIENT
                  ) -> tuple[FootContact, ...]:
    """The :class:`FootContact` of each foot in ``sides`` where it stands in the plant's
    current posture, its sole shrunk by ``margin_m`` (m) on every side."""
    out = []
    for s in sides:
        p = [plant.GetFrameByName(f"{n}_{s}").CalcPoseInWorld(plant_context).translation() for n in SOLE_POINTS]
        z = float(np.mean([pi[2] for pi in p[:2]]))
        corners = sole_corners(*p)
        along = corners[2] - corners[1]
        length = float(np.linalg.norm(along))
        width = float(np.linalg.norm(corners[0] - corners[1]))
        x = np.append(along / length, 0.0)
        R = np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])
        centre = np.append(corners.mean(axis=0), z)
        out.append(FootContact(s, f"foot_{s}", centre, R, 0.5 * length - margin_m, 0.5 * width - margin_m,
                               mu / np.sqrt(2.0)))
    return tuple(out)
