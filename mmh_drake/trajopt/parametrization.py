"""Trajectory parametrization of a symmetric (sagittal) lift: reduced coordinates on rest-to-rest B-splines.

Reduced coordinates
-------------------
A symmetric lift is sagittal: left = right, pelvis y / roll / yaw = 0, lateral and axial
joint angles 0. What is left are the six coordinates of :data:`SAGITTAL_COORDINATES`
(lumbar flexion; hip, knee and ankle flexion; shoulder flexion; elbow flexion (rad)),
each driving one or both sides' CSV columns. Shoulder abduction is not a coordinate: the
handles (0.457 m apart on the original's box) are wider than the shoulders, and the
abduction that puts the grip at the handle's y follows in closed form from the elbow
angle (:class:`GripWidthAbduction`; about 4.7 degrees), so the hands hold the rigid box's
width exactly at every instant (as a coordinate with one grip-y equality per knot it
over-determined its spline like the pelvis below). The pelvis pose is not a
coordinate either: with the feet flat and fixed it follows from the leg angles through the
planar chain foot -> shank -> thigh -> pelvis (:class:`FootAnchoredPelvis`), so the feet
hold exactly at every instant, not only at knots. (Measured: with pelvis x, z, pitch as
three more splines and the feet as 3 equalities per knot, 25 knots over-determine the 18
pelvis spline values; SNOPT then stopped "infeasible" (INFO 13) at 1e-6-2e-5 m foot and
grip residuals as soon as strength and platform clearance were active.)
The shoulder's axial rotation follows the task's linear shoulder law exactly
(``rotation = slope * flexion + intercept``), so it holds everywhere, not only at knots.

Splines
-------
Each reduced coordinate is a clamped cubic B-spline on [0, T] with ``control_points``
uniform control points (C2: accelerations continuous, which inverse dynamics needs).
Rest at both ends (zero velocity and acceleration) is built in: the first three and the
last three control points are equal, so the decision variables are ``control_points - 4``
values per coordinate (:attr:`RestSplineBasis.free`). By the convex-hull property a bound
on the control points bounds the whole curve, so joint ranges hold between knots too.

(r, rdot, rddot) at time t = (B0, B1, B2)(t) @ Z with Z the (free, coordinates) matrix of
decision values; joint columns = S r + s0; the pelvis is a closed-form function of the legs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import acos, atan2
from scipy.interpolate import BSpline

from ..body.joints import CSV_POSITION_COLUMNS, SIDES
from ..errors import InputError
from ..tasks.schema import ShoulderLawForm

SPLINE_DEGREE = 3

#: Reduced coordinate -> the CSV columns it drives (the same value on both sides).
SAGITTAL_COORDINATES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("lumbar_flexion", ("lumbar_flexion",)),
    ("hip_flexion", tuple(f"hip_{s}_flexion" for s in SIDES)),
    ("knee_flexion", tuple(f"knee_{s}_flexion" for s in SIDES)),
    ("ankle_dorsiflexion", tuple(f"ankle_{s}_dorsiflexion" for s in SIDES)),
    ("shoulder_flexion", tuple(f"shoulder_{s}_flexion" for s in SIDES)),
    ("elbow_flexion", tuple(f"elbow_{s}_flexion" for s in SIDES)),
)
COORDINATE_NAMES: tuple[str, ...] = tuple(n for n, _ in SAGITTAL_COORDINATES)
#: The leg coordinates of the foot -> pelvis chain, from the foot up.
LEG_CHAIN = ("ankle_dorsiflexion", "knee_flexion", "hip_flexion")
PELVIS_COLUMNS = ("pelvis_x", "pelvis_z", "pelvis_pitch")
ABDUCTION_COLUMNS = tuple(f"shoulder_{s}_abduction" for s in SIDES)


def _acos(x):
    return acos(x) if isinstance(x, AutoDiffXd) else np.arccos(x)


def _atan2(y, x):
    return atan2(y, x) if isinstance(y, AutoDiffXd) or isinstance(x, AutoDiffXd) else np.arctan2(y, x)


@dataclass(frozen=True)
class GripWidthAbduction:
    """The shoulder abduction that puts the right grip at the handle's y, from the elbow
    angle e, with the shoulder's axial rotation fixed at ``rotation_rad`` (psi).

    Right arm (chain flexion about -y, abduction about -x, rotation about +z, elbow about
    -y): the shoulder -> grip vector in the upper arm before abduction is
    w = (g sin e, 0, -L - g cos e) (L upper-arm length, g
    elbow -> grip); flexion, the lumbar and the pelvis pitch all rotate about y, so the
    grip's y is ``y_shoulder + A cos(alpha) + B sin(alpha)`` with A = sin(psi) g sin e,
    B = -L - g cos e. Holding it at ``y_handle``: F(alpha, e) = A cos alpha + B sin alpha
    - C = 0, C = y_handle - y_shoulder, solved by alpha = atan2(B, A) + acos(C / |(A, B)|);
    rates and accelerations by implicit differentiation (alpha' = -F_e / F_alpha,
    alpha'' = -(F_ee + 2 F_ea alpha' + F_aa alpha'^2) / F_alpha)."""

    y_shoulder_m: float
    upper_arm_m: float
    grip_from_elbow_m: float
    y_handle_m: float
    rotation_rad: float = 0.0

    @classmethod
    def of_plant(cls, plant, plant_context, y_handle_m: float, rotation_rad: float) -> "GripWidthAbduction":
        """From the right arm's frames in the standing posture (arms hanging)."""
        p = {n: plant.GetFrameByName(n).CalcPoseInWorld(plant_context).translation() for n in
             ("shoulder_r", "elbow_r", "grip_r")}
        if max(abs(p["shoulder_r"][:2] - p["elbow_r"][:2]).max(), abs(p["elbow_r"][:2] - p["grip_r"][:2]).max()) > 1e-9:
            raise InputError("model", "the hanging arm is not vertical", "the mmh-drake whole-body model")
        return cls(float(p["shoulder_r"][1]), float(p["shoulder_r"][2] - p["elbow_r"][2]),
                   float(p["elbow_r"][2] - p["grip_r"][2]), float(y_handle_m), float(rotation_rad))

    def max_elbow_rad(self, max_abduction_rad: float) -> float:
        """The largest elbow flexion (rad) at which the grip still reaches the handle's y
        with at most ``max_abduction_rad`` of abduction (rotation 0): beyond it the forearm
        folds the hand too close to the shoulder and :meth:`abduction` has no solution."""
        C = abs(self.y_handle_m - self.y_shoulder_m)
        c = (C / np.sin(max_abduction_rad) - self.upper_arm_m) / self.grip_from_elbow_m
        return float(np.arccos(np.clip(c, -1.0, 1.0)))

    def _terms(self, e):
        g, L, sp = self.grip_from_elbow_m, self.upper_arm_m, np.sin(self.rotation_rad)
        se, ce = np.sin(e), np.cos(e)
        A, A1, A2 = sp * g * se, sp * g * ce, -sp * g * se
        B, B1, B2 = -L - g * ce, g * se, g * ce
        return A, A1, A2, B, B1, B2

    def abduction(self, e):
        """alpha (rad) for elbow flexion e (floats, arrays or AutoDiffXd)."""
        A, _, _, B, _, _ = self._terms(e)
        C = self.y_handle_m - self.y_shoulder_m
        return _atan2(B, A) + _acos(C / (A * A + B * B) ** 0.5)

    def state(self, e, e_dot, e_ddot):
        """(alpha, alpha rate, alpha acceleration) from the elbow's angle, rate, acceleration."""
        A, A1, A2, B, B1, B2 = self._terms(e)
        a = self.abduction(e)
        ca, sa = np.cos(a), np.sin(a)
        F_a = -A * sa + B * ca
        F_e = A1 * ca + B1 * sa
        F_ee = A2 * ca + B2 * sa
        F_ea = -A1 * sa + B1 * ca
        F_aa = -A * ca - B * sa
        d1 = -F_e / F_a
        d2 = -(F_ee + 2.0 * F_ea * d1 + F_aa * d1 * d1) / F_a
        return a, d1 * e_dot, d2 * e_dot * e_dot + d1 * e_ddot


