"""``mmh-drake analyze``: coordination of one trial, or statistics and coordination of a batch."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..analysis.anova import format_anova
from ..analysis.coordination import coordination
from ..errors import InputError
from ..experiments.analysis import analyze_experiment
from ..io.analysis_files import read_frame_positions, write_experiment_analysis, write_trial_analysis
from ..io.experiment_files import is_batch_folder
from ..io.output_folder import check_output_folder

HELP = "statistics of a batch (peaks by condition, ANOVA) and coordination (phase angles, PCA) of its trials"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("result_dir", metavar="RESULT_DIR", type=Path,
                   help="a `mmh-drake batch` output folder (whole experiment) or a `simulate` output folder (one trial)")
    p.add_argument("--measured", type=Path, metavar="DIR",
                   help="with a batch: measured trials, one sub-folder per trial named as the batch's (fit-markers "
                   "output, with kinetics_summary.json for the peaks): prediction errors, MSE and MNDP")
    p.add_argument("--out", type=Path, help="output folder (default: RESULT_DIR_analysis beside RESULT_DIR)")


def run(args) -> int:
    src = args.result_dir
    if not src.is_dir():
        raise InputError("RESULT_DIR", f"{src} is not a folder", "a batch or simulate output folder")
    out = args.out if args.out is not None else src.parent / f"{src.name}_analysis"
    check_output_folder(out, "--out")
    if is_batch_folder(src):
        analysis = analyze_experiment(src, args.measured)
        paths = write_experiment_analysis(analysis, out)
        print(format_anova(analysis.anova))
        for note in analysis.notes:
            print(f"note: {note}")
        for e in analysis.main_effects():
            means = ", ".join(f"{k} {v:.4g}" for k, v in e["means"].items())
            p = "" if e["p"] is None else f" (p = {e['p']:.2g})"
            print(f"{e['response']} by {e['factor']}: {means}{p}")
        pe = analysis.pca_eigenvalues
        if len(pe):
            print(f"PCA of phase angles over {int(pe['trials'].iloc[0])} trials: first component "
                  f"{100 * pe['proportion'].iloc[0]:.1f} % of the variance, first five {100 * pe['cumulative'].iloc[4]:.1f} %")
    else:
        if args.measured is not None:
            raise InputError("--measured", "given for one trial", "a batch folder (compare one trial with "
                             "`mmh-drake compare`)")
        c = coordination(*read_frame_positions(src))
        paths = write_trial_analysis(c, out, _title(src))
        lam = c.pca.eigenvalue_table()
        print(f"PCA of the phase angles of {len(lam)} joints: first component {100 * lam['proportion'].iloc[0]:.1f} % "
              f"of the variance, first five {100 * lam['cumulative'].iloc[4]:.1f} %")
    print(f"wrote {out}/ ({len(paths)} files)")
    return 0


def _title(folder: Path) -> str:
    path = folder / "summary.json"
    if path.is_file():
        s = json.loads(path.read_text())
        row = s.get("row") or {}
        return row.get("trial") or f"{s.get('task', folder.name)} ({s.get('subject', '')})"
    return folder.name
