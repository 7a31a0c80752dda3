"""1D pancake reference: the hydro scheme on Sod, the exact Zel'dovich phase, convergence after the
caustic, block steps against one global step, and conservation."""
import math

import numpy as np
import pytest

from pasph.analysis import plane_wave
from pasph.analysis.pancake_reference import (cosmic_time, gas_energy, run_pancake_reference, scale_factor,
                                              sod_test, zeldovich)
from pasph.analysis.riemann import riemann_profile

A_C = 1.0 / 7.0
A_I = 1.0 / 28.0
SOD = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))


def _sod_l1(res):
    rho_exact, _, _ = riemann_profile(res["x"], 0.2, 0.5, *SOD, 1.4)
    return float(np.sum(np.abs(res["rho"] - rho_exact) * np.diff(res["x_faces"])))


# ---- 1. the hydro scheme alone ------------------------------------------------------------------

@pytest.mark.parametrize("uniform", [False, True])
def test_sod_density_error_is_small_and_first_order(uniform):
    # Measured: L1(rho) = 2.64e-3 (200 cells), 1.33e-3 (400), 6.7e-4 (800), both step modes.
    coarse, fine = (_sod_l1(sod_test(n, uniform=uniform)) for n in (200, 400))
    assert fine < 2e-3
    assert fine < 0.6 * coarse


def test_sod_conserves_gas_energy():
    # Measured: |dE/E| = 1.1e-5 (block steps), 3.1e-6 (one global step), 400 cells.
    for uniform in (False, True):
        res = sod_test(400, uniform=uniform)
        assert abs(res["E1"] - res["E0"]) < 1e-4 * res["E0"]


# ---- 2. before the caustic: the exact Zel'dovich solution ---------------------------------------

def test_zeldovich_agrees_with_the_plane_wave_module():
    q = np.linspace(-0.5, 0.5, 101)
    a = 0.7 * A_C
    x, v, rho = zeldovich(q, a, A_C)
    amp = a / A_C
    np.testing.assert_allclose(x, plane_wave.positions(q, amp), atol=1e-15)
    np.testing.assert_allclose(rho, plane_wave.density(q, amp, 1.0), rtol=1e-14)
    # v = a dx/dt = a (dA/dt) dx/dA with A = a / a_c, da/dt = a^-1/2 (EdS, H0 = 1)
    np.testing.assert_allclose(v, math.sqrt(a) / A_C * plane_wave.velocity(q, amp), atol=1e-15)


def test_before_the_caustic_gas_and_dark_matter_follow_zeldovich():
    # Measured (1024 cells, 4096 sheets, a = 0.9 a_c), relative to the displacement amplitude
    # A/k and the velocity amplitude a^1/2/(a_c k): gas x 3.6e-8, v 1.4e-7, rho 1.1e-6 (pointwise);
    # dark matter x 3.1e-7, v 6.7e-7; u within 6.6e-4 of the adiabat.
    res = run_pancake_reference(0.9 * A_C, n_cells=1024, n_sheets=4096)
    a = res["a"]
    x_amp, v_amp = (a / A_C) / (2 * math.pi), math.sqrt(a) / A_C / (2 * math.pi)
    xf, vf, _ = zeldovich(res["q_faces"], a, A_C)
    assert np.max(np.abs(res["x_faces"] - xf)) < 1e-5 * x_amp
    assert np.max(np.abs(res["v_faces"] - vf)) < 1e-5 * v_amp
    rho_exact = np.diff(res["q_faces"]) / np.diff(xf)          # cell means of 1 / (1 - A cos kq)
    assert np.max(np.abs(res["rho"] / rho_exact - 1.0)) < 1e-4
    assert res["rho"][0] > 9.0                                 # the plane is ten times the mean
    xd, vd, _ = zeldovich(res["q_dm"], a, A_C)
    assert np.max(np.abs(res["x_dm"] - xd)) < 1e-4 * x_amp
    assert np.max(np.abs(res["v_dm"] - vd)) < 1e-4 * v_amp
    assert np.max(np.abs(res["u"] / res["u_adiabatic"] - 1.0)) < 2e-3
    assert math.isnan(res["x_shock"]) and math.isnan(res["x_shock_mid"])


# ---- 3. after the caustic: convergence ----------------------------------------------------------

@pytest.fixture(scope="module")
def converged():
    """a = 1.5 a_c at 1024 and 2048 cells (about 1 s and 3 s)."""
    return (run_pancake_reference(1.5 * A_C, n_cells=1024, n_sheets=4096),
            run_pancake_reference(1.5 * A_C, n_cells=2048, n_sheets=8192))


def _preshock_cell(res):
    """Width of the coarse cell just outside the shock foot."""
    i = np.searchsorted(res["x_faces"], res["x_shock"])
    return res["x_faces"][i + 1] - res["x_faces"][i]


