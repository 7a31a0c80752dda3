"""A box of primordial gas cooling at rest (the physics module `cooling`): a periodic 3D lattice of uniform
density n_H and temperature T0, in code units of 1 kpc, 1e6 Msun and 1 Myr.  Nothing moves, so each
particle's u follows du/dt = -Lambda(u, rho) / rho, which `diagnostics` integrates independently (SciPy's
LSODA at rtol 1e-10, on the same rate tables, at the particles' SPH density) to compare with the box's
temperature at the end."""
import numpy as np

from ..core.config import PER_SIDE, Param, pos_float, pos_int
from ..core.units import CM_PER_PC, G_PER_MSUN, UnitSystem
from ..physics import cooling  # noqa: F401  (registers the module)
from .base import InitialState, Scene, lattice

CM_PER_KPC = 1e3 * CM_PER_PC
S_PER_MYR = 3.15576e13
UNITS = UnitSystem(length_cgs=CM_PER_KPC, mass_cgs=1e6 * G_PER_MSUN, time_cgs=S_PER_MYR)


class CoolingBox(Scene):
    name = "cooling_box"
    summary = "3D box of primordial gas cooling at rest (cooling: H + He in CIE, KWH96 rates) against the ODE"
    dimension = 3
    physics = ("hydro", "cooling")
    defaults = {"time": {"t_end": 18.0}, "output": {"snapshots": 3}}      # T falls from 1e6 K to 2e5 K
    initial = {
        "n_side": pos_int(8, "particles along each side of the box", high=PER_SIDE[3]),
        "box_kpc": pos_float(10.0, "box side, kpc", low=1e-6, high=1e6),
        "n_H": Param(float, 0.1, "hydrogen number density, cm^-3", bounds=(1e-8, 1e4)),
        "T0": Param(float, 1e6, "initial temperature, K", bounds=(1e2, 1e9)),
    }

    def box(self, cfg):
        return np.zeros(3), np.full(3, cfg.initial.box_kpc)

    def particle_count(self, cfg):
        return cfg.initial.n_side ** 3, "initial.n_side"

    def unit_system(self, cfg):
        return UNITS

    def table(self, cfg):
        return cooling.cooling_table(cfg.cooling.hydrogen_fraction, cfg.hydro.gamma)

    def density_cgs(self, cfg):
        return cfg.initial.n_H * cooling.M_PROTON / cfg.cooling.hydrogen_fraction

    def temperature(self, cfg, u):
        return self.table(cfg).t_of_u(np.asarray(u) * (UNITS.length_cgs / UNITS.time_cgs) ** 2)

    def initial_conditions(self, cfg):
        i = cfg.initial
        n = i.n_side
        side = i.box_kpc
        pos = lattice((n, n, n), np.zeros(3), np.full(3, side))
        rho = self.density_cgs(cfg) * UNITS.length_cgs ** 3 / UNITS.mass_cgs
        u = self.table(cfg).u_of_t(i.T0) / (UNITS.length_cgs / UNITS.time_cgs) ** 2
        count = len(pos)
        return InitialState(pos=pos, vel=np.zeros_like(pos), mass=np.full(count, rho * (side / n) ** 3),
                            u=np.full(count, u), ids=np.arange(count, dtype=np.int64), spacing=np.full(count, side / n))

    def exact_temperature(self, cfg, t, rho):
        """T(t) of gas cooling at fixed density rho (g / cm^3) from T0 (SciPy's LSODA on the module's rate), K."""
        from scipy.integrate import solve_ivp

        table = self.table(cfg)
        floor = table.u_of_t(cfg.cooling.T_floor)
        u0 = table.u_of_t(cfg.initial.T0)
        rhs = lambda _, u: np.where(u > floor, table.rate(np.maximum(u, floor), rho), 0.0)      # noqa: E731
        sol = solve_ivp(rhs, (0.0, t * S_PER_MYR), [u0], method="LSODA", rtol=1e-10, atol=1e-6 * floor)
        return float(table.t_of_u(max(sol.y[0, -1], floor)))

    def diagnostics(self, cfg, t, p):
        """The box's mean, lowest and highest temperature at t against the exact T(t) at the density the
        particles have (the SPH estimate on the lattice, `rho_ratio` times the nominal one: cooling goes as
        n_H^2, so the judge takes the run's own density)."""
        n = p.n_local
        temp = self.temperature(cfg, p.u[:n])
        rho = float(p.rho[:n].mean()) * UNITS.mass_cgs / UNITS.length_cgs ** 3
        exact = self.exact_temperature(cfg, t, rho)
        return {"T_mean": float(temp.mean()), "T_min": float(temp.min()), "T_max": float(temp.max()),
                "T_exact": exact, "T_error": float(abs(temp.mean() / exact - 1.0)),
                "rho_ratio": rho / self.density_cgs(cfg)}
