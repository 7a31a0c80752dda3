"""Sod shock tube on a 2D lattice (planar), periodic in y.

The tube of `sod1d` ([0, 2) in x, the dense gas in [0, 1); periodic or walled
in x as `initial.boundary` says) extruded over a periodic width in y.  Both gases sit on regular lattices of equal-mass
particles: the dense gas on a square lattice of spacing 1/n_dense, the light
gas on a lattice stretched by b = round(sqrt(rho_l / rho_r)) rows in y and
(rho_l / rho_r) / b in x (3 and 8/3 for the default ratio 8: axis ratio 0.89,
nearly square), so the two lattices tile the same periodic width exactly.
The reference is the 1D solution along x.
"""
import numpy as np

from ..core.config import PER_SIDE, pos_int
from .base import InitialState, lattice, require
from .sod1d import Sod1D


class Sod2D(Sod1D):
    name = "sod2d"
    summary = "2D planar Sod shock tube on lattices of equal-mass particles, exact Riemann reference"
    dimension = 2
    # eta = 1.5 (~28 neighbours): the isotropic kernel on the lattice stretched ~2.3:1 by the
    # rarefaction sees too few particles along x at eta = 1.2348 (docs/validation.md).
    defaults = {"hydro": {"gamma": 1.4}, "time": {"t_end": 0.2}, "kernel": {"eta": 1.5}}
    initial = dict(Sod1D.initial)
    initial["n_dense"] = pos_int(128, "dense-gas particles per unit length in x and y", high=PER_SIDE[2])
    initial["rows_dense"] = pos_int(24, "dense-gas rows across the periodic width (a multiple of the light-gas "
                                    "row factor)", high=PER_SIDE[2])

    def row_factor(self, cfg):
        i = cfg.initial
        return max(int(round(np.sqrt(i.rho_left / i.rho_right))), 1)

    def particle_count(self, cfg):
        i = cfg.initial
        return (i.n_dense * i.rows_dense + self.light_columns(cfg) * (i.rows_dense // self.row_factor(cfg)),
                "initial.n_dense")

    def light_columns(self, cfg):
        i = cfg.initial
        ratio = i.rho_left / i.rho_right
        return int(round(i.n_dense * self.row_factor(cfg) / ratio))

    def width(self, cfg):
        return cfg.initial.rows_dense / cfg.initial.n_dense

    def validate(self, cfg):
        b = self.row_factor(cfg)
        require(cfg.initial.rows_dense % b == 0, "initial.rows_dense",
                f"must be a multiple of {b} so the light-gas lattice tiles the width")
        require(self.light_columns(cfg) >= 1, "initial.rho_right",
                "too light: the light gas would hold zero particles")

    def box(self, cfg):
        return np.array([0.0, 0.0]), np.array([2.0, self.width(cfg)])

    def initial_conditions(self, cfg):
        i = cfg.initial
        gamma = cfg.hydro.gamma
        w = self.width(cfg)
        b = self.row_factor(cfg)
        n_cols = self.light_columns(cfg)
        n_rows = i.rows_dense // b
        dense = lattice((i.n_dense, i.rows_dense), np.array([0.0, 0.0]), np.array([1.0, w]))
        light = lattice((n_cols, n_rows), np.array([1.0, 0.0]), np.array([2.0, w]))
        pos = np.concatenate([dense, light])
        n_d = len(dense)
        is_dense = np.arange(len(pos)) < n_d
        mass = np.where(is_dense, i.rho_left * w / n_d, i.rho_right * w / len(light))
        u = np.where(is_dense, i.P_left / (i.rho_left * (gamma - 1)), i.P_right / (i.rho_right * (gamma - 1)))
        vel = np.zeros_like(pos)
        vel[:, 0] = np.where(is_dense, i.v_left, i.v_right)
        spacing = np.sqrt(mass / np.where(is_dense, i.rho_left, i.rho_right))
        return InitialState(pos=pos, vel=vel, mass=mass, u=u,
                            ids=np.arange(len(pos), dtype=np.int64), spacing=spacing)
