"""Box clearances of one knot: signed distances from the box (moving with the hands) to the
body and the platform, with analytic gradients.

The box is not a decision variable: it translates with the grip midpoint (yaw 0 in a
symmetric lift), so its pose follows q. The scene's box mount is moved to that pose and
SceneGraph gives the signed distance d of each pair with its witness points C_a, C_b and
normal; then ``dd/dq = n_BA_W . (J_Ca - J_Cb)`` with J the translational Jacobians w.r.t.
q of the witness points (the box's witness point moves with the grip midpoint; the
platform's is fixed). Pairs: the box with the right thigh and shank (the left mirror the
right), the pelvis and the trunk (bound: the task clearance), and with each platform
(bound 0: the box may touch it when set down, not sink in); and the body (right side and
midline) with each platform (bound: the task clearance; a deep stoop otherwise puts the
trunk into the platform, measured on the default task before this pair was added: -31 mm).
With a free stance (``feet=True``) also the right foot with the box and each platform
(bound 0: the toes may touch the box on the floor, not stand in it; the default task puts
the toes 39 mm behind the box at the task's stance, inside the 50 mm task clearance, so
the body clearance would be infeasible there). At the task's stance the feet are the
task's input and these rows are left out, as before.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from ..body.joints import SIDES
from ..ik.frame_ik import CLEARANCE_TOL_M
from ..scene.builder import Scene

#: Bodies whose collision geometry must clear the box (right side by symmetry).
CLEARANCE_BODIES = ("pelvis", "trunk", "thigh_r", "shank_r")
#: Bodies whose collision geometry must clear the platforms.
PLATFORM_BODIES = ("pelvis", "trunk", "upper_arm_r", "forearm_r", "thigh_r", "shank_r")
#: Bodies that must not penetrate the box or the platforms when the stance is free.
FOOT_BODIES = ("foot_r",)


def clearance_lower_bounds(kinds, clearance_m: float, margin_m: float, *, last: bool, given: bool) -> np.ndarray:
    """Lower bounds (m) of the clearance rows of pairs of ``kinds`` at one knot: box-body >=
    ``clearance_m`` + ``margin_m``; body-platform >= ``clearance_m``; box-platform >= 0 except at
    the ``last`` knot (the box is set down on it); box-foot and foot-platform >= 0.

    ``given``: the knot's posture is fixed by a given posture (``initial_posture``), so the
    program cannot move it; its rows then ask what the per-frame IK accepts of a posture
    (its tolerance ``CLEARANCE_TOL_M`` below each bound), not the margin the other knots keep
    for the motion between them. A set-down starts from the walk's last frame, which the IK
    accepts with the box within that tolerance of the clearance: the margin asked there made
    the program infeasible wherever that posture sits inside it."""
    slack = CLEARANCE_TOL_M if given else 0.0
    out = []
    for kind in kinds:
        if kind == "box-body":
            out.append(clearance_m + (-slack if given else margin_m))
        elif kind == "box-platform":
            out.append(-np.inf if last else -slack)
        elif kind in ("box-foot", "foot-platform"):
            out.append(-slack)
        else:  # body-platform
            out.append(clearance_m - slack)
    return np.array(out)


def _box_and_platform_pairs(sc: Scene, box_bodies, platform_bodies) -> tuple[list, list, list]:
    """(geometry pairs, names, kinds) of the box with ``box_bodies`` ("box-body") and each
    platform ("box-platform"), and of ``platform_bodies`` with each platform ("body-platform")."""
    plant, box = sc.plant, sc.box_geometry
    pairs, names, kinds = [], [], []

    def add(a, b, name, kind):
        pairs.append((a, b))
        names.append(name)
        kinds.append(kind)

    for name in box_bodies:
        for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, sc.instance)):
            add(box, g, f"box-{name}", "box-body")
    for k, p in enumerate(sc.platform_geometries):
        platform = "platform" if k == 0 else f"platform_{k}"
        add(box, p, f"box-{platform}", "box-platform")
        for name in platform_bodies:
            for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, sc.instance)):
                add(g, p, f"{name}-{platform}", "body-platform")
    return pairs, names, kinds


def witness_jacobians(plant, context, inspector, witnesses, box_geometry, cache: dict) -> list:
    """d p_WC / dq (3, nq; w.r.t. qdot) of each witness point C (geometry id, position in the
    geometry's frame) of a signed-distance query at ``context``: zeros for the world's (the
    platforms), None for the box's (``box_geometry``; its motion is the caller's), and for
    the bodies' one Jacobian per body with all its witness points. ``cache`` keeps each
    geometry's (body, X_BG), or (None, None) for the world's."""
    W = plant.world_frame()
    out = [None] * len(witnesses)
    by_body = {}
    for i, (geometry_id, p_GC) in enumerate(witnesses):
        if geometry_id == box_geometry:
            continue
        if geometry_id not in cache:
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            cache[geometry_id] = ((None, None) if body.index() == plant.world_body().index()
                                  else (body, inspector.GetPoseInFrame(geometry_id)))
        body, X_BG = cache[geometry_id]
        if body is None:
            out[i] = np.zeros((3, plant.num_positions()))
            continue
        by_body.setdefault(int(body.index()), (body, []))[1].append((i, X_BG @ np.asarray(p_GC)))
    for body, points in by_body.values():
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kQDot, body.body_frame(),
                                                    np.column_stack([p for _, p in points]), W, W)
        for k, (i, _) in enumerate(points):
            out[i] = J[3 * k:3 * k + 3]
    return out


class BoxClearance:
    """Signed distances (m) of the box to :data:`CLEARANCE_BODIES` and the platforms, and of
    :data:`PLATFORM_BODIES` to the platforms, at q.

    ``scene`` is the task's scene (with box); ``p_MidBox`` the box centre relative to the
    grip midpoint (m, W); ``feet`` adds the :data:`FOOT_BODIES` pairs (kinds "box-foot" and
    "foot-platform", bound 0). ``pair_names`` name the rows of :meth:`evaluate`."""

    def __init__(self, scene: Scene, p_MidBox, feet: bool = False):
        self.scene = sc = scene
        self.p_MidBox = np.asarray(p_MidBox, float)
        plant = sc.plant
        self.inspector = sc.scene_graph.model_inspector()
        self.pairs, self.pair_names, self.kind = _box_and_platform_pairs(sc, CLEARANCE_BODIES, PLATFORM_BODIES)
        box = sc.box_geometry
        for name in FOOT_BODIES if feet else ():
            for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, sc.instance)):
                self._add(box, g, f"box-{name}", "box-foot")
                for k, p in enumerate(sc.platform_geometries):
                    self._add(g, p, f"{name}-{'platform' if k == 0 else f'platform_{k}'}", "foot-platform")
        #: Per row: "box-body", "box-platform", "body-platform", "box-foot" or "foot-platform"
        #: (what bound applies).
        self.kind = tuple(self.kind)
        self.grips = [plant.GetFrameByName(f"grip_{s}") for s in ("r", "l")]
        self._bodies = {}  # geometry id -> (body, X_BG), see witness_jacobians

    def evaluate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(d (k,), dd/dq (k, nq)) at worker positions ``q`` (plant order)."""
        sc, plant, ctx = self.scene, self.scene.plant, self.scene.plant_context
        W = plant.world_frame()
        plant.SetPositions(ctx, q)
        p_mid = np.mean([f.CalcPoseInWorld(ctx).translation() for f in self.grips], axis=0)
        sc.set_box_pose(p_mid + self.p_MidBox, 0.0)
        J_mid = np.mean([plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kQDot, f, np.zeros(3), W, W)
                         for f in self.grips], axis=0)
        query = sc.scene_graph.get_query_output_port().Eval(sc.scene_graph.GetMyContextFromRoot(sc.context))
        d = np.zeros(len(self.pairs))
        normals, witnesses = [], []
        for i, (a, b) in enumerate(self.pairs):
            sd = query.ComputeSignedDistancePairClosestPoints(a, b)
            d[i] = sd.distance
            normals.append(sd.nhat_BA_W)
            witnesses += [(sd.id_A, sd.p_ACa), (sd.id_B, sd.p_BCb)]
        jacobians = [J_mid if J_C is None else J_C for J_C in
                     witness_jacobians(plant, ctx, self.inspector, witnesses, sc.box_geometry, self._bodies)]
        J = np.zeros((len(self.pairs), plant.num_positions()))
        for i, n in enumerate(normals):
            # n_BA_W points from B's witness to A's; J_A - J_B with the box's = J_mid.
            J[i] = n @ (jacobians[2 * i] - jacobians[2 * i + 1])
        return d, J

    def _add(self, a, b, name: str, kind: str) -> None:
        self.pairs.append((a, b))
        self.pair_names.append(name)
        self.kind.append(kind)

