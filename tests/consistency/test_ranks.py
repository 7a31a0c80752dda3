"""The same run on 1, 2 and 3 MPI ranks (3 oversubscribed: an uneven split) agrees to 1e-12,
and a run without mpiexec equals the 1-rank run bit for bit.

Each case launches `mpiexec -n N python -m pasph run ...` on the real command line, with a timeout
so that a hang fails instead of blocking, and compares the final snapshots sorted by ParticleIDs.
"""
import json
import os

import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph_ok

from pasph.io.snapshot import read_snapshot

FIELDS = ("Coordinates", "Velocities", "Densities", "InternalEnergies")

CASES = {
    "sod2d": ["initial.n_dense=64", "time.t_end=0.04"],
    "sedov2d": ["initial.n_side=32", "time.t_end=0.006"],
    "noh2d": ["initial.n_side=32", "time.t_end=0.02"],
    "sod1d": ["time.t_end=0.02"],
}


def run(out, scene, sets, ranks):
    pasph_ok("run", scene, "--out", out, "--quiet", ranks=ranks, sets=["output.snapshots=2", *sets], timeout=240)
    snap = read_snapshot(out / "snapshot_0001.h5")
    order = np.argsort(snap.gas["ParticleIDs"])
    return {k: v[order] for k, v in snap.gas.items()}, snap


# every scene with both methods, all in the slow set: the fast default runs ASPH (caustic switch) with gas
# and dark matter on 1, 2 and 3 ranks in the pancake case below, 2D ASPH's empty ranks and 2-thread runs
# below, 1D SPH on 2 ranks in test_checkpoints
SLOW_CASES = {(scene, method) for scene in CASES for method in ("sph", "asph")}
RANK_CASES = [pytest.param(scene, method, id=f"{scene}-{method}",
                           marks=[pytest.mark.slow] if (scene, method) in SLOW_CASES else [])
              for scene in sorted(CASES) for method in ("sph", "asph")]


@needs_mpiexec
@pytest.mark.parametrize("scene,method", RANK_CASES)
def test_one_two_three_ranks_agree(tmp_path, scene, method):
    sets = CASES[scene] + [f"smoothing.method={method}"]
    serial, serial_snap = run(tmp_path / "serial", scene, sets, 0)
    one, one_snap = run(tmp_path / "n1", scene, sets, 1)
    for name in serial:
        assert np.array_equal(serial[name], one[name]), f"no-mpiexec vs -n 1 differ in {name}"
    assert serial_snap.metadata["step"] == one_snap.metadata["step"] >= 5
    for ranks in (2, 3):
        many, many_snap = run(tmp_path / f"n{ranks}", scene, sets, ranks)
        assert np.array_equal(one["ParticleIDs"], many["ParticleIDs"])
        assert many_snap.metadata["step"] == one_snap.metadata["step"]
        for name in FIELDS:
            scale = np.max(np.abs(one[name]))
            assert np.max(np.abs(one[name] - many[name])) <= 1e-12 * scale, f"{ranks} ranks: {name}"


BLOCK_CASES = {
    "sedov2d-sph": ("sedov2d", ["initial.n_side=32", "time.t_end=0.03"]),
    "sedov2d-asph-caustic": ("sedov2d", ["initial.n_side=32", "time.t_end=0.03", "smoothing.method=asph",
                                         "viscosity.switch=caustic"]),
    # a uniform region's particles share a limit to round-off: their bin must not hang on it
    "sod2d-sph": ("sod2d", ["initial.n_dense=24", "time.t_end=0.05", "viscosity.switch=morris_monaghan"]),
    # PM gravity on the top step, dark matter, comoving kicks
    "pancake2d-asph": ("pancake2d_tilted", ["initial.n_side=16", "gravity.mesh=32"]),
}


@needs_mpiexec
# all in the slow set: block steps on 2 ranks run in the fast default in test_block_steps (the pancake's
# restart, bit for bit, ASPH with the caustic switch, gravity on the top step)
@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(BLOCK_CASES))
def test_block_steps_agree_on_one_two_three_ranks(tmp_path, case):
    """Block steps on N ranks: the same bins, wake-ups and updates (the limiter reads ghosts' steps), and
    the same particles to round-off (ASPH with the caustic switch: H and the flags on a row subset)."""
    scene, sets = BLOCK_CASES[case]
    sets = sets + ["time.stepping=block"]
    one, _ = run(tmp_path / "n1", scene, sets, 1)
    counts = json.loads((tmp_path / "n1" / "summary.json").read_text())["time_stepping"]
    assert counts["deepest_bin"] >= 1 and (counts["woken"] > 0 or scene != "sedov2d")
    for ranks in (2, 3):
        many, _ = run(tmp_path / f"n{ranks}", scene, sets, ranks)
        assert json.loads((tmp_path / f"n{ranks}" / "summary.json").read_text())["time_stepping"] == counts, ranks
        assert np.array_equal(one["ParticleIDs"], many["ParticleIDs"])
        for name in FIELDS:
            scale = np.max(np.abs(one[name]))
            assert np.max(np.abs(one[name] - many[name])) <= 1e-12 * scale, f"{ranks} ranks: {name}"


