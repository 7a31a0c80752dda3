"""Exact self-similar Sedov-Taylor point blast in planar, cylindrical and spherical geometry.

Reference solution for blast-wave tests: energy E released at t = 0 at the
centre of a uniform gas of density rho0 and zero pressure, ideal gas of any
gamma > 1 (spherical: gamma < 7, see below).  The shock radius is

    R(t) = (E t^2 / (alpha rho0))^(1 / (nu + 2)) = xi0 (E t^2 / rho0)^(1 / (nu + 2)),

with nu = 1, 2, 3 for planar, cylindrical, spherical geometry.  Energy
convention: E is the total energy of the blast in the geometry, i.e.
    nu = 3: the energy of the explosion,
    nu = 2: the energy per unit length of the line charge (the total energy of a
            2D simulation),
    nu = 1: the energy per unit area of the plane charge, counting BOTH sides
            (the total energy of a 1D simulation on -R < x < R).
Tables that quote the planar alpha for the energy of one side of the plane
give half our value (0.5387 for gamma = 1.4).

Method (Sedov 1959, ch. IV; Landau & Lifshitz, Fluid Mechanics, sec. 106): with
xi = r / R, D = dR/dt = 2 R / ((nu + 2) t) and

    v = D xi V(xi),   rho = rho0 G(xi),   c^2 = gamma p / rho = D^2 xi^2 Z(xi),

the Euler equations reduce to ODEs in ln xi.  Energy conservation inside every
self-similar surface gives the algebraic integral
Z = gamma (gamma - 1) (1 - V) V^2 / (2 (gamma V - 1)), which leaves one ODE for
V and a quadrature for G, integrated with solve_ivp (DOP853, rtol 1e-13) from
the strong-shock values at xi = 1 inwards.  The unknown is ln(V - 1/gamma):
V -> 1/gamma at the centre, where V - 1/gamma ~ xi^(2 + nu/(gamma - 1)) must be
resolved far below round-off of V itself.  The integration stops once
V - 1/gamma < 1e-30; further in, the exact central power laws are used
(G ~ xi^(nu/(gamma-1)) -> 0, p -> p_c finite, V = 1/gamma), so profile()
is exact down to r = 0.  alpha is the energy integral of the same profile.

For nu = 3 and gamma >= 7 the uniform-density blast is not of the standard type
(Kamm & Timmes 2007: singular at gamma = 7, vacuum type beyond); that case is
refused.
"""

import functools
import math

import numpy as np

# Volume measure dV = _MEASURE[nu] r^(nu-1) dr; planar counts both sides of the plane.
_MEASURE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}
_W_FLOOR = 1e-30


def _z_times_w(v, gamma):
    """Z (V - 1/gamma) from the energy integral; finite where Z -> infinity at the centre."""
    return 0.5 * (gamma - 1.0) * (1.0 - v) * v * v


def _energy_parts(ln_xi, ln_w, ln_g, gamma, nu):
    """Kinetic and thermal energy per unit ln xi, in units of MEASURE rho0 D^2 R^nu."""
    xi = math.exp(ln_xi)
    v = 1.0 / gamma + math.exp(ln_w)
    g = math.exp(ln_g)
    pressure = g * xi * xi * _z_times_w(v, gamma) / (gamma * math.exp(ln_w))  # p / (rho0 D^2)
    return 0.5 * xi ** nu * g * xi * xi * v * v, xi ** nu * pressure / (gamma - 1.0)


def _rhs(ln_xi, y, gamma, nu):
    """d/d(ln xi) of (ln W, ln G, -I) with W = V - 1/gamma; I is the energy integral."""
    ln_w, ln_g, _ = y
    w = math.exp(ln_w)
    v = 1.0 / gamma + w
    a = _z_times_w(v, gamma)
    num = nu * a - v * (v - 1.0) * (v - 0.5 * (nu + 2.0))
    d_ln_w = num / ((v - 1.0) ** 2 * w - a)
    d_ln_g = -(w * d_ln_w + nu * v) / (v - 1.0)  # continuity
    return [d_ln_w, d_ln_g, -sum(_energy_parts(ln_xi, ln_w, ln_g, gamma, nu))]