#: Bodies that must clear the box in a lift that is not symmetric (both sides).
CLEARANCE_BODIES_3D = ("pelvis", "trunk") + tuple(f"{b}_{s}" for b in ("thigh", "shank") for s in SIDES)
#: Bodies that must clear the platforms (both sides).
PLATFORM_BODIES_3D = ("pelvis", "trunk") + tuple(f"{b}_{s}" for b in ("upper_arm", "forearm", "thigh", "shank")
                                                 for s in SIDES)


class BoxPoseClearance:
    """Signed distances (m) of the box at a given pose (centre x, y, z in W, yaw) to both
    sides' bodies (:data:`CLEARANCE_BODIES_3D`) and the platforms, and of
    :data:`PLATFORM_BODIES_3D` to the platforms, for the whole-body problem, where the box
    pose is a decision variable. :meth:`rows` takes (q, box pose) as floats or AutoDiffXd
    and chains the analytic gradients: ``dd = n_BA_W . (dp_Ca - dp_Cb)`` with a box
    witness point moving as ``dp_C = dp_box + (e_z x (p_C - p_box)) dyaw``."""

    def __init__(self, scene: Scene):
        self.scene = sc = scene
        plant = sc.plant
        self.inspector = sc.scene_graph.model_inspector()
        pairs, names, kinds = _box_and_platform_pairs(sc, CLEARANCE_BODIES_3D, PLATFORM_BODIES_3D)
        self.pairs, self.pair_names, self.kind = pairs, names, tuple(kinds)
        self.nq = plant.num_positions()
        self._bodies = {}  # geometry id -> (body, X_BG), see witness_jacobians

    def lower_bounds(self, clearance_m: float, margin_m: float, last: bool, given: bool = False) -> np.ndarray:
        """Row bounds (m) of :func:`clearance_lower_bounds`."""
        return clearance_lower_bounds(self.kind, clearance_m, margin_m, last=last, given=given)

    def evaluate(self, q, box) -> tuple[np.ndarray, np.ndarray]:
        """(d (k,), dd/d(q, box) (k, nq + 4)) at worker positions q and box pose (x, y, z, yaw)."""
        sc, plant, ctx = self.scene, self.scene.plant, self.scene.plant_context
        plant.SetPositions(ctx, q)
        sc.set_box_pose(box[:3], box[3])
        query = sc.scene_graph.get_query_output_port().Eval(sc.scene_graph.GetMyContextFromRoot(sc.context))
        d = np.zeros(len(self.pairs))
        p_box = np.asarray(box[:3], float)
        R_WBox = RotationMatrix.MakeZRotation(float(box[3]))
        normals, witnesses = [], []
        for i, (a, b) in enumerate(self.pairs):
            sd = query.ComputeSignedDistancePairClosestPoints(a, b)
            d[i] = sd.distance
            normals.append(sd.nhat_BA_W)
            witnesses += [(sd.id_A, sd.p_ACa), (sd.id_B, sd.p_BCb)]
        jacobians = self._point_jacobians(witnesses, p_box, R_WBox)
        J = np.zeros((len(self.pairs), self.nq + 4))
        for i, n in enumerate(normals):
            J[i] = n @ (jacobians[2 * i] - jacobians[2 * i + 1])
        return d, J

    def rows(self, x):
        """The distances for Drake: x = (q, box pose), floats or AutoDiffXd."""
        if x.dtype != object:
            return self.evaluate(x[:self.nq], x[self.nq:])[0]
        xv = ExtractValue(x).reshape(-1)
        d, J = self.evaluate(xv[:self.nq], xv[self.nq:])
        return InitializeAutoDiff(d, J @ ExtractGradient(x)).reshape(-1)

    def _point_jacobians(self, witnesses, p_box, R_WBox) -> list:
        """d p_WC / d (q, box) (3, nq + 4) of each witness point C (geometry id, position in
        the geometry's frame): a body's from :func:`witness_jacobians`, the box's from its pose."""
        sc = self.scene
        on_bodies = witness_jacobians(sc.plant, sc.plant_context, self.inspector, witnesses, sc.box_geometry,
                                      self._bodies)
        out = []
        for (_, p_GC), J_q in zip(witnesses, on_bodies):
            J = np.zeros((3, self.nq + 4))
            if J_q is None:  # the box's witness point moves with its pose
                p_WC = p_box + R_WBox.matrix() @ np.asarray(p_GC)
                J[:, self.nq:self.nq + 3] = np.eye(3)
                J[:, self.nq + 3] = np.cross([0.0, 0.0, 1.0], p_WC - p_box)
            else:
                J[:, :self.nq] = J_q
            out.append(J)
        return out