def test_shock_position_converges(converged):
    # Measured: mid 0.019663 (1024) vs 0.019613 (2048): 0.09 of the coarse preshock cell (5.3e-4);
    # foot 0.020596 vs 0.020181: 0.78 cells (1.45 against 4096 cells), the foot ~1.8 preshock cells ahead.
    coarse, fine = converged
    dx = _preshock_cell(coarse)
    assert 0.01 < fine["x_shock_mid"] < 0.03
    assert abs(coarse["x_shock_mid"] - fine["x_shock_mid"]) < 0.25 * dx
    assert abs(coarse["x_shock"] - fine["x_shock"]) < 2.0 * dx
    for res in converged:
        assert res["x_shock_mid"] < res["x_shock"] < res["x_shock_mid"] + 3.0 * _preshock_cell(res)


def test_postshock_profiles_converge(converged):
    # Measured: L1 of log u 3.0e-4 and of log rho 4.9e-4 (x < 0.9 x_shock_mid), 1024 vs 2048 cells
    # (4.2e-4 and 7.2e-4 against 4096).
    coarse, fine = converged
    inside = coarse["x"] < 0.9 * coarse["x_shock_mid"]
    w = np.diff(coarse["x_faces"])[inside]
    for key in ("u", "rho"):
        other = np.interp(coarse["x"][inside], fine["x"], np.log(fine[key]))
        l1 = np.sum(np.abs(np.log(coarse[key][inside]) - other) * w) / np.sum(w)
        assert l1 < 3e-3, key
    heated = coarse["u"][inside] / coarse["u_adiabatic"][inside]
    assert np.median(heated) > 1e5                # shocked gas (but for a cold core at the plane)


def test_preshock_gas_stays_adiabatic(converged):
    # Measured: max |u / u_adiabatic - 1| = 1.0e-5 (1024), 2.5e-6 (2048) outside the shock foot.
    for res in converged:
        outside = res["x"] > res["x_shock"] + 3.0 * _preshock_cell(res)
        assert outside.sum() > 0.4 * len(res["x"])      # about half the gas is not yet shocked
        assert np.max(np.abs(res["u"][outside] / res["u_adiabatic"][outside] - 1.0)) < 0.01


def test_block_steps_agree_with_one_global_step():
    # Measured (128 cells, a = 1.5 a_c): shock mid 0.0205286 vs 0.0205248, interfaces within 5e-6,
    # mean |d log u| 2.3e-3 in the shocked gas.
    block, single = (run_pancake_reference(1.5 * A_C, n_cells=128, n_sheets=512, uniform=u)
                     for u in (False, True))
    assert single["kicks"] > 10 * block["kicks"]
    assert abs(block["x_shock_mid"] - single["x_shock_mid"]) < 1e-4
    assert np.max(np.abs(block["x_faces"] - single["x_faces"])) < 1e-4
    inside = block["x"] < 0.9 * block["x_shock_mid"]
    assert np.mean(np.abs(np.log(block["u"][inside] / single["u"][inside]))) < 1e-2


# ---- 4. conservation ----------------------------------------------------------------------------

def test_gas_mass_is_exact_and_cells_stay_ordered(converged):
    for res in converged:
        assert res["x_faces"][0] == 0.0 and res["x_faces"][-1] == 0.5
        assert np.all(np.diff(res["x_faces"]) > 0.0)
        assert math.isclose(np.sum(res["rho"] * 0.5 * np.diff(res["x_faces"])), 0.25, rel_tol=1e-12)
        assert np.all((res["x_dm"] >= 0.0) & (res["x_dm"] <= 0.5))


@pytest.mark.parametrize("uniform, tol", [(True, 1e-8), (False, 1e-3)])
def test_cold_collision_without_gravity_or_expansion_conserves_energy(uniform, tol):
    # The Zel'dovich velocities coast into the plane (a = 1, no gravity) and shock there.
    # Measured |dE/E| (256 cells): 4e-10 with one global step, 3.4e-4 with block steps.
    a_end = float(scale_factor(cosmic_time(A_I) + 0.8))
    start, end = (run_pancake_reference(a, n_cells=256, n_sheets=64, gravity=False, cosmology=False,
                                        uniform=uniform) for a in (A_I, a_end))
    assert end["x_shock_mid"] > 0.01                         # a strong shock has formed
    e0, e1 = gas_energy(start), gas_energy(end)
    assert abs(e1 - e0) < tol * e0


def test_bad_input_is_rejected():
    with pytest.raises(ValueError):
        run_pancake_reference(0.5 * A_I)
    with pytest.raises(ValueError):
        run_pancake_reference(A_C, n_cells=1)
