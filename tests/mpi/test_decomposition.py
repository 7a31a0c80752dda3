"""Slab decomposition under mpiexec: elongated supports across slab faces, an empty slab."""
import os

import pytest
from cli_runs import command, launch, needs_mpiexec

HERE = os.path.dirname(os.path.abspath(__file__))


@needs_mpiexec
@pytest.mark.parametrize("ranks", [1, 2, 3, 4])
def test_elongated_supports_find_the_serial_pairs(ranks):
    done = launch(command(ranks=ranks, script=os.path.join(HERE, "aniso_pairs.py")), timeout=120)
    assert done.returncode == 0 and "PASS" in done.stdout, done.stdout + done.stderr[-2000:]
    if ranks >= 3:
        assert "particles per rank [" in done.stdout and ", 0" in done.stdout   # a slab with no particles