def _rotate_y(phi, c):
    """R_y(phi) applied to the sagittal vector c = (x, z): (x cos + z sin, -x sin + z cos).
    Works on floats and AutoDiffXd alike."""
    s, co = np.sin(phi), np.cos(phi)
    return c[0] * co + c[1] * s, -c[0] * s + c[1] * co


@dataclass(frozen=True)
class FootAnchoredPelvis:
    """The pelvis pose (x, z, pitch) that keeps the right foot flat where it stands, from
    the ankle, knee and hip angles: a planar chain (all three axes are parallel to W's y in
    a sagittal posture). ``p_WAnkle`` (x, z) the fixed ankle centre (m); ``offsets`` (3, 2)
    the sagittal vectors pelvis origin -> hip, hip -> knee, knee -> ankle in their bodies
    (m); ``signs`` (3,) +1 / -1 for a hip, knee, ankle axis along +y / -y.

    With phi_P = pelvis pitch = -(s_h h + s_k k + s_a a) (the foot's pitch is 0),
    phi_T = phi_P + s_h h, phi_S = phi_T + s_k k, the pelvis origin is
    p_WAnkle - R(phi_P) c_P - R(phi_T) c_T - R(phi_S) c_S; velocities and accelerations
    follow in closed form (u' = (u_z, -u_x) phi', u'' = (u_z, -u_x) phi'' - u phi'^2)."""

    p_WAnkle: tuple[float, float]
    offsets: tuple[tuple[float, float], ...]
    signs: tuple[float, float, float]

    @classmethod
    def of_plant(cls, plant, plant_context) -> "FootAnchoredPelvis":
        """The chain of the right leg of a plant in its standing posture (all joints 0)."""
        p = {n: plant.GetFrameByName(n).CalcPoseInWorld(plant_context).translation() for n in
             ("pelvis", "hip_r", "knee_r", "ankle_r")}
        xz = lambda v: (float(v[0]), float(v[2]))  # noqa: E731 (sagittal components)
        offsets = (xz(p["hip_r"] - p["pelvis"]), xz(p["knee_r"] - p["hip_r"]), xz(p["ankle_r"] - p["knee_r"]))
        signs = []
        for joint in ("hip_r_flexion", "knee_r_flexion", "ankle_r_dorsiflexion"):
            axis = np.asarray(plant.GetJointByName(joint).revolute_axis(), float)
            if abs(abs(axis[1]) - 1.0) > 1e-12:
                raise InputError("model", f"{joint} axis {axis}", "flexion axes along y (a sagittal leg)")
            signs.append(float(np.sign(axis[1])))
        return cls(xz(p["ankle_r"]), offsets, tuple(signs))

    def angles(self, hip, knee, ankle):
        """(phi_P, phi_T, phi_S): pelvis, thigh and shank pitch (rad)."""
        sh, sk, sa = self.signs
        phi_p = -(sh * hip + sk * knee + sa * ankle)
        phi_t = phi_p + sh * hip
        return phi_p, phi_t, phi_t + sk * knee

    def pose(self, hip, knee, ankle):
        """(x, z, pitch) of the pelvis (m, m, rad) for leg angles (floats, arrays or AutoDiffXd)."""
        phis = self.angles(hip, knee, ankle)
        x, z = self.p_WAnkle
        for phi, c in zip(phis, self.offsets):
            ux, uz = _rotate_y(phi, c)
            x, z = x - ux, z - uz
        return x, z, phis[0]

    def state(self, legs, legs_dot, legs_ddot):
        """Pelvis (x, z, pitch), their rates and accelerations from (hip, knee, ankle)
        angles, rates and accelerations (AutoDiffXd or floats)."""
        phis = self.angles(*legs)
        rates = self.angles(*legs_dot)
        accs = self.angles(*legs_ddot)
        x, z = self.p_WAnkle
        vx = vz = ax = az = 0.0
        for phi, w, al, c in zip(phis, rates, accs, self.offsets):
            ux, uz = _rotate_y(phi, c)
            x, z = x - ux, z - uz
            vx, vz = vx - uz * w, vz + ux * w
            ax, az = ax - (uz * al - ux * w * w), az - (-ux * al - uz * w * w)
        return (x, z, phis[0]), (vx, vz, rates[0]), (ax, az, accs[0])


