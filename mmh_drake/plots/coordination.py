"""Figures of joint coordination (the original's Figures 4.9 and 4.10) and of peaks by condition."""

from __future__ import annotations

import numpy as np

from .figure import new_figure, save_png


def plot_phase_planes(portrait, path=None, title: str | None = None):
    """One phase plane per joint: normalised angle (x) against normalised angular velocity
    (y), both in [-1, 1]; the phase angle is the polar angle of a point (positive: flexing).
    The start of the trial is marked with a dot."""
    joints = portrait.joints
    cols = 3
    rows = int(np.ceil(len(joints) / cols))
    fig = new_figure((9, 3 * rows), interactive=path is None)
    axes = np.atleast_1d(fig.subplots(rows, cols)).reshape(-1)
    for k, (ax, joint) in enumerate(zip(axes, joints)):
        x, y = portrait.angle_normalised[:, k], portrait.velocity_normalised[:, k]
        ax.plot(x, y, lw=1.4)
        ax.plot(x[:1], y[:1], "o", ms=4)
        ax.axhline(0, color="0.8", lw=0.8)
        ax.axvline(0, color="0.8", lw=0.8)
        ax.set(xlim=(-1.1, 1.1), ylim=(-1.1, 1.1), title=joint, aspect="equal")
        if k % cols == 0:
            ax.set_ylabel("velocity (normalised)")
        if k >= len(joints) - cols:
            ax.set_xlabel("angle (normalised)")
    for ax in axes[len(joints):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig


def plot_relative_phase(portrait, path=None, title: str | None = None):
    """Relative phase hip minus knee (rad) against the relative time of the trial (%)."""
    fig = new_figure((7, 3.5), interactive=path is None)
    ax = fig.subplots()
    t = 100.0 * portrait.relative_time
    for k, side in enumerate(("right", "left")):
        ax.plot(t, portrait.relative_phase_hip_knee_rad[:, k], "-" if k == 0 else "--", label=f"hip - {side} knee")
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set(xlabel="% of the trial", ylabel="relative phase (rad)", ylim=(-np.pi, np.pi),
           title=title or "relative phase: positive = hip leads")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig


def plot_relative_phase_by_condition(table, factors, path=None):
    """Mean (line) and SD (band) over trials of the hip minus right-knee relative phase on
    normalised time, one line per condition."""
    fig = new_figure((8, 4.5), interactive=path is None)
    ax = fig.subplots()
    for condition, group in table.groupby(list(factors), observed=True, sort=True):
        label = " ".join(condition if isinstance(condition, tuple) else (condition,))
        ax.plot(100 * group["relative_time"], group["mean_rad"], label=label, lw=1.2)
        ax.fill_between(100 * group["relative_time"], group["mean_rad"] - group["sd_rad"],
                        group["mean_rad"] + group["sd_rad"], alpha=0.12)
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set(xlabel="% of the trial", ylabel="hip - right knee relative phase (rad)",
           title="relative phase by condition (mean, SD band): positive = hip leads")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig


def plot_peaks_by_condition(table, factors, path=None):
    """Mean (SD over subjects) of each peak response per condition, one panel per response."""
    responses = list(dict.fromkeys(table["response"]))
    cols = 4
    rows = int(np.ceil(len(responses) / cols))
    fig = new_figure((12, 3 * rows), interactive=path is None)
    axes = np.atleast_1d(fig.subplots(rows, cols)).reshape(-1)
    for ax, r in zip(axes, responses):
        sub = table[table["response"] == r]
        labels = [" ".join(str(sub.iloc[i][f]) for f in factors) for i in range(len(sub))]
        x = np.arange(len(sub))
        ax.bar(x, sub["mean"], yerr=sub["sd"].fillna(0.0), capsize=2, color="tab:blue", alpha=0.7)
        ax.set_xticks(x, labels, rotation=90, fontsize=6)
        ax.set_title(r, fontsize=9)
    for ax in axes[len(responses):]:
        ax.set_visible(False)
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig
