"""Exact Riemann solver for the 1D Euler equations of an ideal gas (Toro 2009, ch. 4).

Reference solution for shock-tube tests (Sod, Toro's tests 1-5, periodic Sod
boxes).  A state is a ``(rho, u, p)`` tuple; ``gamma`` is any ratio of specific
heats > 1.  The star pressure is found by Newton iteration on Toro's pressure
function f(p) = f_L(p) + f_R(p) + u_R - u_L (Toro eqs. 4.5-4.7, 4.37), and
the self-similar solution is sampled following Toro sec. 4.5.  Initial states
that generate vacuum (u_R - u_L >= 2 (a_L + a_R) / (gamma - 1), Toro eq. 4.82)
are sampled as two rarefactions bounded by vacuum fronts (Toro sec. 4.6).

Only the left-facing wave is coded: the right-facing wave is the left-facing
wave of the mirrored problem (x -> -x, u -> -u).
"""

import math

import numpy as np

_REL_TOL = 1e-12
_MAX_NEWTON = 100


def _check_gamma(gamma):
    gamma = float(gamma)
    if not (math.isfinite(gamma) and gamma > 1.0):
        raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
    return gamma


def _state(state, side):
    """Validate one (rho, u, p) state; return it as floats."""
    try:
        rho, u, p = (float(q) for q in state)
    except (TypeError, ValueError):
        raise ValueError(f"{side} state must be a (rho, u, p) triple of numbers, got {state!r}") from None
    if not all(math.isfinite(q) for q in (rho, u, p)):
        raise ValueError(f"{side} state {state!r} is not finite")
    if rho <= 0.0 or p <= 0.0:
        raise ValueError(f"unphysical {side} state {state!r}: density and pressure must be > 0")
    return rho, u, p


def _sound_speed(rho, p, gamma):
    return math.sqrt(gamma * p / rho)


def _wave_function(p, rho, pk, gamma):
    """Toro's f_K(p) and its derivative for the wave between state K and the star region."""
    if p > pk:  # shock, Toro eq. 4.6 / 4.37
        a_k = 2.0 / ((gamma + 1.0) * rho)
        b_k = (gamma - 1.0) / (gamma + 1.0) * pk
        s = math.sqrt(a_k / (p + b_k))
        return (p - pk) * s, s * (1.0 - 0.5 * (p - pk) / (p + b_k))
    a = _sound_speed(rho, pk, gamma)  # rarefaction, Toro eq. 4.7 / 4.37
    ratio = p / pk
    f = 2.0 * a / (gamma - 1.0) * (ratio ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)
    return f, ratio ** (-(gamma + 1.0) / (2.0 * gamma)) / (rho * a)


def _star(left, right, gamma):
    """(p_star, u_star_left, u_star_right): the two velocities differ only for vacuum."""
    rho_l, u_l, p_l = left
    rho_r, u_r, p_r = right
    a_l = _sound_speed(rho_l, p_l, gamma)
    a_r = _sound_speed(rho_r, p_r, gamma)
    du = u_r - u_l
    if du >= 2.0 * (a_l + a_r) / (gamma - 1.0):  # vacuum generation, Toro eq. 4.82
        return 0.0, u_l + 2.0 * a_l / (gamma - 1.0), u_r - 2.0 * a_r / (gamma - 1.0)
    # Two-rarefaction guess (Toro eq. 4.46): exact if both waves are rarefactions.
    # f is increasing and concave, so Newton then converges monotonically from
    # below; a step to p <= 0 is replaced by a cut of the current iterate.
    z = (gamma - 1.0) / (2.0 * gamma)
    p = ((a_l + a_r - 0.5 * (gamma - 1.0) * du) / (a_l / p_l ** z + a_r / p_r ** z)) ** (1.0 / z)
    for _ in range(_MAX_NEWTON):
        f_l, df_l = _wave_function(p, rho_l, p_l, gamma)
        f_r, df_r = _wave_function(p, rho_r, p_r, gamma)
        p_new = p - (f_l + f_r + du) / (df_l + df_r)
        if p_new <= 0.0:
            p_new = 0.1 * p
        converged = abs(p_new - p) <= _REL_TOL * 0.5 * (p_new + p)
        p = p_new
        if converged:
            break
    else:
        raise RuntimeError(f"Newton iteration for p_star did not converge for {left}, {right}")
    f_l, _ = _wave_function(p, rho_l, p_l, gamma)
    f_r, _ = _wave_function(p, rho_r, p_r, gamma)
    u = 0.5 * (u_l + u_r) + 0.5 * (f_r - f_l)  # Toro eq. 4.9
    return p, u, u


