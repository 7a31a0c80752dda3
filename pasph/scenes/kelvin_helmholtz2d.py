"""Kelvin-Helmholtz instability in 2D: the well-posed test of McNally, Lyra & Passy (2012, ApJS 201, 18).

Periodic unit box [0, 1)^2.  A dense band (rho2 = 2, v_x = U2 = -0.5) fills 1/4 < y < 3/4 and light
gas (rho1 = 1, v_x = U1 = 0.5) the rest; density and v_x change smoothly across both interfaces
(exponential ramps of width L = 0.025, continuous with a continuous derivative:
analysis/kelvin_helmholtz.py has the formulas), the pressure is uniform (P = 2.5, gamma = 5/3) and a
single mode v_y = A sin(4 pi x) (A = 0.01) seeds the instability.  The diagnostic is McNally's mode
amplitude of v_y (their eqs. 10-13, volume m/rho per particle): `diagnostics.mode_amplitude` at the
end of the run, beside the grid reference at that time (`mode_amplitude_reference`, from
analysis/data/kh_reference.csv, written by bench/kh_reference.py with the grid code pyro);
`analysis.kelvin_helmholtz.mode_amplitude_series(out_dir)` gives M at every snapshot.

Equal-mass particles on rows of locally square spacing.  The nominal spacing at height y is
s(y) = (1 / n_side) sqrt(rho1 / rho(y)) (n_side particles per unit length in the light gas,
sqrt(rho2 / rho1) n_side in the dense band), so the rows are laid out evenly in the coordinate
xi(y) = int_0^y dy' / s(y'): N_rows = round(xi(1)) rows, row j nominally at xi = (j + 1/2) xi(1) / N_rows,
holding n_j = round(1 / s(y_j)) particles evenly spaced in x (x_i = (i + 1/2) / n_j).  The particle
mass is then m = (total mass) / sum_j n_j, and the rows are moved in y so that each holds exactly its
share of the cumulative mass: row j spans [Y(m N_j), Y(m N_{j+1})) with N_j = sum_{k<j} n_k and Y the
inverse of the cumulative mass per unit width int_0^y rho dy' (closed form), and sits at the mass
midpoint Y(m (N_j + n_j / 2)).  The particles' mean density over any row is therefore the exact
profile's, whatever the rounding of n_j, and the spacing stays square to within one particle per row
(in the uniform regions the rows are square lattices; in the ramps n_j changes by one particle every
row or two).  u = P / ((gamma - 1) rho(y)) from the exact profile at each particle.  Ids follow the rows
(global, from the layout alone).

Defaults: Wendland C4 at eta = 2.6 (~85 neighbours) and the Cullen-Dehnen switch with no alpha floor
(viscosity.alpha_min = 0): the viscosity only where the flow converges, so the shear layer is
inviscid, as in the SPH codes that pass this test.  With the base cubic spline at eta = 1.2348 (~19
neighbours) the particle noise of the shearing rows swamps the seed and M never grows at n_side <= 64
whatever the switch (inviscid included); with an always-on alpha = 1 the viscosity thickens the shear
layer until the mode is stable; at eta = 1.8 with Balsara's switch (the earlier default) M(1.5) was
41% low at 64 (docs/validation.md has the measurements).
"""
import numpy as np

from ..analysis import kelvin_helmholtz as kh
from ..core.config import PER_SIDE, number, pos_float, pos_int
from .base import InitialState, Scene, require

FINE = 1 << 16      # points of the fine y grid on which the layout's maps are tabulated and inverted


