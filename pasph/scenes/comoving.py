"""What the comoving gas + dark-matter scenes share: code units built on a comoving length and h, and T(u).

Code units: length = a comoving length of the scene (`comoving_length_mpc`), time = 1/H0 (so H0 = 1),
mass such that the mean comoving total density is 1 (hence G = 3 / (8 pi)); velocity unit length x H0.
"""
import math

import numpy as np

from ..core.units import CM_PER_KM, CM_PER_MPC, G_NEWTON_CGS, UnitSystem
from ..physics import dark_matter, gravity  # noqa: F401  (register the modules these scenes declare)
from ..physics.cosmology import make_cosmology
from .base import require

K_BOLTZMANN = 1.380649e-16       # erg / K
M_PROTON = 1.67262192e-24        # g


def u_per_kelvin(gamma, mu, units):
    """Specific internal energy of one kelvin, in the code units `units`, for an ideal gas of weight mu."""
    return K_BOLTZMANN / ((gamma - 1.0) * mu * M_PROTON) / units.energy_per_mass_cgs


class ComovingScene:
    """Mixin for Einstein-de Sitter scenes whose `initial` has hubble_h and mu."""

    def comoving_length_mpc(self, cfg):
        """The comoving length (Mpc) that is the code's unit of length."""
        raise NotImplementedError

    def validate_units(self, cfg):
        require(cfg.cosmology.H0 == 1.0, "cosmology.H0", "this scene's code units have H0 = 1 (time unit 1/H0); "
                "set the physical H0 with initial.hubble_h")
        require(cfg.cosmology.Omega_m == 1.0, "cosmology.Omega_m", "this scene's initial conditions, units and "
                "gravity are Einstein-de Sitter's (Omega_m = 1, the paper's)")

    def unit_system(self, cfg):
        h0_cgs = 100.0 * cfg.initial.hubble_h * CM_PER_KM / CM_PER_MPC         # 1/s
        length = self.comoving_length_mpc(cfg) * CM_PER_MPC
        rho_crit = 3.0 * h0_cgs ** 2 / (8.0 * math.pi * G_NEWTON_CGS)
        return UnitSystem(length_cgs=length, mass_cgs=rho_crit * length ** 3, time_cgs=1.0 / h0_cgs)

    def gravitational_constant(self, cfg):
        return 3.0 / (8.0 * math.pi)          # 4 pi G rho_mean = 3/2 H0^2 with rho_mean = H0 = 1

    def u_per_kelvin(self, cfg):
        """Specific internal energy (code units) of one kelvin."""
        return u_per_kelvin(cfg.hydro.gamma, cfg.initial.mu, self.unit_system(cfg))

    def temperature(self, cfg, u):
        return np.asarray(u) / self.u_per_kelvin(cfg)

    def scale_factor(self, cfg, t):
        return make_cosmology(cfg, self).a(t)
