"""Ctrl-C (SIGINT) sent to a real ``mmh-drake simulate`` process at several moments, from
the imports through the IK, the Meshcat start and the HTML writing: exit code 130, one
line, no traceback, no partial folder, earlier results intact; never swallowed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from mmh_drake.io.output_folder import PARTIAL_MARK
from mmh_drake.io.simulation_files import OUTPUT_FILES

CLI = [sys.executable, "-m", "mmh_drake.cli.main"]
#: Seconds after the start. On this machine the imports take about 1.9 s, the 300 IK frames
#: about 1.2 s, the kinetics, figures, Meshcat start and HTML the rest (about 4 s in all);
#: the sweep covers every phase whatever the machine's speed, and the last delays may come
#: after the run has finished (then it must have finished completely).
DELAYS_S = (0.5, 1.0, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0, 3.3, 4.0)


def snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_ctrl_c_at_any_moment(tmp_path):
    out = tmp_path / "results"
    seed = [*CLI, "simulate", "lift_slow_10lb", "--frames", "20", "--no-html", "--out", str(out)]
    subprocess.run(seed, check=True, capture_output=True)
    interrupted = signalled = 0
    for delay in DELAYS_S:
        if snapshot(out).keys() != set(OUTPUT_FILES) - {"animation.html"}:  # a run finished: re-seed
            subprocess.run(seed, check=True, capture_output=True)
        before = snapshot(out)
        proc = subprocess.Popen([*CLI, "simulate", "default", "--frames", "300", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        running = proc.poll() is None
        if running:
            proc.send_signal(signal.SIGINT)
            signalled += 1
        stdout, stderr = proc.communicate(timeout=120)
        lines = [line for line in stderr.replace("\r", "\n").splitlines() if line.strip()
                 and "frame/s" not in line and "it/s" not in line]  # tqdm's bar, cleared on exit
        leftovers = [p.name for p in tmp_path.iterdir() if p.name != "results"]
        assert not leftovers, f"delay {delay} s: {leftovers}"
        assert "Traceback" not in stderr, f"delay {delay} s:\n{stderr}"
        if running and proc.returncode == -signal.SIGINT:
            # Arrived while Python shut down after a complete run (the shell reports 130 too).
            assert stdout.rstrip().endswith(f"wrote {out}/"), stdout
            assert set(snapshot(out)) == set(OUTPUT_FILES)
            continue
        if not running or proc.returncode == 0:
            # Finished before the signal: complete, and no interrupt went unnoticed.
            assert not running, f"delay {delay} s: SIGINT swallowed, exit 0\n{stderr}"
            assert set(snapshot(out)) == set(OUTPUT_FILES)
            continue
        assert proc.returncode == 130, f"delay {delay} s: exit {proc.returncode}\n{stderr}"
        interrupted += 1
        message = [line for line in lines if "interrupted" in line]
        assert len(message) == 1 and message[0].startswith("mmh-drake simulate: interrupted (Ctrl-C)"), stderr
        if "after writing" not in message[0]:
            assert snapshot(out) == before, f"delay {delay} s: earlier results changed"
            assert lines == message, f"delay {delay} s: more than one line\n{stderr}"
        else:  # the signal came after the new folder was complete
            assert set(snapshot(out)) == set(OUTPUT_FILES)
        assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name]
    # The sweep must really interrupt runs (not only arrive after them), whatever the speed.
    assert signalled >= len(DELAYS_S) // 2 and interrupted >= 1, (signalled, interrupted)


MESHCAT_PROBE = """
import signal, sys, time
from mmh_drake import interrupts
from mmh_drake.viz.meshcat import start_quiet_meshcat
interrupts.install()
try:
    print("ready", flush=True)
    start_quiet_meshcat()
    time.sleep(0.5)
    print("swallowed", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""


@pytest.mark.parametrize("delay_s", [0.0, 0.005, 0.01, 0.02, 0.04])
def test_ctrl_c_while_meshcat_starts_is_not_swallowed(delay_s):
    """Drake passes its "Meshcat listening" log line to Python while the server starts; a
    KeyboardInterrupt raised there used to be swallowed (4 runs in 22). It must surface."""
    proc = subprocess.Popen([sys.executable, "-c", MESHCAT_PROBE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert stdout.strip() == "interrupted", stderr
    assert "localhost" not in stderr  # the URL of a server nobody will open is not printed


def test_ctrl_c_during_a_trajopt_with_a_knot_worker_stops_both(tmp_path):
    """Ctrl-C at a terminal reaches the whole process group: the worker ignores it, the
    command stops with one line and exit 130, and the worker is gone after it."""
    out = tmp_path / "results"
    proc = subprocess.Popen([*CLI, "simulate", "default", "--method", "trajopt", "--processes", "2", "--no-html",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    parent = psutil.Process(proc.pid)
    deadline = time.monotonic() + 120
    workers = []
    while not workers and time.monotonic() < deadline and proc.poll() is None:
        workers = [c for c in parent.children() if "serve_worker" in " ".join(c.cmdline())]
        time.sleep(0.1)
    assert workers, "no knot worker started"
    time.sleep(2.0)  # the worker built its problem; the solve is under way
    os.killpg(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mmh-drake simulate: interrupted (Ctrl-C)"), stderr
    assert not out.exists()
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, "a knot worker outlived the command"
