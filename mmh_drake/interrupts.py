"""Ctrl-C that is never lost.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread happens to run
Python code. When that is a callback from C++ (Drake's log messages are passed to Python's
``logging`` while the Meshcat server starts), the exception is swallowed by the C++ caller
and the run would go on as if nothing happened. :func:`install` (done by the ``mmh-drake``
command) replaces the handler with one that also records the interrupt;
:func:`raise_if_interrupted` re-raises it after such calls and before an output folder is
moved into place, so an interrupted run never finishes with exit code 0. :func:`deferred`
holds Ctrl-C back where an exception cannot be handled cleanly (pydrake's import, whose
C++ initialization logs through Python, and the swap of an output folder) and delivers it
right after. :func:`through_solvers` turns the solver's wrapping of a Ctrl-C back into one.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_received = threading.Event()


def _on_sigint(signum, frame):
    _received.set()
    raise KeyboardInterrupt


def install() -> None:
    """Record every SIGINT (from the main thread; elsewhere a no-op)."""
    if threading.current_thread() is threading.main_thread():
        _received.clear()
        signal.signal(signal.SIGINT, _on_sigint)


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT arrived since :func:`install`."""
    if _received.is_set():
        raise KeyboardInterrupt


@contextmanager
def through_solvers() -> Iterator[None]:
    """A Ctrl-C that lands in a Python cost or constraint while SNOPT evaluates it (the
    shoulder law, the trajectory optimization's knots) comes out of the solver as a
    ``RuntimeError`` naming the ``KeyboardInterrupt``; within the block it is raised as the
    ``KeyboardInterrupt`` it was."""
    try:
        yield
    except RuntimeError:
        if _received.is_set():
            raise KeyboardInterrupt from None
        raise


@contextmanager
def deferred() -> Iterator[None]:
    """Within the block a SIGINT is only recorded; it is raised as ``KeyboardInterrupt``
    when the block ends (from the main thread; elsewhere the block runs unchanged)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []

    def record(signum, frame):
        caught.append(signum)
        _received.set()

    previous = signal.signal(signal.SIGINT, record)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt
