"""Noh implosion and Gresho vortex: exact solutions, scene set-up, and a short run of each."""
import json
import math

import numpy as np
import pytest

from pasph.analysis.gresho import (P_OUTSIDE, TURNOVER_TIME, azimuthal_velocity_exact, pressure_exact,
                                   vphi_l1_error)
from pasph.analysis.noh import NohSolution
from pasph.cli import load_scene, main


def _disc_integral(f, r_max, breaks, panels=20, order=20):
    """Gauss-Legendre integral of f(r) 2 pi r dr over [0, r_max], panel edges at `breaks` too."""
    nodes, weights = np.polynomial.legendre.leggauss(order)
    edges = np.unique(np.concatenate([np.linspace(0.0, r_max, panels + 1), [b for b in breaks if b < r_max]]))
    half = 0.5 * np.diff(edges)[:, None]
    r = (0.5 * (edges[:-1] + edges[1:]))[:, None] + half * nodes
    return float(np.sum(half * weights * f(r) * 2.0 * math.pi * r))


# ---- Noh exact solution -------------------------------------------------------------------------

@pytest.mark.parametrize("gamma, nu", [(5.0 / 3.0, 2), (1.4, 2), (5.0 / 3.0, 1), (5.0 / 3.0, 3), (1.2, 3)])
def test_noh_shock_satisfies_rankine_hugoniot(gamma, nu):
    sol = NohSolution(gamma, nu, rho0=1.3, v0=0.7)
    t = 0.9
    radius = float(sol.shock_radius(t))
    d = sol.shock_speed
    assert radius == pytest.approx(0.5 * (gamma - 1) * 0.7 * t, rel=1e-14)
    rho, v, p = sol.profile(np.array([radius * (1 - 1e-12), radius * (1 + 1e-12)]), t)
    # Shock frame: the shock moves out at D, so the frame velocities are v - D.
    w = v - d
    mass_flux = rho * w
    momentum_flux = rho * w * w + p
    energy_flux = rho * w * (0.5 * w * w + gamma * p / ((gamma - 1) * rho))
    np.testing.assert_allclose(mass_flux[0], mass_flux[1], rtol=1e-10)
    np.testing.assert_allclose(momentum_flux[0], momentum_flux[1], rtol=1e-10)
    np.testing.assert_allclose(energy_flux[0], energy_flux[1], rtol=1e-10)
    # Post-shock state: at rest, u = v0^2 / 2.
    assert v[0] == 0.0 and v[1] == -0.7 and p[1] == 0.0
    assert p[0] / ((gamma - 1) * rho[0]) == pytest.approx(0.5 * 0.7 ** 2, rel=1e-14)
    assert rho[0] == pytest.approx(1.3 * ((gamma + 1) / (gamma - 1)) ** nu, rel=1e-14)


def test_noh_cylindrical_values_for_gamma_five_thirds():
    sol = NohSolution(5.0 / 3.0, 2)
    assert sol.inner_density == pytest.approx(16.0, rel=1e-14)
    assert sol.inner_pressure == pytest.approx(16.0 / 3.0, rel=1e-14)
    assert float(sol.shock_radius(0.6)) == pytest.approx(0.2, rel=1e-14)
    rho, v, p = sol.profile(np.array([0.0, 0.1, 0.2, 0.3, 0.6]), 0.6)
    np.testing.assert_allclose(rho, [16, 16, 16, 1 + 0.6 / 0.3, 2.0], rtol=1e-14)
    np.testing.assert_array_equal(v, [0, 0, 0, -1, -1])
    # t = 0: the undisturbed inflow, the origin included.
    rho, v, p = sol.profile(np.array([0.0, 0.5]), 0.0)
    np.testing.assert_array_equal(rho, [1.0, 1.0])
    np.testing.assert_array_equal(v, [-1.0, -1.0])


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_noh_mass_in_a_disc_is_the_mass_that_flowed_in(gamma):
    sol = NohSolution(gamma, 2, rho0=0.8, v0=1.5)
    t = 0.7
    radius = float(sol.shock_radius(t))
    for r_out in (0.5 * radius, 1.5 * radius, 3.0):
        mass = _disc_integral(lambda r: sol.profile(r, t)[0], r_out, [radius])
        if r_out < radius:
            expected = sol.inner_density * math.pi * r_out ** 2
        else:
            expected = 0.8 * math.pi * (r_out + 1.5 * t) ** 2
        assert mass == pytest.approx(expected, rel=1e-12)


def test_noh_preshock_gas_is_a_steady_free_stream():
    """Outside the shock d(r rho)/dt = v0 d(r rho)/dr: continuity of a radial inflow at -v0."""
    sol = NohSolution(5.0 / 3.0, 2, v0=1.2)
    r, t, h = np.linspace(0.5, 1.5, 11), 0.6, 1e-5

    def r_rho(r_, t_):
        return r_ * sol.profile(r_, t_)[0]

    d_t = (r_rho(r, t + h) - r_rho(r, t - h)) / (2 * h)
    d_r = (r_rho(r + h, t) - r_rho(r - h, t)) / (2 * h)
    np.testing.assert_allclose(d_t, 1.2 * d_r, rtol=1e-7)


