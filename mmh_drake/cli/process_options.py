"""The ``--processes`` option of the subcommands that run a trajectory optimization."""

from __future__ import annotations

import argparse
import os

from ..errors import InputError


def available_cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def add_process_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--processes", type=int, default=None,
                   help="with --method trajopt: processes that share a symmetric lift's knot evaluations, 1 to the "
                   "machine's cores (default: up to 2); the result is the same for any count, only the time changes")


def processes_of(args) -> int:
    """``--processes``, checked against the machine's cores; by default 2 (1 on one core)."""
    cores = available_cores()
    if args.processes is None:
        return min(2, cores)
    if not 1 <= args.processes <= cores:
        raise InputError("--processes", f"{args.processes} is out of range", f"1 to {cores}, this machine's cores")
    return args.processes
