"""Meshcat replays of motions: live, and recorded as one self-contained HTML file.

Everything runs headless: Meshcat is Drake's own server, which needs no browser to record
and export ``StaticHtml``. The scene (body, box, platforms) is built by
:func:`mmh_drake.scene.builder.build_scene` from the same description as the IK's.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Rgba
from pydrake.geometry import StartMeshcat as _start_meshcat
from pydrake.math import RigidTransform, RollPitchYaw

from ..body.geometry import body_geometry
from ..body.model import BodyModel
from ..interrupts import raise_if_interrupted
from ..motion.motion import Motion
from ..scene.builder import SceneDescription, build_scene


def StartMeshcat():  # noqa: N802 (Drake's name, re-exported so notebooks import only mmh_drake)
    """Start (or reuse) Drake's Meshcat server; see ``pydrake.geometry.StartMeshcat``."""
    return _start_meshcat()


def start_quiet_meshcat():
    """A Meshcat server for recording only: its "listening at http://localhost:7000" line is
    not printed (nobody will connect, and the URL is dead once the command ends). A Ctrl-C
    that arrived while it started (and was swallowed inside Drake's log callback) is
    raised here."""
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)
    try:
        meshcat = _start_meshcat()
    finally:
        drake_log.setLevel(level)
    raise_if_interrupted()
    return meshcat


#: Footprint marks on the floor: right foot, left foot (RGBA), and their thickness (m).
FOOTPRINT_RGBA = {"r": Rgba(0.85, 0.35, 0.2, 0.6), "l": Rgba(0.2, 0.45, 0.85, 0.6)}
FOOTPRINT_THICKNESS_M = 0.002


def draw_footprints(meshcat, footsteps, foot_length_m: float, foot_width_m: float, floor_z_m: float = 0.0) -> None:
    """Thin marks on the floor where the footstep plan puts the feet (heel at the
    footprint's point, the foot's length along its yaw), right and left in two colours."""
    for k, f in enumerate(footsteps):
        path = f"footprints/{k:02d}_{f.foot}"
        meshcat.SetObject(path, Box(foot_length_m, foot_width_m, FOOTPRINT_THICKNESS_M), FOOTPRINT_RGBA[f.foot])
        along = np.array([np.cos(f.yaw_rad), np.sin(f.yaw_rad), 0.0])
        centre = np.array([f.x_m, f.y_m, floor_z_m + 0.5 * FOOTPRINT_THICKNESS_M]) + 0.5 * foot_length_m * along
        meshcat.SetTransform(path, RigidTransform(RollPitchYaw(0.0, 0.0, f.yaw_rad), centre))


def animate_motion(motion: Motion, scene: SceneDescription | None = None, *, meshcat=None,
                   html_path=None, footsteps=None) -> str | None:
    """Play ``motion`` in Meshcat and optionally save it as one HTML file.

    ``scene`` describes what else is drawn (box, platforms; default: the motion's body
    alone, plus its load's box when it has a size). The box follows ``motion.load``. A
    Meshcat server is started when none is given (quietly, see :func:`start_quiet_meshcat`,
    when only the HTML file is wanted). Returns the path written, if any. The recording
    loops at real time in the browser and needs no network once saved. ``footsteps`` (a
    walk's :class:`~mmh_drake.planning.gait.Footstep` sequence) are drawn on the floor."""
    if scene is None:
        scene = SceneDescription(motion.body)
    motion.require_body(scene.body, "scene")
    if meshcat is None:
        meshcat = start_quiet_meshcat() if html_path is not None else _start_meshcat()
    meshcat.Delete()
    sc = build_scene(scene, meshcat=meshcat)
    if footsteps is not None:
        g = motion.body.geometry or body_geometry(motion.body.subject, motion.body.table)
        draw_footprints(meshcat, footsteps, g.foot_length_m, g.foot_width_m)
    context, plant_context = sc.context, sc.plant_context
    q = sc.columns.to_q(motion.columns, sc.q_standing)
    load = motion.load
    visualizer = sc.visualizer
    visualizer.StartRecording(set_transforms_while_recording=False)
    for k, t in enumerate(motion.time_s):
        context.SetTime(float(t - motion.time_s[0]))
        sc.plant.SetPositions(plant_context, q[k])
        if sc.box is not None and load is not None and load.p_WLoad is not None:
            yaw = 0.0 if load.yaw_rad is None else float(load.yaw_rad[k])
            sc.set_box_pose(load.p_WLoad[k], yaw)
        sc.diagram.ForcedPublish(context)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    if html_path is None:
        return None
    html_path = Path(html_path)
    html_path.parent.mkdir(parents=True, exist_ok=True)
    html_path.write_text(with_time_in_url(meshcat.StaticHtml()))
    return str(html_path)


#: Appended to a recording's HTML: with ``#t=SECONDS`` in the URL (``animation.html#t=1.2``)
#: the recording is shown paused at that time of the motion instead of playing, a posture one
#: can link to or screenshot. Meshcat loads the recording asynchronously after this script,
#: so the seek waits for the animator's ``load``.
_SEEK_FROM_URL_SCRIPT = """<script>
  (function () {
    var match = /(?:^#|&)t=([0-9]*\\.?[0-9]+)/.exec(window.location.hash);
    if (!match) return;
    var t_s = parseFloat(match[1]);
    var animator = viewer.animator;
    var load = animator.load.bind(animator);
    animator.load = function (animations, options) {
      load(animations, options);
      animator.pause();
      animator.seek(t_s);
      animator.display_progress(t_s);
    };
  })();
</script>
"""


def with_time_in_url(html: str) -> str:
    """Meshcat's ``StaticHtml`` page with :data:`_SEEK_FROM_URL_SCRIPT` before ``</body>``."""
    at = html.rfind("</body>")
    if at < 0:
        raise RuntimeError("Meshcat's StaticHtml has no </body>: cannot add the #t= seek")
    return html[:at] + _SEEK_FROM_URL_SCRIPT + html[at:]


def show_posture(body: BodyModel | None = None, *, q_columns=None, meshcat=None, html_path=None):
    """Show one posture (``q_columns`` in CSV order; default: anatomical standing) of
    ``body`` (default: the default subject) in Meshcat; optionally save HTML."""
    body = body if body is not None else BodyModel.from_subject()
    if q_columns is None:
        sc = build_scene(SceneDescription(body))
        q_columns = sc.columns.to_columns(sc.q_standing)
    q = np.atleast_2d(np.asarray(q_columns, float))
    motion = Motion.from_columns(np.arange(len(q), dtype=float), q, body)
    return animate_motion(motion, meshcat=meshcat, html_path=html_path)
