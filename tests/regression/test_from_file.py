"""Initial conditions from a SWIFT-style HDF5 file: written by swiftsimio.Writer, run through the CLI, equal to
the same problem run as a built-in scene; bad files end with one line and exit 2 on 1 and 2 ranks."""
import os
import shutil

import h5py
import numpy as np
import pytest

from cli_runs import MPIEXEC
from cli_runs import pasph as run_pasph

from pasph.core.config import build_schema, resolve
from pasph.io.snapshot import read_snapshot
from pasph.scenes import get_scene

swiftsimio = pytest.importorskip("swiftsimio")
SOD = ["time.t_end=0.05", "hydro.gamma=1.4", "kernel.eta=1.0", "output.snapshots=2"]


def pasph(*args, **kwargs):
    return run_pasph(*args, timeout=240, **kwargs)


def sets(values):
    out = []
    for v in values:
        out += ["--set", v]
    return out


def write_sod_ic(path):
    """sod1d's initial conditions (400 + 50 particles), as a SWIFT user would write them."""
    from swiftsimio import Writer
    from swiftsimio.objects import cosmo_array

    scene = get_scene("sod1d")
    state = scene.initial_conditions(resolve(build_schema(scene), {"initial": {"n_dense": 400}}))
    n = len(state.ids)

    def array(x, unit, exponent=0):
        return cosmo_array(x, unit, comoving=True, scale_factor=1.0, scale_exponent=exponent)

    writer = Writer(unit_system="cgs", boxsize=array([2.0], "cm", 1), dimension=1)
    writer.gas.coordinates = array(np.c_[state.pos, np.zeros((n, 2))], "cm", 1)
    writer.gas.velocities = array(np.c_[state.vel, np.zeros((n, 2))], "cm/s")
    writer.gas.masses = array(state.mass, "g")
    writer.gas.internal_energy = array(state.u, "cm**2/s**2", -2)
    writer.gas.smoothing_lengths = array(1.2348 * state.spacing, "cm", 1)
    writer.gas.particle_ids = array(state.ids.astype(np.uint64) + 1, "dimensionless")
    writer.write(str(path))


def final_gas(out):
    snap = read_snapshot(out / "snapshot_0001.h5")
    order = np.argsort(snap.gas["ParticleIDs"])
    return {k: v[order] for k, v in snap.gas.items()}, snap


def test_swiftsimio_ic_runs_as_the_built_in_scene(tmp_path):
    ic = tmp_path / "sod_ics.hdf5"
    write_sod_ic(ic)
    done = pasph("run", str(ic), "--out", str(tmp_path / "file"), "--quiet", *sets(SOD))
    assert done.returncode == 0, done.stderr
    built = pasph("run", "sod1d", "--out", str(tmp_path / "scene"), "--quiet",
                  *sets(["initial.n_dense=400", "time.t_end=0.05", "output.snapshots=2"]))
    assert built.returncode == 0, built.stderr
    a, snap_a = final_gas(tmp_path / "file")
    b, snap_b = final_gas(tmp_path / "scene")
    assert snap_a.metadata["scene"] == "from_file" and snap_a.metadata["step"] == snap_b.metadata["step"] > 10
    for name in ("Coordinates", "Velocities", "Densities", "InternalEnergies"):
        scale = np.max(np.abs(b[name]))
        assert np.max(np.abs(a[name] - b[name])) <= 1e-10 * scale, name
    assert snap_a.units.length_cgs == 1.0 and np.array_equal(snap_a.box_size, [2.0])


def test_scene_file_names_the_ic_relative_to_itself_and_restarts_without_it(tmp_path):
    ic = tmp_path / "ics" / "sod.h5"
    ic.parent.mkdir()
    write_sod_ic(ic)
    toml = tmp_path / "ics" / "tube.toml"
    toml.write_text('[scene]\nname = "from_file"\n[initial]\nfile = "sod.h5"\nboundaries = "periodic"\n'
                    '[hydro]\ngamma = 1.4\n[kernel]\neta = 1.0\n[time]\nt_end = 0.05\n[output]\nsnapshots = 3\n')
    done = pasph("run", str(toml), "--out", str(tmp_path / "run"), "--quiet", cwd=str(tmp_path))
    assert done.returncode == 0, done.stderr
    os.remove(ic)
    again = pasph("run", str(tmp_path / "run" / "snapshot_0001.h5"), "--out", str(tmp_path / "cont"), "--quiet")
    assert again.returncode == 0, again.stderr
    a = read_snapshot(tmp_path / "run" / "snapshot_0002.h5").gas
    b = read_snapshot(tmp_path / "cont" / "snapshot_0002.h5").gas
    assert np.array_equal(np.sort(a["Densities"]), np.sort(b["Densities"]))


def spoil(src, dst, how):
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as fh:
        gas = fh["PartType0"]
        if how == "no masses":                  # neither the dataset nor a GADGET MassTable entry
            del gas["Masses"]
            table = fh["Header"].attrs["MassTable"]
            table[0] = 0.0
            fh["Header"].attrs["MassTable"] = table
        elif how == "wrong shape":
            del gas["Velocities"]
            gas["Velocities"] = np.zeros((3, 3))
        elif how == "nan energy":
            u = gas["InternalEnergy"][()]
            u[5] = np.nan
            gas["InternalEnergy"][...] = u
        elif how == "duplicate ids":
            ids = gas["ParticleIDs"][()]
            ids[1] = ids[0]
            gas["ParticleIDs"][...] = ids
        elif how == "outside the box":
            x = gas["Coordinates"][()]
            x[3, 0] = 2.5
            gas["Coordinates"][...] = x
        elif how == "no box":
            del fh["Header"].attrs["BoxSize"]


CASES = {"no masses": "PartType0/Masses is missing", "wrong shape": "PartType0/Velocities has shape",
         "nan energy": "PartType0/InternalEnergy must be finite", "duplicate ids": "duplicate ids",
         "outside the box": "outside [0, BoxSize)", "no box": "Header/BoxSize is missing"}


@pytest.mark.parametrize("how", sorted(CASES))
def test_bad_ic_files_end_with_one_line(tmp_path, how):
    good = tmp_path / "good.hdf5"
    write_sod_ic(good)
    bad = tmp_path / "bad.h5"
    spoil(good, bad, how)
    for ranks in ((0, 2) if MPIEXEC and how in ("duplicate ids", "no box") else (0,)):
        done = pasph("run", str(bad), "--out", str(tmp_path / "out"), "--quiet", ranks=ranks)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("pasph: error: initial.file:") and CASES[how] in lines[0]
        assert "Traceback" not in done.stderr + done.stdout
    assert not (tmp_path / "out").exists()
