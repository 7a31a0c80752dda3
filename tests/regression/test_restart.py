"""Restarting from a snapshot continues the run bit for bit; swiftsimio reads run output."""
import json

import numpy as np
import pytest

from pasph.cli import main
from pasph.io.snapshot import read_snapshot


@pytest.mark.parametrize("scene, sets", [
    ("sod2d", ["initial.n_dense=64", "time.t_end=0.06"]),
    ("sedov2d", ["initial.n_side=32", "time.t_end=0.03", "viscosity.switch='balsara'"]),
    ("sod2d", ["initial.n_dense=64", "time.t_end=0.03", "smoothing.method='asph'", "viscosity.switch='caustic'"]),
    ("noh2d", ["initial.n_side=24", "time.t_end=0.05", "smoothing.method='asph'",
               "viscosity.switch='cullen_dehnen'"]),
    ("sod2d", ["initial.n_dense=48", "time.t_end=0.03", "smoothing.method='asph'",
               "smoothing.velocity_gradient='corrected'"]),
    ("sedov2d", ["initial.n_side=32", "time.t_end=0.03", "time.stepping='block'",
                 "viscosity.switch='morris_monaghan'"]),
    ("sedov2d", ["initial.n_side=32", "time.t_end=0.03", "time.stepping='block'", "smoothing.method='asph'"]),
])
def test_restart_from_a_middle_snapshot_is_bit_identical(run_scene, tmp_path, scene, sets):
    full, out = run_scene(scene, *sets, "output.snapshots=4")
    restart_dir = tmp_path / "restart"
    assert main(["run", str(out / "snapshot_0001.h5"), "--out", str(restart_dir), "--quiet"]) == 0
    for k in (2, 3):
        a = read_snapshot(out / f"snapshot_{k:04d}.h5")
        b = read_snapshot(restart_dir / f"snapshot_{k:04d}.h5")
        assert a.time == b.time
        for name, arr in a.gas.items():
            assert np.array_equal(arr, b.gas[name]), f"{name} differs in snapshot {k}"
    resumed = json.loads((restart_dir / "summary.json").read_text())
    assert resumed["conservation"] == full["conservation"]
    assert resumed["errors"] == full["errors"]


@pytest.mark.parametrize("stepping", ["global", "block"])
def test_comoving_restart_with_dark_matter_is_bit_identical(run_scene, tmp_path, stepping):
    """The tilted pancake (gas + dark matter, PM gravity, EdS) restarted from a middle snapshot (block steps:
    the PM forces recomputed at each top step's start, as the uninterrupted run does)."""
    _, out = run_scene("pancake2d_tilted", "initial.n_side=16", "gravity.mesh=32", "cosmology.a_end=0.06",
                       "output.snapshots=4", f"time.stepping={stepping}")
    restart_dir = tmp_path / "restart"
    assert main(["run", str(out / "snapshot_0001.h5"), "--out", str(restart_dir), "--quiet"]) == 0
    for k in (2, 3):
        a = read_snapshot(out / f"snapshot_{k:04d}.h5")
        b = read_snapshot(restart_dir / f"snapshot_{k:04d}.h5")
        assert a.time == b.time and a.scale_factor == b.scale_factor
        for species in ("PartType0", "PartType1"):
            for name, arr in a.species[species].items():
                assert np.array_equal(arr, b.species[species][name]), f"{species}/{name} differs in snapshot {k}"


def test_swiftsimio_reads_dark_matter_and_temperatures(run_scene):
    swiftsimio = pytest.importorskip("swiftsimio")
    _, out = run_scene("pancake2d_tilted", "initial.n_side=16", "gravity.mesh=32", "cosmology.a_end=0.04",
                       "output.snapshots=2")
    path = out / "snapshot_0001.h5"
    ours = read_snapshot(path)
    data = swiftsimio.load(str(path))
    assert np.array_equal(np.asarray(data.dark_matter.particle_ids.value), ours.species["PartType1"]["ParticleIDs"])
    assert np.array_equal(np.asarray(data.gas.temperatures.value), ours.gas["Temperatures"])
    assert str(data.gas.temperatures.units) == "K"
    assert float(data.metadata.scale_factor) == pytest.approx(0.04)


def test_restart_can_extend_the_end_time(run_scene, tmp_path):
    _, out = run_scene("sod1d", "initial.n_dense=200", "time.t_end=0.05", "output.snapshots=2")
    longer = tmp_path / "longer"
    assert main(["run", str(out / "snapshot_0001.h5"), "--out", str(longer), "--quiet",
                 "--set", "time.t_end=0.1", "--set", "output.snapshots=3"]) == 0
    assert read_snapshot(longer / "snapshot_0002.h5").time == pytest.approx(0.1, abs=1e-14)


def test_swiftsimio_reads_a_run_with_units(run_scene):
    swiftsimio = pytest.importorskip("swiftsimio")
    _, out = run_scene("sod2d", "initial.n_dense=64", "time.t_end=0.02", "output.snapshots=2")
    path = out / "snapshot_0001.h5"
    ours = read_snapshot(path).gas
    data = swiftsimio.load(str(path))
    assert np.array_equal(np.asarray(data.gas.densities.value), ours["Densities"])
    assert np.array_equal(np.asarray(data.gas.coordinates.value)[:, :2], ours["Coordinates"])
    assert np.all(np.asarray(data.gas.coordinates.value)[:, 2] == 0)
    assert np.array_equal(np.asarray(data.gas.particle_ids.value), ours["ParticleIDs"])
    assert data.gas.internal_energies.units.dimensions == (data.gas.velocities.units ** 2).dimensions
    assert str(data.gas.coordinates.units) == "cm"
    assert data.gas.densities.units.dimensions == (data.gas.masses.units / data.gas.coordinates.units ** 2).dimensions
    assert float(data.metadata.time.value) == pytest.approx(0.02)
    assert float(np.ravel(data.metadata.gas_gamma)[0]) == pytest.approx(1.4)


def test_a_snapshot_written_before_ideal_every_restarts_correcting_every_step(run_scene, tmp_path):
    """A parameter added after a snapshot was written (config.WRITTEN_BEFORE): the restart continues the run
    as it was written (smoothing.ideal_every = 1, the per-step correction), not with the new default (4);
    a snapshot that stores the parameter keeps its own value."""
    import h5py

    from pasph.api import Simulation

    _, out = run_scene("sod2d", "initial.n_dense=32", "time.t_end=0.02", "smoothing.method='asph'",
                       "output.snapshots=3")
    path = out / "snapshot_0001.h5"
    stored = Simulation.from_snapshot(str(path)).config.smoothing
    assert stored.ideal_every == 4 and stored.vortical_shape == "round"
    with h5py.File(path, "r+") as fh:
        meta = json.loads(fh["pasph/metadata_json"][()].decode())
        del meta["config"]["smoothing"]["ideal_every"]
        del meta["config"]["smoothing"]["vortical_shape"]
        del fh["pasph/metadata_json"]
        fh["pasph/metadata_json"] = np.bytes_(json.dumps(meta).encode())
    stored = Simulation.from_snapshot(str(path)).config.smoothing
    assert stored.ideal_every == 1 and stored.vortical_shape == "same"
