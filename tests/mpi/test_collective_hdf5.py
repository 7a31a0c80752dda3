"""Snapshots through collective MPI-IO: runs where h5py is built with MPI (make setup-parallel-hdf5,
then .venv-mpiio/bin/python -m pytest tests/mpi); skipped with the serial h5py wheel."""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from pasph.io.snapshot import read_snapshot

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def run(out, ranks, *sets):
    cmd = [sys.executable, "-m", "pasph", "run", "sedov2d", "--out", str(out), "--quiet",
           "--set", "initial.n_side=32", "--set", "time.t_end=0.006", "--set", "output.snapshots=2"]
    for s in sets:
        cmd += ["--set", s]
    if ranks:
        cmd = [MPIEXEC, "-n", str(ranks)] + cmd
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=ENV)
    assert done.returncode == 0, done.stderr[-2000:]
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