def solve_star(left, right, gamma):
    """Star-region pressure and velocity ``(p_star, u_star)`` of the Riemann problem.

    Raises ValueError for unphysical states and for states that generate vacuum
    (there is no star region then; :func:`sample` still handles that case).
    """
    gamma = _check_gamma(gamma)
    left, right = _state(left, "left"), _state(right, "right")
    p_star, u_l, u_r = _star(left, right, gamma)
    if u_l != u_r:
        raise ValueError(f"states {left}, {right} generate vacuum: there is no star region")
    return p_star, u_l


def _left_wave_speeds(rho, u, p, p_star, u_star, gamma):
    """(head, tail) speeds of the left-facing wave; equal for a shock (Toro eqs. 4.52, 4.55)."""
    a = _sound_speed(rho, p, gamma)
    if p_star > p:
        s = u - a * math.sqrt((gamma + 1.0) / (2.0 * gamma) * p_star / p + (gamma - 1.0) / (2.0 * gamma))
        return s, s
    a_star = a * (p_star / p) ** ((gamma - 1.0) / (2.0 * gamma))
    return u - a, u_star - a_star


def _left_wave(xi, rho, u, p, p_star, u_star, gamma):
    """Solution at xi = x/t left of the contact, across the left-facing wave (Toro sec. 4.5.1)."""
    head, tail = _left_wave_speeds(rho, u, p, p_star, u_star, gamma)
    ratio = p_star / p
    if p_star > p:
        g = (gamma - 1.0) / (gamma + 1.0)
        rho_star = rho * (ratio + g) / (g * ratio + 1.0)  # Toro eq. 4.50
    else:
        rho_star = rho * ratio ** (1.0 / gamma)  # isentropic, Toro eq. 4.53
    out_rho = np.full(xi.shape, rho)
    out_u = np.full(xi.shape, u)
    out_p = np.full(xi.shape, p)
    star = xi >= tail
    out_rho[star], out_u[star], out_p[star] = rho_star, u_star, p_star
    fan = (xi > head) & (xi < tail)
    if fan.any():  # inside the rarefaction fan, Toro eq. 4.56
        a = _sound_speed(rho, p, gamma)
        c = 2.0 / (gamma + 1.0) + (gamma - 1.0) / ((gamma + 1.0) * a) * (u - xi[fan])
        out_rho[fan] = rho * c ** (2.0 / (gamma - 1.0))
        out_u[fan] = 2.0 / (gamma + 1.0) * (a + 0.5 * (gamma - 1.0) * u + xi[fan])
        out_p[fan] = p * c ** (2.0 * gamma / (gamma - 1.0))
    return out_rho, out_u, out_p


def sample(xi, left, right, gamma):
    """Exact solution ``(rho, u, p)`` at similarity coordinates ``xi = (x - x0) / t``.

    Covers shocks and rarefactions (including the inside of the fans) on both
    sides, and vacuum generation: there rho = p = 0 and u = xi, which joins the
    two fan tails continuously (the vacuum itself has no velocity).
    """
    gamma = _check_gamma(gamma)
    left, right = _state(left, "left"), _state(right, "right")
    xi = np.asarray(xi, dtype=float)
    flat = xi.reshape(-1)
    p_star, u_star_l, u_star_r = _star(left, right, gamma)
    rho_l, u_l, p_l = _left_wave(flat, *left, p_star, u_star_l, gamma)
    mirrored = (right[0], -right[1], right[2])
    rho_r, u_r, p_r = _left_wave(-flat, *mirrored, p_star, -u_star_r, gamma)
    on_left = flat <= 0.5 * (u_star_l + u_star_r)
    rho = np.where(on_left, rho_l, rho_r)
    u = np.where(on_left, u_l, -u_r)
    p = np.where(on_left, p_l, p_r)
    vacuum = (flat > u_star_l) & (flat < u_star_r)
    u[vacuum] = flat[vacuum]
    return rho.reshape(xi.shape), u.reshape(xi.shape), p.reshape(xi.shape)


def riemann_profile(x, t, x0, left, right, gamma):
    """Solution ``(rho, u, p)`` at positions x and time t >= 0 for a discontinuity at x0.

    At t == 0 this is the initial step: ``left`` for x < x0, ``right`` for x >= x0.
    """
    x = np.asarray(x, dtype=float)
    t = float(t)
    if not t >= 0.0:
        raise ValueError(f"t must be >= 0, got {t!r}")
    if t > 0.0:
        return sample((x - x0) / t, left, right, gamma)
    _check_gamma(gamma)
    left, right = _state(left, "left"), _state(right, "right")
    on_left = x < x0
    return tuple(np.where(on_left, ql, qr) for ql, qr in zip(left, right))


