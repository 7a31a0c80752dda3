"""Exact Riemann solver: Toro's tabulated star states, jump conditions, fans, periodic boxes."""

import math

import numpy as np
import pytest

from pasph.analysis.riemann import riemann_profile, sample, sod_periodic_profile, solve_star

GAMMA = 1.4
SOD = ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))

# Toro (2009) Table 4.2 initial data and Table 4.3 exact star states
# (p*, u*, rho*_L, rho*_R), gamma = 1.4, as printed (strings keep the digits).
TORO = {
    1: (SOD, ("0.30313", "0.92745", "0.42632", "0.26557")),
    2: (((1.0, -2.0, 0.4), (1.0, 2.0, 0.4)), ("0.00189", "0.00000", "0.02185", "0.02185")),
    3: (((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01)), ("460.894", "19.5975", "0.57506", "5.99924")),
    4: (((1.0, 0.0, 0.01), (1.0, 0.0, 100.0)), ("46.0950", "-6.19633", "5.99242", "0.57511")),
}


def _star_densities(left, right, gamma):
    """Densities just left and right of the contact, from the sampled solution."""
    _, u_star = solve_star(left, right, gamma)
    eps = 1e-9 * max(1.0, abs(u_star))
    rho, _, _ = sample(np.array([u_star - eps, u_star + eps]), left, right, gamma)
    return rho


def _toro_states(test):
    """Initial states of a Toro test.  Test 5 collides the right shock of test 3
    with the left shock of test 4: its Table 4.2 data are the rounded star states
    of those tests, and Table 4.3 is reproduced only from the unrounded ones."""
    if test != 5:
        return TORO[test][0]
    (l3, r3), (l4, r4) = TORO[3][0], TORO[4][0]
    p3, u3 = solve_star(l3, r3, GAMMA)
    p4, u4 = solve_star(l4, r4, GAMMA)
    return (_star_densities(l3, r3, GAMMA)[1], u3, p3), (_star_densities(l4, r4, GAMMA)[0], u4, p4)


@pytest.mark.parametrize("test, expected", [
    *((n, TORO[n][1]) for n in TORO),
    (5, ("1691.64", "8.68975", "14.2823", "31.0426")),
])
def test_toro_star_states(test, expected):
    left, right = _toro_states(test)
    p_star, u_star = solve_star(left, right, GAMMA)
    rho_l, rho_r = _star_densities(left, right, GAMMA)
    for value, printed in zip((p_star, u_star, rho_l, rho_r), expected):
        half_unit = 0.5 * 10.0 ** -len(printed.split(".")[1])
        assert abs(value - float(printed)) <= half_unit, (value, printed)


def test_toro_test5_printed_inputs_agree_closely():
    p_star, u_star = solve_star((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), GAMMA)
    assert p_star == pytest.approx(1691.64, rel=1e-5)
    assert u_star == pytest.approx(8.68975, rel=1e-5)


def test_star_state_is_converged():
    """p* solves f(p*) = 0 to round-off: both waves give the same u*."""
    (rho_l, u_l, p_l), (rho_r, u_r, p_r) = TORO[3][0]
    p_star, u_star = solve_star(*TORO[3][0], GAMMA)
    # Left rarefaction (isentropic) and right shock (Rankine-Hugoniot) velocity jumps.
    a_l = math.sqrt(GAMMA * p_l / rho_l)
    u_from_left = u_l - 2 * a_l / (GAMMA - 1) * ((p_star / p_l) ** ((GAMMA - 1) / (2 * GAMMA)) - 1)
    b = (GAMMA - 1) / (GAMMA + 1) * p_r
    u_from_right = u_r + (p_star - p_r) * math.sqrt(2 / ((GAMMA + 1) * rho_r) / (p_star + b))
    assert u_from_left == pytest.approx(u_star, rel=1e-12)
    assert u_from_right == pytest.approx(u_star, rel=1e-12)


def _fluxes(rho, u, p, s, gamma):
    """Mass, momentum and energy fluxes in the frame moving with speed s."""
    w = u - s
    return np.array([rho * w, rho * w * w + p, rho * w * (0.5 * w * w + gamma * p / ((gamma - 1) * rho))])


