"""swiftsimio's to_physical() on comoving snapshots gives the physical value of every field, computed here
by hand from pasph's conventions (comoving x and rho per D-volume, physical peculiar v and u)."""
import math
import warnings

import numpy as np
import pytest

from pasph.cli import main

swiftsimio = pytest.importorskip("swiftsimio")


def physical(field):
    return np.asarray(field.to_physical().to_value(field.units))


@pytest.mark.parametrize("scene,sets,dim", [
    ("hdm2d_small", ["cosmology.a_end=0.06"], 2),
    ("pancake1d", ["cosmology.a_end=0.06", "initial.n_side=32", "gravity.mesh=128"], 1),
])
def test_to_physical_matches_the_stored_conventions(tmp_path, scene, sets, dim):
    args = ["run", scene, "--out", str(tmp_path), "--quiet", "--set", "output.snapshots=2"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = swiftsimio.load(str(tmp_path / "snapshot_0001.h5"))
        gas = data.gas
        a = float(data.metadata.scale_factor)
        assert a == pytest.approx(0.06)
        rho = np.asarray(gas.densities.v)
        u = np.asarray(gas.internal_energies.v)
        gamma = 5.0 / 3.0
        assert np.allclose(physical(gas.densities), rho * a ** -dim, rtol=1e-12)
        assert np.allclose(physical(gas.internal_energies), u, rtol=1e-12)
        assert np.allclose(physical(gas.pressures), (gamma - 1.0) * rho * a ** -dim * u, rtol=1e-10)
        assert np.allclose(physical(gas.sound_speeds), np.sqrt(gamma * (gamma - 1.0) * u), rtol=1e-10)
        assert np.allclose(physical(gas.temperatures), np.asarray(gas.temperatures.v), rtol=1e-12)
        assert np.allclose(physical(gas.velocities), np.asarray(gas.velocities.v), rtol=1e-12)
        assert np.allclose(physical(gas.coordinates), a * np.asarray(gas.coordinates.v), rtol=1e-12)
        assert np.allclose(physical(gas.smoothing_lengths), a * np.asarray(gas.smoothing_lengths.v), rtol=1e-12)
        if scene == "hdm2d_small":
            start = swiftsimio.load(str(tmp_path / "snapshot_0000.h5")).gas
            a0 = 0.04
            order0, order1 = np.argsort(start.particle_ids.v), np.argsort(gas.particle_ids.v)
            rho_start = np.asarray(start.densities.v)[order0] * a0 ** -dim
            assert np.allclose(physical(gas.initial_densities)[order1], rho_start, rtol=1e-12)
            assert math.isclose(float(physical(gas.initial_densities)[0]), float(gas.initial_densities.v[0]))