def test_noh_solution_rejects_bad_input():
    with pytest.raises(ValueError):
        NohSolution(1.0, 2)
    with pytest.raises(ValueError):
        NohSolution(5.0 / 3.0, 4)
    with pytest.raises(ValueError):
        NohSolution(5.0 / 3.0, 2).profile(np.array([-0.1]), 0.3)


# ---- Gresho exact solution ----------------------------------------------------------------------

def test_gresho_pressure_is_continuous_at_the_breaks():
    for r_break, value in ((0.2, 5.5), (0.4, P_OUTSIDE)):
        below, at = pressure_exact(np.array([r_break * (1 - 1e-12), r_break]))
        assert below == pytest.approx(value, abs=1e-10) and at == pytest.approx(value, abs=1e-12)
    assert P_OUTSIDE == pytest.approx(3 + 4 * math.log(2), rel=1e-15)
    assert float(pressure_exact(0.0)) == 5.0
    np.testing.assert_allclose(azimuthal_velocity_exact(np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.6])),
                               [0, 0.5, 1.0, 0.5, 0, 0], atol=1e-15)


def test_gresho_pressure_balances_the_centrifugal_force():
    r = np.concatenate([np.linspace(0.01, 0.19, 10), np.linspace(0.21, 0.39, 10), np.linspace(0.41, 0.7, 5)])
    h = 1e-4   # fourth-order central difference; every stencil stays on one branch of P(r)
    dpdr = (8 * (pressure_exact(r + h) - pressure_exact(r - h))
            - (pressure_exact(r + 2 * h) - pressure_exact(r - 2 * h))) / (12 * h)
    np.testing.assert_allclose(dpdr, 1.0 * azimuthal_velocity_exact(r) ** 2 / r, rtol=1e-9, atol=1e-10)


def test_gresho_l1_error_of_the_exact_field_is_zero_and_measures_a_perturbation():
    from pasph.scenes.gresho2d import Gresho2D

    scene, cfg = load_scene("gresho2d", ["initial.n_side=32"])
    assert isinstance(scene, Gresho2D)
    state = scene.initial_conditions(cfg)
    assert vphi_l1_error(state.pos, state.vel, scene.centre(cfg)) < 1e-14
    r = np.hypot(*(state.pos - 0.5).T)
    assert scene.velocity_error(cfg, state.pos, 1.1 * state.vel) == pytest.approx(
        0.1 * np.mean(azimuthal_velocity_exact(r)[r < 0.4]), rel=1e-12)


# ---- scenes -------------------------------------------------------------------------------------

def test_noh_scene_builds_a_radial_inflow():
    scene, cfg = load_scene("noh2d", [])
    assert scene.boundaries(cfg) == ("open", "open")
    assert cfg.hydro.gamma == pytest.approx(5.0 / 3.0) and cfg.time.t_end == 0.6
    state = scene.initial_conditions(cfg)
    assert len(state.pos) == 64 * 64
    assert state.mass.sum() == pytest.approx(4.0, rel=1e-12)          # rho0 (2L)^2
    lo, hi = scene.box(cfg)
    np.testing.assert_array_equal(lo, 0.0)
    np.testing.assert_array_equal(hi, 2.0)
    assert np.all(state.pos >= lo) and np.all(state.pos < hi)
    d = state.pos - 1.0                                                         # from the centre (L, L)
    r = np.hypot(*d.T)
    speed = np.hypot(*state.vel.T)
    np.testing.assert_allclose(speed, 1.0, rtol=1e-14)
    np.testing.assert_allclose((d * state.vel).sum(axis=1), -r, rtol=1e-12)     # along -r_hat
    np.testing.assert_allclose(state.u, 1e-6 / (2.0 / 3.0), rtol=1e-14)
    np.testing.assert_allclose(state.vel.sum(axis=0), 0.0, atol=1e-10)
    # Odd n_side: a particle sits exactly at the centre, at rest (49: the plain lattice misses it by an ulp).
    for n_side in (9, 49):
        scene, cfg = load_scene("noh2d", [f"initial.n_side={n_side}", "initial.v0=2.0", "initial.P_ambient=1e-4",
                                          "time.t_end=0.1"])
        state = scene.initial_conditions(cfg)
        at_centre = np.all(state.pos == scene.centre(cfg), axis=1)
        assert at_centre.sum() == 1 and np.all(state.vel[at_centre] == 0.0)
        np.testing.assert_allclose(np.hypot(*state.vel[~at_centre].T), 2.0, rtol=1e-14)


