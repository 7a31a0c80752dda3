"""The [hydro] section: ideal-gas equation of state and the SPH force pass (`Hydro`)."""
import numpy as np

from ..kernels.hydro import (ForceSums, PairList, Particles, ScalarSmoothing, TensorSmoothing, force_settings,
                             hydro_forces, metric_squares)


def equation_of_state(gamma, rho, u, pressure, cs):
    """Ideal gas: P = (gamma - 1) rho u, c = sqrt(gamma P / rho), in place."""
    np.multiply((gamma - 1.0) * rho, u, out=pressure)
    np.sqrt(gamma * pressure / rho, out=cs)


class Hydro:
    """The [hydro] section as the driver runs it: the ideal-gas equation of state and the SPH force pass, SPH
    or ASPH by the smoothing's method, with the pair averages, energy equation and velocity-gradient level
    the run asked for (`want_gradient` 1; 2 adds its correction matrix)."""

    def __init__(self, cfg, dim, kid, smoothing, viscosity, want_gradient):
        self.gamma = cfg.hydro.gamma
        self.dim = dim
        self.kid = kid
        self.aniso = smoothing.method == "asph"
        self.tensor_average = cfg.smoothing.pair_average == "tensor"
        self.symmetric_energy = cfg.hydro.energy_equation == "symmetric"
        self.viscosity = viscosity
        self.want_gradient = want_gradient

    def pressures(self, p):
        """P and c of every local particle from its rho and u."""
        n = p.n_local
        equation_of_state(self.gamma, p.rho[:n], p.u[:n], p.pressure[:n], p.cs[:n])

    def forces(self, view, rows=None, active=None, hubble=0.0):
        """Accelerations, du/dt, velocity gradient, div v, |curl v| and signal speeds of the local particles,
        and the rate at which the caustic switch's gate drops viscous heat (`dudt_lost`); comoving runs:
        `hubble` = a H adds the Hubble flow to the viscosity's velocity differences; block steps: only the
        slots `rows` (ascending), flagged in `active`."""
        p, visc = view.p, self.viscosity
        box3, per3 = view.geometry3
        hydro_forces(smoothing_group(p, self.aniso), particle_group(p), force_sums(p), force_settings(
                         self.dim, box3, per3, self.kid, self.tensor_average, visc.beta_over_alpha, visc.eps2,
                         self.symmetric_energy, visc.conductivity, self.want_gradient, hubble, visc.unheated,
                         visc.length),
                     PairList(view.nlist.offsets, view.nlist.neighbours), p.n_local, view.threads, rows, active)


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
