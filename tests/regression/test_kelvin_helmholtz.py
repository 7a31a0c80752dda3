"""Kelvin-Helmholtz 2D (McNally, Lyra & Passy 2012): the initial profile, conservation, and the growth
of the mode amplitude against the grid-code reference (pasph/analysis/data/kh_reference.csv, made by
bench/kh_reference.py with pyro; docs/validation.md)."""
import numpy as np
import pytest

from pasph.analysis import kelvin_helmholtz as kh
from pasph.cli import load_scene
from pasph.core.simulation import Simulation
from pasph.parallel.comm import Comm


def test_mode_amplitude_of_the_seed_and_of_a_shifted_mode():
    n = 128
    x, y = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    x, y = x.ravel(), y.ravel()
    assert kh.mode_amplitude(x, y, 0.01 * np.sin(4 * np.pi * x), 1.0 / n ** 2) == pytest.approx(0.01, rel=1e-9)
    # the phase does not matter; another wavenumber or a uniform v_y projects to nothing
    assert kh.mode_amplitude(x, y, 0.03 * np.cos(4 * np.pi * x + 0.7), 1.0 / n ** 2) == pytest.approx(0.03, rel=1e-9)
    assert kh.mode_amplitude(x, y, 0.01 * np.sin(6 * np.pi * x) + 0.02, 1.0 / n ** 2) < 1e-12


def test_cumulative_mass_is_the_integral_of_the_profile():
    y = np.linspace(0.0, 1.0, 400001)
    rho = kh.density_profile(y)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(y))])
    assert np.max(np.abs(kh.cumulative_mass(y) - integral)) < 1e-9
    assert kh.cumulative_mass(1.0) == pytest.approx(1.5)             # mean density (1 + 2) / 2


def test_initial_particles_follow_the_mcnally_profile():
    """Default resolution: the SPH density of the equal-mass rows against the exact profile, and the
    velocities and pressure as McNally et al. set them."""
    scene, cfg = load_scene("kelvin_helmholtz2d", ["output.progress=false"])
    sim = Simulation.from_scene(scene, cfg, Comm())          # computes the t = 0 density (h iterated)
    p = sim.p
    n = p.n_local
    pos, vel = p.pos[:n], p.vel[:n]
    exact = kh.density_profile(pos[:, 1])
    rel = p.rho[:n] / exact - 1.0
    assert np.all(p.mass[:n] == p.mass[0])
    assert p.mass[:n].sum() == pytest.approx(1.5, rel=1e-12)
    # eta = 2.6: the kernel (support ~0.08 in the light gas) smooths the ramps of width L = 0.025
    assert np.abs(rel).max() < 0.04                             # 3.5% measured (eta 1.8: 1.9%), at the interfaces
    assert np.abs(rel).mean() < 0.006                           # 0.47% measured
    d_interface = np.minimum(np.abs(pos[:, 1] - 0.25), np.abs(pos[:, 1] - 0.75))
    assert np.abs(rel[d_interface > 0.1]).max() < 0.003         # uniform gas: 0.26% measured
    # the dense band holds twice the light gas's density on average, row by row
    band = np.abs(pos[:, 1] - 0.5) < 0.15
    assert p.rho[:n][band].mean() == pytest.approx(2.0, rel=3e-3)
    assert np.allclose(vel[:, 0], kh.velocity_profile(pos[:, 1]))
    assert np.allclose(vel[:, 1], 0.01 * np.sin(4 * np.pi * pos[:, 0]))
    assert np.allclose(p.pressure[:n] / (p.rho[:n] / exact), 2.5)   # P = 2.5 at the exact density
    # the spacing is nearly square everywhere: each row holds round(n_side sqrt(rho / rho1)) particles
    _, per_row, _ = scene.rows(cfg)
    assert per_row.min() == 64 and per_row.max() == round(64 * np.sqrt(2.0))
    assert scene.mode_amplitude(cfg, pos, vel, p.mass[:n], p.rho[:n]) == pytest.approx(0.01, rel=1e-3)


def test_mode_grows_and_tracks_the_grid_reference(run_scene):
    """n_side = 32 (1543 particles) to t = 1: mass and momentum conserved, M dips then grows (as on the
    grid), and at t = 1 it lies within a factor of 2 of pyro's 32^2 grid and below the converged curve
    (default kernel and switch: Wendland C4 at eta = 2.6, Cullen-Dehnen without an alpha floor)."""
    s, out = run_scene("kelvin_helmholtz2d", "initial.n_side=32", "time.t_end=1.0", "output.snapshots=11")
    assert s["conservation"]["mass"] < 1e-14
    assert s["conservation"]["momentum"] < 1e-12
    assert s["conservation"]["energy"] < 1e-3
    series = dict((round(t, 6), m) for t, m in kh.mode_amplitude_series(out))
    assert sorted(series) == [round(0.1 * k, 6) for k in range(11)]
    assert series[0.0] == pytest.approx(0.01, rel=1e-3)
    assert s["diagnostics"]["mode_amplitude"] == pytest.approx(series[1.0], rel=1e-12)
    early_min = min(m for t, m in series.items() if t <= 0.5)
    assert early_min < 0.01                                 # the seed is not the eigenmode: M first falls
    assert series[1.0] > 2.0 * early_min                    # then the instability grows (3.7x measured)
    assert series[1.0] > series[0.8] > series[0.6]
    ref = kh.load_reference()
    grid_same_resolution = float(np.interp(1.0, ref["t"], ref["M_32"]))
    converged = float(kh.reference_amplitude(1.0))
    assert 0.5 < series[1.0] / grid_same_resolution < 1.5   # 1.23 measured (M = 0.0312 against 0.0253)
    assert series[1.0] < converged                          # not faster than the converged 0.0475 (0.66)
    assert s["diagnostics"]["mode_amplitude_reference"] == pytest.approx(converged, rel=1e-9)


def test_stored_grid_reference_is_converged_and_matches_mcnally():
    """The data file itself: its two finest pyro resolutions agree to 2%, and the finest lies within 2% of
    McNally et al.'s published Pencil Code 4096^2 curve (0.07% measured at t = 1 and 1.5)."""
    ref = kh.load_reference()
    cols = sorted(int(k[2:]) for k in ref if k.startswith("M_"))
    assert cols[-1] >= 256
    for t, published in kh.MCNALLY_PENCIL_4096.items():
        fine, coarse = (float(np.interp(t, ref["t"], ref[f"M_{n}"])) for n in (cols[-1], cols[-2]))
        assert abs(fine - coarse) < 0.02 * fine
        assert float(kh.reference_amplitude(t)) == pytest.approx(published, rel=0.02)