def restart(out, snapshot, ranks):
    pasph_ok("run", snapshot, "--out", out, "--quiet", ranks=ranks, timeout=240)
    snap = read_snapshot(out / "snapshot_0002.h5")
    order = np.argsort(snap.gas["ParticleIDs"])
    return {k: v[order] for k, v in snap.gas.items()}


@needs_mpiexec
def test_snapshot_written_on_two_ranks_restarts_on_one(tmp_path):
    sets = ["initial.n_dense=64", "time.t_end=0.05", "output.snapshots=3", "smoothing.method=asph"]
    pasph_ok("run", "sod2d", "--out", tmp_path / "two", "--quiet", ranks=2, sets=sets, timeout=240)
    middle = tmp_path / "two" / "snapshot_0001.h5"
    on_one = restart(tmp_path / "one", middle, 0)
    on_two = restart(tmp_path / "again", middle, 2)
    original = read_snapshot(tmp_path / "two" / "snapshot_0002.h5").gas
    order = np.argsort(original["ParticleIDs"])
    for name in FIELDS:
        scale = np.max(np.abs(on_one[name]))
        assert np.max(np.abs(on_one[name] - on_two[name])) <= 1e-12 * scale, name
        assert np.max(np.abs(on_one[name] - original[name][order])) <= 1e-12 * scale, name