SHOCKS = [  # (test, gamma, side of the shock)
    (1, GAMMA, "right"), (1, 5.0 / 3.0, "right"), (3, GAMMA, "right"),
    (4, GAMMA, "left"), (5, GAMMA, "left"), (5, GAMMA, "right"),
]


@pytest.mark.parametrize("test, gamma, side", SHOCKS)
def test_rankine_hugoniot_across_sampled_shock(test, gamma, side):
    left, right = _toro_states(test)
    p_star, u_star = solve_star(left, right, gamma)
    rho_star = _star_densities(left, right, gamma)[0 if side == "left" else 1]
    pre = left if side == "left" else right
    post = (rho_star, u_star, p_star)
    assert p_star > pre[2]
    # Shock speed from mass conservation; then momentum and energy must balance too.
    s = (post[0] * post[1] - pre[0] * pre[1]) / (post[0] - pre[0])
    np.testing.assert_allclose(_fluxes(*post, s, gamma), _fluxes(*pre, s, gamma),
                               rtol=1e-10, atol=1e-10 * pre[2])
    # The sampled solution jumps exactly there.
    eps = 1e-9 * max(1.0, abs(s))
    inner, outer = (s + eps, s - eps) if side == "left" else (s - eps, s + eps)
    sampled = np.array(sample(np.array([inner, outer]), left, right, gamma))
    np.testing.assert_allclose(sampled[:, 0], post, rtol=1e-12)
    np.testing.assert_allclose(sampled[:, 1], pre, rtol=1e-12)


VACUUM = ((1.0, -5.0, 0.4), (1.0, 5.0, 0.4))  # u_R - u_L = 10 > 2 (a_L + a_R) / (gamma - 1)

FANS = [  # (left, right, gamma, side of the rarefaction, generates vacuum)
    (*SOD, GAMMA, "left", False), (*SOD, 5.0 / 3.0, "left", False),
    (*TORO[2][0], GAMMA, "left", False), (*TORO[2][0], GAMMA, "right", False),
    (*TORO[3][0], GAMMA, "left", False), (*TORO[4][0], GAMMA, "right", False),
    (*VACUUM, GAMMA, "left", True), (*VACUUM, GAMMA, "right", True),
]


