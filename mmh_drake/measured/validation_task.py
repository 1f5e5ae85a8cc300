"""The task of a measured lift, for simulating it and comparing (``mmh-drake validate``).

As the original did, the simulation gets what the measurement fixes: the subject, the box's
start and end (its positions at lift-off and arrival, :func:`~mmh_drake.analysis.validation.lift_phase`),
the lift's duration (arrival - lift-off) and the fitted pickup posture (the frame of
lift-off) as the initial posture. Everything is moved into the task frame (x forward, y
left, z up, origin on the floor midway between the heels): origin and heading from the
fitted heel and toe points at lift-off.

The box: centred laterally between the fitted grip points at lift-off (the hands hold its
sides; a sagittal box file has no lateral position), handles where the grips are relative to
its centre. Its size, when measured (``box_size_m``: depth, width, height), is the measured
one, and the tracked point's height at rest (the box stands on the floor or its plate, upright)
places the box's centre: half the height above the box's bottom. Otherwise the size is
guessed, said in the task file: width between the grips, height twice the tracked point's
rest height (the point taken for the centre), the default task's depth
(:data:`DEFAULT_BOX_DEPTH_M`). The depth matters: the box's back face is where the clearance
keeps the body away. No platform: the end position is where the box was at arrival, held in
the hands or put down.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..analysis.validation import frame_positions, lift_phase
from ..body.joints import CSV_POSITION_COLUMNS
from ..errors import InputError
from ..motion.motion import Motion
from ..tasks.loader import load_task
from ..tasks.schema import HANDLE_OUTSIDE_BOX_M, Task

#: Box depth (m) when the data do not give it: that of the packaged default task's 11 x 13 x 18 in box.
DEFAULT_BOX_DEPTH_M = 0.3302


@dataclass(frozen=True)
class MeasuredTask:
    """What the task file is built from (task frame, SI): lift phase (s, measured clock)
    and its frames, box start/end centres, box size, handle points in the box frame,
    the pickup posture {column: value}, and the task frame's origin and heading in W."""

    phase_s: tuple[float, float]
    phase_frames: tuple[int, int]
    start_box_m: np.ndarray
    end_box_m: np.ndarray
    box_size_m: np.ndarray
    p_BoxHandleR: np.ndarray
    p_BoxHandleL: np.ndarray
    initial_posture: dict[str, float]
    origin_W: np.ndarray
    yaw_rad: float
    #: Whether ``box_size_m`` was measured (given), rather than guessed from the data.
    box_size_measured: bool = False

    @property
    def duration_s(self) -> float:
        return self.phase_s[1] - self.phase_s[0]


def _to_task(p_W, origin, yaw) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(p_W, float) - origin
    return np.array([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]]).T


def measured_task(motion: Motion, box_size_m=None) -> MeasuredTask:
    """The :class:`MeasuredTask` of a fitted lift with its box path (see the module text);
    ``box_size_m`` the measured box (depth along the lift, width between the hands, height;
    m), or None to guess it from the data."""
    if motion.load is None or motion.load.p_WLoad is None:
        raise InputError("--box-trajectory", "the motion has no box path", "a box trajectory CSV")
    t = motion.time_s
    p_box = motion.load.p_WLoad
    t0, t1 = lift_phase(t, p_box)
    i0, i1 = int(np.searchsorted(t, t0)), int(np.searchsorted(t, t1))
    P = frame_positions(motion)
    heel = 0.5 * (P["heel_r"][i0] + P["heel_l"][i0])
    fwd = 0.5 * ((P["toe_r"][i0] - P["heel_r"][i0]) + (P["toe_l"][i0] - P["heel_l"][i0]))
    yaw = float(np.arctan2(fwd[1], fwd[0]))
    origin = np.array([heel[0], heel[1], 0.0])
    start, end = _to_task(p_box[i0], origin, yaw), _to_task(p_box[i1], origin, yaw)
    # The box rests before lift-off: there the tracked point's height is its height above the box's bottom.
    rest_z = float(_to_task(p_box[0], origin, yaw)[2])
    grips = {s: _to_task(P[f"grip_{s}"][i0], origin, yaw) for s in ("r", "l")}
    # The hands hold the box's sides: its lateral centre is between them (a sagittal box file has no y).
    dy = 0.5 * (grips["r"][1] + grips["l"][1]) - start[1]
    start, end = start + [0.0, dy, 0.0], end + [0.0, dy, 0.0]
    grips = {k: g - start for k, g in grips.items()}
    width = float(grips["l"][1] - grips["r"][1])
    if box_size_m is None:
        height = 2.0 * rest_z
        if not (0.05 <= height <= 1.0 and 0.1 <= width <= 1.0):
            raise InputError("box_trajectory", f"box {width:.3f} m between the hands and {height:.3f} m high at "
                             "lift-off", "a box held at its sides, resting on the floor before lift-off")
        size = np.array([DEFAULT_BOX_DEPTH_M, width, height])
    else:
        size = np.asarray(box_size_m, float)
        if not 0.0 < rest_z < size[2]:
            raise InputError("--box-size-m", f"height {size[2]:g} m, but the tracked box point rests {rest_z:.3f} m "
                             "above the floor", f"a height above {max(rest_z, 0.0):.3f} m, the point inside the box")
        # The box taken upright: its centre straight above the point.
        lift_centre = np.array([0.0, 0.0, 0.5 * size[2] - rest_z])
        start, end, grips = start + lift_centre, end + lift_centre, {k: g - lift_centre for k, g in grips.items()}
    half = 0.5 * size + HANDLE_OUTSIDE_BOX_M - 1e-4
    if box_size_m is not None:
        outside = {k: g for k, g in grips.items() if np.any(np.abs(g) > half)}
        if outside:
            k, g = next(iter(outside.items()))
            raise InputError("--box-size-m", f"the fitted {k} grip at lift-off is at {np.round(g, 3).tolist()} m from "
                             f"the centre of a {' x '.join(f'{x:g}' for x in size)} m box",
                             f"a box the hands hold: grips within {HANDLE_OUTSIDE_BOX_M:g} m of its faces")
    handles = {s: np.clip(g, -half, half) for s, g in grips.items()}
    q = dict(zip(CSV_POSITION_COLUMNS, motion.columns[i0].astype(float)))
    pel = _to_task(np.array([q["pelvis_x"], q["pelvis_y"], q["pelvis_z"]]), origin, yaw)
    q.update(pelvis_x=float(pel[0]), pelvis_y=float(pel[1]), pelvis_z=float(pel[2]),
             pelvis_yaw=float(q["pelvis_yaw"] - yaw))
    return MeasuredTask((t0, t1), (i0, i1), start, end, size, handles["r"], handles["l"], q, origin, yaw,
                        box_size_measured=box_size_m is not None)


