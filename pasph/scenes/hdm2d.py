"""The paper's 2D Hot-Dark-Matter universe (Shapiro et al. sec. 6): gas and dark matter from a COBE-normalised
HDM Gaussian random field, Einstein-de Sitter, PM gravity, z_i = 24 (cosmology.a_start = 1/25) to z = 0.

The particles start on one cell-centred lattice of n_side^2 Lagrangian sites over the box (side 1 in code
units, `initial.box_mpc` comoving): one site in gas_stride^2 is gas (the sites with both indices = gas_stride/2
mod gas_stride, a 64^2 sub-lattice of the 256^2 one), every other site is dark matter.  With the paper's
Omega_b = 1/16 and 1/16 of the sites gas, every particle has the same mass, 1 / n_side^2 (the mean comoving
density is 1), so the total mass is uniform on the lattice.  Ids: gas 0..N_gas-1, then dark matter, each in
lattice order.  Both species take the Zel'dovich displacement and growing-mode velocity of their own site
(scenes/hdm_field.py); the gas starts adiabatic, T = T_i (rho / mean)^(gamma - 1).  Snapshots are evenly spaced in a.
"""
import math

import numpy as np

from ..core.config import PER_SIDE, Param, merge, pos_float, pos_int
from ..physics import shock_heating  # noqa: F401  (registers the shock_tracking module)
from .base import CollisionlessState, InitialState, Scene, lattice, require
from .comoving import ComovingScene
from .hdm_field import cobe_delta_h, lattice_fields, mode_amplitudes, rms_contrast
from .pancake1d import PANCAKE_DEFAULTS

# The paper's viscosity sees peculiar velocities (cosmology.viscous_hubble_flow = false): with the Hubble
# flow, standard SPH shock-heats 55% of the gas instead of the paper's "almost the entire system" (88%
# without it); ASPH 21% and 19% (docs/validation.md)
HDM_DEFAULTS = merge(PANCAKE_DEFAULTS, {"gravity": {"mesh": 512},
                                        "cosmology": {"a_start": 1.0 / 25.0, "a_end": 1.0,
                                                      "viscous_hubble_flow": False},
                                        "output": {"snapshots": 7}})


class Hdm2D(ComovingScene, Scene):
    name = "hdm2d"
    summary = "2D Hot-Dark-Matter universe (paper sec. 6): COBE-normalised HDM field, gas + dark matter, z = 24 to 0"
    dimension = 2
    physics = ("hydro", "gravity", "cosmology", "dark_matter", "shock_tracking")
    figure = "hdm"
    defaults = HDM_DEFAULTS
    initial = {
        "n_side": pos_int(256, "Lagrangian lattice sites per box side (gas and dark matter together)",
                          high=PER_SIDE[2]),
        "gas_stride": pos_int(4, "one site in gas_stride^2 is gas (the paper: 1/16)", high=64),
        "box_mpc": pos_float(200.0, "comoving box side, Mpc (present units, no little-h)", low=1e-3, high=1e5),
        "hubble_h": pos_float(0.5, "H0 / (100 km/s/Mpc)", low=0.01, high=10.0),
        "omega_b": Param(float, 0.0625, "baryon fraction Omega_b (EdS: Omega_DM = 1 - Omega_b)",
                         bounds=(0.0, 1.0, True, True)),
        "T_i": pos_float(10.0, "initial gas temperature at mean density, K (adiabatic since decoupling: ~11 K)",
                         low=1e-3, high=1e8),
        "mu": pos_float(0.6, "mean molecular weight", low=0.1, high=10.0),
        "k_min": pos_float(1.0, "smallest |wavevector| of the field, in units of 2 pi / box", low=1.0,
                           high=1e4),
        "k_max": pos_float(32.0, "largest |wavevector| of the field, in units of 2 pi / box", low=1.0,
                           high=1e4),
        "spectral_index": Param(float, 1.0, "primordial spectral index n (Harrison-Zel'dovich: 1)",
                                bounds=(0.0, 3.0, True, True)),
        "delta_h": pos_float(cobe_delta_h(1.0, 1.0), "COBE normalisation delta_H (Bunn & White 1997: EdS, n = 1)",
                             low=1e-12, high=1.0),
        "seed": Param(int, 1, "seed of the random phases and amplitudes", bounds=(0, 2 ** 63 - 1)),
    }

    # ---- set-up -----------------------------------------------------------------------
    def particle_count(self, cfg):
        return cfg.initial.n_side ** 2, "initial.n_side"

    def comoving_length_mpc(self, cfg):
        return cfg.initial.box_mpc

    def box(self, cfg):
        return np.zeros(2), np.ones(2)

    def validate(self, cfg):
        i = cfg.initial
        self.validate_units(cfg)
        require(i.gas_stride >= 2, "initial.gas_stride", f"must be >= 2: the other sites are the dark matter "
                f"(got {i.gas_stride})")
        require(i.n_side % i.gas_stride == 0, "initial.gas_stride",
                f"must divide initial.n_side = {i.n_side} (got {i.gas_stride})")
        require(i.n_side // i.gas_stride >= 8, "initial.n_side", "needs at least 8 gas particles per side")
        require(i.n_side <= 2048, "initial.n_side", f"at most 2048 sites per side (got {i.n_side}; every rank "
                "builds the whole lattice: 0.7 GB at 2048)")
        require(abs(i.omega_b * i.gas_stride ** 2 - 1.0) < 1e-9, "initial.omega_b",
                f"must be 1 / gas_stride^2 = {1.0 / i.gas_stride ** 2:g} so that gas and dark matter have equal "
                f"masses (got {i.omega_b:g}; unequal masses on the two sub-lattices are a density wave)")
        nyquist = i.n_side // 2
        require(1.0 <= i.k_min <= i.k_max <= nyquist, "initial.k_max",
                f"need 1 <= k_min <= k_max <= n_side / 2 = {nyquist} (got {i.k_min:g}, {i.k_max:g})")
        mx, _, _ = self.modes(cfg)
        require(len(mx) > 0, "initial.k_min", f"no integer wavevector has {i.k_min:g} <= |m| <= {i.k_max:g}")
        _, grad = self.field(cfg)
        crossing = float(np.linalg.eigvalsh(-grad).max()) * cfg.cosmology.a_start
        require(crossing < 0.5, "cosmology.a_start", f"the field has shell-crossed or nearly so at the start "
                f"(largest Zel'dovich compression a lambda_1 = {crossing:.3g}, needs < 0.5): start earlier")

    def modes(self, cfg):
        """(m_x, m_y, delta_m) of the linear z = 0 field this lattice can carry."""
        i = cfg.initial
        return mode_amplitudes(i.seed, i.k_min, i.k_max, i.box_mpc, i.delta_h, i.spectral_index, i.hubble_h,
                               nyquist=i.n_side // 2, omega_nu=1.0 - i.omega_b)

    def field(self, cfg):
        """psi and d psi / d q at every lattice site (code units, z = 0 linear amplitude)."""
        mx, my, delta = self.modes(cfg)
        return lattice_fields(mx, my, delta, cfg.initial.n_side)

    def sites(self, cfg):
        """(gas site indices, dark-matter site indices) into the lattice order."""
        i = cfg.initial
        ix, iy = np.divmod(np.arange(i.n_side * i.n_side), i.n_side)
        half = i.gas_stride // 2
        gas = (ix % i.gas_stride == half) & (iy % i.gas_stride == half)
        return np.nonzero(gas)[0], np.nonzero(~gas)[0]

    def site_of_ids(self, cfg, ids):
        gas, dark = self.sites(cfg)
        return np.concatenate([gas, dark])[np.asarray(ids)]

    def lagrangian(self, cfg):
        n = cfg.initial.n_side
        return lattice((n, n), np.zeros(2), np.ones(2))

    def deformation(self, cfg, ids):
        """Zel'dovich d psi / d q (z = 0 linear) at the Lagrangian sites of `ids`: its most negative
        eigenvalue's vector is the collapse direction, D lambda_1 = 1 shell crossing."""
        return self.field(cfg)[1][self.site_of_ids(cfg, ids)]

    def initial_shape(self, cfg, ids):
        """The Zel'dovich map's Jacobian I + a psi' at the start."""
        return np.eye(2) + cfg.cosmology.a_start * self.deformation(cfg, ids)

    def initial_conditions(self, cfg):
        i, a0 = cfg.initial, cfg.cosmology.a_start
        psi, grad = self.field(cfg)
        q = self.lagrangian(cfg)
        x = q + a0 * psi
        x -= np.floor(x)
        v = math.sqrt(a0) * psi
        over = 1.0 / np.linalg.det(np.eye(2) + a0 * grad)
        gas, dark = self.sites(cfg)
        n_gas, n_dark = len(gas), len(dark)
        u = i.T_i * self.u_per_kelvin(cfg) * over[gas] ** (cfg.hydro.gamma - 1.0)
        spacing = i.gas_stride / i.n_side * over[gas] ** -0.5
        cold = CollisionlessState(pos=x[dark], vel=v[dark], mass=np.full(n_dark, (1.0 - i.omega_b) / n_dark),
                                  ids=np.arange(n_gas, n_gas + n_dark, dtype=np.int64))
        return InitialState(pos=x[gas], vel=v[gas], mass=np.full(n_gas, i.omega_b / n_gas), u=u,
                            ids=np.arange(n_gas, dtype=np.int64), spacing=spacing, dark_matter=cold)

    # ---- diagnostics --------------------------------------------------------------------
    def field_statistics(self, cfg):
        """rms delta of the linear field at z = 0 and at the start (D = a)."""
        sigma = rms_contrast(self.modes(cfg)[2])
        return {"sigma_linear_z0": sigma, "sigma_linear_start": sigma * cfg.cosmology.a_start}

    def diagnostics(self, cfg, t, p, dark_matter=None):
        from ..analysis.hdm import collapse_alignment

        n = p.n_local
        a = self.scale_factor(cfg, t)
        out = {"scale_factor": a, "redshift": 1.0 / a - 1.0, "field": self.field_statistics(cfg)}
        if cfg.smoothing.method == "asph":       # SPH's H = h I has no axes
            out["alignment"] = collapse_alignment(self, cfg, a, p.pos[:n], p.H[:n], p.ids[:n], p.rho[:n])
        return out


class Hdm2DSmall(Hdm2D):
    name = "hdm2d_small"
    summary = "hdm2d at 64^2 sites (16^2 gas) on a 128^2 mesh: the same field's modes, for tests"
    defaults = merge(HDM_DEFAULTS, {"gravity": {"mesh": 128}})
    initial = dict(Hdm2D.initial)
    initial["n_side"] = pos_int(64, "Lagrangian lattice sites per box side (gas and dark matter together)",
                                high=PER_SIDE[2])