@needs_mpiexec
def test_two_rank_snapshot_is_per_rank_files_joined_by_a_virtual_dataset(tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    sets = ["initial.n_side=16", "time.t_end=0.006"]
    one, _ = run(tmp_path / "n1", "sedov2d", sets, 1)
    two, _ = run(tmp_path / "n2", "sedov2d", sets, 2)
    names = sorted(os.listdir(tmp_path / "n2"))
    assert "snapshot_0001.rank0000.h5" in names and "snapshot_0001.rank0001.h5" in names
    data = swiftsimio.load(str(tmp_path / "n2" / "snapshot_0001.h5"))
    ids = np.asarray(data.gas.particle_ids.value)
    order = np.argsort(ids)
    assert np.array_equal(ids[order], one["ParticleIDs"])
    rho = np.asarray(data.gas.densities.value)[order]
    assert np.array_equal(rho, two["Densities"])
    assert np.max(np.abs(rho - one["Densities"])) <= 1e-12 * np.max(one["Densities"])


@needs_mpiexec
# SPH's empty ranks run in the slow set: the slabs and the migration into them are the scheme's alike
@pytest.mark.parametrize("method", [pytest.param("sph", marks=pytest.mark.slow), "asph"])
def test_ranks_with_no_particles_run_correctly(tmp_path, method):
    """Gas in half the periodic box, slabs held still: the ranks over the vacuum start with no particle
    and fill as the gas expands into them; the run equals the 1-rank one, which matches the exact solution."""
    sets = ["initial.n_gas=48", "initial.rows=8", "time.t_end=0.04", "parallel.balance_threshold=1e20",
            "output.check_ids=true", f"smoothing.method={method}"]
    one, one_snap = run(tmp_path / "n1", "vacuum2d", sets, 1)
    serial_l1 = json.loads((tmp_path / "n1" / "summary.json").read_text())["errors"]["rho"]
    assert serial_l1 < 0.03
    for ranks in (2, 3):
        many, many_snap = run(tmp_path / f"n{ranks}", "vacuum2d", sets, ranks)
        summary = json.loads((tmp_path / f"n{ranks}" / "summary.json").read_text())
        assert summary["imbalance"]["empty_rank_builds"] >= 1
        assert summary["imbalance"]["rebalances"] == 0
        assert np.array_equal(one["ParticleIDs"], many["ParticleIDs"])
        for name in FIELDS:
            scale = np.max(np.abs(one[name]))
            assert np.max(np.abs(one[name] - many[name])) <= 1e-12 * scale, f"{ranks} ranks: {name}"


def run_species(out, scene, sets, ranks):
    """Like `run`, for both species: {PartType0: fields, PartType1: fields} sorted by ParticleIDs."""
    _, snap = run(out, scene, sets, ranks)
    result = {}
    for name in ("PartType0", "PartType1"):
        fields = snap.species[name]
        order = np.argsort(fields["ParticleIDs"])
        result[name] = {k: v[order] for k, v in fields.items()}
    return result, snap


@needs_mpiexec
def test_pancake_gas_and_dark_matter_agree_on_one_two_three_ranks(tmp_path):
    """The tilted pancake (PM gravity on the distributed slab FFT, comoving), 51 steps: 1e-10.  Its flow
    crosses the periodic x boundary all the time, and N ranks rebuild the list no more often than one
    (x wraps at the builds, so a crossing is no jump in the slabs' geometry)."""
    sets = ["cosmology.a_end=0.0589"]
    one, one_snap = run_species(tmp_path / "n1", "pancake2d_tilted", sets, 1)
    assert one_snap.metadata["step"] >= 50
    builds = json.loads((tmp_path / "n1" / "summary.json").read_text())["neighbour_list_rebuilds"]
    for ranks in (2, 3):
        many, many_snap = run_species(tmp_path / f"n{ranks}", "pancake2d_tilted", sets, ranks)
        assert many_snap.metadata["step"] == one_snap.metadata["step"]
        summary = json.loads((tmp_path / f"n{ranks}" / "summary.json").read_text())
        assert summary["neighbour_list_rebuilds"] == builds, f"{ranks} ranks"
        for species in many:
            x = many[species]["Coordinates"]
            assert np.all((x >= 0.0) & (x < many_snap.box_size)), f"{ranks} ranks: {species} outside the box"
        for species in one:
            assert np.array_equal(one[species]["ParticleIDs"], many[species]["ParticleIDs"])
            for name in FIELDS:
                if name in one[species]:
                    scale = np.max(np.abs(one[species][name]))
                    diff = np.max(np.abs(one[species][name] - many[species][name]))
                    assert diff <= 1e-10 * scale, f"{ranks} ranks: {species}/{name}"


@needs_mpiexec
def test_pancake_written_on_two_ranks_restarts_on_one(tmp_path):
    """Gas and dark matter through the per-rank files + virtual-dataset master, continued on 1 rank."""
    sets = ["initial.n_side=16", "gravity.mesh=32", "cosmology.a_end=0.06", "output.snapshots=3"]
    pasph_ok("run", "pancake2d_tilted", "--out", tmp_path / "two", "--quiet", ranks=2, sets=sets, timeout=240)
    pasph_ok("run", tmp_path / "two" / "snapshot_0001.h5", "--out", tmp_path / "one", "--quiet", timeout=240)
    a = read_snapshot(tmp_path / "two" / "snapshot_0002.h5")
    b = read_snapshot(tmp_path / "one" / "snapshot_0002.h5")
    assert a.scale_factor == b.scale_factor
    for species in ("PartType0", "PartType1"):
        fa, fb = a.species[species], b.species[species]
        oa, ob = np.argsort(fa["ParticleIDs"]), np.argsort(fb["ParticleIDs"])
        assert np.array_equal(fa["ParticleIDs"][oa], fb["ParticleIDs"][ob])
        for name in ("Coordinates", "Velocities"):
            scale = np.max(np.abs(fa[name]))
            assert np.max(np.abs(fa[name][oa] - fb[name][ob])) <= 1e-12 * scale, f"{species}/{name}"


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_two_threads_agree_with_one(tmp_path, method):
    """parallel.threads = 2 splits the pair loops' rows between two threads (each writing its own rows, a
    pair across the boundary computed in both): the same run as one thread to 1e-12, and the same run
    again bit for bit."""
    sets = CASES["sod2d"] + [f"smoothing.method={method}"]
    one, one_snap = run(tmp_path / "t1", "sod2d", sets, 0)
    two, two_snap = run(tmp_path / "t2", "sod2d", sets + ["parallel.threads=2"], 0)
    again, _ = run(tmp_path / "t2again", "sod2d", sets + ["parallel.threads=2"], 0)
    assert two_snap.metadata["step"] == one_snap.metadata["step"] >= 5
    for name in FIELDS:
        scale = np.max(np.abs(one[name]))
        assert np.max(np.abs(one[name] - two[name])) <= 1e-12 * scale, name
        assert np.array_equal(two[name], again[name]), name
