"""The [hydro] section: ideal-gas equation of state and the SPH force pass."""
import numpy as np

from ..kernels.hydro import (ForceSums, PairList, Particles, ScalarSmoothing, TensorSmoothing, force_settings,
                             hydro_forces, metric_squares)


def equation_of_state(gamma, rho, u, pressure, cs):
    """Ideal gas: P = (gamma - 1) rho u, c = sqrt(gamma P / rho), in place."""
    np.multiply((gamma - 1.0) * rho, u, out=pressure)
    np.sqrt(gamma * pressure / rho, out=cs)


def compute_forces(p, nlist, box3, periodic3, kid, aniso, tensor_average, viscosity, symmetric_energy,
                   want_gradient, hubble=0.0, threads=1, rows=None, active=None):
    """Accelerations, du/dt, velocity gradient (`want_gradient` 1; 2 adds its correction matrix), div v,
    |curl v| and signal speeds of the local particles,
    and the rate at which the caustic switch's gate drops viscous heat (`dudt_lost`); comoving runs:
    `hubble` = a H adds the Hubble flow to the viscosity's velocity differences; `threads` row ranges at once;
    block steps: only the slots `rows` (ascending), flagged in `active`."""
    hydro_forces(smoothing_group(p, aniso), particle_group(p), force_sums(p), force_settings(
                     p.dim, box3, periodic3, kid, tensor_average, viscosity.beta_over_alpha, viscosity.eps2,
                     symmetric_energy, viscosity.conductivity, want_gradient, hubble, viscosity.unheated,
                     viscosity.length),
                 PairList(nlist.offsets, nlist.neighbours), p.n_local, threads, rows, active)


def smoothing_group(p, aniso):
    """The force pass's smoothing: SPH's h, or ASPH's H, G = H^-1, M = G G (per slot, ghosts included)
    and det G."""
    if not aniso:
        return ScalarSmoothing(p.h)
    metric = np.empty((p.n_total, p.dim, p.dim))
    metric_squares(p.G, p.n_total, p.dim, metric)
    return TensorSmoothing(p.H, p.G, metric, p.det_g)


def particle_group(p):
    """The per-slot fields the force pass reads."""
    return Particles(p.pos, p.vel, p.mass, p.u, p.rho, p.pressure, p.cs, p.alpha, p.balsara, p.heat, p.inversion)


def force_sums(p):
    """What the force pass writes (the gradient and its correction matrix only where this run carries them)."""
    return ForceSums(p.acc, p.dudt, p.divv, p.curlv, p.vsig, p.optional("vgrad"), p.optional("vcorr"), p.dudt_lost)
