"""The cosmological pancake (Zel'dovich plane wave) of gas and dark matter, 1D: the base of the three.

Einstein-de Sitter, comoving, PM gravity; code units (scenes/comoving.py) on the comoving
wavelength lambda (`initial.wavelength_mpc`).
Gas and dark matter sit on the same lattice of Lagrangian points q, equal in number, masses in the
ratio Omega_b : 1 - Omega_b.  With A = a / a_c, s = k_hat . q - s0 (s0 the pancake plane), the exact
solution until the caustic at a = a_c is
    x = q - A k_hat sin(2 pi s) / (2 pi),  v = -a^(1/2) / a_c k_hat sin(2 pi s) / (2 pi),
    rho = mean / (1 - A cos(2 pi s)),  u = u_i (a_i / a)^2 (rho / mean)^(2/3),
u_i set by T_i (K) at mean density at a_i.  The 2D tilted and 3D scenes subclass this one.
"""
import math

import numpy as np

from ..analysis.pancake import shock_profile
from ..core.boundaries import Boundaries
from ..core.config import PER_SIDE, Param, merge, pos_float, pos_int
from .base import CollisionlessState, InitialState, Scene, lattice, lattice_at, part_range, require
from .comoving import ComovingScene


# What every pancake changes: ASPH with the persistent caustic switch, eta = 1 (docs/validation.md),
# snapshots every 0.2 a_i from a_i to 6 a_i.  Each dimension adds its mesh.
PANCAKE_DEFAULTS = {"hydro": {"gamma": 5.0 / 3.0}, "kernel": {"eta": 1.0},
                    "viscosity": {"switch": "caustic", "caustic_persist": True},
                    "smoothing": {"method": "asph"}, "output": {"snapshots": 26}}


