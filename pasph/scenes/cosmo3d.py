"""A 3D Lambda-CDM box of gas and dark matter from Zel'dovich initial conditions (issue 25, item 3).

The field is the z = 0 linear one of `initial.spectrum` (scenes/cosmo_field.py: Eisenstein & Hu 1998
normalised to sigma8), carried to the start by the growing mode of the run's cosmology: x = q + D psi(q),
peculiar v = a H f D psi, D(a) / D(1) and f from physics/cosmology.py.  Dark matter sits on the cell-centred
lattice of n_side^3 sites, gas on the cell-centred lattice of (n_side / gas_stride)^3 sites, each taking the
field at its own sites (the gas's lattice carries the modes below its own Nyquist index only); the masses
make the mean densities Omega_b and Omega_m - Omega_b times rho_crit.  Ids: gas 0..N_gas-1, then dark
matter, each in lattice order.  The gas starts at T_i (1 + delta)^(gamma - 1), adiabatic.

Code units: Mpc (comoving), 1e10 Msun and km/s (`units.system = astro`, GADGET/SWIFT's), so H0 is 100 h in
them and G is Newton's; the box is [0, box_mpc)^3.
"""
import math
from functools import lru_cache

import numpy as np

from ..core.config import PER_SIDE, Param, pos_int
from ..core.units import UnitSystem
from ..physics import dark_matter as _dark_matter, gravity as _gravity  # noqa: F401  (register the modules)
from ..physics.cosmology import make_cosmology
from .base import CollisionlessState, InitialState, Scene, lattice, require
from .comoving import u_per_kelvin
from .cosmo_field import LinearPower, lattice_fields, mode_amplitudes

COSMO_DEFAULTS = {"hydro": {"gamma": 5.0 / 3.0},
                  "cosmology": {"H0": 70.0, "Omega_m": 0.3, "Omega_Lambda": 0.7, "a_start": 1.0 / 50.0, "a_end": 1.0,
                                "viscous_hubble_flow": True},
                  "gravity": {"mesh": 64}, "units": {"system": "astro"}, "output": {"snapshots": 6}}


