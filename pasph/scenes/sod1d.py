"""Sod shock tube in 1D (Sod 1978), set up as SWIFT's SodShock_1D example.

Box [0, 2): the dense state fills [0, 1) and the light state [1, 2).  With
`initial.boundary = "periodic"` (the default) the box holds two interfaces
(x = 1 and x = 0 = 2, the second mirrored); with "reflecting" the tube is
closed by walls at 0 and 2 (mirror ghosts) and holds one interface, x = 1.
Equal-mass particles on regular spacings (n_dense per unit length in the dense
gas, n_dense * rho_right / rho_left in the light gas).  Until the two wave
fans meet (t < ~0.28 for the default states) the exact solution is the
superposition of the two Riemann problems.
"""
import numpy as np

from ..analysis.riemann import riemann_profile, sod_periodic_profile
from ..core.config import PER_SIDE, Param, number, pos_float, pos_int
from .base import InitialState, PlanarScene, require


class Sod1D(PlanarScene):
    name = "sod1d"
    summary = "1D Sod shock tube, periodic box with two interfaces, exact Riemann reference"
    dimension = 1
    # eta = 1 (h = dx, support 2 dx): the M4 kernel is a partition of unity on a uniform 1D lattice
    # when h / dx is an integer, so the undisturbed gas has no summation bias (at eta = 1.2348 it is
    # +0.23%, a resolution-independent floor in the L1 norm); see docs/validation.md.
    defaults = {"hydro": {"gamma": 1.4}, "time": {"t_end": 0.2}, "kernel": {"eta": 1.0}}
    initial = {
        "n_dense": pos_int(800, "particles per unit length in the dense (left) gas", high=PER_SIDE[1]),
        "rho_left": pos_float(1.0, "density of the left (dense) state"),
        "P_left": pos_float(1.0, "pressure of the left state"),
        "v_left": number(0.0, "x velocity of the left state"),
        "rho_right": pos_float(0.125, "density of the right (light) state"),
        "P_right": pos_float(0.1, "pressure of the right state"),
        "v_right": number(0.0, "x velocity of the right state"),
        "boundary": Param(str, "periodic", "x boundary: periodic (two interfaces) or reflecting walls",
                          choices=("periodic", "reflecting")),
    }

    def states(self, cfg):
        i = cfg.initial
        return (i.rho_left, i.v_left, i.P_left), (i.rho_right, i.v_right, i.P_right)

    def n_light(self, cfg):
        i = cfg.initial
        return int(round(i.n_dense * i.rho_right / i.rho_left))

    def particle_count(self, cfg):
        return cfg.initial.n_dense + self.n_light(cfg), "initial.n_dense"

    def validate(self, cfg):
        require(self.n_light(cfg) >= 1, "initial.rho_right",
                "too light: the light gas would hold zero particles")

    def box(self, cfg):
        return np.array([0.0]), np.array([2.0])

    def boundaries(self, cfg):
        return (cfg.initial.boundary,) + ("periodic",) * (self.dimension - 1)

    def tube_profile(self, cfg, t, x):
        """(rho, v_x, P) of the exact solution along the tube."""
        left, right = self.states(cfg)
        if cfg.initial.boundary == "periodic":
            return sod_periodic_profile(x, t, 0.0, 2.0, 1.0, left, right, cfg.hydro.gamma)
        return riemann_profile(x, t, 1.0, left, right, cfg.hydro.gamma)

    def initial_conditions(self, cfg):
        i = cfg.initial
        gamma = cfg.hydro.gamma
        n_l, n_r = i.n_dense, self.n_light(cfg)
        x = np.concatenate([(np.arange(n_l) + 0.5) / n_l, 1.0 + (np.arange(n_r) + 0.5) / n_r])
        dense = x < 1.0
        mass = np.where(dense, i.rho_left / n_l, i.rho_right / n_r)
        u = np.where(dense, i.P_left / (i.rho_left * (gamma - 1)), i.P_right / (i.rho_right * (gamma - 1)))
        vel = np.where(dense, i.v_left, i.v_right)[:, None]
        spacing = np.where(dense, 1.0 / n_l, 1.0 / n_r)
        return InitialState(pos=x[:, None], vel=vel, mass=mass, u=u,
                            ids=np.arange(x.size, dtype=np.int64), spacing=spacing)
