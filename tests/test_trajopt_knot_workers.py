"""The sagittal program's knots shared with worker processes (mmh_drake.trajopt.knot_workers):
the worker count changes the time a solve takes, never its result."""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pytest
from pydrake.autodiffutils import InitializeAutoDiff

from mmh_drake.errors import InputError
from mmh_drake.tasks.loader import load_task
from mmh_drake.trajopt.knot_workers import KnotWorkers
from mmh_drake.trajopt.problem import SagittalLiftProblem, TrajoptOptions
from mmh_drake.trajopt.solve import TrajoptSolver, solve_trajopt

#: Knots of the solves here: fewer than the default 25, for time; the comparison holds at any count.
KNOTS = 12
#: Seconds a worker may take to import Drake and build its problem on a loaded machine.
READY_TIMEOUT_S = 120.0


def wait_ready(workers: KnotWorkers, count: int = 1) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    while workers.ready < count:
        assert workers._starting, "a knot worker exited before it was ready"
        assert time.monotonic() < deadline, "no knot worker became ready"
        time.sleep(0.05)


def spline_point(problem: SagittalLiftProblem, seed: int) -> np.ndarray:
    """All the prefetch cost's variables: spline values near standing (and the stance)."""
    rng = np.random.default_rng(seed)
    n = problem.Z.size + (0 if problem.stance is None else 1)
    return 0.2 * rng.standard_normal(n)


def test_two_processes_find_the_serial_solution_to_the_bit(monkeypatch):
    """The default task solved with one process and with two: the same spline values to the
    last bit, the same verdict and costs; and the worker did compute knots (else the
    comparison would be of two serial solves)."""
    shared = []
    close = KnotWorkers.close

    def counting_close(self):
        shared.append(self.worker_knots)
        close(self)
    monkeypatch.setattr(KnotWorkers, "close", counting_close)
    task = load_task("default")
    serial = solve_trajopt(task, TrajoptOptions(knots=KNOTS), TrajoptSolver.SNOPT, check_strength=False)
    assert not shared
    two = solve_trajopt(task, TrajoptOptions(knots=KNOTS), TrajoptSolver.SNOPT, check_strength=False, processes=2)
    assert shared and shared[0] > 0, "the worker computed no knot"
    assert serial.success and two.success, (serial.describe(), two.describe())
    assert np.array_equal(serial.z, two.z)
    assert serial.cost_terms == two.cost_terms
    assert serial.status == two.status


@pytest.mark.parametrize("free_stance", [False, True])
def test_the_prefetch_fills_the_cache_with_the_knots_this_process_computes(free_stance):
    """At a new point the zero prefetch cost has this process and a worker compute every knot;
    each cached knot equals, to the bit, the knot computed here afterwards. With a free stance
    the stance is the variables' last value."""
    task = load_task("default")
    options = TrajoptOptions(knots=6, control_points=8, free_stance=free_stance)
    problem = SagittalLiftProblem(task, options)
    with KnotWorkers(task, options, None, None, 1) as workers:
        wait_ready(workers)
        problem.workers = workers
        x = spline_point(problem, 1)
        cost = problem._prefetch(InitializeAutoDiff(x).reshape(-1))
        assert cost.value() == 0.0 and not np.any(cost.derivatives())
        assert problem.evaluations == len(problem.t_knots)
        assert workers.worker_knots > 0
    stance = float(x[-1]) if free_stance else 0.0
    z = x[:-1] if free_stance else x
    for k in range(len(problem.t_knots)):
        z_local = problem.local(k, z, stance)
        cached = problem._cache[(k, z_local.tobytes())]
        here = problem.compute_knot(k, z_local)
        for a, b in zip(cached, here):
            assert np.array_equal(a, b), f"knot {k}"


def test_a_worker_that_dies_is_dropped_with_a_warning_and_its_knots_computed_here():
    task = load_task("default")
    options = TrajoptOptions(knots=6, control_points=8)
    problem = SagittalLiftProblem(task, options)
    with KnotWorkers(task, options, None, None, 1) as workers:
        wait_ready(workers)
        workers._ready[0].kill()
        workers._ready[0].wait()
        z = spline_point(problem, 2)
        wanted = {k: (k, problem.local(k, z)) for k in range(len(problem.t_knots))}
        with pytest.warns(RuntimeWarning, match="knot worker"):
            out = workers.evaluate(problem, wanted)
        assert workers.ready == 0
    for k, (_, z_local) in wanted.items():
        assert np.array_equal(out[k][1], problem.compute_knot(k, z_local)[1])


def test_processes_must_be_a_positive_integer():
    for bad in (0, -2, 1.5, True):
        with pytest.raises(InputError, match="processes"):
            solve_trajopt(load_task("default"), processes=bad)


def test_a_worker_ignores_ctrl_c_and_exits_when_its_input_closes():
    task = load_task("default")
    options = TrajoptOptions(knots=6, control_points=8)
    workers = KnotWorkers(task, options, None, None, 1)
    wait_ready(workers)
    proc = workers._ready[0]
    proc.send_signal(signal.SIGINT)
    time.sleep(0.5)
    assert proc.poll() is None, "the worker died of Ctrl-C, which its caller handles"
    workers.close()
    assert proc.poll() == 0


def test_a_worker_runs_this_package_not_one_in_the_working_directory(tmp_path, monkeypatch):
    """A folder named mmh_drake in the working directory (an old checkout, say) is not what the
    worker imports: it becomes ready, and computes the knots this process computes."""
    fake = tmp_path / "mmh_drake"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('the mmh_drake in the working directory')\n")
    monkeypatch.chdir(tmp_path)
    task = load_task("default")
    options = TrajoptOptions(knots=6, control_points=8)
    problem = SagittalLiftProblem(task, options)
    with KnotWorkers(task, options, None, None, 1) as workers:
        wait_ready(workers)
        z = spline_point(problem, 3)
        wanted = {k: (k, problem.local(k, z)) for k in range(len(problem.t_knots))}
        out = workers.evaluate(problem, wanted)
        assert workers.worker_knots > 0
    for k, (_, z_local) in wanted.items():
        assert np.array_equal(out[k][0], problem.compute_knot(k, z_local)[0])


def test_workers_that_cannot_start_leave_every_knot_to_this_process(monkeypatch):
    """A machine that refuses new processes: one warning, and the knots computed here."""
    def refuse(*args, **kwargs):
        raise OSError("Resource temporarily unavailable")
    monkeypatch.setattr(subprocess, "Popen", refuse)
    task = load_task("default")
    options = TrajoptOptions(knots=6, control_points=8)
    problem = SagittalLiftProblem(task, options)
    with pytest.warns(RuntimeWarning, match="could not start"):
        workers = KnotWorkers(task, options, None, None, 1)
    with workers:
        assert workers.ready == 0
        z = spline_point(problem, 4)
        out = workers.evaluate(problem, {k: (k, problem.local(k, z)) for k in range(len(problem.t_knots))})
    assert workers.worker_knots == 0 and len(out) == len(problem.t_knots)
