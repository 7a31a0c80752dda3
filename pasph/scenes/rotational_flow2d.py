"""Paper test 4.2: the 2D rotational kinematic flow (Shapiro et al. 1996, Fig. 2).

v_x = c1 y + c2 x^2 / 2, v_y = c3 x (c1, c2, c3 = 1, 0.5, 3; x, y from the box centre, the flow's
fixed point): deformation with vorticity.  Particles on a square lattice of spacing dx follow their
exact (high-order ODE) trajectories; ASPH evolves H with the exact velocity gradient along each path,
SPH takes h ~ rho^-1/2.  The particle at the centre (the paper's origin) stays there at constant
density; we follow its H against the exact G(t) = [F^-T G0^2 F^-1]^(1/2), and the fraction of its
initial neighbours (within 3h = 6 dx at t = 0; Gaussian kernel, h = 2 dx) still inside the ASPH
ellipse |G r| < 3 and inside the SPH circle r < 3h.  Its axis ratio reaches 10 at t = 0.598.
"""
import numpy as np

from ..analysis import rotational_flow as flow
from ..core.config import PER_SIDE, number, pos_float, pos_int
from .base import InitialState, Scene, centred_lattice, require


class RotationalFlow2D(Scene):
    name = "rotational_flow2d"
    summary = "paper 4.2: kinematic 2D flow with vorticity; ASPH ellipse vs SPH circle vs exact G(t)"
    dimension = 2
    kinematic = True
    figure = "rotational_flow"
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.6},
                "kernel": {"name": "gaussian", "eta": 3.0}, "output": {"snapshots": 7}}
    initial = {
        "n_side": pos_int(31, "lattice particles per side (odd: one sits at the centre)", high=PER_SIDE[2]),
        "dx": pos_float(0.05, "lattice spacing"),
        "c1": number(1.0, "v_x = c1 y + c2 x^2 / 2"),
        "c2": number(0.5, "v_x = c1 y + c2 x^2 / 2"),
        "c3": number(3.0, "v_y = c3 x"),
        "steps": pos_int(200, "H-evolution steps between outputs", high=10 ** 7),
    }

    def validate(self, cfg):
        require(cfg.initial.n_side % 2 == 1, "initial.n_side", "must be odd so that a particle sits at the centre")
        require(cfg.initial.n_side >= 15, "initial.n_side", "needs >= 15 so the initial neighbours (6 dx) fit")

    def coefficients(self, cfg):
        return (cfg.initial.c1, cfg.initial.c2, cfg.initial.c3)

    def steps_per_output(self, cfg):
        return cfg.initial.steps

    def boundaries(self, cfg):
        return ("open", "open")

    def box(self, cfg):
        return np.zeros(2), np.full(2, cfg.initial.n_side * cfg.initial.dx)

    def initial_conditions(self, cfg):
        i = cfg.initial
        lo, hi = self.box(cfg)
        pos = centred_lattice((i.n_side, i.n_side), lo, hi)
        n = len(pos)
        mass = np.full(n, i.dx * i.dx)
        rho = np.ones(n)
        vel = flow.velocity(pos - self.centre(cfg), self.coefficients(cfg))
        return InitialState(pos=pos, vel=vel, mass=mass,
                            u=rho ** (cfg.hydro.gamma - 1) / (cfg.hydro.gamma - 1),
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, i.dx))

    def kinematics(self, cfg, times):
        """Exact states; the flow's x, y (analysis/rotational_flow.py) are measured from the box centre."""
        c = self.coefficients(cfg)
        centre = self.centre(cfg)
        rel0 = self.initial_conditions(cfg).pos - centre
        times = np.asarray(times, dtype=float)
        if times.max() <= 0.0:
            rel = np.broadcast_to(rel0, (len(times),) + rel0.shape).copy()
            deform = np.broadcast_to(np.eye(2), (len(times), len(rel0), 2, 2)).copy()
        else:
            rel, deform = flow.trajectories(rel0, times, c)
        rho = flow.density(deform, 1.0)
        return {"pos": centre + rel, "vel": flow.velocity(rel, c), "vgrad": flow.velocity_gradient(rel, c),
                "rho": rho, "P": rho ** cfg.hydro.gamma, "F": deform}

    def origin(self, cfg):
        """Index of the particle at the centre, the flow's fixed point (the paper's origin particle)."""
        return (cfg.initial.n_side ** 2) // 2

    def initial_neighbours(self, cfg, run):
        """Ids within 3h = 6 dx of the centre particle at t = 0 (excluding it)."""
        pos0 = run.pos0
        r = np.linalg.norm(pos0 - pos0[self.origin(cfg)], axis=1)
        return np.nonzero((r < run.kappa * run.h0[self.origin(cfg)]) & (r > 0))[0]

    def kinematic_metrics(self, cfg, t, run, state, smoothed):
        o = self.origin(cfg)
        p = run.p
        g0 = np.eye(2) / run.h0[o]
        h_exact = flow.exact_H(g0, state["F"][0, o])
        h_asph = p.H[o]
        nbrs = self.initial_neighbours(cfg, run)
        rel = state["pos"][0, nbrs] - state["pos"][0, o]
        inside_ellipse = np.linalg.norm(rel @ p.G[o].T, axis=1) < run.kappa
        inside_circle = np.linalg.norm(rel, axis=1) < run.kappa * p.h[o]
        return {
            "H_relative_error": float(np.linalg.norm(h_asph - h_exact) / np.linalg.norm(h_exact)),
            "axis_ratio_exact": float(flow.axis_ratio(np.linalg.inv(h_exact))),
            "axis_ratio_asph": float(flow.axis_ratio(p.G[o])),
            "neighbours_kept_asph": float(inside_ellipse.mean()),
            "neighbours_kept_sph": float(inside_circle.mean()),
            "initial_neighbours": int(len(nbrs)),
            "min_det_H": float(np.linalg.det(p.H[: p.n_local]).min()),
        }