def _wave_extent(left, right, gamma):
    """Slowest and fastest wave speeds (s_min, s_max) of the Riemann problem."""
    p_star, u_star_l, u_star_r = _star(left, right, gamma)
    s_min, _ = _left_wave_speeds(*left, p_star, u_star_l, gamma)
    s_max, _ = _left_wave_speeds(right[0], -right[1], right[2], p_star, -u_star_r, gamma)
    return s_min, -s_max


def sod_periodic_profile(x, t, box_lo, box_hi, x_interface, left, right, gamma):
    """Exact solution ``(rho, u, p)`` in a periodic box holding two Riemann problems.

    The box [box_lo, box_hi) holds ``left`` on [box_lo, x_interface) and ``right``
    on [x_interface, box_hi), so there are two interfaces: A at x_interface
    (left | right) and B at box_lo == box_hi (right | left).  Until the wave fans
    of A and B meet, the solution is the superposition of the two single-interface
    solutions, each used on its side of a split point chosen inside the
    undisturbed gap between the fans (the gap midpoint).  For states at rest B is
    the mirror image of A, the split points are the midpoints between the
    interfaces, and every point takes the solution of its nearest interface.
    Positions outside the box are wrapped periodically.  Raises ValueError once
    the fans overlap.
    """
    gamma = _check_gamma(gamma)
    left, right = _state(left, "left"), _state(right, "right")
    t = float(t)
    if not t >= 0.0:
        raise ValueError(f"t must be >= 0, got {t!r}")
    if not box_lo < x_interface < box_hi:
        raise ValueError(f"need box_lo < x_interface < box_hi, got {box_lo}, {x_interface}, {box_hi}")
    length = box_hi - box_lo
    a_min, a_max = _wave_extent(left, right, gamma)
    b_min, b_max = _wave_extent(right, left, gamma)
    # Undisturbed gaps: in the left state (B's fastest vs A's slowest wave) and
    # in the right state (A's fastest vs B's slowest wave); each closes linearly in t.
    gaps = ((x_interface - box_lo, a_min - b_max), (box_hi - x_interface, b_min - a_max))
    t_meet = min((gap / -rate for gap, rate in gaps if rate < 0.0), default=math.inf)
    if t > t_meet:
        raise ValueError(f"t = {t} is too late: the wave fans of the two interfaces meet at t = {t_meet:.6g}")
    split_lo = 0.5 * (box_lo + b_max * t + x_interface + a_min * t)
    split_hi = 0.5 * (x_interface + a_max * t + box_hi + b_min * t)
    # Unwrap positions onto [split_lo, split_lo + length): A owns [split_lo, split_hi),
    # B (located at box_hi in this frame) owns the rest.
    xw = split_lo + np.mod(np.asarray(x, dtype=float) - split_lo, length)
    near_a = xw < split_hi
    sol_a = riemann_profile(xw, t, x_interface, left, right, gamma)
    sol_b = riemann_profile(xw, t, box_hi, right, left, gamma)
    return tuple(np.where(near_a, qa, qb) for qa, qb in zip(sol_a, sol_b))


def vacuum_profile(x, t, x0, gas, gamma):
    """Exact expansion of a uniform gas at rest on x < x0 into vacuum on x >= x0 (Toro sec. 4.6).

    A rarefaction fan from the head x0 - c0 t to the vacuum front x0 + 2 c0 t / (gamma - 1):
    u = 2 (c0 + xi) / (gamma + 1), c = c0 - (gamma - 1) u / 2, isentropic, xi = (x - x0) / t.
    Returns ``(rho, u, p)``; the vacuum has all three zero.
    """
    gamma = _check_gamma(gamma)
    rho0, u0, p0 = _state(gas, "gas")
    if u0 != 0.0:
        raise ValueError(f"the gas must start at rest, got u = {u0!r}")
    x = np.asarray(x, dtype=float)
    c0 = _sound_speed(rho0, p0, gamma)
    if t <= 0.0:
        inside = x < x0
        return rho0 * inside, np.zeros_like(x), p0 * inside
    xi = (x - x0) / t
    u = np.clip(2.0 * (c0 + xi) / (gamma + 1.0), 0.0, 2.0 * c0 / (gamma - 1.0))
    c = np.maximum(c0 - 0.5 * (gamma - 1.0) * u, 0.0)
    rho = rho0 * (c / c0) ** (2.0 / (gamma - 1.0))
    return rho, np.where(rho > 0.0, u, 0.0), p0 * (rho / rho0) ** gamma
