"""Gresho-Chan (1990) vortex: a stationary rotating equilibrium at the centre of the periodic box [0, 1)^2.

Uniform density 1 on a square lattice, the azimuthal velocity and the
pressure of analysis/gresho.py about the box centre (u = P / ((gamma - 1) rho)).  The exact
solution is the initial state at every t, so the test measures how well the
scheme keeps a pure rotation still: the L1 error of v_phi over r < 0.4
(`velocity_error`), and whether a shock switch stays quiet in the rigidly
rotating core r < 0.2 (`core_mask`).  The default t_end is one turnover of
the velocity peak at r = 0.2, 2 pi 0.2 = 1.2566.
"""
import numpy as np

from ..analysis.gresho import R_PEAK, TURNOVER_TIME, GreshoSolution, azimuthal_velocity, vphi_l1_error
from ..core.config import PER_SIDE, pos_int
from .base import InitialState, Scene, lattice, require


class Gresho2D(Scene):
    name = "gresho2d"
    summary = "2D Gresho-Chan vortex (stationary rotation) in a periodic box, exact reference"
    dimension = 2
    profile_label = "r"
    velocity_label = r"v_\phi"
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": TURNOVER_TIME}}
    initial = {
        "n_side": pos_int(64, "particles per side of the box", high=PER_SIDE[2]),
    }

    def validate(self, cfg):
        n = cfg.initial.n_side
        require(n >= 8, "initial.n_side", f"needs at least 8 particles per side (got {n})")

    def box(self, cfg):
        return np.zeros(2), np.ones(2)

    def initial_conditions(self, cfg):
        n_side = cfg.initial.n_side
        lo, hi = self.box(cfg)
        pos = lattice((n_side, n_side), lo, hi)
        dx = 1.0 / n_side
        n = len(pos)
        ref = self.reference(cfg, 0.0, pos)
        mass = ref["rho"] * dx * dx
        u = ref["P"] / ((cfg.hydro.gamma - 1.0) * ref["rho"])
        return InitialState(pos=pos, vel=ref["vel"], mass=mass, u=u,
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, dx))

    def solution(self, cfg):
        return GreshoSolution()

    def profile_coordinate(self, cfg, pos):
        """r from the vortex centre (the box centre)."""
        d = pos - self.centre(cfg)
        return np.hypot(d[:, 0], d[:, 1])

    def profile_velocity(self, cfg, pos, vel):
        return azimuthal_velocity(pos, vel, self.centre(cfg))

    def reference_profile(self, cfg, t, coord):
        rho, v, p = self.solution(cfg).profile(np.asarray(coord, dtype=float), t)
        return {"rho": rho, "v": v, "P": p}

    def reference(self, cfg, t, pos):
        r = self.profile_coordinate(cfg, pos)
        rho, v_phi, p = self.solution(cfg).profile(r, t)
        d = pos - self.centre(cfg)
        phi_hat = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(r, 1e-300)[:, None]
        return {"rho": rho, "vel": v_phi[:, None] * phi_hat, "P": p}

    def core_mask(self, cfg, pos):
        """Particles in the rigidly rotating core r < 0.2 (div v = 0 and no shock: a switch must stay off)."""
        return self.profile_coordinate(cfg, pos) < R_PEAK

    def velocity_error(self, cfg, pos, vel):
        """L1 error of v_phi over r < 0.4: mean |v_phi - v_phi_exact|."""
        return vphi_l1_error(pos, vel, self.centre(cfg))

    def step_counts(self, cfg, p):
        n = p.n_local
        return {"caustic_flags_core": int(p.caustic[:n][self.core_mask(cfg, p.pos[:n])].sum())}

    def diagnostics(self, cfg, t, p):
        n = p.n_local
        return {"vphi_l1": float(self.velocity_error(cfg, p.pos[:n], p.vel[:n]))}
