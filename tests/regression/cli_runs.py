"""The command line as the tests drive it: `pasph` in a subprocess (under mpiexec for ranks > 0, with a
timeout so that a hang fails) and the one-line error contract."""
import os
import shutil
import subprocess
import sys

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")


def pasph(*args, ranks=0, cwd=None, timeout=60):
    """`python -m pasph ARGS` (under `mpiexec -n ranks` when ranks > 0): the CompletedProcess, text output."""
    cmd = [sys.executable, "-m", "pasph", *args]
    if ranks:
        cmd = [MPIEXEC, "-n", str(ranks)] + cmd
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)


def refused(done, *words):
    """Bad input: exit 2, one line `pasph: error: ...` holding every word of `words`, no traceback."""
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("pasph: error:"), done.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert "Traceback" not in done.stdout + done.stderr
