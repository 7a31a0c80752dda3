"""The paper's Hot-Dark-Matter universe (sec. 6) in 3D (issue 25, item 4): the 2D scene's field, units and
physics in a cube.

Einstein-de Sitter (Omega_m = 1, h = 0.5), Omega_b = 1/16 of gas, the rest massive neutrinos, from z = 24;
the linear spectrum is hdm2d's (scenes/hdm_field.py: the BBKS adiabatic HDM transfer function with Omega_nu
= 1 - Omega_b, COBE-normalised by Bunn & White's delta_H), now with the 3D mode variance P(k) / V =
2 pi^2 Delta^2(k) / (k^3 V); everything else (lattices, Zel'dovich map, hashed modes, code units of Mpc,
1e10 Msun and km/s) is cosmo3d's.  The paper's viscosity sees peculiar velocities
(cosmology.viscous_hubble_flow = false), as in hdm2d, and the gas is tracked for shock heating (paper eq. 10).
"""
import math

import numpy as np

from ..core.config import Param, merge
from ..physics import shock_heating as _shock_heating  # noqa: F401  (registers the shock_tracking module)
from .base import require
from .cosmo3d import COSMO_DEFAULTS, Cosmo3D
from .hdm_field import cobe_delta_h, dimensionless_power
from .pancake1d import PANCAKE_DEFAULTS

HDM3D_DEFAULTS = merge(merge(COSMO_DEFAULTS, PANCAKE_DEFAULTS),
                       {"cosmology": {"H0": 50.0, "Omega_m": 1.0, "Omega_Lambda": 0.0, "a_start": 1.0 / 25.0,
                                      "viscous_hubble_flow": False},
                        "gravity": {"mesh": 64}, "output": {"snapshots": 7}})


class HdmPower:
    """P(k) = 2 pi^2 Delta^2(k) / k^3 of the BBKS HDM spectrum (Mpc^3, k in 1/Mpc)."""

    def __init__(self, delta_h, n_s, h, omega_nu):
        self.delta_h, self.n_s, self.h, self.omega_nu = delta_h, n_s, h, omega_nu

    def __call__(self, k_mpc):
        k = np.maximum(np.asarray(k_mpc, dtype=float), 1e-300)
        return 2.0 * math.pi ** 2 * dimensionless_power(k, self.delta_h, self.n_s, self.h, self.omega_nu) / k ** 3


class Hdm3D(Cosmo3D):
    name = "hdm3d"
    summary = "3D Hot-Dark-Matter universe (paper sec. 6 in 3D): COBE-normalised HDM field, gas + dark matter, z = 24 to 0"
    physics = ("hydro", "gravity", "cosmology", "dark_matter", "shock_tracking")
    defaults = HDM3D_DEFAULTS
    initial = {key: value for key, value in Cosmo3D.initial.items() if key != "sigma8"}
    initial.update({
        "box_mpc": Param(float, 200.0, "comoving box side, Mpc (no little-h; the paper's 2D box)",
                         bounds=(1e-3, 1e5)),
        "omega_b": Param(float, 0.0625, "baryon density today / critical (the paper: 1/16; the rest is HDM)",
                         bounds=(0.0, 1.0, True, True)),
        "spectral_index": Param(float, 1.0, "primordial spectral index n (Harrison-Zel'dovich: 1)",
                                bounds=(0.0, 3.0, True, True)),
        "delta_h": Param(float, cobe_delta_h(1.0, 1.0), "COBE normalisation delta_H (Bunn & White 1997: EdS, n = 1)",
                         bounds=(1e-12, 1.0, False, True)),
        "T_i": Param(float, 10.0, "initial gas temperature at mean density, K", bounds=(1e-3, 1e8)),
        "mu": Param(float, 0.6, "mean molecular weight", bounds=(0.1, 10.0)),
    })

    def check_cosmology(self, cfg):
        require(cfg.cosmology.Omega_m == 1.0, "cosmology.Omega_m", "hdm3d's field is the paper's Einstein-de Sitter "
                "HDM universe (Omega_m = 1); cosmo3d runs Lambda-CDM")

    def power(self, cfg):
        i = cfg.initial
        return HdmPower(i.delta_h, i.spectral_index, self.hubble_h(cfg), 1.0 - i.omega_b)
