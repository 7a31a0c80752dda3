"""Expansion of a gas into vacuum in 1D: half the box is empty.

Box [0, 2), periodic: uniform gas at rest fills [0, 1), [1, 2) is vacuum.  Two
rarefactions run into the vacuum (from x = 1 to the right, from x = 0 = 2 to
the left) with fronts at 2 c0 t / (gamma - 1); the exact solution is their
superposition until the fronts meet at x = 1.5 (t = (gamma - 1) / (4 c0)) or
the heads meet at x = 0.5 (t = 1 / (2 c0)).  The slabs of an MPI run start
equal in width, so the ranks over the vacuum own no particle at the start:
the scene exercises empty ranks (`parallel.balance_threshold` large keeps
the slabs still) as much as the vacuum front.
"""
import numpy as np

from ..analysis.riemann import vacuum_profile
from ..core.config import PER_SIDE, pos_float, pos_int
from .base import InitialState, PlanarScene, require


class Vacuum1D(PlanarScene):
    name = "vacuum1d"
    summary = "1D expansion into vacuum (half the periodic box empty), exact rarefaction reference"
    dimension = 1
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.08}, "kernel": {"eta": 1.0}}
    initial = {
        "n_gas": pos_int(400, "particles per unit length in the gas", high=PER_SIDE[1]),
        "rho0": pos_float(1.0, "density of the gas"),
        "P0": pos_float(1.0, "pressure of the gas"),
    }

    def sound_speed(self, cfg):
        return float(np.sqrt(cfg.hydro.gamma * cfg.initial.P0 / cfg.initial.rho0))

    def t_meet(self, cfg):
        c0 = self.sound_speed(cfg)
        return min((cfg.hydro.gamma - 1.0) / (4.0 * c0), 1.0 / (2.0 * c0))

    def validate(self, cfg):
        t_meet = self.t_meet(cfg)
        require(cfg.time.t_end < t_meet, "time.t_end",
                f"the two rarefactions meet at t = {t_meet:.4g}: the exact reference ends there")

    def box(self, cfg):
        lo = np.zeros(self.dimension)
        return lo, np.concatenate([[2.0], self.width(cfg) * np.ones(self.dimension - 1)])

    def width(self, cfg):
        return 1.0

    def tube_profile(self, cfg, t, x):
        """(rho, v_x, P) of the exact solution: each point takes its nearer interface (x = 1 or 0 = 2)."""
        gas = (cfg.initial.rho0, 0.0, cfg.initial.P0)
        xw = np.mod(np.asarray(x, dtype=float) - 0.5, 2.0) + 0.5        # in [0.5, 2.5): gas [0.5, 1) U [2, 2.5)
        right = vacuum_profile(xw, t, 1.0, gas, cfg.hydro.gamma)
        left = vacuum_profile(3.0 - xw, t, 1.0, gas, cfg.hydro.gamma)   # mirror about 1.5
        near_right = xw < 1.5
        return (np.where(near_right, right[0], left[0]), np.where(near_right, right[1], -left[1]),
                np.where(near_right, right[2], left[2]))

    def particle_count(self, cfg):
        return cfg.initial.n_gas, "initial.n_gas"

    def initial_conditions(self, cfg):
        i = cfg.initial
        x = (np.arange(i.n_gas) + 0.5) / i.n_gas
        mass = np.full(x.size, i.rho0 / i.n_gas)
        u = np.full(x.size, i.P0 / (i.rho0 * (cfg.hydro.gamma - 1.0)))
        return InitialState(pos=x[:, None], vel=np.zeros((x.size, 1)), mass=mass, u=u,
                            ids=np.arange(x.size, dtype=np.int64), spacing=np.full(x.size, 1.0 / i.n_gas))
