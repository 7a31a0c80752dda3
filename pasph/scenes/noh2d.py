"""Noh (1987) implosion in 2D (cylindrical), square lattice with open edges.

Uniform gas of density rho0 on a square lattice over [0, 2L)^2, nearly cold
(pressure P_ambient), every particle moving towards the box centre (L, L) at
speed v0 (a particle exactly at the centre, which exists for odd n_side, is at
rest); r below is the distance from the centre.
A shock moves out at (gamma - 1) v0 / 2 (t / 3 for gamma = 5/3), leaving gas at
rest with density 16 rho0 and u = v0^2 / 2 (analysis/noh.py derives it).

The exact solution assumes the inflow never ends; a finite box cannot supply
it.  The edges are open: nothing pushes on the outermost particles, and since
the gas is cold (sound speed ~ sqrt(gamma P_ambient / rho0) ~ 1e-3 v0) no
rarefaction runs inwards from the edge -- the edge particles just coast in
with everyone else.  What the box does lack is the gas that started outside
it: the gas at radius r at time t started at r + v0 t, so the edge of the
gas (on the axes, where the box is narrowest) is at L - v0 t, and the SPH
density there is short by up to one kernel support (2 eta dx).  The exact
solution therefore holds for

    r < r_valid(t) = min(L / 2, L - v0 t - 2 eta dx),

and only there should a run be compared with it (`comparison_mask`).  For
the defaults (L = 1, v0 = 1, t_end = 0.6, n_side = 64, eta = 1.2348):
the edge disturbance reaches r = 0.40 - 0.08 = 0.32 by t_end, so r_valid =
0.32, not L / 2 = 0.5; the shock is at R = 0.2.  `reference` still returns the
exact solution for every particle (what the run summary averages over).
"""
import numpy as np

from ..analysis.noh import NohSolution, origin_density_deficit, preshock_heated
from ..core.config import PER_SIDE, pos_float, pos_int
from .base import InitialState, RadialScene, centred_lattice, require

# The shock must stay within this fraction of r_valid at t_end, so a band of
# undisturbed pre-shock gas is left to compare with.
SHOCK_FRACTION = 0.8


