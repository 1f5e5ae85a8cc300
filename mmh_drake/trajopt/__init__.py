"""Trajectory optimization of whole lifts (``--method trajopt``): any lift with both feet on the ground.

Joint strengths live in :mod:`mmh_drake.body.strength` and the feet's contact wrench cone in
:mod:`mmh_drake.dynamics.contact_cone`: the kinetics use them too.

Modules, one concern each: :mod:`.parametrization` (reduced sagittal coordinates on
rest-to-rest B-splines), :mod:`.dynamics` (inverse dynamics of one knot with the ground
wrench and its AutoDiff derivatives), :mod:`.clearance` (box distances with gradients),
:mod:`.problem` (the MathematicalProgram) and :mod:`.solve` (warm start, solve, independent checks, typed result).
"""
