"""Output folders written atomically: complete and new, or not there at all.

A command's results go to a temporary folder beside the target (``.NAME.partial-XXXX``) and
are moved into place only when every file is written. An existing target is replaced as a
whole (its old files do not linger beside the new ones) but only when it is empty or holds
nothing but files mmh-drake writes; a folder with other files is refused, so ``--out ~``
cannot delete a home directory. A failed or interrupted run removes its temporary folder
and leaves the previous results untouched.

:func:`check_output_folder` is the pre-check (run before any long computation): the target
is not a file, no part of its path is a file, and the first existing ancestor is a
writable folder.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError
from ..interrupts import deferred, raise_if_interrupted

#: Every file name an mmh-drake command writes into its output folder (simulate, kinetics,
#: control, model). A folder holding only these may be replaced by a new run.
KNOWN_OUTPUT_FILES = frozenset({
    "joint_angles.csv", "motion.json", "joint_velocities.csv", "box_path.csv", "constraints.csv",
    "summary.json", "joint_angles.png", "kinetics.csv", "kinetics.png", "animation.html",
    "kinetics_summary.json", "torques.csv", "errors.csv", "stability.json",
    "fig_3_7_torques_errors.png", "fig_3_8_impulse_responses.png", "fig_3_9_impulse_responses.png",
    "frame_positions.csv", "marker_errors.csv", "model.urdf", "marker_set.toml", "comparison.csv",
    "comparison.png", "task.toml", "validation.json", "initial_posture.csv",
    "l5s1_agreement.png",
    # mmh-drake analyze (mmh_drake.io.analysis_files)
    "phase_angles.csv", "relative_phase.csv", "pca_correlation.csv", "pca_eigenvalues.csv", "pca_eigenvectors.csv",
    "phase_planes.png", "relative_phase.png", "peaks_by_condition.csv", "marginal_means.csv", "anova.csv",
    "pca_by_trial.csv", "relative_phase_by_condition.csv", "relative_phase_by_condition.png",
    "peaks_by_condition.png", "analysis_summary.json", "prediction_errors.csv", "motion_errors_by_factor.csv",
    "motion_errors_by_trial.csv",
})
#: Sub-folders of ``mmh-drake validate``'s output folder; one holding only known files may be replaced too.
KNOWN_OUTPUT_SUBFOLDERS = frozenset({"measured", "simulated", "measured_kinetics", "simulated_kinetics"})
PARTIAL_MARK = ".partial-"
OLD_MARK = ".replaced-"
#: Output folders moved into place in this process, in order (for an accurate message when
#: Ctrl-C comes after a folder was complete).
COMMITTED: list[Path] = []


def _foreign_entries(folder: Path) -> list[str]:
    """Names in ``folder`` that mmh-drake does not write (sub-folders, other files)."""
    return sorted(p.name for p in folder.iterdir() if not (p.is_file() and p.name in KNOWN_OUTPUT_FILES) and not (
        p.is_dir() and p.name in KNOWN_OUTPUT_SUBFOLDERS and not _foreign_entries(p)))


def check_output_folder(path, field: str = "--out") -> Path:
    """Raise :class:`InputError` (naming ``field``) unless ``path`` can become an output
    folder; returns it. Checked before any computation."""
    out = Path(path)
    allowed = "a new folder, or an earlier mmh-drake output folder, in a writable place"
    if out.exists() and not out.is_dir():
        raise InputError(field, f"{out} exists and is not a folder", allowed)
    if out.is_dir():
        foreign = _foreign_entries(out)
        if foreign:
            shown = ", ".join(foreign[:3]) + (" ..." if len(foreign) > 3 else "")
            raise InputError(field, f"{out} holds files mmh-drake did not write ({shown}); it is not replaced",
                             allowed)
    ancestor = out.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(field, f"{ancestor} in the path {out} is a file, not a folder", allowed)
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(field, f"{ancestor} is not writable", allowed)
    return out


@contextmanager
def atomic_output_folder(path, field: str = "--out") -> Iterator[Path]:
    """Yield a temporary folder to write into; on success it becomes ``path`` (replacing an
    earlier output folder there as a whole). On any exception, Ctrl-C included, the
    temporary folder is removed and ``path`` is left as it was."""
    out = check_output_folder(path, field)
    home = out.absolute().parent  # where the folder goes
    created = [p for p in (home, *home.parents) if not p.exists()]
    home.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}{PARTIAL_MARK}", dir=home))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; an output folder is not
    try:
        yield tmp
        raise_if_interrupted()  # a Ctrl-C swallowed on the way must not become a result
        check_output_folder(out, field)  # the target may have changed while computing
        with deferred():
            old = None
            if out.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}{OLD_MARK}", dir=tmp.parent))
                os.rename(out, old / out.name)
            try:
                os.rename(tmp, out)
            except OSError:
                if old is not None:
                    os.rename(old / out.name, out)
                raise
            COMMITTED.append(out)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for p in created:  # parents this run made, innermost first
            try:
                p.rmdir()
            except OSError:
                break
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

