"""Trajectory optimization that comes out the same on every machine."""

from __future__ import annotations

import functools

from threadpoolctl import threadpool_limits

#: numpy's BLAS threads while a trajectory optimization is built and solved. With several,
#: OpenBLAS splits a product (the warm start's least-squares fit, for one) by its thread
#: count, which changes the last bits of the initial guess and with them the path SNOPT
#: takes; its matrices are small, so one thread loses nothing.
BLAS_THREADS = 1


def one_blas_thread(function):
    """``function`` run with numpy's BLAS on :data:`BLAS_THREADS` threads (restored after).

    Not ``threadpool_limits.wrap``: before threadpoolctl 3.8 it finds the BLAS libraries once,
    when the function is decorated, and would miss one loaded after (scipy's, if imported
    later); a limit entered on each call covers every library loaded by then."""
    @functools.wraps(function)
    def pinned(*args, **kwargs):
        with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
            return function(*args, **kwargs)
    return pinned