class Pancake1D(ComovingScene, Scene):
    name = "pancake1d"
    summary = "1D cosmological pancake: gas + dark matter, PM gravity, EdS, exact Zel'dovich solution until the caustic"
    dimension = 1
    physics = ("hydro", "gravity", "cosmology", "dark_matter")
    profile_label = "distance from the pancake plane"
    figure = "pancake"
    # caustic_steps 300: in 1D the global step is ~5x shorter against the shock's collapse time than in
    # 2D (the dense core sets it), and at 100 the switch misses the shock (docs/validation.md)
    defaults = merge(PANCAKE_DEFAULTS, {"gravity": {"mesh": 1024}, "viscosity": {"caustic_steps": 300.0}})
    initial = {
        "n_side": pos_int(64, "gas (and dark-matter) particles per box side", high=PER_SIDE[1]),
        "wavelength_mpc": pos_float(128.0, "comoving wavelength of the perturbation, Mpc", low=1e-3, high=1e5),
        "hubble_h": pos_float(0.5, "H0 / (100 km/s/Mpc)", low=0.01, high=10.0),
        "omega_b": Param(float, 0.5, "baryon fraction of the matter (Omega_b, EdS: Omega_m = 1)",
                         bounds=(0.0, 1.0, True, True)),
        "T_i": pos_float(100.0, "initial gas temperature at mean density, K", low=1e-3, high=1e8),
        "mu": pos_float(0.6, "mean molecular weight", low=0.1, high=10.0),
        "a_caustic": pos_float(4.0 / 28.0, "scale factor of the caustic (a_c)", low=1e-6, high=100.0),
        "plane_offset": Param(float, 0.0, "pancake plane from the box centre along k_hat, in wavelengths",
                              bounds=(-1e6, 1e6)),
    }

    # ---- geometry -------------------------------------------------------------------
    def direction(self, cfg):
        """Unit wave vector k_hat."""
        return np.array([1.0])

    def box_side(self, cfg):
        return 1.0

    def n_lattice(self, cfg):
        return (cfg.initial.n_side,) * self.dimension

    def box(self, cfg):
        return np.zeros(self.dimension), np.full(self.dimension, self.box_side(cfg))

    def plane(self, cfg):
        """s0: the pancake plane's k_hat . x (the box centre's, shifted by plane_offset)."""
        return float(self.direction(cfg) @ self.centre(cfg)) + cfg.initial.plane_offset

    def validate(self, cfg):
        i, c = cfg.initial, cfg.cosmology
        require(i.n_side >= 8, "initial.n_side", f"needs at least 8 particles per side (got {i.n_side})")
        require(c.a_start < i.a_caustic, "initial.a_caustic",
                f"the caustic must come after the start (cosmology.a_start = {c.a_start:.4g})")
        self.validate_units(cfg)

    def comoving_length_mpc(self, cfg):
        return cfg.initial.wavelength_mpc

    # ---- the exact solution -------------------------------------------------------------
    def phase(self, cfg, q):
        """2 pi (k_hat . q - s0) of Lagrangian points q."""
        return 2.0 * math.pi * (q @ self.direction(cfg) - self.plane(cfg))

    def wave(self, cfg, a, ph):
        """(displacement, velocity) along k_hat and rho / mean of the exact solution at Lagrangian phase ph."""
        a_c = cfg.initial.a_caustic
        shift = -np.sin(ph) / (2.0 * math.pi)
        return (a / a_c) * shift, (math.sqrt(a) / a_c) * shift, 1.0 / (1.0 - (a / a_c) * np.cos(ph))

    def zeldovich(self, cfg, q, a):
        """Exact (x, v, rho / mean) at Lagrangian q and scale factor a < a_c."""
        k_hat = self.direction(cfg)
        shift, v, over = self.wave(cfg, a, self.phase(cfg, q))
        return q + shift[:, None] * k_hat, v[:, None] * k_hat, over

    def lagrangian(self, cfg):
        side = self.box_side(cfg)
        return lattice(self.n_lattice(cfg), np.zeros(self.dimension), np.full(self.dimension, side))

    def lagrangian_of_ids(self, cfg, ids):
        """q of particles from their ids (gas 0..N-1, dark matter N..2N-1, the same lattice)."""
        n_lattice = self.n_lattice(cfg)
        side = self.box_side(cfg)
        return lattice_at(n_lattice, np.zeros(self.dimension), np.full(self.dimension, side),
                          np.asarray(ids) % int(np.prod(n_lattice)))

    def initial_shape(self, cfg, ids):
        """The Zel'dovich map's Jacobian dx/dq = I - A cos(phase) k_hat k_hat^T at a_start: the lattice's
        kernel deformed as the particles were (an isotropic start would be 1 / (1 - A) too wide along k)."""
        if self.dimension == 1:
            return None
        A = cfg.cosmology.a_start / cfg.initial.a_caustic
        k_hat = self.direction(cfg)
        squeeze = A * np.cos(self.phase(cfg, self.lagrangian_of_ids(cfg, ids)))
        return np.eye(self.dimension) - squeeze[:, None, None] * np.outer(k_hat, k_hat)

    def initial_conditions(self, cfg):
        return self.initial_part(cfg, 0, 1)

    def initial_part(self, cfg, part, parts):
        """Lattice sites [start, stop) of this share: gas ids start..stop-1, dark matter n + the same, both
        displaced by the Zel'dovich map (only the share's sites are built)."""
        i, a0 = cfg.initial, cfg.cosmology.a_start
        n = int(np.prod(self.n_lattice(cfg)))
        start, stop = part_range(n, part, parts)
        ids = np.arange(start, stop, dtype=np.int64)
        q = self.lagrangian_of_ids(cfg, ids)
        m = len(q)
        volume = self.box_side(cfg) ** self.dimension
        x, v, over = self.zeldovich(cfg, q, a0)
        Boundaries(self.boundaries(cfg), *self.box(cfg)).apply(x, v)    # those displaced out: wrapped, as a run does
        u = i.T_i * self.u_per_kelvin(cfg) * over ** (2.0 / 3.0)
        spacing = self.box_side(cfg) / i.n_side * over ** (-1.0 / self.dimension)
        dark = CollisionlessState(pos=x.copy(), vel=v.copy(), mass=np.full(m, (1.0 - i.omega_b) * volume / n),
                                  ids=ids + n)
        return InitialState(pos=x, vel=v, mass=np.full(m, i.omega_b * volume / n), u=u, ids=ids,
                            spacing=spacing, dark_matter=dark)

    def distance(self, cfg, pos):
        """Signed distance from the nearest pancake plane along k_hat (periodic: plane spacing lambda = 1)."""
        s = pos @ self.direction(cfg) - self.plane(cfg)
        return s - np.round(s)

    def invert(self, cfg, s, a):
        """Lagrangian phase offset sq with s = sq - A sin(2 pi sq) / (2 pi) (Newton; monotonic for A < 1)."""
        A = a / cfg.initial.a_caustic
        sq = np.array(s, dtype=float)
        for _ in range(60):
            f = sq - A * np.sin(2 * math.pi * sq) / (2 * math.pi) - s
            sq -= f / (1.0 - A * np.cos(2 * math.pi * sq))
        return sq

    def exact_at(self, cfg, a, s):
        """(rho / mean, v along k_hat, u) of the exact solution at signed distances s from the plane."""
        _, v, over = self.wave(cfg, a, 2 * math.pi * self.invert(cfg, s, a))
        u = cfg.initial.T_i * self.u_per_kelvin(cfg) * (cfg.cosmology.a_start / a) ** 2 * over ** (2.0 / 3.0)
        return over, v, u

    def reference(self, cfg, t, pos):
        """Zel'dovich until the caustic (None after it)."""
        a = self.scale_factor(cfg, t)
        if a >= cfg.initial.a_caustic:
            return None
        over, v, u = self.exact_at(cfg, a, self.distance(cfg, pos))
        rho = cfg.initial.omega_b * over
        return {"rho": rho, "vel": v[:, None] * self.direction(cfg), "P": (cfg.hydro.gamma - 1.0) * rho * u}

    def profile_coordinate(self, cfg, pos):
        return self.distance(cfg, pos)

    def profile_velocity(self, cfg, pos, vel):
        return vel @ self.direction(cfg)

    def diagnostics(self, cfg, t, p, dark_matter=None):
        """Before the caustic: relative L1 of the gas density and the largest position and velocity errors
        of gas and dark matter against Zel'dovich (in units of the displacement and velocity amplitudes);
        after it: the accretion shocks (analysis/pancake.py); always: the extreme temperatures."""
        n = p.n_local
        a = self.scale_factor(cfg, t)
        T = self.temperature(cfg, p.u[:n])
        out = {"scale_factor": a, "T_min": float(T.min()), "T_max": float(T.max())}
        if a < cfg.initial.a_caustic:
            _, _, over = self.zeldovich(cfg, self.lagrangian_of_ids(cfg, p.ids[:n]), a)
            z = {"density_l1_relative": float(np.mean(np.abs(p.rho[:n] / cfg.initial.omega_b - over) / over))}
            z.update(self.map_errors(cfg, a, p.pos[:n], p.vel[:n], p.ids[:n], "gas"))
            if dark_matter is not None:
                m = dark_matter.n_local
                z.update(self.map_errors(cfg, a, dark_matter.pos[:m], dark_matter.vel[:m], dark_matter.ids[:m],
                                         "dark_matter"))
            out["zeldovich"] = z
        else:
            out["shock"] = shock_profile(self.distance(cfg, p.pos[:n]), T, p.rho[:n] / cfg.initial.omega_b,
                                         cfg.initial.T_i, cfg.cosmology.a_start, a,
                                         per_row=n / cfg.initial.n_side)
        return out

    def map_errors(self, cfg, a, pos, vel, ids, label):
        """Largest position and velocity errors against the exact map, relative to its amplitudes."""
        x, v, _ = self.zeldovich(cfg, self.lagrangian_of_ids(cfg, ids), a)
        side = self.box_side(cfg)
        dx = pos - x
        dx -= side * np.round(dx / side)
        amp_x = (a / cfg.initial.a_caustic) / (2 * math.pi)
        amp_v = math.sqrt(a) / cfg.initial.a_caustic / (2 * math.pi)
        return {f"{label}_position_error_max": float(np.abs(dx).max() / amp_x),
                f"{label}_velocity_error_max": float(np.abs(vel - v).max() / amp_v)}
