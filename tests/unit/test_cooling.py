"""Primordial cooling (physics/cooling.py): the equilibrium abundances and Lambda against their physical
limits, the tables against the formulas, and the sub-cycled integration against SciPy's LSODA at four
sub-step sizes (it must converge to the ODE's solution)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pasph.physics import cooling

TABLE = cooling.CoolingTable(0.76, 5.0 / 3.0)
Y = TABLE.y


def crossing(fraction_a, fraction_b, temps):
    """The temperature where fraction_a - fraction_b changes sign (log-interpolated)."""
    d = fraction_a - fraction_b
    k = np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
    w = d[k] / (d[k] - d[k + 1])
    return 10 ** (np.log10(temps[k]) * (1 - w) + np.log10(temps[k + 1]) * w)


def test_collisional_ionisation_equilibrium_has_its_known_transitions():
    """CIE (no radiation field): hydrogen half ionised near 1.6e4 K; helium's He0/He+ and He+/He++
    transitions near 2.5e4-3e4 K and 6e4-8e4 K; every abundance in [0, its element], charge conserved."""
    temps = np.logspace(3.5, 9, 2000)
    h0, hp, he0, hep, hepp, e = cooling.equilibrium(temps, Y)
    assert np.all((h0 >= 0) & (h0 <= 1)) and np.allclose(h0 + hp, 1.0)
    assert np.allclose(he0 + hep + hepp, Y) and np.allclose(e, hp + hep + 2 * hepp)
    assert np.all(np.diff(e) >= -1e-12)                    # ionisation only rises with T
    assert 1.4e4 < crossing(hp, h0, temps) < 1.9e4
    assert 2.0e4 < crossing(hep, he0, temps) < 4.0e4
    assert 5.0e4 < crossing(hepp, hep, temps) < 1.0e5
    assert e[-1] == pytest.approx(1 + 2 * Y, rel=1e-6)     # fully ionised at 1e9 K


def test_lambda_tends_to_free_free_emission_and_has_its_peaks():
    """At 1e8-1e9 K Lambda / n_H^2 is the bremsstrahlung of the fully ionised plasma, 1.42e-27 g_ff sqrt(T)
    n_e (n_H+ + n_He+ + 4 n_He++) / n_H^2 (recombination adds under 3%); below it the hydrogen peak near
    2e4 K and the He+ shoulder near 1e5 K, with a minimum near 1e6 K; almost no cooling at 1e4 K."""
    for T in (1e8, 1e9):
        gaunt = 1.1 + 0.34 * np.exp(-(5.5 - np.log10(T)) ** 2 / 3)
        brems = 1.42e-27 * gaunt * np.sqrt(T) * (1 + 2 * Y) * (1 + 4 * Y)
        assert cooling.lambda_two_body(T, Y) == pytest.approx(brems, rel=0.03)
    temps = np.logspace(4, 8, 801)
    lam = cooling.lambda_two_body(temps, Y)
    peak = temps[np.argmax(lam)]
    assert 1.5e4 < peak < 2.5e4 and 1e-22 < lam.max() < 3e-22
    low = temps[np.argmin(np.where(temps > 2e5, lam, np.inf))]
    assert 5e5 < low < 1.5e7
    assert cooling.lambda_two_body(1e4, Y) < 1e-3 * lam.max()


def test_the_tables_follow_the_formulas():
    temps = np.logspace(2, 9, 997)
    u = cooling.u_per_kelvin(temps, Y, 5.0 / 3.0) * temps
    assert np.allclose(TABLE.t_of_u(u), temps, rtol=2e-5)
    assert np.allclose(TABLE.u_of_t(temps), u, rtol=2e-5)
    rho = 1e-25
    n_h = 0.76 * rho / cooling.M_PROTON
    direct = -n_h ** 2 * cooling.lambda_two_body(temps, Y) / rho
    mask = temps > 1.2e4              # where the rate is not ~0
    assert np.allclose(TABLE.rate(u, rho)[mask], direct[mask], rtol=5e-3)


def exact(u0, rho, seconds, floor):
    rhs = lambda _, u: np.where(u > floor, TABLE.rate(np.maximum(u, floor), rho), 0.0)      # noqa: E731
    sol = solve_ivp(rhs, (0.0, seconds), [u0], method="LSODA", rtol=1e-11, atol=1e-8 * floor)
    return max(sol.y[0, -1], floor)


def integrate(u0, rho, seconds, floor, subcycle, z=-1.0):
    out = np.empty(len(u0))
    cooling.cool(np.asarray(u0, float), np.asarray(rho, float), np.asarray(seconds, float), TABLE.X, z, floor,
                 subcycle, TABLE.log_u, TABLE.log_t, TABLE.lam, TABLE.electrons, out)
    return out


def test_the_sub_cycled_integration_converges_to_the_ode():
    """Gas from 1e5-1e7 K at 0.01-10 cm^-3 over 0.3-3 cooling times: the largest error against LSODA
    falls with each halving of the sub-step and is below 1e-3 at the default (measured: 1.5e-2, 5.4e-3,
    3.0e-4, 2.1e-5 at 0.2, 0.1, 0.05, 0.025; the worst cases end near 9e3 K, where Lambda falls steeply as
    hydrogen recombines and the cooling stalls)."""
    floor = float(TABLE.u_of_t(100.0))
    cases = [(T0, n_h, f) for T0 in (1e5, 1e6, 1e7) for n_h in (0.01, 1.0, 10.0) for f in (0.3, 3.0)]
    u0 = np.array([TABLE.u_of_t(T0) for T0, _, _ in cases])
    rho = np.array([n_h * cooling.M_PROTON / 0.76 for _, n_h, _ in cases])
    t_cool = -u0 / TABLE.rate(u0, rho)
    seconds = np.array([f for _, _, f in cases]) * t_cool
    reference = np.array([exact(u0[k], rho[k], seconds[k], floor) for k in range(len(cases))])
    errors = [np.max(np.abs(integrate(u0, rho, seconds, floor, s) / reference - 1))
              for s in (0.2, 0.1, 0.05, 0.025)]
    assert errors[0] > errors[1] > errors[2] > errors[3]
    assert errors[2] < 1e-3 and errors[0] / errors[3] > 100


def test_the_floor_holds_and_gas_below_it_is_left_alone():
    floor = float(TABLE.u_of_t(2e4))
    u0 = np.array([TABLE.u_of_t(1e6), TABLE.u_of_t(1e4)])
    out = integrate(u0, np.full(2, 1e-22), np.full(2, 1e18), floor, 0.05)
    assert out[0] == floor and out[1] == u0[1]


def test_compton_cooling_off_the_cmb():
    """In a comoving run, ionised gas above T_CMB cools also by inverse Compton scattering
    (5.41e-36 n_e (T - T_CMB) (1 + z)^4): at z = 10 and a low density it dominates."""
    u = np.array([TABLE.u_of_t(1e6)])
    rho = 1e-4 * cooling.M_PROTON / 0.76
    plain, compton = TABLE.rate(u, rho)[0], TABLE.rate(u, rho, z=10.0)[0]
    n_h = 1e-4
    e = cooling.equilibrium(1e6, Y)[5]
    expected = -5.41e-36 * n_h * e * (1e6 - cooling.T_CMB0 * 11) * 11 ** 4 / rho
    assert compton - plain == pytest.approx(expected, rel=1e-3)
    assert compton < 10 * plain < 0
