"""Every kernel index inside its array (Numba does not check them): short runs over the main paths with
NUMBA_BOUNDSCHECK=1 in a cache of their own, on 2 ranks, where the particle store's arrays are longer than
the slots in use (the force pass's ASPH table once read M beyond its rows; hdm2d_small on 2 ranks caught
it only as a crash).  Slow: every kernel compiles again, about a minute a run."""
import subprocess

import pytest
from cli_runs import MPI_ENV, command, needs_mpiexec

CASES = {
    "hdm2d_small-asph": ("hdm2d_small", ["cosmology.a_end=0.3"]),
    "sod2d-asph-block-tensor": ("sod2d", ["initial.n_dense=24", "time.t_end=0.02", "smoothing.method=asph",
                                          "time.stepping=block", "smoothing.pair_average=tensor"]),
    "sedov2d-sph-threads": ("sedov2d", ["initial.n_side=24", "time.t_end=0.01", "parallel.threads=2"]),
}


@pytest.mark.slow
@needs_mpiexec
@pytest.mark.parametrize("case", sorted(CASES))
def test_kernels_stay_inside_their_arrays(tmp_path, case):
    scene, sets = CASES[case]
    env = dict(MPI_ENV, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    done = subprocess.run(command("run", scene, "--out", tmp_path / "out", "--quiet", ranks=2,
                                  sets=["output.snapshots=2", *sets]),
                          capture_output=True, text=True, timeout=900, env=env)
    assert done.returncode == 0, (done.stdout + done.stderr)[-2000:]     # an IndexError ends the run
