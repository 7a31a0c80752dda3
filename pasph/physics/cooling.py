"""Radiative cooling of primordial gas (the physics module `cooling`): hydrogen and helium in collisional
ionisation equilibrium, with the rates of Katz, Weinberg & Hernquist (1996, ApJS 105, 19; their Table 2,
after Cen 1992): collisional excitation of H0 and He+, collisional ionisation of H0, He0 and He+,
recombination to H0, He0 (radiative and dielectronic) and He+, free-free emission, and, in a comoving run,
inverse Compton scattering off the CMB (T_CMB = 2.7255 (1 + z) K).  No UV background: the abundances at
each T follow from the collisional rates alone, so Lambda / n_H^2 depends on T only (the Compton term on
n_H too).  The tables hold, on a grid in log T, the electron fraction, Lambda / n_H^2 and u / T (the mean
molecular weight follows the ionisation); T(u) is read back from them.

Each particle's u is integrated over its own step, after the hydro's share (operator split): a
sub-cycled fourth-order Runge-Kutta integration of du/dt = -Lambda / rho at fixed density, each sub-step
at most `cooling.subcycle` of the cooling time u / |du/dt| and none below `cooling.T_floor`, so the step
of the hydro is not limited by the cooling time and the result does not depend on it.  The change comes
off the step's mid-point energy (u_half), so the closing kick lands on the cooled value; each particle's
energy radiated so far (field `radiated`, per unit mass, in every snapshot and read back on a restart) joins
the conserved total.  A run of fewer than three dimensions reads its density per D-volume
as per cubic code length (a slab or column one code length deep), as the comoving scenes do.
"""
import functools
import math

import numpy as np
from numba import njit

from ..core.config import ConfigError, Param
from ..core.fields import Field, declare
from .modules import PhysicsModule, physics_module

K_BOLTZMANN = 1.380649e-16      # erg / K
M_PROTON = 1.67262192e-24       # g
T_CMB0 = 2.7255                 # K today
LOG_T_MIN, LOG_T_MAX, TABLE_SIZE = 1.0, 9.5, 4251      # 0.002 dex

SCHEMA = {
    "hydrogen_fraction": Param(float, 0.76, "hydrogen mass fraction X (the rest is helium)",
                               bounds=(0.1, 1.0)),
    "T_floor": Param(float, 100.0, "no gas cools below this temperature, K",
                     bounds=(10.0, 1e8)),
    "subcycle": Param(float, 0.05, "largest sub-step of the integration, in cooling times u / |du/dt|",
                      bounds=(1e-4, 0.5)),
}

declare(Field("radiated", "RadiatedEnergies", units={"length": 2, "time": -2}, physical=True, optional=True,
              owner="cooling", description="Energy radiated so far per unit mass (cooling; restart state)"))


# ---- the rates (KWH96 Table 2; T in K, cgs) -------------------------------------------------------------
def equilibrium(T, y):
    """Abundances per hydrogen nucleus (H0, H+, He0, He+, He++, e) in collisional ionisation equilibrium
    at temperature T, y = n_He / n_H."""
    T = np.asarray(T, dtype=float)
    sq, t3, t5, t6 = np.sqrt(T), T / 1e3, T / 1e5, T / 1e6
    damp = 1.0 / (1.0 + np.sqrt(t5))
    alpha_hp = 8.40e-11 / sq * t3 ** -0.2 / (1.0 + t6 ** 0.7)
    alpha_hep = 1.50e-10 * T ** -0.6353
    alpha_d = 1.9e-3 * T ** -1.5 * np.exp(-470000.0 / T) * (1.0 + 0.3 * np.exp(-94000.0 / T))
    alpha_hepp = 3.36e-10 / sq * t3 ** -0.2 / (1.0 + t6 ** 0.7)
    gamma_h0 = 5.85e-11 * sq * np.exp(-157809.1 / T) * damp
    gamma_he0 = 2.38e-11 * sq * np.exp(-285335.4 / T) * damp
    gamma_hep = 5.68e-12 * sq * np.exp(-631515.0 / T) * damp
    h0 = alpha_hp / (alpha_hp + gamma_h0)
    hp = 1.0 - h0
    # He0 : He+ : He++ = (alpha_He+ + alpha_d) / Gamma_He0 : 1 : Gamma_He+ / alpha_He++ (Gamma_He0 held
    # above 1e-300, where exp(-285335 / T) underflows: the ratio stays finite, ~1e290, down to 10 K)
    r0 = (alpha_hep + alpha_d) / np.maximum(gamma_he0, 1e-300)
    r2 = gamma_hep / alpha_hepp
    hep = y / (1.0 + r0 + r2)
    he0 = hep * r0
    hepp = hep * r2
    e = hp + hep + 2.0 * hepp
    return h0, hp, he0, hep, hepp, e