class Cosmo3D(Scene):
    name = "cosmo3d"
    summary = "3D Lambda-CDM box: Zel'dovich gas + dark matter from an Eisenstein-Hu P(k), z = 49 to 0"
    dimension = 3
    physics = ("hydro", "gravity", "cosmology", "dark_matter")
    figure = "cosmology"
    defaults = COSMO_DEFAULTS
    initial = {
        "n_side": pos_int(32, "dark-matter particles per box side", high=PER_SIDE[3]),
        "gas_stride": Param(int, 2, "gas particles per side: n_side / gas_stride", bounds=(1, 8)),
        "box_mpc": Param(float, 100.0, "comoving box side, Mpc (no little-h)", bounds=(1e-3, 1e5)),
        "omega_b": Param(float, 0.05, "baryon density today / critical (the gas)", bounds=(0.0, 1.0, True, True)),
        "sigma8": Param(float, 0.8, "rms linear density contrast at z = 0 in top-hat spheres of 8 Mpc/h",
                        bounds=(1e-6, 10.0)),
        "spectral_index": Param(float, 0.965, "primordial spectral index n_s", bounds=(0.0, 3.0, True, True)),
        "k_min": Param(float, 1.0, "smallest |wavevector| of the field, in units of 2 pi / box",
                       bounds=(1.0, 1e4)),
        "k_max": Param(float, 1e4, "largest |wavevector| of the field, in units of 2 pi / box (the lattice's "
                       "Nyquist index caps it)", bounds=(1.0, 1e4)),
        "T_i": Param(float, 100.0, "initial gas temperature at mean density, K", bounds=(1e-3, 1e8)),
        "mu": Param(float, 1.22, "mean molecular weight (neutral primordial gas: 1.22)", bounds=(0.1, 10.0)),
        "seed": Param(int, 1, "seed of the random phases and amplitudes", bounds=(0, 2 ** 63 - 1)),
    }

    # ---- set-up -----------------------------------------------------------------------
    def particle_count(self, cfg):
        i = cfg.initial
        return i.n_side ** 3 + (i.n_side // i.gas_stride) ** 3, "initial.n_side"

    def box(self, cfg):
        return np.zeros(3), np.full(3, cfg.initial.box_mpc)

    def unit_system(self, cfg):
        return UnitSystem.from_name("astro")

    def gravitational_constant(self, cfg):
        return self.unit_system(cfg).gravitational_constant

    def hubble_h(self, cfg):
        return cfg.cosmology.H0 / 100.0            # H0 in km/s/Mpc: the code units' own

    def validate(self, cfg):
        i, c = cfg.initial, cfg.cosmology
        require(cfg.units.system == "astro", "units.system", "cosmo3d's code units are Mpc, 1e10 Msun and km/s "
                "(astro): H0 is given in them")
        require(10.0 <= c.H0 <= 200.0, "cosmology.H0", f"is 100 h in km/s/Mpc here, in [10, 200] (got {c.H0:g})")
        require(i.omega_b < c.Omega_m, "initial.omega_b", f"must be below cosmology.Omega_m = {c.Omega_m:g}")
        self.check_cosmology(cfg)
        require(i.n_side % i.gas_stride == 0, "initial.gas_stride", f"must divide initial.n_side = {i.n_side}")
        require(i.n_side // i.gas_stride >= 4, "initial.n_side", "needs at least 4 gas particles per side")
        require(i.n_side <= 256, "initial.n_side", f"at most 256 per side (got {i.n_side}; every rank builds "
                "the whole field)")
        require(i.k_min <= i.k_max, "initial.k_max", f"must be >= initial.k_min = {i.k_min:g}")
        require(len(self.modes(cfg)[0]) > 0, "initial.k_min", "no wavevector of the lattice lies in "
                "[k_min, k_max]")
        crossing = self.max_compression(cfg)
        require(crossing < 0.5, "cosmology.a_start", f"the field has shell-crossed or nearly so at the start "
                f"(largest Zel'dovich compression D lambda_1 = {crossing:.3g}, needs < 0.5): start earlier")

    def power(self, cfg):
        """P(k) of the z = 0 linear field (Mpc^3, k in 1/Mpc)."""
        i = cfg.initial
        return _power(cfg.cosmology.Omega_m, i.omega_b, self.hubble_h(cfg), i.spectral_index, i.sigma8)

    def check_cosmology(self, cfg):
        """The background this scene's spectrum is for (any flat Lambda-CDM)."""

    def modes(self, cfg):
        i = cfg.initial
        return mode_amplitudes(self.power(cfg), i.seed, i.box_mpc, i.n_side, i.k_min, i.k_max)

    def growth_to_start(self, cfg):
        """(D(a_start) / D(1), a H f D at the start): the Zel'dovich map's position and velocity factors."""
        cosmo = make_cosmology(cfg, self)
        a0 = cfg.cosmology.a_start
        d = cosmo.growth(a0) / cosmo.growth(1.0)
        return d, a0 * cosmo.hubble(cosmo.t_of_a(a0)) * cosmo.growth_rate(a0) * d

    def fields(self, cfg, species):
        """(psi, d psi / d q) of the z = 0 field at the sites of `species` ("gas" or "dark"), in Mpc."""
        i = cfg.initial
        n = i.n_side if species == "dark" else i.n_side // i.gas_stride
        m, delta = self.modes(cfg)
        keep = np.all(np.abs(m) < (n + 1) // 2, axis=1)      # the modes this lattice can carry
        return _fields(m[keep], delta[keep], n, i.box_mpc)

    def max_compression(self, cfg):
        d, _ = self.growth_to_start(cfg)
        _, grad = self.fields(cfg, "dark")
        return float(np.linalg.eigvalsh(-0.5 * (grad + np.swapaxes(grad, 1, 2))).max()) * d

    def initial_conditions(self, cfg):
        i, c = cfg.initial, cfg.cosmology
        d, v_factor = self.growth_to_start(cfg)
        rho_crit = 3.0 * c.H0 ** 2 / (8.0 * math.pi * self.gravitational_constant(cfg))
        volume = i.box_mpc ** 3
        states = {}
        for species, n, omega in (("gas", i.n_side // i.gas_stride, i.omega_b),
                                  ("dark", i.n_side, c.Omega_m - i.omega_b)):
            psi, grad = self.fields(cfg, species)
            q = lattice((n,) * 3, np.zeros(3), np.full(3, i.box_mpc))
            x = np.mod(q + d * psi, i.box_mpc)
            x[x >= i.box_mpc] = 0.0                        # mod can round up to the box side
            states[species] = (x, v_factor * psi, np.full(n ** 3, omega * rho_crit * volume / n ** 3), grad)
        x, v, mass, grad = states["gas"]
        over = 1.0 / np.linalg.det(np.eye(3) + d * grad)
        n_gas = len(mass)
        u = i.T_i * self.u_per_kelvin(cfg) * over ** (cfg.hydro.gamma - 1.0)
        spacing = i.box_mpc / (i.n_side // i.gas_stride) * over ** (-1.0 / 3.0)
        xd, vd, md, _ = states["dark"]
        cold = CollisionlessState(pos=xd, vel=vd, mass=md, ids=np.arange(n_gas, n_gas + len(md), dtype=np.int64))
        return InitialState(pos=x, vel=v, mass=mass, u=u, ids=np.arange(n_gas, dtype=np.int64), spacing=spacing,
                            dark_matter=cold)

    def initial_shape(self, cfg, ids):
        """The Zel'dovich map's Jacobian I + D psi' at the gas's sites."""
        d, _ = self.growth_to_start(cfg)
        return np.eye(3) + d * self.fields(cfg, "gas")[1][np.asarray(ids)]

    # ---- physical values ------------------------------------------------------------------
    def u_per_kelvin(self, cfg):
        return u_per_kelvin(cfg.hydro.gamma, cfg.initial.mu, self.unit_system(cfg))

    def temperature(self, cfg, u):
        return np.asarray(u) / self.u_per_kelvin(cfg)

    def diagnostics(self, cfg, t, p, dark_matter=None):
        a = make_cosmology(cfg, self).a(t)
        return {"scale_factor": a, "redshift": 1.0 / a - 1.0}


@lru_cache(maxsize=4)
def _power(omega_m, omega_b, h, n_s, sigma8):
    return LinearPower(omega_m, omega_b, h, n_s, sigma8)


_FIELD_CACHE = {}


def _fields(m, delta, n, box_mpc):
    """lattice_fields in Mpc, cached per field (a run asks for each species' field several times)."""
    key = (n, box_mpc, m.tobytes(), delta.tobytes())
    if key not in _FIELD_CACHE:
        if len(_FIELD_CACHE) >= 4:
            _FIELD_CACHE.clear()
        psi, grad = lattice_fields(m, delta, n, 0.5)
        _FIELD_CACHE[key] = (psi * box_mpc, grad)
    return _FIELD_CACHE[key]