_BOX_SIZE_MEASURED = """# The measured box (depth, width, height), its centre half its height above its bottom, which rests
# where the tracked box point's height says before lift-off."""
_BOX_SIZE_GUESSED = f"""# Not measured, guessed: width between the fitted grips, height twice the tracked point's rest height
# (the point taken for the centre), the default task's depth ({DEFAULT_BOX_DEPTH_M} m)."""


def task_toml(m: MeasuredTask, motion: Motion, load_mass_kg: float, name: str) -> str:
    """The task file (TOML, loadable with :func:`mmh_drake.tasks.loader.load_task`)."""
    s = motion.body.subject

    def v(a):
        return "[" + ", ".join(f"{float(x):.4f}" for x in a) + "]"

    return f"""# Task of the measured lift {motion.label} (mmh_drake.measured.validation_task, as mmh-drake validate
# writes it).
# Task frame: x forward, y left, z up, origin on the floor midway between the fitted heels at lift-off
# (W origin {v(m.origin_W)} m, heading {np.degrees(m.yaw_rad):.1f} deg in the measurement's axes).
name = "{name}"
kind = "lift"
description = "Measured lift {motion.label}: box from lift-off (t = {m.phase_s[0]:.2f} s) to arrival \
(t = {m.phase_s[1]:.2f} s)"
# Arrival - lift-off of the measured box (lift-off: 1 cm above its start; arrival: within 1 cm of its end).
duration_s = {m.duration_s:.4f}
twist_deg = 0.0
start_box_position_m = {v(m.start_box_m)}
end_box_position_m = {v(m.end_box_m)}

[subject]
name = "{s.name}"
sex = "{s.sex.value}"
stature_m = {s.stature_m:g}
body_mass_kg = {s.body_mass_kg:g}
table = "{motion.body.table.value}"

[load]
mass = {load_mass_kg:g}
unit = "kg"
{_BOX_SIZE_MEASURED if m.box_size_measured else _BOX_SIZE_GUESSED}
size_m = {v(m.box_size_m)}
# The fitted grip points (hand centres of mass) at lift-off relative to the box centre.
p_BoxHandleR = {v(m.p_BoxHandleR)}
p_BoxHandleL = {v(m.p_BoxHandleL)}

[workstation]
floor_height_m = 0.0
"""


def load_measured_task(m: MeasuredTask, motion: Motion, load_mass_kg: float, name: str) -> Task:
    """The :func:`task_toml` file loaded with :func:`~mmh_drake.tasks.loader.load_task`
    (through a temporary file, so it is validated exactly as the file ``validate`` writes)."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{name}.toml"
        path.write_text(task_toml(m, motion, load_mass_kg, name))
        return load_task(path)


def sagittal_task(m: MeasuredTask) -> MeasuredTask:
    """``m`` made a symmetric lift (what ``--method trajopt`` handles so far): box centres on
    the task's mid-plane (y = 0) and mirror-image handles (the mean of the measured x, z and
    of their |y|). A measured sagittal lift is symmetric up to a few cm of lateral offset
    (2 cm on the msm2017 stoop)."""
    r, l = np.asarray(m.p_BoxHandleR, float), np.asarray(m.p_BoxHandleL, float)
    x, z, w = 0.5 * (r[0] + l[0]), 0.5 * (r[2] + l[2]), 0.5 * (abs(r[1]) + abs(l[1]))
    start, end = np.array(m.start_box_m, float), np.array(m.end_box_m, float)
    start[1] = end[1] = 0.0
    return replace(m, start_box_m=start, end_box_m=end, p_BoxHandleR=np.array([x, -w, z]),
                   p_BoxHandleL=np.array([x, w, z]))