class Noh2D(RadialScene):
    name = "noh2d"
    summary = "2D cylindrical Noh implosion on a lattice with open edges, exact reference"
    dimension = 2
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.6}}
    initial = {
        "n_side": pos_int(64, "particles per side of the box", high=PER_SIDE[2]),
        "half_width": pos_float(1.0, "half-width L of the box [0, 2L)^D, the implosion at its centre"),
        "rho0": pos_float(1.0, "ambient density"),
        "v0": pos_float(1.0, "inflow speed towards the centre"),
        "P_ambient": pos_float(1e-6, "ambient pressure"),
    }

    # ---- geometry --------------------------------------------------------------------
    def spacing(self, cfg):
        """Initial lattice spacing 2 L / n_side."""
        return 2.0 * cfg.initial.half_width / cfg.initial.n_side

    def edge_margin(self, cfg):
        """One kernel support at the initial density, 2 eta dx: how far the SPH edge deficit reaches."""
        return 2.0 * cfg.kernel.eta * self.spacing(cfg)

    def comparison_radius(self, cfg, t=None):
        """r_valid(t) = min(L/2, L - v0 t - 2 eta dx): inside it the finite box is the infinite inflow."""
        t = cfg.time.t_end if t is None else float(t)
        i = cfg.initial
        return min(0.5 * i.half_width, i.half_width - i.v0 * t - self.edge_margin(cfg))

    def comparison_mask(self, cfg, pos, t=None):
        """Particles the tests should compare with the exact solution (r < r_valid(t), t = t_end by default)."""
        return self.profile_coordinate(cfg, pos) < self.comparison_radius(cfg, t)

    def validate(self, cfg):
        i = cfg.initial
        require(i.n_side >= 8, "initial.n_side", f"needs at least 8 particles per side (got {i.n_side})")
        t_end = cfg.time.t_end
        r_shock = float(self.solution(cfg).shock_radius(t_end))
        r_valid = self.comparison_radius(cfg, t_end)
        require(r_shock < SHOCK_FRACTION * r_valid, "time.t_end",
                f"the shock (radius {r_shock:.3g} at t_end) must stay well inside the region the open box "
                f"still models, r < {max(r_valid, 0.0):.3g} (the lesser of L/2 and L - v0 t_end - 2 eta dx); "
                f"lower t_end or raise initial.half_width")

    def box(self, cfg):
        return np.zeros(self.dimension), np.full(self.dimension, 2.0 * cfg.initial.half_width)

    def boundaries(self, cfg):
        return ("open",) * self.dimension

    # ---- particles -------------------------------------------------------------------
    def initial_conditions(self, cfg):
        i = cfg.initial
        lo, hi = self.box(cfg)
        pos = centred_lattice((i.n_side,) * self.dimension, lo, hi)
        dx = self.spacing(cfg)
        n = len(pos)
        r = self.profile_coordinate(cfg, pos)
        # The centred lattice holds the centre exactly (odd n_side; r = 0 there) or not at all.
        rhat = np.where(r[:, None] > 0, (pos - self.centre(cfg)) / np.where(r > 0, r, 1.0)[:, None], 0.0)
        mass = np.full(n, i.rho0 * dx * dx if self.dimension == 2 else i.rho0 * dx ** self.dimension)
        u = np.full(n, self.initial_energy(cfg))
        return InitialState(pos=pos, vel=-i.v0 * rhat, mass=mass, u=u,
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, dx))

    def initial_energy(self, cfg):
        """u of the ambient gas, P_ambient / ((gamma - 1) rho0)."""
        i = cfg.initial
        return i.P_ambient / ((cfg.hydro.gamma - 1.0) * i.rho0)

    # ---- reference -------------------------------------------------------------------
    def solution(self, cfg):
        i = cfg.initial
        return NohSolution(cfg.hydro.gamma, self.dimension, rho0=i.rho0, v0=i.v0)

    def _exact(self, cfg, t, r):
        """(rho, v_r, P); the cold pre-shock P = 0 replaced by the ambient gas compressed adiabatically."""
        rho, v, p = self.solution(cfg).profile(r, t)
        ahead = r > self.solution(cfg).shock_radius(t) if t > 0 else np.ones(r.shape, dtype=bool)
        p = np.where(ahead, cfg.initial.P_ambient * (rho / cfg.initial.rho0) ** cfg.hydro.gamma, p)
        return rho, v, p

    def reference_profile(self, cfg, t, coord):
        rho, v, p = self._exact(cfg, t, np.asarray(coord, dtype=float))
        return {"rho": rho, "v": v, "P": p}

    def reference(self, cfg, t, pos):
        r = self.profile_coordinate(cfg, pos)
        rho, v, p = self._exact(cfg, t, r)
        rhat = (pos - self.centre(cfg)) / np.maximum(r, 1e-300)[:, None]
        return {"rho": rho, "vel": v[:, None] * rhat, "P": p}

    # ---- diagnostics -----------------------------------------------------------------
    def origin_density_deficit(self, cfg, t, pos, rho):
        """1 - mean(rho within 2 lattice spacings of the centre) / rho_inner (16 rho0 for gamma = 5/3)."""
        return origin_density_deficit(rho, self.profile_coordinate(cfg, pos), self.spacing(cfg),
                            self.solution(cfg).inner_density)

    def preshock_heated(self, cfg, t, pos, u, rho):
        """Pre-shock particles (R(t) + 2 dx < r < r_valid(t)) with u above 10 x the adiabatic u."""
        i = cfg.initial
        r = self.profile_coordinate(cfg, pos)
        r_lo = float(self.solution(cfg).shock_radius(t)) + 2.0 * self.spacing(cfg)
        return preshock_heated(r, u, rho, r_lo, self.comparison_radius(cfg, t), self.initial_energy(cfg),
                               i.rho0, cfg.hydro.gamma)

    def diagnostics(self, cfg, t, p):
        n = p.n_local
        return {"origin_density_deficit": float(self.origin_density_deficit(cfg, t, p.pos[:n], p.rho[:n])),
                "preshock_heated": int(self.preshock_heated(cfg, t, p.pos[:n], p.u[:n], p.rho[:n]))}


class Noh3D(Noh2D):
    """The spherical Noh implosion: the same scene on a cubic lattice in [0, 2L)^3 (64 rho0 behind the
    shock for gamma = 5/3), at 32^3 by default."""
    name = "noh3d"
    summary = "3D spherical Noh implosion on a lattice with open faces, exact reference"
    dimension = 3
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.5}}
    initial = dict(Noh2D.initial, n_side=pos_int(32, "particles per side of the box", high=PER_SIDE[3]))
