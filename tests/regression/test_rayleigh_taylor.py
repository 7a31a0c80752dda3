"""Rayleigh-Taylor 2D through the physics-module interface (external_gravity): hydrostatic equilibrium holds
without a seed, the total energy with the module's potential energy is conserved, and the seeded mode grows
(heavy spike down, light bubble up); with g = 0 nothing falls."""
import numpy as np
import pytest

from pasph.io.snapshot import read_snapshot


def test_hydrostatic_without_a_seed(run_scene):
    s, out = run_scene("rayleigh_taylor2d", "initial.delta=1e-9", "time.t_end=1.0", "output.snapshots=2")
    gas = read_snapshot(out / "snapshot_0001.h5").gas
    assert np.abs(gas["Velocities"]).max() < 0.005 * gas["SoundSpeeds"].min()
    assert abs(s["conservation"]["energy"]) < 1e-6


# the control without gravity in the slow set
@pytest.mark.parametrize("g, grows", [(-0.5, True), pytest.param(0.0, False, marks=pytest.mark.slow)])
def test_the_seeded_mode_grows_only_under_gravity(run_scene, g, grows):
    s, _ = run_scene("rayleigh_taylor2d", f"external_gravity.g={g}", "output.snapshots=2")
    assert abs(s["conservation"]["energy"]) < 1e-6          # kinetic + thermal + m |g| y
    d = s["diagnostics"]
    if grows:
        assert d["spike_depth"] > 0.02 and d["bubble_height"] > 0.02
    else:
        assert d["spike_depth"] < 0.01 and d["bubble_height"] < 0.01
