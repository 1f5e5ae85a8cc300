"""One validation of a measured lift: fit it, simulate the task it defines, compare both.

Steps: the marker fit (:func:`mmh_drake.measured.fit.fit_markers`); the task of the lift
(:mod:`mmh_drake.measured.validation_task`: subject, measured box start and end, lift
duration, the fitted pickup posture as the initial posture), loaded through the same
validation as a task file; the simulation on the fitted model by the chosen method; the
kinetics of both (the measured one with the plates when given, else the ground split
between the feet, like the simulation's); the per-joint comparison
(:func:`mmh_drake.analysis.comparison.compare_motions`). Loads are compared over the lift
phase (lift-off to arrival) of each motion: peak L5/S1 compression and extension moment,
simulated against measured.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.comparison import MotionComparison, compare_motions
from ..analysis.l5s1_agreement import agreement_summary
from ..analysis.peaks import kinetics_peaks
from ..body.anthropometry import Subject
from ..dynamics.analyze import analyze_motion
from ..dynamics.ground_reaction import GroundReaction
from ..dynamics.result import KineticsResult
from ..measured.fit import MarkerFit, fit_markers
from ..measured.ground import measured_grf
from ..measured.marker_sets import DEFAULT_MARKER_SET
from ..measured.validation_task import MeasuredTask, load_measured_task, measured_task, sagittal_task, task_toml
from ..simulation.simulate import SimulationResult, simulate_task
from ..tasks.schema import Method, Task
from ..trajopt.problem import TrajoptOptions
from ..trajopt.solve import TrajoptResult, simulation_result, solve_trajopt

#: Loads compared between the motions (keys of :func:`~mmh_drake.analysis.peaks.kinetics_peaks`).
COMPARED_LOADS = ("l5s1_compression_N", "l5s1_extension_moment_Nm", "l5s1_moment_Nm")


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """A validated lift: the ``fit`` and its measured motion, the ``measured_task`` it
    defines (``task_text`` its TOML, ``task`` loaded from it), the ``simulation`` by
    ``method`` (``trajopt`` its optimization when that method ran), the kinetics of both,
    the joint ``comparison``, ``loads`` (peak measured, simulated and their difference over
    the lift phase, per :data:`COMPARED_LOADS`), the top-down/bottom-up L5/S1 ``agreement``
    of the measured kinetics (with plates only) and ``notes`` on what was assumed."""

    fit: MarkerFit
    measured_task: MeasuredTask
    task_text: str
    task: Task
    method: Method
    simulation: SimulationResult
    trajopt: TrajoptResult | None
    grf: GroundReaction | None
    kinetics_measured: KineticsResult
    kinetics_simulated: KineticsResult
    comparison: MotionComparison
    loads: dict
    agreement: dict | None
    notes: tuple[str, ...]

    def summary(self) -> dict:
        """The content of ``validation.json`` (lengths m, times s, loads N and N m)."""
        measured, sim = self.fit.motion, self.simulation.motion
        return {
            "label": measured.label, "method": self.method.value,
            "marker_rms_mean_m": float(self.fit.rms_m.mean()), "marker_rms_max_m": float(self.fit.rms_m.max()),
            "lift_phase_s": list(self.measured_task.phase_s),
            "simulated_frames_ok": int(sim.frame_ok.sum()), "simulated_frames": sim.frames,
            "measured_ground": "plates (--grf)" if self.grf is not None else "split between the feet",
            "loads_over_the_lift": self.loads, "l5s1_agreement": self.agreement,
            "comparison": self.comparison.table.to_dict(orient="records"),
            "comparison_notes": list(self.comparison.notes), "notes": list(self.notes)}


def validate_trial(trial, static, subject: Subject, load_mass_kg: float, box_trajectory,
                   grf: GroundReaction | None = None, marker_set=DEFAULT_MARKER_SET,
                   method: Method = Method.FRAME_IK, urdf_path: str | Path | None = None,
                   box_size_m=None, processes: int = 1) -> ValidationResult:
    """Fit ``trial`` (C3D/TRC) on the model scaled to ``static``, simulate the task it defines
    with ``method`` on that model and compare. ``grf`` are the measured plates in the lab's
    frame and clock (as read by :func:`mmh_drake.io.grf_files.read_grf_csv`); ``urdf_path``
    where the fitted model will be written (recorded in its provenance); ``box_size_m`` the
    measured box (depth, width, height; m), or None to guess it
    (:func:`~mmh_drake.measured.validation_task.measured_task`); ``processes`` share the
    trajectory optimization's knots (:func:`~mmh_drake.trajopt.solve.solve_trajopt`'s)."""
    fit = fit_markers(trial, static, subject, marker_set=marker_set, box_trajectory=box_trajectory,
                      load_mass_kg=load_mass_kg, urdf_path=urdf_path)
    measured = fit.motion
    notes = list(fit.notes)
    mt = measured_task(measured, box_size_m)
    if box_size_m is None:
        notes.append(f"box size not given (--box-size-m): guessed {' x '.join(f'{x:.3f}' for x in mt.box_size_m)} m "
                     "(the default task's depth); the clearance keeps the body from its back face")
    if method is Method.TRAJOPT:
        mt = sagittal_task(mt)  # trajopt handles symmetric lifts so far
    name = f"{measured.label}_measured"
    task_text = task_toml(mt, measured, load_mass_kg, name)
    task = load_measured_task(mt, measured, load_mass_kg, name)
    grf_W = None
    if grf is not None:
        grf_W, extra = measured_grf(grf, measured.time_s, fit.scaling.R_WL)
        notes += extra
    kin_m = analyze_motion(measured, grf_W)
    trajopt = None
    if method is Method.TRAJOPT:
        trajopt = solve_trajopt(task, TrajoptOptions(technique=task.solver.technique), body=measured.body,
                                initial_posture=mt.initial_posture, processes=processes)
        sim = simulation_result(trajopt)
    else:
        sim = simulate_task(task, initial_posture=mt.initial_posture, body=measured.body, keep_going=True)
    kin_s = sim.kinetics()
    comparison = compare_motions(sim.motion, measured)
    peaks_m = _lift_peaks(kin_m, measured.frame_ok, mt.phase_s)
    peaks_s = _lift_peaks(kin_s, sim.motion.frame_ok, (sim.motion.time_s[0], sim.motion.time_s[-1]))
    agreement = agreement_summary(kin_m, measured.frame_ok) if grf_W is not None else None
    return ValidationResult(fit, mt, task_text, task, method, sim, trajopt, grf_W, kin_m, kin_s, comparison,
                            compare_loads(peaks_m, peaks_s), agreement, tuple(notes))


def _lift_peaks(result: KineticsResult, ok, phase_s) -> dict:
    t = result.time_s
    return kinetics_peaks(result, np.asarray(ok, bool) & (t >= phase_s[0] - 1e-9) & (t <= phase_s[1] + 1e-9))


def compare_loads(measured: dict, simulated: dict) -> dict:
    """Peak loads of two motions side by side: {key: measured, simulated, difference, relative}."""
    out = {}
    for key in COMPARED_LOADS:
        m, s = measured[key]["value"], simulated[key]["value"]
        out[key] = {"measured": m, "simulated": s, "simulated_minus_measured": s - m,
                    "relative_difference": (s - m) / m if m else None}
    return out
