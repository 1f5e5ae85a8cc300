"""Entry point ``mmh-drake``: one subcommand per module of :mod:`mmh_drake.cli`.

Each subcommand module exposes ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported only when their subcommand is used (through :mod:`importlib`), so
``mmh-drake --help`` and errors in the arguments do not wait for pydrake to load.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from .. import interrupts
from ..errors import MmhError
from ..io.output_folder import COMMITTED

#: Exit codes: 2 for an error the user can fix (bad input, unwritable --out), 130 for Ctrl-C
#: (128 + SIGINT, as a shell reports it).
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130

#: Subcommand -> (module, one-line help). The help is repeated here so that the top-level
#: ``--help`` needs no module import.
COMMANDS = {
    "model": ("mmh_drake.cli.model", "build a subject's whole-body model, print its joints and bodies, write the URDF"),
    "simulate": ("mmh_drake.cli.simulate", "simulate a lifting task file: hand path, per-frame IK, kinetics, outputs"),
    "kinetics": ("mmh_drake.cli.kinetics",
                 "inverse dynamics and L5/S1 compression of a motion (joint_angles.csv with its motion.json)"),
    "fit-markers": ("mmh_drake.cli.fit_markers",
                    "fit the whole-body model to measured markers (C3D/TRC): static-trial scaling, marker IK, joint angles"),
    "compare": ("mmh_drake.cli.compare",
                "compare a simulated with a measured motion: per-joint MSE, MNDP, RMSE and the original's figure"),
    "validate": ("mmh_drake.cli.validate",
                 "fit a measured lift, simulate the task it defines, compare motion (MSE, MNDP) and L5/S1 loads"),
    "control": ("mmh_drake.cli.control", "two-link body with a Jacobian-transpose PD controller; postural stability"),
    "batch": ("mmh_drake.cli.batch",
              "run an experiment file (factors x subjects x replications) on local processes or a dask cluster"),
    "analyze": ("mmh_drake.cli.analyze",
                "statistics of a batch (peaks by condition, ANOVA) and coordination (phase angles, PCA) of its trials"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported to define its arguments."""
    parser = argparse.ArgumentParser(
        prog="mmh-drake",
        description="Simulate manual material handling (lifting, lifting with a twist) on a Drake whole-body model.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module_name)
        if name == command:
            importlib.import_module(module_name).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if a in COMMANDS), None)
    name = f"mmh-drake {command}" if command else "mmh-drake"
    previous = signal.getsignal(signal.SIGINT)
    interrupts.install()
    try:
        # The subcommand's module is imported here; pydrake's initialization logs through
        # Python and fails with a traceback if interrupted, so Ctrl-C waits until it is done.
        with interrupts.deferred():
            parser = build_parser(command)
        args = parser.parse_args(argv)
        with interrupts.through_solvers():
            return int(importlib.import_module(args._module).run(args) or 0)
    except KeyboardInterrupt:
        done = f"after writing {COMMITTED[-1]} (complete)" if COMMITTED else \
            "no output written, earlier results left as they were"
        print(f"{name}: interrupted (Ctrl-C); {done}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MmhError as e:
        print(f"{name}: error: {_one_line(str(e))}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as e:
        where = f": {e.filename}" if e.filename else ""
        print(f"{name}: error: {e.strerror or e}{where}", file=sys.stderr)
        return EXIT_USER_ERROR
    finally:
        signal.signal(signal.SIGINT, previous)  # for callers in the same process (tests, notebooks)


def run_cli() -> int:
    """The ``mmh-drake`` script: :func:`main`, and a Ctrl-C that comes after main has
    returned (its outputs, if any, complete and in place) still says so in one line and
    exits 130, instead of ending the process silently during shutdown."""
    signal.signal(signal.SIGINT, _interrupted_after_the_command)  # main restores it when it ends
    return main()


def _interrupted_after_the_command(signum, frame):
    command = next((a for a in sys.argv[1:] if a in COMMANDS), None)
    name = f"mmh-drake {command}" if command else "mmh-drake"
    done = f"after writing {COMMITTED[-1]} (complete)" if COMMITTED else "after the command had ended"
    sys.stdout.flush()
    print(f"{name}: interrupted (Ctrl-C) {done}; nothing more was written", file=sys.stderr, flush=True)
    os._exit(EXIT_INTERRUPTED)  # the interpreter may be shutting down: no exception can be handled


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_cli())