def lambda_two_body(T, y):
    """Lambda / n_H^2 of the two-body processes, erg cm^3 / s (positive: cooling)."""
    T = np.asarray(T, dtype=float)
    h0, hp, he0, hep, hepp, e = equilibrium(T, y)
    sq, t3, t5, t6 = np.sqrt(T), T / 1e3, T / 1e5, T / 1e6
    damp = 1.0 / (1.0 + np.sqrt(t5))
    excitation = (7.50e-19 * np.exp(-118348.0 / T) * damp * h0
                  + 5.54e-17 * T ** -0.397 * np.exp(-473638.0 / T) * damp * hep)
    ionisation = (1.27e-21 * sq * np.exp(-157809.1 / T) * damp * h0
                  + 9.38e-22 * sq * np.exp(-285335.4 / T) * damp * he0
                  + 4.95e-22 * sq * np.exp(-631515.0 / T) * damp * hep)
    recombination = (8.70e-27 * sq * t3 ** -0.2 / (1.0 + t6 ** 0.7) * hp
                     + 1.55e-26 * T ** 0.3647 * hep
                     + 1.24e-13 * T ** -1.5 * np.exp(-470000.0 / T) * (1.0 + 0.3 * np.exp(-94000.0 / T)) * hep
                     + 3.48e-26 * sq * t3 ** -0.2 / (1.0 + t6 ** 0.7) * hepp)
    gaunt = 1.1 + 0.34 * np.exp(-(5.5 - np.log10(T)) ** 2 / 3.0)
    free_free = 1.42e-27 * gaunt * sq * (hp + hep + 4.0 * hepp)
    return e * (excitation + ionisation + recombination + free_free)


def u_per_kelvin(T, y, gamma):
    """Specific internal energy per kelvin, erg / g / K: k (1 + y + x_e) / ((gamma - 1) m_p (1 + 4 y))."""
    e = equilibrium(T, y)[5]
    return K_BOLTZMANN * (1.0 + y + e) / ((gamma - 1.0) * M_PROTON * (1.0 + 4.0 * y))


class CoolingTable:
    """log T, log u, Lambda / n_H^2 and x_e on one grid, for hydrogen mass fraction X and adiabatic index
    gamma (u(T) rises with T, so T(u) is its inverse by interpolation)."""

    def __init__(self, hydrogen_fraction, gamma):
        self.X = hydrogen_fraction
        self.y = (1.0 - hydrogen_fraction) / (4.0 * hydrogen_fraction)
        self.log_t = np.linspace(LOG_T_MIN, LOG_T_MAX, TABLE_SIZE)
        T = 10.0 ** self.log_t
        self.log_u = np.log10(u_per_kelvin(T, self.y, gamma) * T)
        self.lam = lambda_two_body(T, self.y)
        self.electrons = equilibrium(T, self.y)[5]
        if not np.all(np.diff(self.log_u) > 0):
            raise ConfigError("cooling.hydrogen_fraction", f"{hydrogen_fraction:g} with hydro.gamma = {gamma:g}: the "
                              "equilibrium u(T) does not rise with T, so T cannot be read from u")

    def u_of_t(self, T):
        """u (erg / g) at temperature T (K)."""
        return 10.0 ** np.interp(np.log10(T), self.log_t, self.log_u)

    def t_of_u(self, u):
        """T (K) of specific internal energy u (erg / g)."""
        return 10.0 ** np.interp(np.log10(u), self.log_u, self.log_t)

    def rate(self, u, rho, z=None):
        """du/dt (erg / g / s) of gas at u (erg / g) and physical density rho (g / cm^3); z: the redshift of
        a comoving run (Compton cooling off the CMB), None without one."""
        u, rho = (np.array(x, dtype=float) for x in np.broadcast_arrays(u, rho))
        return rate_of(u.ravel(), rho.ravel(), self.X,
                       -1.0 if z is None else z, self.log_u, self.log_t, self.lam, self.electrons).reshape(u.shape)


@functools.lru_cache(maxsize=None)
def cooling_table(hydrogen_fraction, gamma):
    """The `CoolingTable` of X and gamma, built once per process (the module, and a scene's temperature at
    every snapshot, read the same one; it is never written)."""
    return CoolingTable(hydrogen_fraction, gamma)


@njit(cache=True)
def _interp(x, xs, ys):
    """Linear interpolation of ys(xs) at x, xs uniform and rising; clamped to the ends."""
    step = (xs[-1] - xs[0]) / (xs.shape[0] - 1)
    f = (x - xs[0]) / step
    if f <= 0.0:
        return ys[0]
    k = int(f)
    if k >= xs.shape[0] - 1:
        return ys[-1]
    w = f - k
    return ys[k] * (1.0 - w) + ys[k + 1] * w


