"""Smoothing differentiator for joint-angle trajectories (simulated and measured alike).

Every column is fitted by a cubic smoothing spline (``scipy.interpolate.make_smoothing_spline``)
minimising ``sum_i w_i (y_i - f(t_i))^2 + lam * integral f''(t)^2 dt`` with quadrature weights
``w_i`` (trapezoid, s) and ``lam = (2 pi f_c)^-4``. Its frequency response is
``1 / (1 + (f / f_c)^4)``, the same as a zero-lag (forward-backward) second-order
Butterworth filter with cut-off ``f_c``, independent of the sampling rate. Positions,
velocities and accelerations all come from the same spline; the natural end conditions put
the acceleration to zero at the first and last sample (motions that start and end at rest).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_smoothing_spline

from ..errors import InputError, check_range

#: Default smoothing cut-off (Hz): the usual value for marker data of whole-body movement
#: (Winter, Biomechanics and Motor Control of Human Movement, 4th ed. 2009, ch. 2).
DEFAULT_CUTOFF_HZ = 6.0
CUTOFF_RANGE_HZ = (0.1, 100.0)
LOAD_MASS_RANGE_KG = (0.0, 100.0)


def smooth_derivatives(time_s, values, cutoff_hz: float = DEFAULT_CUTOFF_HZ):
    """Smoothed values, first and second time derivatives of ``values`` (N, ...) sampled at
    ``time_s`` (N,), by the smoothing spline of the module docstring (cut-off ``cutoff_hz``)."""
    t = np.asarray(time_s, float).reshape(-1)
    y = np.asarray(values, float)
    cutoff_hz = check_range("cutoff_hz", cutoff_hz, *CUTOFF_RANGE_HZ, "Hz")
    if len(t) < 5:
        raise InputError("time_s", f"{len(t)} samples", "at least 5 samples")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise InputError("time_s", "must be finite and strictly increasing")
    if y.shape[0] != len(t) or not np.all(np.isfinite(y)):
        raise InputError("values", f"need {len(t)} finite rows, got shape {y.shape}")
    w = np.empty_like(t)
    w[1:-1] = (t[2:] - t[:-2]) / 2
    w[0], w[-1] = (t[1] - t[0]) / 2, (t[-1] - t[-2]) / 2
    spline = make_smoothing_spline(t, y, w=w, lam=(2 * np.pi * cutoff_hz) ** -4, axis=0)
    return spline(t), spline.derivative(1)(t), spline.derivative(2)(t)


def rpy_rates_to_angular(rpy, rpy_dt, rpy_ddt):
    """Angular velocity and acceleration in W (arrays (..., 3)) of a frame with orientation
    ``R_WB = Rz(yaw) Ry(pitch) Rx(roll)`` (Drake's ``RollPitchYaw``) from the angles, their
    rates and second rates (rad, rad/s, rad/s^2), columns roll, pitch, yaw. Floats, or
    AutoDiffXd (object arrays, kept as they are: the trajectory optimization's gradients)."""
    def values(a):
        a = np.asarray(a)
        return a if a.dtype == object else a.astype(float)
    r, p, y = np.moveaxis(values(rpy), -1, 0)
    rd, pd, yd = np.moveaxis(values(rpy_dt), -1, 0)
    rdd, pdd, ydd = np.moveaxis(values(rpy_ddt), -1, 0)
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # w = Rz Ry (rd x) + Rz (pd y) + yd z, and its time derivative.
    w = np.stack([cy * cp * rd - sy * pd, sy * cp * rd + cy * pd, -sp * rd + yd], axis=-1)
    alpha = np.stack([
        cy * cp * rdd - sy * cp * yd * rd - cy * sp * pd * rd - sy * pdd - cy * yd * pd,
        sy * cp * rdd + cy * cp * yd * rd - sy * sp * pd * rd + cy * pdd - sy * yd * pd,
        -sp * rdd - cp * pd * rd + ydd], axis=-1)
    return w, alpha

