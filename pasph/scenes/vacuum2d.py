"""Expansion into vacuum on a 2D lattice (planar), periodic in y: `vacuum1d` extruded over a width."""
import numpy as np

from ..core.config import PER_SIDE, pos_int
from .base import InitialState, lattice
from .vacuum1d import Vacuum1D


class Vacuum2D(Vacuum1D):
    name = "vacuum2d"
    summary = "2D planar expansion into vacuum (half the periodic box empty), exact rarefaction reference"
    dimension = 2
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.08}, "kernel": {"eta": 1.5}}
    initial = dict(Vacuum1D.initial)
    initial["n_gas"] = pos_int(64, "gas particles per unit length in x and y", high=PER_SIDE[2])
    initial["rows"] = pos_int(12, "lattice rows across the periodic width", high=PER_SIDE[2])

    def particle_count(self, cfg):
        return cfg.initial.n_gas * cfg.initial.rows, "initial.n_gas"

    def width(self, cfg):
        return cfg.initial.rows / cfg.initial.n_gas

    def initial_conditions(self, cfg):
        i = cfg.initial
        w = self.width(cfg)
        pos = lattice((i.n_gas, i.rows), np.array([0.0, 0.0]), np.array([1.0, w]))
        n = len(pos)
        return InitialState(pos=pos, vel=np.zeros_like(pos), mass=np.full(n, i.rho0 * w / n),
                            u=np.full(n, i.P0 / (i.rho0 * (cfg.hydro.gamma - 1.0))),
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, 1.0 / i.n_gas))
