"""`python -m pasph` and the `pasph` command fix one BLAS thread a process before NumPy loads (pasph's threads
are its own), and leave a user's setting of OpenBLAS's threads as it is."""
import os
import subprocess
import sys

import pytest

# the variable after `import pasph.__main__`, whether NumPy was loaded before it, and the threads that
# NumPy's OpenBLAS (the PyPI wheels' BLAS) says it runs ("?" where this NumPy's BLAS is another)
PROBE = """
import ctypes, glob, os, sys
import pasph.__main__
loaded = 'numpy' in sys.modules
import numpy
threads = '?'
for path in glob.glob(os.path.join(os.path.dirname(numpy.__file__), os.pardir, 'numpy.libs', '*openblas*')):
    lib = ctypes.CDLL(path)
    for name in ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads64_', 'openblas_get_num_threads'):
        if hasattr(lib, name):
            threads = str(getattr(lib, name)())
print(loaded, os.environ.get('OPENBLAS_NUM_THREADS'), threads)
"""
UNSET = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
TWO = str(min(2, os.cpu_count() or 1))       # OpenBLAS runs no more threads than the machine has cores


@pytest.mark.parametrize("given, expected, threads", [({}, "1", "1"), ({"OPENBLAS_NUM_THREADS": "2"}, "2", TWO),
                                                      ({"OMP_NUM_THREADS": "2"}, None, TWO)])
def test_one_blas_thread_unless_the_user_says(given, expected, threads):
    env = {k: v for k, v in os.environ.items() if k not in UNSET} | given
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True)
    loaded, value, reported = done.stdout.split()
    assert loaded == "False" and value == str(expected), done.stdout + done.stderr
    if reported != "?":
        assert reported == threads, done.stdout
