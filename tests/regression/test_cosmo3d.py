"""The 3D Lambda-CDM box (issue 25, items 3, 5 and 7): 1, 2 and 4 ranks agree after 20 steps, the large-scale modes
of the dark matter grow as linear theory's D(a) / D(a_start), `pasph ics` writes the scene as an IC file in
SWIFT's convention that swiftsimio reads with its physical values and that `pasph run` runs bit for bit as
the scene, and `pasph power` recovers the field's own power at the start."""
import json
import math

import h5py
import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph_ok

from pasph.cli import main
from pasph.core.config import build_schema, resolve
from pasph.physics.cosmology import make_cosmology
from pasph.scenes import get_scene
from pasph.scenes.base import lattice

BOX = 100.0
TWENTY_STEPS = ["initial.n_side=16", "gravity.mesh=32", "cosmology.a_end=0.0244", "output.snapshots=2"]


def sets(values):
    return sum((["--set", v] for v in values), [])


def config(**initial):
    scene = get_scene("cosmo3d")
    return scene, resolve(build_schema(scene), {"initial": initial})


def positions(path):
    """{type: (positions, velocities)} of a snapshot, in id order."""
    with h5py.File(path) as fh:
        out = {}
        for group in ("PartType0", "PartType1"):
            order = np.argsort(fh[f"{group}/ParticleIDs"][:])
            out[group] = fh[f"{group}/Coordinates"][:][order], fh[f"{group}/Velocities"][:][order]
    return out


@pytest.fixture(scope="module")
def twenty_steps(tmp_path_factory):
    out = tmp_path_factory.mktemp("cosmo3d") / "one"
    assert main(["run", "cosmo3d", "--out", str(out), "--quiet"] + sets(TWENTY_STEPS)) == 0
    assert json.loads((out / "summary.json").read_text())["n_steps"] >= 20
    return out


@needs_mpiexec
@pytest.mark.parametrize("ranks", [2, 4])            # 4: oversubscribed on 2 cores (issue 25, item 7)
def test_one_and_n_ranks_agree_after_twenty_steps(twenty_steps, tmp_path, ranks):
    pasph_ok("run", "cosmo3d", "--out", tmp_path / "many", "--quiet", ranks=ranks, sets=TWENTY_STEPS, timeout=240)
    one, many = positions(twenty_steps / "snapshot_0001.h5"), positions(tmp_path / "many" / "snapshot_0001.h5")
    for group in one:
        assert np.abs(one[group][0] - many[group][0]).max() <= 1e-10 * BOX
        assert np.abs(one[group][1] - many[group][1]).max() <= 1e-10 * np.abs(one[group][1]).max()


def displacement_modes(path, n_side):
    """(a, the Fourier modes |m|^2 <= 2 of the dark matter's displacement from its lattice sites)."""
    with h5py.File(path) as fh:
        a = float(np.ravel(fh["Header"].attrs["Scale-factor"])[0])
        ids, pos = fh["PartType1/ParticleIDs"][:], fh["PartType1/Coordinates"][:]
    sites = lattice((n_side,) * 3, np.zeros(3), np.full(3, BOX))[ids - ids.min()]
    d = pos - sites
    d -= BOX * np.round(d / BOX)
    m = np.array([(i, j, k) for i in range(-1, 2) for j in range(-1, 2) for k in range(-1, 2)
                  if 0 < i * i + j * j + k * k <= 2])
    return a, d.T @ np.exp(-2j * math.pi * (sites @ m.T) / BOX) / len(ids)


def test_large_scale_dark_matter_modes_grow_as_linear_theory(tmp_path):
    run = ["initial.n_side=16", "gravity.mesh=32", "cosmology.a_end=0.2", "cosmology.max_dlna=0.03"]
    assert main(["run", "cosmo3d", "--out", str(tmp_path), "--quiet"] + sets(run)) == 0
    scene, cfg = config(n_side=16)
    cosmo = make_cosmology(cfg, scene)
    paths = sorted(tmp_path.glob("snapshot_????.h5"))
    a0, first = displacement_modes(paths[0], 16)
    for path in paths[1:]:
        a, modes = displacement_modes(path, 16)
        growth = math.sqrt((np.abs(modes) ** 2).sum() / (np.abs(first) ** 2).sum())
        assert abs(growth / (cosmo.growth(a) / cosmo.growth(a0)) - 1.0) < 0.03, a      # measured: < 1%


def test_ics_file_is_the_scene_in_swift_convention(twenty_steps, tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    path = tmp_path / "ics.hdf5"
    assert main(["ics", "cosmo3d", "--out", str(path), "--set", "initial.n_side=16"]) == 0
    scene, cfg = config(n_side=16)
    state = scene.initial_conditions(cfg)
    data = swiftsimio.load(str(path))
    a = cfg.cosmology.a_start
    assert math.isclose(float(data.metadata.scale_factor), a, rel_tol=1e-12)
    assert math.isclose(data.metadata.cosmology.Om0, 0.3) and math.isclose(data.metadata.cosmology.Ob0, 0.05)
    assert math.isclose(data.metadata.cosmology.H0.value, 70.0, rel_tol=1e-5)     # swiftsimio's rounded units
    rho_crit = 3.0 * 70.0 ** 2 / (8.0 * math.pi * scene.gravitational_constant(cfg))      # 1e10 Msun / Mpc^3
    for species, ours, omega in ((data.gas, state, 0.05), (data.dark_matter, state.dark_matter, 0.25)):
        physical = species.coordinates.to_physical().to("Mpc").value
        assert np.allclose(physical, a * ours.pos, rtol=1e-5, atol=0)
        assert np.allclose(species.velocities.to("km/s").value, ours.vel, rtol=1e-5, atol=1e-8)
        mass = species.masses.to("Msun").value
        assert math.isclose(mass.sum(), 1e10 * omega * rho_crit * BOX ** 3, rel_tol=1e-4)
    assert np.allclose(data.gas.internal_energies.to("km**2/s**2").value, state.u, rtol=1e-5)
    # the file runs as the scene, bit for bit
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet"]
                + sets([s for s in TWENTY_STEPS if "n_side" not in s] + ["hydro.gamma=1.6666666666666667"])) == 0
    theirs, ours = positions(out / "snapshot_0001.h5"), positions(twenty_steps / "snapshot_0001.h5")
    for group in ours:
        assert np.array_equal(theirs[group][0], ours[group][0])


