"""The centre-of-mass path of a planned walk whose needed centre of pressure stays on the feet.

A walk of a step or carry task solved with ``--method trajopt`` takes its feet from the
footstep plan (:class:`~mmh_drake.planning.walk_path.WalkPath`) and its horizontal CoM path
from this quadratic program; the whole-body posture then follows that CoM at every frame
(:mod:`mmh_drake.trajopt.walking`).

Model: the centre of pressure (zero-moment point) that a point mass at the CoM needs on a
level floor at height 0 (Kajita et al. 2003, "Biped walking pattern generation by using
preview control of zero-moment point", ICRA; here with the CoM height ``z(t)`` of the gait
plan's pelvis path, known in advance, so the relation stays linear in the horizontal CoM)::

    p(t) = c(t) - z(t) / (g + z''(t)) * c''(t)            (m, W, horizontal)

The whole body differs from a point mass (legs swinging, the trunk's angular momentum); the
difference ``e(t)``, measured by the project's inverse dynamics of the solved whole-body motion,
is added to ``p`` and the program solved again (the iterative correction of Kajita's
preview-control papers; :mod:`mmh_drake.trajopt.walking` does the iterations).

Program, on a uniform grid of ``dt`` (``COM_GRID_S``), decision variables the CoM ``c_k``
(2 per sample) and one slack ``s_k >= 0`` per sample:

* ``p_k + e_k`` inside the support region of the feet in contact at ``t_k`` shrunk by the
  margin, up to ``s_k`` (linear rows; :func:`support_region`);
* at rest at both ends: ``c_0 = c_1`` = the start CoM, ``c_N-2 = c_N-1`` = the end CoM;
* cost ``W_SLACK sum s_k + mean_k (|c_k - r_k|^2 + W_ACCELERATION |c''_k|^2 + W_JERK |c'''_k|^2)``
  with ``r`` the gait plan's pelvis path carried to the CoM (so the legs still reach the
  feet as that path was planned for). The slack is an exact penalty: zero whenever the
  region can hold the centre of pressure, else it says where and by how much it cannot.

With ``frames`` (:class:`FrameSampling`, what :mod:`mmh_drake.trajopt.walking` passes first)
the CoP rows are not on the grid but at the motion's frames, where the acceptance judges
it: the CoM sampled at the frames (with the frames before and after the walk, which the
kinetics smooths together with it), its acceleration and the height's by the kinetics'
smoothing spline (:func:`~mmh_drake.dynamics.smoothing.smooth_derivatives`, linear in the
samples, so the rows stay linear in ``c``). On the grid, a CoM acceleration shorter than the
smoothing's cut-off moves the model's CoP but not the one the kinetics computes, and the
correction of the next solve undoes it; at the frames the model sees the accelerations the
kinetics will.

Solved by Drake's ``Solve`` (OSQP or Clarabel, whichever it picks for a QP).

The support region of a foot in contact (model choice, stricter than the sole's outline that
the kinetics check, :attr:`~mmh_drake.dynamics.inverse_dynamics.FrameDynamics.cop_support_margin_m`):
a flat foot's whole sole rectangle; a foot rolling about its heel (toes up after heel strike)
or about its toe (heel up before toe off) only the strip of the sole
``ROLLING_PATCH_FRACTION`` of its length at that edge, since only that part touches the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from ..dynamics.smoothing import DEFAULT_CUTOFF_HZ, smooth_derivatives
from ..errors import SolverError
from ..planning.gait import FEET
from ..planning.walk_path import SOLE_POINTS, WalkPath
from ..scene.support import convex_polygon, polygon_halfplanes, polygon_margin, sole_corners

GRAVITY_MPS2 = 9.81
#: Sample interval (s) of the CoM program.
COM_GRID_S = 0.01
#: Length of the strip at the heel or the toe edge that carries a rolling foot, as a fraction of
#: the sole's heel-to-toe length (model choice: about the forefoot from the metatarsal heads to
#: the toe tips, some 30 % of foot length, and a heel pad of the same length).
ROLLING_PATCH_FRACTION = 0.3
#: Weights of the CoM program, against ``mean |c - r|^2`` (m^2) with weight 1. Chosen by
#: order of magnitude, not fitted to any measured walk: ``W_ACCELERATION`` (s^4) makes 1 m/s^2
#: of CoM acceleration cost as much as 3 cm off the planned path; ``W_JERK`` (s^6) the same for
#: 30 m/s^3, enough to keep the path smooth between samples; ``W_SLACK`` (per m) large, an
#: exact penalty.
W_ACCELERATION = 1e-3
W_JERK = 1e-6
W_SLACK = 1e3
#: A rolling foot counts as rolling beyond this pitch (rad).
ROLLING_PITCH_RAD = 1e-3


@dataclass(frozen=True)
class FrameSampling:
    """Where the motion is judged: the frames at which the whole body follows the CoM path
    and at which the project's kinetics computes the needed CoP from accelerations smoothed
    by :func:`~mmh_drake.dynamics.smoothing.smooth_derivatives` (cut-off ``cutoff_hz``).
    ``time_s`` (m,) all frames the kinetics smooths together (s, increasing); ``fixed_xyz``
    (m, 3) the CoM at the frames that are not the walk's (before it, after it; m, W) and NaN
    at the walk's frames, whose horizontal CoM is the program's and whose height is
    ``com_height_m``."""

    time_s: np.ndarray
    fixed_xyz: np.ndarray
    cutoff_hz: float = DEFAULT_CUTOFF_HZ

    @property
    def walk_frames(self) -> np.ndarray:
        return np.flatnonzero(np.isnan(self.fixed_xyz[:, 0]))


@dataclass(frozen=True)
class ComPath:
    """The planned horizontal CoM of a walk: ``time_s`` (N,) the grid (s); ``p_WCom_xy``
    (N, 2) and its acceleration ``a_WCom_xy`` (m, m/s^2, W); ``z_m`` (N,) the CoM height the
    model used; ``zmp_xy`` (N, 2) the point-mass centre of pressure plus the correction;
    ``support_margin_m`` (N,) its distance inside the support region (negative: outside);
    ``shortfall_m`` the largest slack (0 when the region held it everywhere). With frames
    (:class:`FrameSampling`): ``frame_time_s`` the walk's frames and ``frame_point_mass_cop_xy``
    the point-mass CoP there from the kinetics' smoothed accelerations, without the
    correction (m, W); else empty."""

    time_s: np.ndarray
    p_WCom_xy: np.ndarray
    a_WCom_xy: np.ndarray
    z_m: np.ndarray
    zmp_xy: np.ndarray
    support_margin_m: np.ndarray
    shortfall_m: float
    frame_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frame_point_mass_cop_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def position_at(self, t_s) -> np.ndarray:
        """(n, 2) CoM at times ``t_s`` (linear between the grid's samples, 10 ms apart)."""
        t = np.atleast_1d(np.asarray(t_s, float))
        return np.stack([np.interp(t, self.time_s, self.p_WCom_xy[:, i]) for i in range(2)], axis=-1)

    def point_mass_cop_at(self, t_s) -> np.ndarray:
        """(n, 2) the point-mass centre of pressure without the correction, at ``t_s``."""
        t = np.atleast_1d(np.asarray(t_s, float))
        p = self.p_WCom_xy - (self.z_m / (GRAVITY_MPS2 + _second_difference(self.z_m, self._dt)))[:, None] \
            * self.a_WCom_xy
        return np.stack([np.interp(t, self.time_s, p[:, i]) for i in range(2)], axis=-1)

    @property
    def _dt(self) -> float:
        return float(self.time_s[1] - self.time_s[0])


def foot_support(points: dict[str, np.ndarray], pitch_rad: float) -> np.ndarray:
    """(4, 2) corners of the part of one foot's sole on the floor (see the module doc):
    ``points`` its sole points ({heel, toe, sole_lateral, sole_medial}: p_W, m) in its current
    pose, ``pitch_rad`` the pose's pitch (positive: heel up, rolling about the toe)."""
    heel, toe, lat, med = (np.asarray(points[n], float) for n in SOLE_POINTS)
    corners = sole_corners(heel, toe, lat, med)  # heel+, heel-, toe-, toe+
    along = (toe[:2] - heel[:2]) / np.linalg.norm(toe[:2] - heel[:2])
    # A share of the sole's own length (its projection shortens as the foot rolls).
    strip = ROLLING_PATCH_FRACTION * np.linalg.norm(toe - heel) * along
    if pitch_rad > ROLLING_PITCH_RAD:  # heel up: the toe strip
        return np.array([corners[3] - strip, corners[2] - strip, corners[2], corners[3]])
    if pitch_rad < -ROLLING_PITCH_RAD:  # toes up: the heel strip
        return np.array([corners[0], corners[1], corners[1] + strip, corners[0] + strip])
    return corners


def support_region(walk: WalkPath, t_s: float) -> np.ndarray:
    """CCW corners (k, 2) of the support region of the feet in contact at ``t_s`` (m, W):
    the convex hull of each foot's :func:`foot_support`."""
    on = walk.in_contact(t_s)[0]
    parts = [foot_support(walk.foot_points(s, t_s, SOLE_POINTS), walk.foot_pose(s, t_s).pitch_rad)
             for s, c in zip(FEET, on) if c]
    return convex_polygon(np.vstack(parts))


def plan_com_path(walk: WalkPath, com_height_m, p_WCom_start_xy, p_WCom_end_xy, reference_xy,
                  correction_xy=None, margin_m: float = 0.01, extra_margin_m=None,
                  dt_s: float = COM_GRID_S, frames: FrameSampling | None = None) -> ComPath:
    """Solve the CoM program of ``walk`` (see the module doc) from rest at
    ``p_WCom_start_xy`` to rest at ``p_WCom_end_xy`` (m, W). ``com_height_m``,
    ``reference_xy`` and ``correction_xy`` are callables of time (s) giving the CoM height
    (m), the reference CoM (2,) and the correction ``e`` (2,) (None: zero); ``margin_m`` how
    far inside the support region the centre of pressure is kept, ``extra_margin_m`` (a
    callable of time, m; None: 0) where more is needed. Raises SolverError when
    the QP solver fails; a region too small for any motion shows as ``shortfall_m`` > 0."""
    t0, t1 = walk.plan.start_time_s, walk.plan.end_time_s
    n = int(round((t1 - t0) / dt_s)) + 1
    t = np.linspace(t0, t1, n)
    dt = float(t[1] - t[0])
    z = np.array([float(com_height_m(tk)) for tk in t])
    zdd = _second_difference(z, dt)
    ref = np.array([np.asarray(reference_xy(tk), float) for tk in t])
    e = np.zeros((n, 2)) if correction_xy is None else np.array([np.asarray(correction_xy(tk), float) for tk in t])
    extra = np.zeros(n) if extra_margin_m is None else np.array([float(np.ravel(extra_margin_m(tk))[0]) for tk in t])
    c0, c1 = np.asarray(p_WCom_start_xy, float), np.asarray(p_WCom_end_xy, float)

    prog = MathematicalProgram()
    c = prog.NewContinuousVariables(n, 2, "c")
    for k in (0, 1):
        prog.AddBoundingBoxConstraint(c0, c0, c[k])
    for k in (n - 2, n - 1):
        prog.AddBoundingBoxConstraint(c1, c1, c[k])
    # p_k = c_k - h_k (c_k+1 - 2 c_k + c_k-1) / dt^2, h_k = z_k / (g + z''_k): linear in c.
    h = z / (GRAVITY_MPS2 + zdd)
    regions = [support_region(walk, tk) for tk in t]
    if frames is None:
        s = prog.NewContinuousVariables(n, "s")
        for k in range(1, n - 1):
            A, b = polygon_halfplanes(regions[k])
            a = h[k] / dt ** 2
            # Rows A (c_k (1 + 2a) - a c_k-1 - a c_k+1) - s_k <= b - margin - A e_k, per axis pair.
            coeffs = np.hstack([-a * A, (1.0 + 2.0 * a) * A, -a * A, -np.ones((len(b), 1))])
            variables = np.concatenate([c[k - 1], c[k], c[k + 1], [s[k]]])
            prog.AddLinearConstraint(coeffs, np.full(len(b), -np.inf), b - margin_m - extra[k] - A @ e[k], variables)
    else:
        # The rows at the frames, where the motion is judged: p_j = M_j c + m0_j, per axis.
        M, m0 = _frame_cop_rows(frames, t, com_height_m)
        walk_t = frames.time_s[frames.walk_frames]
        s = prog.NewContinuousVariables(len(walk_t), "s")
        for j, tj in enumerate(walk_t):
            A, b = polygon_halfplanes(support_region(walk, tj))
            ej = np.zeros(2) if correction_xy is None else np.asarray(correction_xy(tj), float)
            xj = 0.0 if extra_margin_m is None else float(np.ravel(extra_margin_m(tj))[0])
            keep = np.flatnonzero(np.abs(M[j]) > 1e-9 * np.abs(M[j]).max())  # the smoothing's reach
            coeffs = np.hstack([A[:, :1] * M[j, keep], A[:, 1:] * M[j, keep], -np.ones((len(b), 1))])
            variables = np.concatenate([c[keep, 0], c[keep, 1], [s[j]]])
            prog.AddLinearConstraint(coeffs, np.full(len(b), -np.inf), b - margin_m - xj - A @ (ej + m0[j]), variables)
    prog.AddBoundingBoxConstraint(0.0, np.inf, s)
    prog.AddLinearCost(W_SLACK * np.ones(len(s)), s)
    w = 1.0 / n  # time means
    for k in range(n):
        prog.AddQuadraticErrorCost(w * np.eye(2), ref[k], c[k])
    D2 = _difference_matrix(n, 2) / dt ** 2
    D3 = _difference_matrix(n, 3) / dt ** 3
    Q = w * (W_ACCELERATION * D2.T @ D2 + W_JERK * D3.T @ D3)
    for axis in range(2):
        prog.AddQuadraticCost(2.0 * Q, np.zeros(n), c[:, axis], is_convex=True)
    result = Solve(prog)
    if not result.is_success():
        raise SolverError(f"walk CoM program: {result.get_solver_id().name()} returned "
                          f"{result.get_solution_result().name}")
    cs = result.GetSolution(c)
    acc = np.zeros_like(cs)
    acc[1:-1] = (cs[2:] - 2.0 * cs[1:-1] + cs[:-2]) / dt ** 2
    zmp = cs - h[:, None] * acc + e
    margin = np.array([polygon_margin(r, p) for r, p in zip(regions, zmp)])
    shortfall = float(np.max(result.GetSolution(s)))
    if frames is None:
        return ComPath(t, cs, acc, z, zmp, margin, shortfall)
    return ComPath(t, cs, acc, z, zmp, margin, shortfall, walk_t, M @ cs + m0)


def _frame_cop_rows(frames: FrameSampling, t_grid: np.ndarray, com_height_m) -> tuple[np.ndarray, np.ndarray]:
    """(M (w, n), m0 (w, 2)): the point-mass CoP at the walk's frames that the kinetics
    computes, ``p = M c + m0`` for the CoM program's grid values ``c`` (n, 2): the CoM at
    the frames (linear between grid samples) minus ``z / (g + z'') c''``, with ``c''`` and
    ``z''`` the smoothed second derivatives of :class:`FrameSampling` over all its frames
    (a linear operator of the frame values)."""
    tf = np.asarray(frames.time_s, float)
    walk = frames.walk_frames
    P = np.zeros((len(tf), len(t_grid)))  # frame values from grid values (walk frames only)
    for i, tk in zip(walk, tf[walk]):
        j = int(np.clip(np.searchsorted(t_grid, tk) - 1, 0, len(t_grid) - 2))
        u = float(np.clip((tk - t_grid[j]) / (t_grid[j + 1] - t_grid[j]), 0.0, 1.0))
        P[i, j], P[i, j + 1] = 1.0 - u, u
    fixed = np.nan_to_num(frames.fixed_xyz)
    _, _, S2 = smooth_derivatives(tf, np.eye(len(tf)), frames.cutoff_hz)  # a_f = S2 y_f
    z = fixed[:, 2].copy()
    z[walk] = [float(com_height_m(tk)) for tk in tf[walk]]
    h = (z / (GRAVITY_MPS2 + S2 @ z))[walk]
    M = P[walk] - h[:, None] * (S2[walk] @ P)
    m0 = fixed[walk, :2] - h[:, None] * (S2[walk] @ fixed[:, :2])
    return M, m0


def _second_difference(x, dt: float) -> np.ndarray:
    out = np.zeros_like(x)
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt ** 2
    return out


def _difference_matrix(n: int, order: int) -> np.ndarray:
    """(n - order, n) forward differences of ``order``."""
    D = np.eye(n)
    for _ in range(order):
        D = D[1:] - D[:-1]
    return D
