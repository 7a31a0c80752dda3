"""`python -m pasph` and the `pasph` command fix one BLAS thread a process before NumPy loads (pasph's threads
are its own), and leave a user's setting as it is."""
import os
import subprocess
import sys

import pytest

PROBE = ("import sys, os; import pasph.__main__; loaded = 'numpy' in sys.modules; import numpy; "
         "print(loaded, os.environ.get('OPENBLAS_NUM_THREADS'))")


@pytest.mark.parametrize("given, expected", [(None, "1"), ("2", "2")])
def test_one_blas_thread_unless_the_user_says(given, expected):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True)
    assert done.stdout.split() == ["False", expected], done.stderr
