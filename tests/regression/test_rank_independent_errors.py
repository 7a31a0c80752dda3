"""Validation does not depend on the rank count: a tube too small for its kernel is refused on 1 and on 2
ranks with the same line (on 2 ranks x is split into slabs, whose images come as remote ghosts)."""
import os
import shutil
import subprocess
import sys

import pytest

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_a_two_particle_tube_is_refused_on_any_rank_count(tmp_path):
    lines = []
    for ranks in (1, 2):
        cmd = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "pasph", "run", "sod1d", "--out",
               str(tmp_path / f"n{ranks}"), "--quiet", "--set", "initial.n_dense=2", "--set", "initial.rho_right=0.5"]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=60,
                              env=dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1"))
        assert done.returncode == 2, done.stderr
        lines.append(done.stderr.strip())
        assert not (tmp_path / f"n{ranks}").exists()
    assert lines[0] == lines[1] and lines[0].startswith("pasph: error: kernel.eta:") and "\n" not in lines[0]
