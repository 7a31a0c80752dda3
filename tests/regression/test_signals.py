"""SIGTERM and SIGINT end a run with one line and exit 128 + signal (143, 130), no traceback, no temporary file
left, the snapshots written so far intact; under mpiexec every rank stops."""
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from pasph.io.snapshot import read_snapshot

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")


def start(out, ranks):
    cmd = [sys.executable, "-m", "pasph", "run", "gresho2d", "--out", str(out), "--quiet",
           "--set", "initial.n_side=48", "--set", "output.snapshots=200"]
    if ranks:
        cmd = [MPIEXEC, "-n", str(ranks)] + cmd
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.parametrize("sig, code, ranks", [(signal.SIGTERM, 143, 0), (signal.SIGINT, 130, 0),
                                              (signal.SIGTERM, 143, 2)])
def test_a_signal_stops_the_run_cleanly(tmp_path, sig, code, ranks):
    if ranks and not MPIEXEC:
        pytest.skip("no mpiexec")
    out = tmp_path / "run"
    proc = start(out, ranks)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (out / "snapshot_0003.h5").exists():
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pasph: stopped by {signal.Signals(sig).name}"), err
    assert "Traceback" not in err
    assert not [f for f in os.listdir(out) if ".tmp-" in f]
    snaps = sorted(f for f in os.listdir(out) if f.startswith("snapshot_") and f.count(".") == 1)
    assert len(snaps) >= 4
    for name in snaps:
        read_snapshot(out / name)          # every snapshot that exists is complete
    assert not (out / "summary.json").exists()


def interpreter_start_s():
    """How long this machine's Python takes to start and find a module to run (`python -m` of a stdlib
    module): a signal before that lands in CPython's own start-up, before any code of pasph runs."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "this"], capture_output=True, check=True)
    return time.perf_counter() - t


@pytest.mark.parametrize("delay", [0.05, 0.3, 0.8])
def test_a_signal_during_start_up_gives_one_line(tmp_path, delay):
    """SIGINT while pasph's imports and the set-up run (before or after the run's own handlers are in
    place), `delay` after the interpreter itself has started."""
    start_up = interpreter_start_s()
    proc = start(tmp_path / "run", 0)
    time.sleep(start_up + delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pasph: stopped by SIGINT") and "Traceback" not in err
