"""Sedov–Taylor point blast in 2D (cylindrical symmetry) at the centre of a periodic square box [0, L)^2.

Uniform density rho0 on a square lattice, a cold ambient gas (pressure
P_ambient, negligible against the blast), and energy E deposited at t = 0 in
the particles within r_inject of the centre, weighted by a cubic-spline kernel
so the deposit is smooth and independent of the lattice phase.  The exact
self-similar solution (nu = 2, E per unit length) is the reference; it ignores
the ambient pressure, which is why P_ambient is tiny.
"""
import numpy as np

from ..analysis.sedov import SedovSolution
from ..core.config import PER_SIDE, Param, pos_float, pos_int
from .base import InitialState, RadialScene, lattice, require


class Sedov2D(RadialScene):
    name = "sedov2d"
    summary = "2D Sedov-Taylor blast wave on a lattice, exact self-similar reference"
    dimension = 2
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.1}}
    initial = {
        "n_side": pos_int(64, "particles per side of the box", high=PER_SIDE[2]),
        "box_size": pos_float(1.0, "side of the periodic box"),
        "rho0": pos_float(1.0, "ambient density"),
        "P_ambient": pos_float(1e-6, "ambient pressure"),
        "energy": pos_float(1.0, "blast energy (per unit length of the cylinder)"),
        "r_inject": Param(float, 2.0, "radius of the energy deposit in lattice spacings",
                          bounds=(1.0, 1e6)),
    }

    def validate(self, cfg):
        i = cfg.initial
        require(i.n_side >= 8, "initial.n_side", f"needs at least 8 particles per side (got {i.n_side})")
        require(i.r_inject < 0.45 * i.n_side, "initial.r_inject", f"a deposit of {i.r_inject:g} lattice spacings "
                f"reaches the periodic images of a box {i.n_side} spacings across: keep it below {0.45 * i.n_side:g}")
        sol = SedovSolution(i.energy, i.rho0, cfg.hydro.gamma, 2)
        r_end = sol.shock_radius(cfg.time.t_end)
        require(r_end < 0.45 * i.box_size, "time.t_end",
                f"the blast (radius {r_end:.3g} at t_end) would reach the periodic images; "
                f"lower t_end or raise initial.box_size")

    def box(self, cfg):
        return np.zeros(2), np.full(2, cfg.initial.box_size)

    def initial_conditions(self, cfg):
        i = cfg.initial
        lo, hi = self.box(cfg)
        pos = lattice((i.n_side, i.n_side), lo, hi)
        dx = i.box_size / i.n_side
        n = len(pos)
        mass = np.full(n, i.rho0 * dx * dx)
        u = np.full(n, i.P_ambient / (i.rho0 * (cfg.hydro.gamma - 1)))
        q = self.profile_coordinate(cfg, pos) / (0.5 * i.r_inject * dx)
        weight = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
        u += i.energy * weight / (weight.sum() * mass)
        return InitialState(pos=pos, vel=np.zeros_like(pos), mass=mass, u=u,
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, dx))

    def solution(self, cfg):
        i = cfg.initial
        return SedovSolution(i.energy, i.rho0, cfg.hydro.gamma, 2)

    def reference_profile(self, cfg, t, coord):
        rho, v, p = self.solution(cfg).profile(coord, t)
        return {"rho": rho, "v": v, "P": p}

    def reference(self, cfg, t, pos):
        r = self.profile_coordinate(cfg, pos)
        rho, v, p = self.solution(cfg).profile(r, t)
        p = np.maximum(p, cfg.initial.P_ambient)
        rhat = (pos - self.centre(cfg)) / np.maximum(r, 1e-300)[:, None]
        return {"rho": rho, "vel": v[:, None] * rhat, "P": p}
