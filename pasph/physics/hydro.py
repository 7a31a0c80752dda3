"""The [hydro] section: ideal-gas equation of state and the SPH force pass."""
import numpy as np

from ..kernels.hydro import hydro_forces, metric_squares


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
    H, G, det_g = p.optional("H"), p.optional("G"), p.optional("det_g")   # SPH carries and reads no tensor
    metric = G
    if aniso:
        metric = np.empty((p.n_total, p.dim, p.dim))
        metric_squares(G, p.n_total, p.dim, metric)
    hydro_forces(p.pos, p.vel, p.mass, p.u, p.h, H, G, metric, det_g, p.rho, p.pressure, p.cs,
                 p.alpha, p.balsara, p.heat, p.inversion, p.n_local, nlist.offsets, nlist.neighbours, p.dim, box3,
                 periodic3, kid, aniso, tensor_average, viscosity.beta_over_alpha, viscosity.eps2, symmetric_energy,
                 viscosity.conductivity, want_gradient, hubble, viscosity.unheated,
                 p.acc, p.dudt, p.divv, p.curlv, p.vsig, p.optional("vgrad"), p.optional("vcorr"), p.dudt_lost,
                 threads, viscosity.length, rows, active)
