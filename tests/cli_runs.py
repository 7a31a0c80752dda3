"""The command line as the tests drive it, shared by every test directory (`tests/conftest.py` puts this
folder on the path): `pasph` or a Python script in a subprocess, under `mpiexec -n N` for N > 0 ranks,
with the environment OpenMPI needs as root and a timeout so that a hang fails; and the one-line error
contract."""
import os
import shutil
import subprocess
import sys
import time

import pytest

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
MPI_ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
needs_mpiexec = pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")


def command(*args, ranks=0, sets=(), script=None):
    """argv of `python -m pasph ARGS --set S ...` (of `python SCRIPT ARGS` with `script`), under
    `mpiexec -n ranks` when ranks > 0."""
    cmd = [sys.executable, *([script] if script else ["-m", "pasph"]), *map(str, args)]
    for s in sets:
        cmd += ["--set", s]
    return ([MPIEXEC, "-n", str(ranks)] if ranks else []) + cmd


def launch(cmd, cwd=None, timeout=60, env=None):
    """Run argv `cmd` with the MPI environment (and `env`'s entries): the CompletedProcess, text output."""
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env={**MPI_ENV, **(env or {})},
                          cwd=cwd)


def pasph(*args, ranks=0, sets=(), cwd=None, timeout=60):
    """`python -m pasph ARGS` (under `mpiexec -n ranks` when ranks > 0): the CompletedProcess, text output."""
    return launch(command(*args, ranks=ranks, sets=sets), cwd=cwd, timeout=timeout)


def pasph_ok(*args, **kwargs):
    """`pasph`, which must exit 0 (the failure shows the end of its stderr)."""
    done = pasph(*args, **kwargs)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def refused(done, *words):
    """Bad input: exit 2, one line `pasph: error: ...` holding every word of `words`, no traceback."""
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("pasph: error:"), done.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert "Traceback" not in done.stdout + done.stderr


def day_seed():
    """The seed of the day's sample of cases (tests/every_param.py): PASPH_PARAM_SEED, else the UTC date."""
    day = time.gmtime()
    return int(os.environ.get("PASPH_PARAM_SEED", day.tm_yday + 1000 * day.tm_year))


def parallel_jobs():
    """The runs `run_all` keeps going at once: the cores over the pytest-xdist workers sharing them."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    return max(1, (os.cpu_count() or 1) // workers)


def run_all(cmds, jobs=None, timeout=600):
    """Run the argv lists `cmds` (independent serial runs) `jobs` at a time (default: as many as the cores
    the test workers share allow): a CompletedProcess each, in order (a test that compares several runs
    waits for the longest of each batch instead of their sum)."""
    jobs = jobs or parallel_jobs()
    done = [None] * len(cmds)
    running = {}
    pending = list(enumerate(cmds))
    try:
        while pending or running:
            while pending and len(running) < jobs:
                k, cmd = pending.pop(0)
                running[k] = (cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                                    env=MPI_ENV))
            k = next(iter(running))
            cmd, proc = running[k]
            out, err = proc.communicate(timeout=timeout)
            del running[k]
            done[k] = subprocess.CompletedProcess(cmd, proc.returncode, out, err)
    finally:
        for _, proc in running.values():
            proc.kill()
            proc.wait()
    return done