class KelvinHelmholtz2D(Scene):
    name = "kelvin_helmholtz2d"
    summary = ("2D Kelvin-Helmholtz instability, McNally et al. (2012) smooth setup, periodic unit box, "
               "mode amplitude against a grid-code reference")
    dimension = 2
    profile_label = "y"
    # Wendland C4 at eta = 2.6 and Cullen-Dehnen without an alpha floor (the module docstring says why)
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 1.5}, "output": {"snapshots": 16},
                "kernel": {"name": "wendland_c4", "eta": 2.6},
                "viscosity": {"switch": "cullen_dehnen", "alpha_min": 0.0}}
    initial = {
        "n_side": pos_int(64, "particles per unit length in the light gas (the dense band has "
                              "sqrt(rho2 / rho1) times as many)", high=PER_SIDE[2]),
        "rho1": pos_float(1.0, "density of the light gas (y < 1/4 and y > 3/4)"),
        "rho2": pos_float(2.0, "density of the dense band (1/4 < y < 3/4)"),
        "U1": number(0.5, "x velocity of the light gas"),
        "U2": number(-0.5, "x velocity of the dense band"),
        "L": pos_float(0.025, "e-folding width of the smooth density and velocity transitions"),
        "P0": pos_float(2.5, "uniform pressure"),
        "amplitude": number(0.01, "amplitude A of the seed v_y = A sin(4 pi x)"),
    }

    def validate(self, cfg):
        i = cfg.initial
        require(i.n_side >= 8, "initial.n_side", f"needs at least 8 particles per unit length (got {i.n_side})")
        require(i.L < 0.125, "initial.L", f"must be < 1/8 so the two interfaces stay apart (got {i.L})")
        ratio = max(i.rho1, i.rho2) / min(i.rho1, i.rho2)
        require(ratio <= 100.0, "initial.rho2", f"density ratio {ratio:.3g} too large for equal-mass rows (<= 100)")

    def particle_count(self, cfg):
        """An upper bound: the whole box at the dense band's spacing."""
        i = cfg.initial
        return int(i.n_side ** 2 * max(1.0, i.rho2 / i.rho1, i.rho1 / i.rho2)), "initial.n_side"

    def box(self, cfg):
        return np.array([0.0, 0.0]), np.array([1.0, 1.0])

    # ---- the profile -------------------------------------------------------------------
    def density(self, cfg, y):
        i = cfg.initial
        return kh.density_profile(y, i.rho1, i.rho2, i.L)

    def x_velocity(self, cfg, y):
        i = cfg.initial
        return kh.velocity_profile(y, i.U1, i.U2, i.L)

    def reference_profile(self, cfg, t, coord):
        """The initial profile along y (the steady state the seed perturbs): only exact at t = 0."""
        if t > 0:
            return None
        y = np.asarray(coord, dtype=float)
        return {"rho": self.density(cfg, y), "v": self.x_velocity(cfg, y), "P": np.full(y.shape, cfg.initial.P0)}

    def profile_coordinate(self, cfg, pos):
        return pos[:, 1]

    def profile_velocity(self, cfg, pos, vel):
        return vel[:, 0]

    # ---- particles ---------------------------------------------------------------------
    def rows(self, cfg):
        """(y of each row, particles in each row, particle mass) of the equal-mass layout."""
        i = cfg.initial
        y = np.linspace(0.0, 1.0, FINE + 1)
        inv_s = i.n_side * np.sqrt(self.density(cfg, y) / i.rho1)          # 1 / s(y)
        xi = np.concatenate([[0.0], np.cumsum(0.5 * (inv_s[1:] + inv_s[:-1]) * np.diff(y))])
        n_rows = max(int(round(xi[-1])), 1)
        y_nominal = np.interp((np.arange(n_rows) + 0.5) * xi[-1] / n_rows, xi, y)
        per_row = np.maximum(np.rint(i.n_side * np.sqrt(self.density(cfg, y_nominal) / i.rho1)), 1).astype(np.int64)
        mass_curve = kh.cumulative_mass(y, i.rho1, i.rho2, i.L)
        m = float(mass_curve[-1]) / int(per_row.sum())
        before = np.concatenate([[0], np.cumsum(per_row)[:-1]])
        y_rows = np.interp(m * (before + 0.5 * per_row), mass_curve, y)
        return y_rows, per_row, m

    def initial_conditions(self, cfg):
        i = cfg.initial
        y_rows, per_row, m = self.rows(cfg)
        row = np.repeat(np.arange(len(per_row)), per_row)
        first = np.concatenate([[0], np.cumsum(per_row)[:-1]])
        k = np.arange(int(per_row.sum())) - first[row]
        pos = np.stack([(k + 0.5) / per_row[row], y_rows[row]], axis=1)
        n = len(pos)
        rho = self.density(cfg, pos[:, 1])
        vel = np.zeros_like(pos)
        vel[:, 0] = self.x_velocity(cfg, pos[:, 1])
        vel[:, 1] = i.amplitude * np.sin(4.0 * np.pi * pos[:, 0])
        u = i.P0 / ((cfg.hydro.gamma - 1.0) * rho)
        return InitialState(pos=pos, vel=vel, mass=np.full(n, m), u=u, ids=np.arange(n, dtype=np.int64),
                            spacing=np.sqrt(m / rho))

    # ---- diagnostics -------------------------------------------------------------------
    def mode_amplitude(self, cfg, pos, vel, mass, rho):
        """McNally et al.'s mode amplitude of v_y (eqs. 10-13) over these particles (volume m / rho)."""
        return kh.particle_mode_amplitude(pos, vel, mass, rho)

    def reference_amplitude(self, cfg, t):
        """The grid reference M(t) (finest pyro run of analysis/data/kh_reference.csv), or None when this
        run's parameters are not McNally's or t lies outside the stored curve."""
        i = cfg.initial
        mcnally = (i.rho1, i.rho2, i.U1, i.U2, i.L, i.P0, i.amplitude) == (1.0, 2.0, 0.5, -0.5, 0.025, 2.5, 0.01)
        if not mcnally or abs(cfg.hydro.gamma - 5.0 / 3.0) > 1e-12:
            return None
        ref = kh.load_reference()
        if not ref["t"][0] <= t <= ref["t"][-1]:
            return None
        return float(kh.reference_amplitude(t))

    def diagnostics(self, cfg, t, p):
        n = p.n_local
        amplitude = self.mode_amplitude(cfg, p.pos[:n], p.vel[:n], p.mass[:n], p.rho[:n])
        out = {"mode_amplitude": amplitude}
        ref = self.reference_amplitude(cfg, t)
        if ref is not None:
            out["mode_amplitude_reference"] = ref
            out["mode_amplitude_ratio"] = amplitude / ref
        return out
