"""Exact solution of the Noh (1987) implosion in planar, cylindrical and spherical geometry.

A cold (zero-pressure) ideal gas of uniform density rho0 flows towards the
origin (line, point) with speed v0.  A shock starts at the origin at t = 0 and
moves out at constant speed D; behind it the gas is at rest, uniform and hot.
With nu = 1, 2, 3 for planar, cylindrical, spherical geometry:

Pre-shock gas (r > R(t)).  It is pressureless, so every element coasts
inwards at -v0: the gas at r at time t started at r + v0 t, and continuity in
nu dimensions, rho r^(nu-1) = rho0 (r + v0 t)^(nu-1), gives

    rho = rho0 (1 + v0 t / r)^(nu - 1),   v = -v0 r_hat,   P = 0.

Shock jump (shock frame, shock speed D outwards; state 1 just ahead of the
shock at R: rho1, velocity -(v0 + D), P1 = 0; state 2 behind: rho2, velocity
-D, P2):

    mass      rho1 (v0 + D) = rho2 D
    momentum  rho1 (v0 + D)^2 = rho2 D^2 + P2     =>  P2 = rho1 (v0 + D) v0 = rho2 D v0
    energy    (v0 + D)^2 / 2 = D^2 / 2 + gamma P2 / ((gamma - 1) rho2)
              =>  v0^2 / 2 + v0 D = gamma D v0 / (gamma - 1)  =>  D = (gamma - 1) v0 / 2.

Hence R(t) = (gamma - 1) v0 t / 2, the compression across the shock is
rho2 / rho1 = (v0 + D) / D = (gamma + 1) / (gamma - 1) (the strong-shock limit,
as it must be for P1 = 0), and since rho1 = rho0 (1 + v0 / D)^(nu - 1) =
rho0 ((gamma + 1) / (gamma - 1))^(nu - 1) is constant in time,

    rho2 = rho0 ((gamma + 1) / (gamma - 1))^nu,   v2 = 0,
    P2 = rho2 D v0 = rho2 v0^2 (gamma - 1) / 2,   u2 = P2 / ((gamma - 1) rho2) = v0^2 / 2:

the whole kinetic energy per unit mass of the inflow becomes heat.  For gamma =
5/3 and nu = 2: R = t / 3, rho2 = 16, P2 = 16 / 3, u2 = 1 / 2.

The SPH diagnostics of the test are here too: the "wall heating" density
deficit at the origin, and the count of pre-shock particles heated well above
their adiabatic temperature.
"""
import math

import numpy as np


class NohSolution:
    """Noh implosion: ideal gas of index ``gamma``, geometry ``nu`` (1, 2, 3), inflow rho0, v0."""

    def __init__(self, gamma, nu, rho0=1.0, v0=1.0):
        self.gamma, self.rho0, self.v0 = float(gamma), float(rho0), float(v0)
        if nu not in (1, 2, 3):
            raise ValueError(f"nu must be 1 (planar), 2 (cylindrical) or 3 (spherical), got {nu!r}")
        self.nu = int(nu)
        if not (self.gamma > 1.0 and math.isfinite(self.gamma)):
            raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
        if not (self.rho0 > 0.0 and self.v0 > 0.0 and math.isfinite(self.rho0 * self.v0)):
            raise ValueError(f"rho0 and v0 must be finite and > 0, got {rho0!r}, {v0!r}")
        compression = (self.gamma + 1.0) / (self.gamma - 1.0)
        self.shock_speed = 0.5 * (self.gamma - 1.0) * self.v0
        self.inner_density = self.rho0 * compression ** self.nu
        self.inner_energy = 0.5 * self.v0 ** 2                       # u behind the shock
        self.inner_pressure = (self.gamma - 1.0) * self.inner_density * self.inner_energy
        self.preshock_density = self.rho0 * compression ** (self.nu - 1)  # just ahead of the shock

    def shock_radius(self, t):
        """R(t) = (gamma - 1) v0 t / 2."""
        return self.shock_speed * np.asarray(t, dtype=float)

    def profile(self, r, t):
        """Density, radial velocity and pressure ``(rho, v_r, P)`` at radii r >= 0 and time t >= 0.

        The shock itself (r = R) counts as post-shock.  For nu = 1, r may be a
        signed coordinate x; v_r is then the x-velocity.  The pre-shock pressure
        is exactly 0 (the cold limit).
        """
        t = float(t)
        if not t >= 0.0:
            raise ValueError(f"t must be >= 0, got {t!r}")
        r = np.asarray(r, dtype=float)
        if self.nu > 1 and np.any(r < 0.0):
            raise ValueError("radii must be >= 0 for cylindrical and spherical implosions")
        a = np.abs(r)
        inside = (a <= self.shock_radius(t)) if t > 0.0 else np.zeros(r.shape, dtype=bool)
        outside = ~inside
        rho = np.full(r.shape, self.inner_density)
        vel = np.zeros(r.shape)
        pres = np.full(r.shape, self.inner_pressure)
        if self.nu > 1 and t > 0.0:   # (at t = 0 the origin too holds the undisturbed rho0)
            rho[outside] = self.rho0 * (1.0 + self.v0 * t / a[outside]) ** (self.nu - 1)
        else:
            rho[outside] = self.rho0
        vel[outside] = -self.v0 * (np.sign(r[outside]) if self.nu == 1 else 1.0)
        pres[outside] = 0.0
        return rho, vel, pres


def origin_density_deficit(rho, r, spacing, inner_density):
    """Density deficit at the centre r = 0: 1 - mean(rho over r < 2 spacings) / inner_density.

    The standard "wall heating" measure of the Noh test (0 when exact; SPH with
    artificial viscosity gives a positive deficit with a hot, light core).
    """
    near = r < 2.0 * spacing
    if not near.any():
        raise ValueError(f"no particle within 2 spacings ({2.0 * spacing:.3g}) of the centre")
    return 1.0 - float(np.mean(rho[near])) / inner_density


def preshock_heated(r, u, rho, r_lo, r_hi, u_initial, rho0, gamma, factor=10.0):
    """Particles with r_lo < r < r_hi whose u exceeds `factor` x the adiabatic u_initial (rho/rho0)^(gamma-1)."""
    band = (r > r_lo) & (r < r_hi)
    u_ad = u_initial * (rho[band] / rho0) ** (gamma - 1.0)
    return int(np.count_nonzero(u[band] > factor * u_ad))
