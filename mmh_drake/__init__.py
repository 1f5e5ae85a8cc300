"""mmh-drake: manual material handling simulation and biomechanics on Drake.

The public API is re-exported here and imported lazily, so ``import mmh_drake`` (and the
command line's ``--help``) does not pay for importing pydrake until it is needed.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module that defines it (relative to mmh_drake)
_EXPORTS = {
    # errors
    "MmhError": "errors", "InputError": "errors", "TaskFileError": "errors", "SolverError": "errors",
    # body
    "Subject": "body.anthropometry", "Sex": "body.anthropometry", "Table": "body.anthropometry",
    "scale_segments": "body.anthropometry", "DEFAULT_SUBJECT": "body.anthropometry",
    "load_subjects": "body.subjects", "subject_by_id": "body.subjects",
    "BodyGeometry": "body.geometry", "body_geometry": "body.geometry",
    "generate_urdf": "body.urdf", "urdf_from_geometry": "body.urdf",
    "JOINT_NAMES": "body.joints", "CSV_POSITION_COLUMNS": "body.joints",
    "BodyModel": "body.model", "make_whole_body": "body.model",
    "joint_table": "analysis.model_tables", "body_table": "analysis.model_tables",
    # motion and scene
    "Motion": "motion.motion", "LoadPath": "motion.motion", "MotionSource": "motion.motion",
    "PositionColumns": "motion.columns",
    "SceneDescription": "scene.builder", "build_scene": "scene.builder",
    "read_motion": "io.motion_files", "write_motion": "io.motion_files",
    # tasks and hand path planning
    "Task": "tasks.schema", "Load": "tasks.schema", "Platform": "tasks.schema", "Workstation": "tasks.schema",
    "ListingLaw": "tasks.schema", "DondersSurface": "tasks.schema", "SolverOptions": "tasks.schema",
    "load_task": "tasks.loader", "list_tasks": "resources", "vary_task": "tasks.variants",
    "plan_box_path": "planning.hand_path", "BoxPath": "planning.hand_path", "key_points": "planning.hand_path",
    "KeyPoints": "planning.hand_path", "box_pose": "planning.hand_path", "reach_model": "planning.reach",
    "gait_parameters": "planning.gait", "plan_footsteps": "planning.gait", "FootstepPlan": "planning.gait",
    "feet_in_contact": "planning.gait", "write_footprints": "io.footprints_files",
    "read_footprints": "io.footprints_files",
    # step and carry (per-frame IK)
    "plan_walking_task": "planning.carry_path", "WalkingTaskPlan": "planning.carry_path",
    "plan_walk": "planning.walk_path", "WalkPath": "planning.walk_path", "WalkingSolution": "simulation.walking",
    "stance_moment_peaks": "dynamics.stance", "plot_stance_moments": "plots.stance",
    # visualization and figures
    "animate_motion": "viz.meshcat", "show_posture": "viz.meshcat", "StartMeshcat": "viz.meshcat",
    "plot_joint_angles": "plots.joint_angles", "plot_kinetics": "plots.kinetics",
    # lift simulation (per-frame IK)
    "simulate_task": "simulation.simulate", "SimulationResult": "simulation.simulate",
    "write_outputs": "io.simulation_files", "constraints_table": "io.simulation_files",
    "FrameIK": "ik.frame_ik", "FrameReport": "ik.report", "FrameOutcome": "ik.report", "IKFrameError": "ik.report",
    "KEY_POSTURES": "ik.postures",
    # whole-lift trajectory optimization
    "solve_trajopt": "trajopt.solve", "TrajoptResult": "trajopt.result", "TrajoptSolver": "trajopt.result",
    "trajopt_simulation_result": "trajopt.simulation_result", "TrajoptOptions": "trajopt.problem",
    "solve_walking_trajopt": "trajopt.walking", "WalkingTrajoptResult": "trajopt.walking",
    "walking_simulation_result": "trajopt.walking",
    "Method": "tasks.schema", "Technique": "tasks.schema", "STRENGTH_TABLE": "body.strength",
    "StrengthRow": "body.strength", "strength_row": "body.strength",
    # kinetics
    "KineticsModel": "dynamics.inverse_dynamics", "posture_on_floor": "dynamics.inverse_dynamics",
    "analyze_motion": "dynamics.analyze", "analyze_columns": "dynamics.analyze",
    "smooth_derivatives": "dynamics.smoothing", "KineticsResult": "dynamics.result",
    "KINETICS_COLUMNS": "dynamics.result", "kinetics_peaks": "analysis.peaks",
    "low_back_load": "dynamics.low_back", "niosh_verdict": "analysis.niosh", "NIOSH_ACTION_LIMIT_N": "analysis.niosh",
    "NIOSH_MAXIMUM_PERMISSIBLE_LIMIT_N": "analysis.niosh",
    "niosh_lifting_equation": "analysis.niosh_lifting_equation",
    "niosh_lifting_equation_for_task": "analysis.niosh_lifting_equation",
    "LiftGeometry": "analysis.niosh_lifting_equation", "LiftingConditions": "analysis.niosh_lifting_equation",
    "LiftingDuration": "analysis.niosh_lifting_equation", "Coupling": "analysis.niosh_lifting_equation",
    "GroundReaction": "dynamics.ground_reaction", "ForcePlate": "dynamics.ground_reaction",
    "read_grf_csv": "io.grf_files", "read_msm2017_forces": "io.grf_files",
    # measured motion and validation
    "MarkerTrial": "measured.markers", "read_markers": "measured.markers", "Forward": "measured.markers",
    "MarkerSet": "measured.marker_sets", "read_marker_set": "measured.marker_sets",
    "scale_to_static": "measured.scaling", "MarkerIK": "measured.marker_ik",
    "fit_markers": "measured.fit", "MarkerFit": "measured.fit", "write_fit": "io.measured_files",
    "mse_rad2": "analysis.validation", "mndp": "analysis.validation", "lift_phase": "analysis.validation",
    "normalise_time": "analysis.validation", "sagittal_angles": "analysis.validation",
    "validate_trial": "validation.run", "ValidationResult": "validation.run",
    "write_validation": "io.validation_files", "write_comparison": "io.comparison_files",
    "frame_positions": "analysis.validation", "ShoulderMethod": "measured.shoulder",
    "shoulder_centres": "measured.shoulder", "measured_grf": "measured.ground",
    "agreement_summary": "analysis.l5s1_agreement", "compare_motions": "analysis.comparison",
    "MotionComparison": "analysis.comparison", "plot_comparison": "plots.comparison",
    "measured_task": "measured.validation_task", "task_toml": "measured.validation_task",
    "load_measured_task": "measured.validation_task", "plot_l5s1_agreement": "plots.l5s1_agreement",
    # dynamic & control approach (two-link body)
    "TwoLinkParameters": "two_link.model", "make_two_link_plant": "two_link.model",
    "two_link_urdf": "two_link.model", "two_link_from_subject": "two_link.model",
    "two_link_endpoint_position": "two_link.model",
    "JacobianTransposePDController": "two_link.control", "make_control_diagram": "two_link.control",
    "simulate_control": "two_link.control", "triangular_profile": "two_link.control",
    "EndpointLoad": "two_link.control",
    "TWO_LINK_POSTURES": "two_link.stability", "linearize_posture": "two_link.stability",
    "critical_stiffness": "two_link.stability", "impulse_response": "two_link.stability",
    "stability_report": "two_link.stability", "stability_findings": "two_link.stability",
    "ControlOptions": "two_link.experiment", "ControlExperiment": "two_link.experiment",
    "run_control_experiment": "two_link.experiment", "figure_impulse_cases": "two_link.experiment",
    "impulse_findings": "two_link.experiment",
    "plot_fig_3_7": "plots.control", "plot_impulse_figure": "plots.control",
    # experiments: batch runs, statistics, coordination
    "Experiment": "experiments.schema", "ExperimentFileError": "experiments.schema",
    "load_experiment": "experiments.loader", "list_experiments": "resources", "Trial": "experiments.design",
    "design_trials": "experiments.design", "run_trial": "experiments.trial", "run_batch": "experiments.runner",
    "BatchResult": "experiments.runner", "read_results": "io.experiment_files",
    "analyze_experiment": "experiments.analysis", "ExperimentAnalysis": "experiments.analysis",
    "write_experiment_analysis": "io.analysis_files", "write_trial_analysis": "io.analysis_files",
    "read_frame_positions": "io.analysis_files", "anova_type1": "analysis.anova", "anova_tables": "analysis.anova",
    "format_anova": "analysis.anova", "peaks_by_condition": "analysis.condition_stats",
    "marginal_means": "analysis.condition_stats", "phase_angle": "analysis.phase", "relative_phase": "analysis.phase",
    "phase_portrait": "analysis.phase", "PhasePortrait": "analysis.phase", "pca": "analysis.pca",
    "PcaResult": "analysis.pca", "coordination": "analysis.coordination", "Coordination": "analysis.coordination",
    "plot_phase_planes": "plots.coordination", "plot_relative_phase": "plots.coordination",
    "plot_peaks_by_condition": "plots.coordination",
    # notebooks
    "test_mode": "notebook",
}

# public name -> name inside its module, where they differ
_RENAMED = {"two_link_from_subject": "from_subject", "two_link_endpoint_position": "endpoint_position",
            "trajopt_simulation_result": "simulation_result"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mmh_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__():
    return __all__