@njit(cache=True)
def _search(x, xs, ys):
    """Linear interpolation of ys(xs) at x, xs rising (not uniform): bisection for the interval."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] * (1.0 - w) + ys[hi] * w


@njit(cache=True)
def _du_dt(u, rho, n_h, z, log_u, log_t, lam, electrons):
    """du/dt (cgs) of one particle at fixed density: -(n_H^2 Lambda + Compton) / rho."""
    log_temp = _search(math.log10(u), log_u, log_t)
    temp = 10.0 ** log_temp
    loss = n_h * n_h * _interp(log_temp, log_t, lam)
    if z >= 0.0:                    # Compton: 5.41e-36 n_e (T - T_CMB) (1 + z)^4 erg / cm^3 / s
        zp1 = 1.0 + z
        loss += 5.41e-36 * n_h * _interp(log_temp, log_t, electrons) * (temp - T_CMB0 * zp1) * zp1 ** 4
    return -loss / rho


@njit(cache=True)
def rate_of(u, rho, hydrogen_fraction, z, log_u, log_t, lam, electrons):
    """du/dt (cgs) of each of u (erg / g) at the matching density rho (g / cm^3)."""
    out = np.empty(u.shape[0])
    for k in range(u.shape[0]):
        out[k] = _du_dt(u[k], rho[k], hydrogen_fraction * rho[k] / M_PROTON, z, log_u, log_t, lam, electrons)
    return out


@njit(cache=True)
def cool(u, rho, dt, hydrogen_fraction, z, u_floor, subcycle, log_u, log_t, lam, electrons, out):
    """u of each particle after cooling for its step dt at fixed density rho (cgs): RK4 sub-steps of at most
    `subcycle` cooling times, none below u_floor (gas below it is left as it is).  Returns the sub-steps."""
    substeps = 0
    for k in range(u.shape[0]):
        value, left = u[k], dt[k]
        n_h = hydrogen_fraction * rho[k] / M_PROTON
        while left > 0.0 and value > u_floor:
            k1 = _du_dt(value, rho[k], n_h, z, log_u, log_t, lam, electrons)
            if k1 == 0.0:
                break
            h = min(left, subcycle * value / abs(k1))
            k2 = _du_dt(max(value + 0.5 * h * k1, u_floor), rho[k], n_h, z, log_u, log_t, lam, electrons)
            k3 = _du_dt(max(value + 0.5 * h * k2, u_floor), rho[k], n_h, z, log_u, log_t, lam, electrons)
            k4 = _du_dt(max(value + h * k3, u_floor), rho[k], n_h, z, log_u, log_t, lam, electrons)
            value = max(value + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0, u_floor)
            left -= h
            substeps += 1
        out[k] = value
    return substeps


@physics_module("cooling", SCHEMA)
class Cooling(PhysicsModule):
    """The module: cools each particle at its step's end (global steps: every one; block steps: the rows
    whose step ends) and keeps the energy each has radiated."""
    summary_key = "cooling"

    def __init__(self, cfg, dimension):
        super().__init__(cfg, dimension)
        c = cfg.cooling
        self.table = cooling_table(c.hydrogen_fraction, cfg.hydro.gamma)
        self.u_floor_cgs = float(self.table.u_of_t(c.T_floor))
        self.subcycle = c.subcycle
        self.substeps = 0

    def attach(self, sim):
        units = sim.units
        if sim.scene.temperature(sim.cfg, 1.0) is None:
            raise ConfigError("cooling", f"cooling needs physical units, and {sim.scene.name}'s are not "
                              "(a scene with cooling gives its code units in cgs and its temperature)")
        self.rho_cgs = units.mass_cgs / units.length_cgs ** 3
        self.u_cgs = (units.length_cgs / units.time_cgs) ** 2
        self.t_cgs = units.time_cgs

    def sources(self, sim, rows):
        """Cool the slots `rows` (None: every local one) over their steps ending now: u_half loses what the
        integration takes off the step's predicted end value."""
        p = sim.p
        n = p.n_local
        steps = sim.integrator.row_steps(p, rows)          # one number for every slot on global steps
        rows = np.arange(n) if rows is None else rows
        steps = np.broadcast_to(steps, (len(rows),))
        if not len(rows) or not np.any(steps > 0.0):
            return
        a = sim.cosmology.a(sim.t)
        z = 1.0 / a - 1.0 if sim.cosmology.comoving else -1.0
        u = p.u[rows] * self.u_cgs
        rho = p.rho[rows] * (self.rho_cgs / a ** 3)
        cooled = np.empty(len(rows))
        t = self.table
        self.substeps += cool(u, rho, steps * self.t_cgs, t.X, z, self.u_floor_cgs, self.subcycle, t.log_u,
                              t.log_t, t.lam, t.electrons, cooled)
        loss = (u - cooled) / self.u_cgs          # 0 for gas at or below the floor, which `cool` leaves alone
        p.u_half[rows] -= loss
        p.radiated[rows] += loss

    def potential_energy(self, sim):
        """The energy radiated joins the conserved total (thermal + kinetic + potential + radiated)."""
        n = sim.p.n_local
        return float(np.dot(sim.p.mass[:n], sim.p.radiated[:n]))

    def summary(self, sim):
        comm = sim.comm
        return {"radiated_energy": comm.sum(self.potential_energy(sim)), "substeps": int(comm.sum(self.substeps)),
                "hydrogen_fraction": self.table.X, "T_floor": self.cfg.cooling.T_floor}