def test_noh_reference_mask_and_diagnostics():
    scene, cfg = load_scene("noh2d", [])
    state = scene.initial_conditions(cfg)
    pos, t = state.pos, 0.6
    # The gas edge is at L - v0 t = 0.4 on the axes; one kernel support (2 eta dx) inside it the
    # finite box still is the infinite inflow.
    r_valid = 1.0 - 0.6 - 2 * cfg.kernel.eta * (2.0 / 64)
    assert scene.comparison_radius(cfg) == pytest.approx(r_valid, rel=1e-14)
    assert scene.comparison_radius(cfg, 0.01) == 0.5
    mask = scene.comparison_mask(cfg, pos)
    r = np.hypot(*(pos - 1.0).T)
    np.testing.assert_array_equal(mask, r < r_valid)
    ref = scene.reference(cfg, t, pos)
    assert ref["rho"].shape == (len(pos),) and ref["vel"].shape == pos.shape
    inside = r <= 0.2
    np.testing.assert_allclose(ref["rho"][inside], 16.0)
    np.testing.assert_allclose(ref["P"][inside], 16.0 / 3.0)
    np.testing.assert_array_equal(ref["vel"][inside], 0.0)
    np.testing.assert_allclose(ref["rho"][~inside], 1 + 0.6 / r[~inside])
    np.testing.assert_allclose(ref["P"][~inside], 1e-6 * ref["rho"][~inside] ** (5.0 / 3.0))
    np.testing.assert_allclose(scene.profile_velocity(cfg, pos, ref["vel"])[~inside], -1.0)
    prof = scene.reference_profile(cfg, t, np.array([0.1, 0.3]))
    np.testing.assert_allclose(prof["rho"], [16.0, 3.0])
    np.testing.assert_allclose(prof["v"], [0.0, -1.0])
    # Diagnostics on the exact fields: no wall heating, no pre-shock heating.
    u_exact = ref["P"] / ((cfg.hydro.gamma - 1) * ref["rho"])
    assert scene.origin_density_deficit(cfg, t, pos, ref["rho"]) == pytest.approx(0.0, abs=1e-14)
    assert scene.origin_density_deficit(cfg, t, pos, 0.75 * ref["rho"]) == pytest.approx(0.25, rel=1e-12)
    assert scene.preshock_heated(cfg, t, pos, u_exact, ref["rho"]) == 0
    hot = u_exact.copy()
    band = (r > 0.2 + 2 * 2.0 / 64) & (r < r_valid)
    hot[band] *= 11.0
    assert band.sum() > 50
    assert scene.preshock_heated(cfg, t, pos, hot, ref["rho"]) == band.sum()


def test_noh_validate_keeps_the_shock_inside_the_valid_region():
    from pasph.core.config import ConfigError

    load_scene("noh2d", ["time.t_end=0.64"])
    with pytest.raises(ConfigError, match="time.t_end"):
        load_scene("noh2d", ["time.t_end=0.66"])
    load_scene("noh2d", ["time.t_end=1.2", "initial.half_width=2.0", "initial.n_side=128"])
    with pytest.raises(ConfigError, match="initial.n_side"):
        load_scene("noh2d", ["initial.n_side=4"])


def test_gresho_scene_builds_the_vortex():
    scene, cfg = load_scene("gresho2d", [])
    assert cfg.time.t_end == pytest.approx(TURNOVER_TIME) and TURNOVER_TIME == pytest.approx(2 * math.pi * 0.2)
    assert scene.boundaries(cfg) == ("periodic", "periodic")
    state = scene.initial_conditions(cfg)
    n = 64 * 64
    assert len(state.pos) == n
    assert state.mass.sum() == pytest.approx(1.0, rel=1e-12)
    momentum = (state.mass[:, None] * state.vel).sum(axis=0)
    assert np.all(np.abs(momentum) < 1e-14 * (state.mass * np.hypot(*state.vel.T)).sum())
    d = state.pos - 0.5                                                         # from the centre
    r = np.hypot(*d.T)
    np.testing.assert_allclose((d * state.vel).sum(axis=1), 0.0, atol=1e-15)   # purely azimuthal
    np.testing.assert_allclose(scene.profile_velocity(cfg, state.pos, state.vel), azimuthal_velocity_exact(r),
                               atol=1e-14)
    np.testing.assert_allclose(state.u, pressure_exact(r) / (2.0 / 3.0), rtol=1e-14)
    ref = scene.reference(cfg, 3.7, state.pos)                # stationary: the same at any t
    np.testing.assert_allclose(ref["vel"], state.vel, atol=1e-15)
    np.testing.assert_array_equal(ref["rho"], 1.0)
    np.testing.assert_allclose(ref["P"], pressure_exact(r), rtol=1e-15)
    np.testing.assert_array_equal(scene.core_mask(cfg, state.pos), r < 0.2)
    prof = scene.reference_profile(cfg, 0.5, np.array([0.1, 0.3, 0.45]))
    np.testing.assert_allclose(prof["v"], [0.5, 0.5, 0.0], atol=1e-15)


# ---- end to end ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["noh2d", "gresho2d"])
def test_short_run(name, tmp_path):
    rc = main(["run", name, "--set", "initial.n_side=24", "--set", "time.t_end=0.05",
               "--set", "output.snapshots=2", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_particles"] == 24 * 24 and summary["final_time"] == pytest.approx(0.05)
    assert summary["n_steps"] > 0
    assert all(math.isfinite(v) for v in summary["errors"].values())
    assert summary["conservation"]["mass"] < 1e-12
