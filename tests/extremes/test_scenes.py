"""The extremes suite beyond the tubes (issue 12): the Noh implosion with every viscosity switch and in 3D, expansion
into vacuum, a cold pancake whose shock heats the gas by over 8 decades in temperature, H driven to its
axis-ratio limiter, and runs of one and two particles; each with SPH and ASPH.  Every run must end (the
per-step health check stops a non-finite or non-positive state), keep rho and u positive, conserve energy
within a stated bound (the viscous heat the caustic switch's gate drops counted back) and, where an exact
solution exists, stay within a stated L1 of it.  Bounds are ~1.5x what was measured (docs/validation.md)."""
import h5py
import numpy as np
import pytest

import pasph
from pasph.core.config import ConfigError

SWITCHES = ("monaghan", "balsara", "morris_monaghan", "cullen_dehnen", "caustic")
ENERGY_BOUND = 5e-4           # |dE / E| (less the caustic gate's dropped heat); measured <= 2.1e-4
# mean |rho - exact| / mean exact inside noh2d's comparison region (r < r_valid) at 24^2 and t = 0.3, where
# the 16x jump spans two smoothing lengths: measured 0.53-0.56, Cullen-Dehnen 0.23 (SPH and ASPH alike)
NOH_L1_BOUND = {"monaghan": 0.83, "balsara": 0.84, "morris_monaghan": 0.8, "cullen_dehnen": 0.34, "caustic": 0.82}


def run(tmp_path, scene, **sections):
    sections.setdefault("output", {})["snapshots"] = 2
    sim = pasph.Simulation.from_scene(scene, **sections)
    summary = sim.run(out=str(tmp_path / "out"))
    gas = sim.gas
    assert np.all(np.isfinite(gas["pos"])) and np.all(np.isfinite(gas["vel"]))
    assert gas["rho"].min() > 0 and gas["u"].min() > 0
    return sim, summary, gas


def energy_error(summary):
    c = summary["conservation"]
    return abs(c["energy"] - c["viscous_loss"])


@pytest.mark.parametrize("method", ["sph", "asph"])
@pytest.mark.parametrize("switch", SWITCHES)
def test_noh_with_every_switch(tmp_path, method, switch):
    sim, summary, gas = run(tmp_path, "noh2d", initial={"n_side": 24}, time={"t_end": 0.3},
                            smoothing={"method": method}, viscosity={"switch": switch})
    assert energy_error(summary) < ENERGY_BOUND
    scene, cfg = sim.scene, sim.config
    inside = scene.comparison_mask(cfg, gas["pos"])
    exact = scene.reference(cfg, sim.time, gas["pos"][inside])["rho"]
    assert np.mean(np.abs(gas["rho"][inside] - exact)) / np.mean(exact) < NOH_L1_BOUND[switch]


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_spherical_noh(tmp_path, method):
    """noh3d at 16^3 to t = 0.3 (64x compression behind the shock): measured L1 0.32 (SPH) / 0.33 (ASPH)."""
    sim, summary, gas = run(tmp_path, "noh3d", initial={"n_side": 16}, time={"t_end": 0.3},
                            smoothing={"method": method})
    assert energy_error(summary) < ENERGY_BOUND
    scene, cfg = sim.scene, sim.config
    inside = scene.comparison_mask(cfg, gas["pos"])
    exact = scene.reference(cfg, sim.time, gas["pos"][inside])["rho"]
    assert inside.sum() > 500
    assert np.mean(np.abs(gas["rho"][inside] - exact)) / np.mean(exact) < 0.5


@pytest.mark.parametrize("method", ["sph", "asph"])
@pytest.mark.parametrize("scene,initial,bound", [("vacuum1d", {"n_gas": 100}, 0.007), ("vacuum2d", {}, 0.025)])
def test_expansion_into_vacuum(tmp_path, method, scene, initial, bound):
    _, summary, _ = run(tmp_path, scene, initial=initial, smoothing={"method": method})
    assert energy_error(summary) < ENERGY_BOUND
    assert summary["errors"]["rho"] < bound


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_cold_pancake_spans_eight_decades_of_temperature(tmp_path, method):
    """T_i = 0.01 K: the shocked sheet is over 10^8 times hotter than the cold inflow, in one run."""
    _, summary, gas = run(tmp_path, "pancake1d", initial={"T_i": 0.01}, smoothing={"method": method})
    assert gas["u"].max() / gas["u"].min() > 1e8
    assert summary["n_steps"] > 0


def test_asph_axes_driven_to_the_limiter(tmp_path):
    """The tilted pancake past its caustic with a tight axis-ratio limit: the limiter acts, the run stays sane."""
    _, summary, gas = run(tmp_path, "pancake2d_tilted", initial={"n_side": 24},
                          smoothing={"method": "asph", "min_axis_ratio": 0.5})
    assert summary["limiter_actions"] > 0
    axes = np.linalg.eigvalsh(gas["H"])
    assert axes.min() > 0 and (axes[:, 0] / axes[:, -1]).min() >= 0.5 * (1 - 1e-9)


def write_ic(path, x, box=1.0):
    with h5py.File(path, "w") as f:
        f.create_group("Header").attrs.update({"BoxSize": [box], "Dimension": 1})
        gas = f.create_group("PartType0")
        gas["Coordinates"] = np.asarray(x, dtype=float)[:, None]
        gas["Velocities"] = np.zeros((len(x), 1))
        gas["Masses"] = np.full(len(x), 0.1)
        gas["InternalEnergy"] = np.ones(len(x))
        gas["SmoothingLengths"] = np.full(len(x), 0.1)


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_a_lone_particle_needs_an_h_limit(tmp_path, method):
    """A particle with no neighbour has no h that holds eta neighbours: refused in one line naming h_max."""
    ic = tmp_path / "ic.hdf5"
    write_ic(ic, [0.5])
    with pytest.raises(ConfigError, match="smoothing.h_max"):
        pasph.Simulation.from_scene("from_file", initial={"file": str(ic), "boundaries": "open"},
                                    smoothing={"method": method})


@pytest.mark.parametrize("method", ["sph", "asph"])
@pytest.mark.parametrize("x", [[0.5], [0.45, 0.55]])
def test_one_and_two_particles(tmp_path, method, x):
    """Alone in an open box (h capped) a particle keeps still; a pair pushes itself apart symmetrically."""
    ic = tmp_path / "ic.hdf5"
    write_ic(ic, x)
    _, summary, gas = run(tmp_path, "from_file", initial={"file": str(ic), "boundaries": "open"},
                          time={"t_end": 0.05}, smoothing={"method": method, "h_max": 0.2})
    assert abs(summary["conservation"]["energy"]) < 1e-4       # leapfrog's error at this step: 9e-6
    if len(x) == 1:
        assert gas["pos"][0, 0] == 0.5 and gas["vel"][0, 0] == 0.0
    else:
        order = np.argsort(gas["pos"][:, 0])
        v = gas["vel"][order, 0]
        assert v[0] < 0 < v[1] and v[0] == pytest.approx(-v[1], rel=1e-12)
