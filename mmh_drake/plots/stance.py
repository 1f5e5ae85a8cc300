"""Figure of a walk's stance-phase kinetics: each leg's sagittal hip, knee and ankle moments
over time with its single-support phases shaded, and the L5/S1 compression."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.niosh import NIOSH_ACTION_LIMIT_N
from ..dynamics.stance import STANCE_MOMENTS, single_support
from .figure import new_figure, save_png
from .kinetics import _spans

LEG_COLOURS = {"r": "tab:red", "l": "tab:blue"}


def plot_stance_moments(kinetics, foot_contact, path=None, title: str = ""):
    """Hip, knee and ankle moments (N m, extension/plantarflexion positive) of both legs and
    the L5/S1 compression (N) against time (s), single support of each foot shaded. Writes
    ``path`` when given (headless) and returns the figure."""
    t = np.asarray(kinetics.time_s, float)
    tn = (t - t[0]) / max(t[-1] - t[0], 1e-12)
    alone = single_support(foot_contact)
    fig = new_figure((8.0, 9.0), interactive=path is None)
    axes = fig.subplots(len(STANCE_MOMENTS) + 1, 1, sharex=True)
    for ax, (joint, pattern) in zip(axes, STANCE_MOMENTS.items()):
        for s, colour in LEG_COLOURS.items():
            ax.plot(t, -np.asarray(kinetics.table[pattern.format(s=s)], float), color=colour, label=f"{s} leg")
            for a, b in _spans(alone[s], tn):
                ax.axvspan(t[0] + a * (t[-1] - t[0]), t[0] + b * (t[-1] - t[0]), color=colour, alpha=0.08)
        ax.set_ylabel(f"{joint} ext. (N m)" if joint != "ankle" else "ankle plantarfl. (N m)")
        ax.axhline(0.0, color="0.6", lw=0.5)
    axes[0].legend(loc="upper right", fontsize=8, title="shaded: single support", title_fontsize=8)
    axes[-1].plot(t, kinetics.table["l5s1_compression_N"], color="k")
    axes[-1].axhline(NIOSH_ACTION_LIMIT_N, color="tab:orange", ls="--", lw=1, label="NIOSH action limit")
    axes[-1].set_ylabel("L5/S1 compression (N)")
    axes[-1].set_xlabel("time (s)")
    axes[-1].legend(loc="upper right", fontsize=8)
    if title:
        axes[0].set_title(title)
    if path is not None:
        save_png(fig, Path(path))
    return fig