def test_power_spectrum_recovers_the_field_at_the_start(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "cosmo3d", "--out", str(out), "--quiet"] + sets(["initial.n_side=32", "cosmology.a_end=0.0202",
                                                                        "output.snapshots=2"])) == 0
    from pasph.analysis.power import power_run

    png, table = power_run(str(out), None, 0, 64)
    assert png.endswith(".png") and json.loads(open(table).read())["scale_factor"] == pytest.approx(0.02)
    spectrum = json.loads(open(table).read())["species"]["dark matter"]
    scene, cfg = config(n_side=32)
    cosmo = make_cosmology(cfg, scene)
    m, delta = scene.modes(cfg)
    shell = np.floor(np.sqrt((m * m).sum(axis=1)) + 0.5).astype(int)
    d2 = (cosmo.growth(0.02) / cosmo.growth(1.0)) ** 2
    assert spectrum["shot_noise"] == pytest.approx(BOX ** 3 / 32 ** 3)
    for k_shell in (1, 2, 3):         # k below a quarter of the particles' Nyquist wavenumber (16)
        realised = BOX ** 3 * d2 * np.mean(np.abs(delta[shell == k_shell]) ** 2)
        assert abs(spectrum["power"][k_shell - 1] / realised - 1.0) < 0.05, k_shell
    linear = json.loads(open(table).read())["linear"]
    assert np.allclose(linear["power"], scene.power(cfg)(np.asarray(linear["k"])) * d2)


@pytest.mark.parametrize("args, words", [
    (["ics", "cosmo3d", "--out", "{tmp}/ics.hdf5"], ["--out", "exists"]),
    (["ics", "plane_wave1d", "--out", "{tmp}/k.hdf5"], ["kinematic"]),
    (["power", "{tmp}", "--mesh", "4"], ["--mesh"]),
])
def test_bad_requests_end_with_one_line(tmp_path, capsys, args, words):
    (tmp_path / "ics.hdf5").write_bytes(b"")
    assert main([a.format(tmp=tmp_path) for a in args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pasph: error:") and all(w in lines[0] for w in words), lines


def test_plot_draws_projected_maps_and_the_phase_diagram(twenty_steps, tmp_path):
    from pasph.analysis.plots import plot_run

    output = plot_run(str(twenty_steps), str(tmp_path / "cosmo.png"))
    import matplotlib.image

    image = matplotlib.image.imread(output)
    assert image.shape[1] > 3 * image.shape[0]        # four panels side by side
    assert image[..., :3].std() > 0.05                # not blank


def test_hdm3d_tracks_shocks_in_3d(tmp_path):
    """The paper's HDM universe in 3D at 16^3 dark matter and 8^3 gas: the scene's field is the BBKS HDM one
    (no power beyond its free-streaming cut), it runs with shock tracking, and its summary counts the gas."""
    scene = get_scene("hdm3d")
    cfg = resolve(build_schema(scene), {"initial": {"n_side": 16}})
    power = scene.power(cfg)
    assert power(0.01) > 0 and power(2.0) < 1e-6 * power(0.05)        # the neutrinos' cut-off
    assert main(["run", "hdm3d", "--out", str(tmp_path), "--quiet", "--set", "initial.n_side=16",
                 "--set", "gravity.mesh=32", "--set", "cosmology.a_end=0.05", "--set", "output.snapshots=2"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["shock_heating"]["gas"] == 8 ** 3 and summary["shock_heating"]["shocked"] == 0   # linear still


def test_swiftsimio_reads_the_snapshots_physical_values(twenty_steps):
    """A comoving run's snapshot declares its cosmology as SWIFT does: swiftsimio's astropy cosmology and
    to_physical() give the physical values of both species."""
    swiftsimio = pytest.importorskip("swiftsimio")
    path = twenty_steps / "snapshot_0001.h5"
    data = swiftsimio.load(str(path))
    cosmology = data.metadata.cosmology
    assert math.isclose(cosmology.Om0, 0.3) and math.isclose(cosmology.Ob0, 0.05, rel_tol=1e-12)
    assert math.isclose(cosmology.H0.value, 70.0, rel_tol=1e-5)
    with h5py.File(path) as fh:
        a = float(np.ravel(fh["Header"].attrs["Scale-factor"])[0])
        stored = {g: {k: fh[f"{g}/{k}"][:] for k in ("Coordinates", "Velocities")} for g in ("PartType0", "PartType1")}
        density = fh["PartType0/Densities"][:]
    for species, group in ((data.gas, "PartType0"), (data.dark_matter, "PartType1")):
        assert np.allclose(species.coordinates.to_physical().to("Mpc").value, a * stored[group]["Coordinates"],
                           rtol=1e-5)
        assert np.allclose(species.velocities.to_physical().to("km/s").value, stored[group]["Velocities"],
                           rtol=1e-5, atol=1e-9)
    physical = data.gas.densities.to_physical().to("Msun/Mpc**3").value
    assert np.allclose(physical, 1e10 * density / a ** 3, rtol=1e-4)
