"""Rayleigh-Taylor instability in 2D: a heavy fluid over a light one in uniform gravity (the physics module
`external_gravity`), periodic in x, walls in y.

The setup of Abel (2011) and Hopkins (2015): box [0, 1/2] x [0, 1], rho = 2 above y = 1/2 and 1 below (a
tanh step of width `initial.width`), g = -1/2, gamma = 1.4, hydrostatic P = P0 + g int rho dy with P = 2.5 at
the interface, and a single-mode seed v_y = delta (1 + cos(4 pi (x - 1/4))) (1 + cos(3 pi (y - 1/2))) / 4.
The particles sit on one square lattice with masses rho dx dy.  Linear theory: the mode (lambda = 1/2)
grows as exp(sigma t), sigma = sqrt(A k |g|) = 1.45 for the Atwood number A = 1/3; `diagnostics`
reports where the heavy fluid's spike and the light fluid's bubble have reached.
"""
import numpy as np

from ..core.config import PER_SIDE, pos_float, pos_int
from ..physics import external_gravity  # noqa: F401  (registers the module)
from .base import InitialState, Scene, lattice


class RayleighTaylor2D(Scene):
    name = "rayleigh_taylor2d"
    summary = "2D Rayleigh-Taylor instability: heavy over light gas in uniform gravity (external_gravity)"
    dimension = 2
    physics = ("hydro", "external_gravity")
    # Wendland C4 at eta 1.8 with Balsara, as for Kelvin-Helmholtz: the lattice noise stays below the seed
    defaults = {"hydro": {"gamma": 1.4}, "time": {"t_end": 3.0}, "external_gravity": {"g": -0.5},
                "viscosity": {"switch": "balsara"}, "kernel": {"name": "wendland_c4", "eta": 1.8}}
    initial = {
        "n_x": pos_int(32, "particles across the box (x); 2 n_x rows in y", high=PER_SIDE[2]),
        "rho_heavy": pos_float(2.0, "density of the upper fluid"),
        "rho_light": pos_float(1.0, "density of the lower fluid"),
        "P_interface": pos_float(2.5, "pressure at the interface y = 1/2"),
        "delta": pos_float(0.025, "amplitude of the velocity seed"),
        "width": pos_float(0.05, "width of the tanh density step"),
    }

    def box(self, cfg):
        return np.zeros(2), np.array([0.5, 1.0])

    def boundaries(self, cfg):
        return ("periodic", "reflecting")

    def particle_count(self, cfg):
        return 2 * cfg.initial.n_x ** 2, "initial.n_x"

    def density(self, cfg, y):
        i = cfg.initial
        step = 0.5 * (1.0 + np.tanh((y - 0.5) / i.width))
        return i.rho_light + (i.rho_heavy - i.rho_light) * step

    def pressure(self, cfg, y):
        """Hydrostatic: dP/dy = g rho, integrated exactly for the tanh step."""
        i, g = cfg.initial, cfg.external_gravity.g
        mean = 0.5 * (i.rho_heavy + i.rho_light)
        jump = 0.5 * (i.rho_heavy - i.rho_light)
        integral = mean * (y - 0.5) + jump * i.width * np.log(np.cosh((y - 0.5) / i.width))
        return i.P_interface + g * integral

    def validate(self, cfg):
        if np.min(self.pressure(cfg, np.array([0.0, 1.0]))) <= 0:
            from ..core.config import ConfigError
            raise ConfigError("initial.P_interface", "the hydrostatic pressure falls to zero inside the box")

    def initial_conditions(self, cfg):
        i = cfg.initial
        nx, ny = i.n_x, 2 * i.n_x
        dx = 0.5 / nx
        pos = lattice((nx, ny), np.zeros(2), np.array([0.5, 1.0]))
        x, y = pos[:, 0], pos[:, 1]
        rho = self.density(cfg, y)
        u = self.pressure(cfg, y) / ((cfg.hydro.gamma - 1.0) * rho)
        vel = np.zeros_like(pos)
        vel[:, 1] = i.delta * (1 + np.cos(4 * np.pi * (x - 0.25))) * (1 + np.cos(3 * np.pi * (y - 0.5))) / 4
        n = len(pos)
        return InitialState(pos=pos, vel=vel, mass=rho * dx * dx, u=u, ids=np.arange(n, dtype=np.int64),
                            spacing=np.full(n, dx))

    def diagnostics(self, cfg, t, p):
        """How far the heavy fluid's spike has fallen and the light fluid's bubble risen past y = 1/2
        (the fluids by their initial side, from the ids' lattice rows)."""
        n = p.n_local
        heavy = (p.ids[:n] % (2 * cfg.initial.n_x)) >= cfg.initial.n_x
        y = p.pos[:n, 1]
        return {"spike_depth": float(0.5 - y[heavy].min()), "bubble_height": float(y[~heavy].max() - 0.5)}