@pytest.mark.parametrize("left, right, gamma, side, vacuum", FANS)
def test_rarefaction_fan_is_isentropic(left, right, gamma, side, vacuum):
    sign = -1.0 if side == "left" else 1.0
    rho0, u0, p0 = left if side == "left" else right
    a0 = math.sqrt(gamma * p0 / rho0)
    head = u0 + sign * a0
    if vacuum:
        tail = u0 - sign * 2 * a0 / (gamma - 1)
    else:
        p_star, u_star = solve_star(left, right, gamma)
        tail = u_star + sign * a0 * (p_star / p0) ** ((gamma - 1) / (2 * gamma))
    xi = np.linspace(head, tail, 201)[1:-1]
    rho, u, p = sample(xi, left, right, gamma)
    a = np.sqrt(gamma * p / rho)
    np.testing.assert_allclose(p / rho ** gamma, p0 / rho0 ** gamma, rtol=1e-12)
    # The Riemann invariant across the fan is constant and the characteristics are straight.
    invariant = u0 - sign * 2 * a0 / (gamma - 1)
    np.testing.assert_allclose(u - sign * 2 * a / (gamma - 1), invariant, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u + sign * a, xi, rtol=1e-12, atol=1e-12)
    # The fan joins the outer state at its head and the star state (or vacuum) at its tail.
    eps = 1e-9
    outer = np.array(sample(np.array([head + sign * eps]), left, right, gamma))[:, 0]
    np.testing.assert_allclose(outer, (rho0, u0, p0), rtol=1e-12)
    rho_t, u_t, p_t = np.array(sample(np.array([tail - sign * 1e-7, tail + sign * 1e-7]), left, right, gamma))
    np.testing.assert_allclose(rho_t[0], rho_t[1], rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(u_t[0], u_t[1], atol=1e-6)
    np.testing.assert_allclose(p_t[0], p_t[1], rtol=1e-5, atol=1e-12)


def test_vacuum_generation():
    left, right = VACUUM
    a = math.sqrt(GAMMA * 0.4)
    front = -5.0 + 2 * a / (GAMMA - 1)  # left front; the right one is its mirror image
    xi = np.linspace(-front, front, 11)[1:-1]
    rho, u, p = sample(xi, left, right, GAMMA)
    assert np.all(rho == 0.0) and np.all(p == 0.0)
    np.testing.assert_array_equal(u, xi)
    with pytest.raises(ValueError, match="vacuum"):
        solve_star(left, right, GAMMA)


@pytest.mark.parametrize("left, right, gamma", [
    ((0.0, 0.0, 1.0), (0.125, 0.0, 0.1), GAMMA),
    ((1.0, 0.0, 1.0), (0.125, 0.0, -0.1), GAMMA),
    ((1.0, 0.0, 0.0), (0.125, 0.0, 0.1), GAMMA),
    ((1.0, math.nan, 1.0), (0.125, 0.0, 0.1), GAMMA),
    ((1.0, 0.0), (0.125, 0.0, 0.1), GAMMA),
    (*SOD, 1.0),
    (*SOD, 0.5),
])
def test_unphysical_input_raises(left, right, gamma):
    with pytest.raises(ValueError):
        solve_star(left, right, gamma)
    with pytest.raises(ValueError):
        sample(np.zeros(3), left, right, gamma)
    with pytest.raises(ValueError):
        riemann_profile(np.zeros(3), 0.0, 0.5, left, right, gamma)


def test_riemann_profile_scaling_and_initial_step():
    x = np.linspace(0.0, 1.0, 101)
    t = 0.2
    np.testing.assert_array_equal(np.array(riemann_profile(x, t, 0.5, *SOD, GAMMA)),
                                  np.array(sample((x - 0.5) / t, *SOD, GAMMA)))
    rho, u, p = riemann_profile(x, 0.0, 0.5, *SOD, GAMMA)
    np.testing.assert_array_equal(rho, np.where(x < 0.5, 1.0, 0.125))
    np.testing.assert_array_equal(u, 0.0)
    np.testing.assert_array_equal(p, np.where(x < 0.5, 1.0, 0.1))
    with pytest.raises(ValueError):
        riemann_profile(x, -0.1, 0.5, *SOD, GAMMA)


def test_sample_keeps_shape():
    xi = np.linspace(-2.0, 2.0, 12).reshape(3, 4)
    rho, u, p = sample(xi, *SOD, GAMMA)
    assert rho.shape == u.shape == p.shape == (3, 4)
    np.testing.assert_array_equal(rho.ravel(), sample(xi.ravel(), *SOD, GAMMA)[0])
    assert np.shape(sample(0.3, *SOD, GAMMA)[0]) == ()


# Sod in the periodic box [0, 1): dense gas on [0, 0.5), interfaces at 0.5 and 0 == 1.
S_SHOCK = 1.7521557320  # Sod shock speed (Toro 2009, sec. 4.3.3 test 1)
T_MEET = 0.25 / S_SHOCK  # the two shocks meet at x = 0.75; the rarefaction heads later


def _nearest_interface_solution(x, t):
    """Each point takes the solution of the nearest interface (valid for states at rest)."""
    x = np.mod(x, 1.0)
    near_mid = (x >= 0.25) & (x < 0.75)
    sol_mid = riemann_profile(x, t, 0.5, *SOD, GAMMA)
    s = np.where(x >= 0.75, x - 1.0, x)  # position relative to the interface at 0 == 1
    sol_edge = riemann_profile(s, t, 0.0, SOD[1], SOD[0], GAMMA)
    return np.array([np.where(near_mid, a, b) for a, b in zip(sol_mid, sol_edge)])


@pytest.mark.parametrize("t", [0.0, 0.05, 0.1, 0.99 * T_MEET])
def test_periodic_sod_is_mirror_symmetric(t):
    d = np.linspace(0.0, 0.25, 251)[:-1]
    for centre in (0.25, 0.75):
        rho_p, u_p, p_p = sod_periodic_profile(centre + d, t, 0.0, 1.0, 0.5, *SOD, GAMMA)
        rho_m, u_m, p_m = sod_periodic_profile(centre - d, t, 0.0, 1.0, 0.5, *SOD, GAMMA)
        np.testing.assert_allclose(rho_p, rho_m, rtol=1e-12)
        np.testing.assert_allclose(u_p, -u_m, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p_p, p_m, rtol=1e-12)
    x = np.linspace(0.0, 1.0, 401)[:-1]
    periodic = np.array(sod_periodic_profile(x, t, 0.0, 1.0, 0.5, *SOD, GAMMA))
    np.testing.assert_allclose(periodic, _nearest_interface_solution(x, t), rtol=1e-12, atol=1e-12)
    # Positions are wrapped periodically.
    np.testing.assert_allclose(np.array(sod_periodic_profile(x + 3.0, t, 0.0, 1.0, 0.5, *SOD, GAMMA)),
                               periodic, rtol=1e-12)


def test_periodic_sod_matches_single_interface_near_it():
    t = 0.1
    x = np.linspace(0.3, 0.7, 101)
    np.testing.assert_allclose(np.array(sod_periodic_profile(x, t, 0.0, 1.0, 0.5, *SOD, GAMMA)),
                               np.array(riemann_profile(x, t, 0.5, *SOD, GAMMA)), rtol=1e-12, atol=1e-12)


def test_periodic_sod_raises_once_fans_overlap():
    x = np.linspace(0.0, 1.0, 11)
    sod_periodic_profile(x, T_MEET * (1 - 1e-9), 0.0, 1.0, 0.5, *SOD, GAMMA)
    with pytest.raises(ValueError, match="meet"):
        sod_periodic_profile(x, T_MEET * (1 + 1e-9), 0.0, 1.0, 0.5, *SOD, GAMMA)
    # An off-centre interface in a shifted box: the shocks now meet first in the
    # narrow low-density region, at t = 0.1 / S_SHOCK.
    sod_periodic_profile(x, 0.99 * 0.1 / S_SHOCK, -1.0, 0.0, -0.2, *SOD, GAMMA)
    with pytest.raises(ValueError, match="meet"):
        sod_periodic_profile(x, 1.01 * 0.1 / S_SHOCK, -1.0, 0.0, -0.2, *SOD, GAMMA)


def test_periodic_box_with_moving_gas_uses_gap_not_midpoint():
    """Sod advected at u = 2: by t = 0.1 the shock from x = 0.5 (at 0.875) is past the
    midpoint 0.75, yet the superposition still equals each single-interface solution."""
    left, right = (1.0, 2.0, 1.0), (0.125, 2.0, 0.1)
    t = 0.1
    x_a = np.linspace(0.55, 0.95, 81)
    np.testing.assert_allclose(np.array(sod_periodic_profile(x_a, t, 0.0, 1.0, 0.5, left, right, GAMMA)),
                               np.array(riemann_profile(x_a, t, 0.5, left, right, GAMMA)), rtol=1e-12, atol=1e-12)
    assert sample(np.array([(0.87 - 0.5) / t]), left, right, GAMMA)[0][0] > 0.2  # shocked gas beyond 0.75
    x_b = np.linspace(0.96, 1.4, 89)  # around the interface at 1 == 0, given unwrapped
    np.testing.assert_allclose(np.array(sod_periodic_profile(x_b, t, 0.0, 1.0, 0.5, left, right, GAMMA)),
                               np.array(riemann_profile(x_b, t, 1.0, right, left, GAMMA)), rtol=1e-12, atol=1e-12)


def test_vacuum_profile_is_the_limit_of_a_near_vacuum_riemann_problem():
    from pasph.analysis.riemann import riemann_profile, vacuum_profile
    gamma, t = 5.0 / 3.0, 0.1
    x = np.linspace(0.5, 1.6, 500)
    rho, u, p = vacuum_profile(x, t, 1.0, (1.0, 0.0, 1.0), gamma)
    r_rho, r_u, r_p = riemann_profile(x, t, 1.0, (1.0, 0.0, 1.0), (1e-12, 0.0, 1e-18), gamma)
    c0 = np.sqrt(gamma)
    inside = x < 1.0 + 0.95 * 2.0 * c0 * t / (gamma - 1.0)
    assert np.max(np.abs(rho - r_rho)) < 1e-3
    assert np.max(np.abs(u - r_u)[inside]) < 1e-2 and np.max(np.abs(p - r_p)) < 1e-3
    assert np.all(rho[x > 1.0 + 2.0 * c0 * t / (gamma - 1.0)] == 0.0)
    assert rho[0] == 1.0 and p[0] == 1.0 and u[0] == 0.0
