"""The Gresho-Chan (1990) vortex: a stationary, rotating equilibrium in 2D.

Uniform density rho = 1, azimuthal velocity

    v_phi(r) = 5 r          r < 0.2
             = 2 - 5 r      0.2 <= r < 0.4
             = 0            r >= 0.4,

and the pressure that balances the centrifugal force, dP/dr = rho v_phi^2 / r,
integrated from P(0) = 5:

    P(r) = 5 + 12.5 r^2                          r < 0.2
         = 9 + 12.5 r^2 - 20 r + 4 ln(5 r)       0.2 <= r < 0.4
         = 3 + 4 ln 2                            r >= 0.4

(continuous: 5.5 at r = 0.2, 3 + 4 ln 2 at r = 0.4).  The flow is
incompressible and steady, so the exact solution at any t is the initial
state.  The peak speed 1 at r = 0.2 turns over once in 2 pi 0.2 = 1.2566.
"""
import math

import numpy as np

R_PEAK = 0.2
R_EDGE = 0.4
P_CENTRE = 5.0
P_OUTSIDE = 3.0 + 4.0 * math.log(2.0)
TURNOVER_TIME = 2.0 * math.pi * R_PEAK    # one revolution of the peak at r = 0.2 (speed 1)


def azimuthal_velocity_exact(r):
    """v_phi(r) of the vortex."""
    r = np.asarray(r, dtype=float)
    return np.where(r < R_PEAK, 5.0 * r, np.where(r < R_EDGE, 2.0 - 5.0 * r, 0.0))


def pressure_exact(r):
    """P(r) of the vortex (P(0) = 5)."""
    r = np.asarray(r, dtype=float)
    ring = 9.0 + 12.5 * r ** 2 - 20.0 * r + 4.0 * np.log(5.0 * np.clip(r, R_PEAK, R_EDGE))
    return np.where(r < R_PEAK, P_CENTRE + 12.5 * r ** 2, np.where(r < R_EDGE, ring, P_OUTSIDE))


def azimuthal_velocity(pos, vel, centre):
    """v_phi = (x v_y - y v_x) / r of particles about the vortex centre (x, y from it; 0 at r = 0)."""
    d = pos - centre
    r = np.hypot(d[:, 0], d[:, 1])
    return (d[:, 0] * vel[:, 1] - d[:, 1] * vel[:, 0]) / np.maximum(r, 1e-300)


def vphi_l1_error(pos, vel, centre, r_max=R_EDGE):
    """L1 error of the azimuthal velocity about the vortex centre: mean over particles with r < r_max (0.4)
    of |v_phi - v_phi_exact|."""
    d = pos - centre
    r = np.hypot(d[:, 0], d[:, 1])
    inside = r < r_max
    if not inside.any():
        raise ValueError(f"no particle within r < {r_max}")
    return float(np.mean(np.abs(azimuthal_velocity(pos[inside], vel[inside], centre)
                                - azimuthal_velocity_exact(r[inside]))))


class GreshoSolution:
    """The stationary vortex as a profile: ``profile(r, t) -> (rho, v_phi, P)``, the same at every t."""

    rho0 = 1.0

    def profile(self, r, t=0.0):
        r = np.asarray(r, dtype=float)
        if np.any(r < 0.0):
            raise ValueError("radii must be >= 0")
        return np.full(r.shape, self.rho0), azimuthal_velocity_exact(r), pressure_exact(r)
