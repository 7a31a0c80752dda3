"""Snapshots through collective MPI-IO: runs where h5py is built with MPI (make setup-parallel-hdf5,
then .venv-mpiio/bin/python -m pytest tests/mpi); skipped with the serial h5py wheel."""
import os

import h5py
import numpy as np
import pytest
from cli_runs import MPIEXEC, pasph_ok

from pasph.io.snapshot import read_snapshot


def run(out, ranks, *sets):
    pasph_ok("run", "sedov2d", "--out", out, "--quiet", ranks=ranks, timeout=240,
             sets=["initial.n_side=32", "time.t_end=0.006", "output.snapshots=2", *sets])
    snap = read_snapshot(out / "snapshot_0001.h5")
    order = np.argsort(snap.gas["ParticleIDs"])
    return {k: v[order] for k, v in snap.gas.items()}, snap


REQUIRED = os.environ.get("PASPH_REQUIRE_MPIIO") == "1"      # make test-mpiio: a skip would hide the path


@pytest.mark.skipif(not REQUIRED and (not h5py.get_config().mpi or MPIEXEC is None), reason="h5py without MPI")
def test_collective_snapshot_is_one_file_equal_to_the_serial_run(tmp_path):
    assert h5py.get_config().mpi, "PASPH_REQUIRE_MPIIO=1 but this h5py was built without MPI"
    assert MPIEXEC is not None, "PASPH_REQUIRE_MPIIO=1 but no mpiexec"
    serial, _ = run(tmp_path / "serial", 0)
    collective, snap = run(tmp_path / "two", 2, "output.parallel_hdf5=collective")
    assert snap.metadata["ranks"] == 2
    assert sorted(n for n in os.listdir(tmp_path / "two") if n.endswith(".h5")) == \
        ["snapshot_0000.h5", "snapshot_0001.h5"]
    for name in ("Coordinates", "Velocities", "Densities", "InternalEnergies"):
        scale = np.max(np.abs(serial[name]))
        assert np.max(np.abs(serial[name] - collective[name])) <= 1e-12 * scale, name
    swiftsimio = pytest.importorskip("swiftsimio")
    data = swiftsimio.load(str(tmp_path / "two" / "snapshot_0001.h5"))
    order = np.argsort(np.asarray(data.gas.particle_ids.value))
    assert np.array_equal(np.asarray(data.gas.densities.value)[order], collective["Densities"])