@dataclass(frozen=True, eq=False)
class SagittalCoordinates:
    """The map from reduced coordinates r (6) to CSV columns (29): ``S r + s0`` for the
    joints (the linear shoulder law, rotation = slope * flexion + intercept, is in S and
    s0), :class:`FootAnchoredPelvis` for the pelvis columns and :class:`GripWidthAbduction`
    for the shoulder abduction (zero rows of S)."""

    S: np.ndarray  # (29, 6)
    s0: np.ndarray  # (29,)
    pelvis: FootAnchoredPelvis
    arms: GripWidthAbduction

    @classmethod
    def of_shoulder_law(cls, law, pelvis: FootAnchoredPelvis, arms: GripWidthAbduction) -> "SagittalCoordinates":
        """The map with the task's ``ListingLaw``: the linear law of rotation on flexion
        with slope 0 (a constant rotation), or Listing's plane approximated by rotation 0.
        In a sagittal lift the abduction only holds the grip width (a few degrees), and
        rotation 0 leaves a torsion off Listing's plane of the order of flexion x abduction
        / 2 (measured per frame by the independent check of a walking task's handling
        phases: ``max_listing_torsion_deg`` in its summary; not yet for a lift). A Donders
        surface or another pair of angles is not supported."""
        linear = law.form is ShoulderLawForm.LINEAR
        if law.enabled and (law.form is ShoulderLawForm.DONDERS or (linear and (
                law.dependent != "shoulder_rotation" or law.independent != "shoulder_flexion" or law.slope != 0.0))):
            raise InputError("listing_law", f"{law.form.value} law with slope {law.slope} of {law.dependent} "
                             f"on {law.independent}",
                             "trajopt: listing-plane, or linear shoulder_rotation on shoulder_flexion with slope 0")
        expected = law.intercept_rad if law.enabled and linear else 0.0
        if arms.rotation_rad != expected:
            raise InputError("arms", f"rotation {arms.rotation_rad} rad", f"the law's {expected} rad")
        col = {c: i for i, c in enumerate(CSV_POSITION_COLUMNS)}
        S = np.zeros((len(CSV_POSITION_COLUMNS), len(SAGITTAL_COORDINATES)))
        s0 = np.zeros(len(CSV_POSITION_COLUMNS))
        for j, (_, columns) in enumerate(SAGITTAL_COORDINATES):
            S[[col[c] for c in columns], j] = 1.0
        if law.enabled and linear:
            flex = COORDINATE_NAMES.index("shoulder_flexion")
            for s in SIDES:
                S[col[f"shoulder_{s}_rotation"], flex] = law.slope
                s0[col[f"shoulder_{s}_rotation"]] = law.intercept_rad
        return cls(S, s0, pelvis, arms)

    def elbow(self, r):
        return np.asarray(r)[..., COORDINATE_NAMES.index("elbow_flexion")]

    def legs(self, r):
        """(hip, knee, ankle) out of reduced values r (..., 7)."""
        r = np.asarray(r)
        return tuple(r[..., COORDINATE_NAMES.index(n)] for n in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion"))

    def columns(self, r, stance_m: float = 0.0) -> np.ndarray:
        """CSV columns (..., 29) of reduced positions r (..., 7), the pelvis from the legs,
        with the feet ``stance_m`` further along W's x than in the standing posture."""
        out = np.asarray(r, float) @ self.S.T + self.s0
        x, z, pitch = self.pelvis.pose(*self.legs(r))
        for name, value in zip(PELVIS_COLUMNS, (x + stance_m, z, pitch)):
            out[..., CSV_POSITION_COLUMNS.index(name)] = value
        for name in ABDUCTION_COLUMNS:
            out[..., CSV_POSITION_COLUMNS.index(name)] = self.arms.abduction(self.elbow(r))
        return out

    def velocities(self, r, r_dot) -> np.ndarray:
        """Column rates (..., 29) (rad/s, m/s) of reduced positions and rates (..., 7)."""
        out = np.asarray(r_dot, float) @ self.S.T
        legs = self.legs(r)
        _, rates, _ = self.pelvis.state(legs, self.legs(r_dot), tuple(np.zeros_like(a) for a in legs))
        for name, value in zip(PELVIS_COLUMNS, rates):
            out[..., CSV_POSITION_COLUMNS.index(name)] = value
        e = self.elbow(r)
        _, rate, _ = self.arms.state(e, self.elbow(r_dot), np.zeros_like(e))
        for name in ABDUCTION_COLUMNS:
            out[..., CSV_POSITION_COLUMNS.index(name)] = rate
        return out

    def reduce(self, columns) -> np.ndarray:
        """Least-squares reduced coordinates (..., 7) of CSV columns (e.g. a per-frame IK
        motion: the mean of both sides; the pelvis columns are ignored)."""
        return np.linalg.lstsq(self.S, (np.asarray(columns, float) - self.s0).T, rcond=None)[0].T


class RestSplineBasis:
    """Clamped uniform cubic B-spline basis on [0, ``duration_s``] with ``control_points``
    control points, rest at both ends built in.

    ``matrices(t)`` gives (B0, B1, B2), each (len(t), free): values, first and second time
    derivatives (per s, per s^2) of a spline whose free values are the columns' weights."""

    def __init__(self, duration_s: float, control_points: int):
        if control_points < 6:
            raise InputError("control_points", f"{control_points}", "6 or more (rest at both ends takes 3 each)")
        self.duration_s = float(duration_s)
        self.control_points = m = int(control_points)
        k = SPLINE_DEGREE
        interior = np.linspace(0.0, self.duration_s, m - k + 1)[1:-1]
        self.knots = np.concatenate([np.zeros(k + 1), interior, np.full(k + 1, self.duration_s)])
        self.free = m - 4
        # Control points from free values: c0 = c1 = c2 = z0, c_{m-3..m-1} = z_last.
        P = np.zeros((m, self.free))
        P[:3, 0] = 1.0
        P[m - 3:, -1] = 1.0
        P[3:m - 3, 1:-1] = np.eye(m - 6)
        self.P = P
        self._spline = BSpline(self.knots, np.eye(m), k, extrapolate=False)

    def matrices(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration_s)
        return tuple(np.nan_to_num(self._spline(t, nu)) @ self.P for nu in range(3))

    def fit(self, t, values) -> np.ndarray:
        """Free values (free, k) of the rest-to-rest spline closest (least squares) to
        ``values`` (len(t), k) sampled at ``t``."""
        B0, _, _ = self.matrices(t)
        return np.linalg.lstsq(B0, np.asarray(values, float), rcond=None)[0]

    def acceleration_gram(self, samples: int = 400) -> np.ndarray:
        """G (free, free) with integral_0^T s''(t)^2 dt / T = z^T G z (trapezoid rule on
        ``samples`` points; exact enough for a piecewise linear s'')."""
        t = np.linspace(0.0, self.duration_s, samples)
        _, _, B2 = self.matrices(t)
        w = np.full(samples, 1.0 / (samples - 1))
        w[[0, -1]] *= 0.5
        return B2.T @ (w[:, None] * B2)