@functools.lru_cache(maxsize=None)
def _similarity_solution(gamma, nu):
    """Dense solution in ln xi on [ln_xi_end, 0], ln_xi_end and alpha(gamma, nu)."""
    def floor_reached(ln_xi, y, gamma, nu):
        return y[0] - math.log(_W_FLOOR)
    floor_reached.terminal = True

    w_shock = 2.0 / (gamma + 1.0) - 1.0 / gamma
    y0 = [math.log(w_shock), math.log((gamma + 1.0) / (gamma - 1.0)), 0.0]
    # The floor event ends the integration long before the nominal end ln xi = -1e4.
    from scipy.integrate import solve_ivp     # here: SciPy costs every run ~20 MB and a fifth of a second

    sol = solve_ivp(_rhs, (0.0, -1e4), y0, method="DOP853", rtol=1e-13, atol=1e-15,
                    events=floor_reached, dense_output=True, args=(gamma, nu))
    if sol.status != 1:
        raise RuntimeError(f"Sedov ODE integration failed for gamma={gamma}, nu={nu}: {sol.message}")
    ln_xi_end = sol.t[-1]
    # Energy inside xi_end, from the central power laws that profile() uses there:
    # kinetic ~ xi^(nu + 2 + nu/(gamma-1)), thermal ~ xi^nu per unit ln xi.
    kinetic, thermal = _energy_parts(ln_xi_end, *sol.y[:2, -1], gamma, nu)
    energy = sol.y[2, -1] + kinetic / (nu + 2.0 + nu / (gamma - 1.0)) + thermal / nu
    alpha = _MEASURE[nu] * (2.0 / (nu + 2.0)) ** 2 * energy
    return sol.sol, ln_xi_end, alpha


class SedovSolution:
    """Sedov-Taylor blast of energy ``energy`` in ambient density ``rho0``.

    ``nu`` = 1 (planar), 2 (cylindrical) or 3 (spherical); see the module
    docstring for the energy convention.  Attributes ``alpha`` and ``xi0``
    give R = (E t^2 / (alpha rho0))^(1/(nu+2)) = xi0 (E t^2 / rho0)^(1/(nu+2)).
    """

    def __init__(self, energy, rho0, gamma, nu):
        self.energy, self.rho0, self.gamma = float(energy), float(rho0), float(gamma)
        if nu not in _MEASURE:
            raise ValueError(f"nu must be 1 (planar), 2 (cylindrical) or 3 (spherical), got {nu!r}")
        self.nu = int(nu)
        if not (self.energy > 0.0 and self.rho0 > 0.0 and math.isfinite(self.energy * self.rho0)):
            raise ValueError(f"energy and rho0 must be finite and > 0, got {energy!r}, {rho0!r}")
        if not (self.gamma > 1.0 and math.isfinite(self.gamma)):
            raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
        if self.nu == 3 and self.gamma >= 7.0:
            raise ValueError("spherical blasts with gamma >= 7 are not of the standard Sedov type "
                             "(singular at gamma = 7, central vacuum beyond); not implemented")
        self._sol, self._ln_xi_end, self.alpha = _similarity_solution(self.gamma, self.nu)
        self.xi0 = self.alpha ** (-1.0 / (self.nu + 2.0))

    def shock_radius(self, t):
        """Shock radius R(t) for t >= 0."""
        t = np.asarray(t, dtype=float)
        return (self.energy * t * t / (self.alpha * self.rho0)) ** (1.0 / (self.nu + 2.0))

    def shock_speed(self, t):
        """Shock speed dR/dt = 2 R / ((nu + 2) t) for t > 0."""
        t = np.asarray(t, dtype=float)
        return 2.0 / (self.nu + 2.0) * self.shock_radius(t) / t

    def profile(self, r, t):
        """Density, radial velocity and pressure ``(rho, v_r, p)`` at radii r and time t > 0.

        Outside the shock (r > R) the ambient state (rho0, 0, 0) is returned.  For
        nu = 1, r may be a signed coordinate x and v_r is then the x-velocity.
        """
        t = float(t)
        if not t > 0.0:
            raise ValueError(f"t must be > 0, got {t!r}")
        r = np.asarray(r, dtype=float)
        if self.nu > 1 and np.any(r < 0.0):
            raise ValueError("radii must be >= 0 for cylindrical and spherical blasts")
        gamma, nu = self.gamma, self.nu
        radius = self.shock_radius(t)
        speed = self.shock_speed(t)
        xi = np.abs(r) / radius
        rho = np.full(r.shape, self.rho0)
        vel = np.zeros(r.shape)
        pres = np.zeros(r.shape)
        inside = xi <= 1.0
        if inside.any():
            with np.errstate(divide="ignore"):
                ln_xi = np.log(xi[inside])
            ln_xi_c = np.maximum(ln_xi, self._ln_xi_end)
            ln_w, ln_g, _ = self._sol(ln_xi_c)
            v = 1.0 / gamma + np.exp(ln_w)
            a = _z_times_w(v, gamma)
            # Central power law G ~ xi^(nu/(gamma-1)) below xi_end; p and V are constant there.
            rho[inside] = self.rho0 * np.exp(ln_g + nu / (gamma - 1.0) * (ln_xi - ln_xi_c))
            vel[inside] = np.sign(r[inside]) * speed * xi[inside] * v
            pres[inside] = self.rho0 * speed ** 2 * np.exp(ln_g + 2.0 * ln_xi_c + np.log(a / gamma) - ln_w)
        return rho, vel, pres
