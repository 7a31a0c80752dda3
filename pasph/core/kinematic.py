"""Kinematic runs: particles follow prescribed exact trajectories (paper section 4).

Nothing is integrated from forces.  Each step moves the particles to their
exact state at the step's end and evolves the ASPH metric M = G^2 with the
exact velocity gradient at the step's midpoint (the same Cayley update the
dynamic ASPH uses); the SPH smoothing length follows h = h_0 (rho / rho_0)^-s
with the exact density (s = the scene's `sph_h_exponent`, 1/3 in the paper's
1D test).  At every output time the smoothed density and the pressure force
F_p = -grad P / rho (the SPH momentum equation without viscosity, fed the
exact P and rho as in the paper) are computed both ways, SPH and ASPH, and
written beside the exact values.  Scenes declare `kinematic = True` and give
`kinematics(cfg, times) -> dict(pos, vel, vgrad, rho, P)` (leading axis: time).
"""
import math
import os
import time as wallclock

import numpy as np

from .. import __version__
from ..io.log import get_logger
from ..io.snapshot import register_field, write_snapshot
from .fields import dataset
from ..kernels.hydro import PairList, aniso_density, density_h, force_settings, h_solve, hydro_forces
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..physics.hydro import force_sums, particle_group, smoothing_group
from ..physics.smoothing import ASPHSmoothing
from . import stop
from .boundaries import Boundaries
from .config import ConfigError
from .neighbour_list import find_neighbours
from .particles import Particles
from .preflight import check_memory
from .boundaries import Geometry
from .output import write_json_atomic
from .units import UnitSystem

for _name, _desc in (("DensitySPH", "smoothed density, SPH"), ("DensityASPH", "smoothed density, ASPH"),
                     ("DensityExact", "exact density")):
    register_field(_name, mass=1, length_per_dim=-1, a_scale_per_dim=-1, description=_desc)
for _name, _desc in (("PressureForceSPH", "pressure force -grad P / rho, SPH"),
                     ("PressureForceASPH", "pressure force -grad P / rho, ASPH"),
                     ("PressureForceExact", "exact pressure force -grad P / rho")):
    register_field(_name, length=1, time=-2, shape="vector", description=_desc)
register_field("InitialPositions", length=1, shape="vector", description="positions at the start (Lagrangian coordinates)")
register_field("SmoothingLengthsSPH", length=1, description="SPH smoothing length h = h0 (rho/rho0)^-s")


class KinematicRun:
    def __init__(self, scene, cfg, comm):
        if comm.size > 1:
            raise ConfigError("mpi", "kinematic scenes run on one rank")
        self.scene, self.cfg, self.comm = scene, cfg, comm
        self.dim = scene.dimension
        self.log = get_logger(comm)
        lo, hi = scene.box(cfg)
        self.boundaries = Boundaries(scene.boundaries(cfg), lo, hi)
        self.geometry = Geometry(self.boundaries.lo, self.boundaries.box, self.boundaries.periodic)
        self.kid = kernel_id(cfg.kernel.name)
        self.kappa = float(KAPPA[self.kid])
        self.asph = ASPHSmoothing(cfg, self.dim, self.kid, cfg.smoothing.h_max or math.inf)
        total = scene.steps_per_output(cfg) * (cfg.output.snapshots - 1)
        if total > cfg.time.max_steps:
            raise ConfigError("time.max_steps", f"this run takes {total} steps (initial.steps per output, "
                              f"{cfg.output.snapshots - 1} outputs), more than time.max_steps = {cfg.time.max_steps}")
        # the exact states at every sub-step between two outputs: position, velocity, gradient, rho, P
        sub_step_bytes = 8.0 * scene.steps_per_output(cfg) * (2 * self.dim + self.dim ** 2 + 2)
        check_memory(scene, cfg, comm, per_particle=sub_step_bytes, extra_parameter="initial.steps")
        state = scene.initial_conditions(cfg)
        n = len(state.ids)
        self.p = Particles(self.dim, n)
        p = self.p
        p.mass[:n] = state.mass
        p.ids[:n] = state.ids
        p.pos[:n] = state.pos
        self.pos0 = state.pos.copy()
        self.t0 = scene.start_time(cfg)
        first = scene.kinematics(cfg, np.array([self.t0]))
        self.rho0 = first["rho"][0]
        self.h0 = 2.0 * cfg.kernel.eta / self.kappa * (p.mass[:n] / self.rho0) ** (1.0 / self.dim)
        self.exponent = scene.sph_h_exponent(cfg)
        p.h[:n] = self.h0
        self.asph.set_metric(p, (self.h0 ** -2.0)[:, None, None] * np.eye(self.dim), limit=False)
        self.units = UnitSystem.from_name(cfg.units.system)
        self.metrics = []

    def output_times(self):
        k = self.cfg.output.snapshots
        return self.t0 + (self.cfg.time.t_end - self.t0) * np.arange(k) / (k - 1)

    def run(self, out_dir):
        cfg, p, n = self.cfg, self.p, self.p.n_local
        steps = self.scene.steps_per_output(cfg)
        times = self.output_times()
        t_wall = wallclock.perf_counter()
        n_steps = 0
        state = self.scene.kinematics(cfg, times[:1])
        self.write(out_dir, 0, times[0], state, 0)
        for k in range(1, len(times)):
            stop.check(self.comm)              # SIGINT / SIGTERM: stop between outputs
            grid = np.linspace(times[k - 1], times[k], steps + 1)
            mids = 0.5 * (grid[1:] + grid[:-1])
            mid_state = self.scene.kinematics(cfg, mids)
            for s in range(steps):
                metric = np.einsum("nij,njk->nik", p.G[:n], p.G[:n])
                self.asph.set_metric(p, self.asph.advect(metric, mid_state["vgrad"][s], grid[s + 1] - grid[s]),
                                     limit=True)
            n_steps += steps
            state = self.scene.kinematics(cfg, times[k:k + 1])
            self.write(out_dir, k, times[k], state, n_steps)
        wall = wallclock.perf_counter() - t_wall
        final = self.metrics[-1]
        summary = {
            "scene": self.scene.name, "parameters": cfg.to_dict(), "n_particles": int(n), "n_ranks": 1,
            "n_steps": int(n_steps), "final_time": float(times[-1]), "wall_s": wall,
            "particle_updates_per_s": n * n_steps / wall if wall > 0 else 0.0,
            "errors": final["errors"][cfg.smoothing.method],
            "conservation": {"mass": 0.0, "momentum": 0.0, "energy": 0.0},
            "limiter_actions": self.asph.limiter.actions,
            "smoothing_method": cfg.smoothing.method,
            "kinematic": self.metrics,
            "snapshots": [f"snapshot_{k:04d}.h5" for k in range(len(times))],
        }
        write_json_atomic(os.path.join(out_dir, "summary.json"), summary)
        self.log.info("%s: %d kinematic steps to t = %.4g; %s", self.scene.name, n_steps, times[-1],
                      ", ".join(f"{k} {v}" for k, v in final["errors"].items()))
        return summary

    def smoothed(self, state):
        """Smoothed density and pressure force, SPH and ASPH, at the exact particle state."""
        p, n, dim = self.p, self.p.n_local, self.dim
        p.pos[:n] = state["pos"][0]
        p.vel[:n] = state["vel"][0]
        rho_exact, pressure = state["rho"][0], state["P"][0]
        self.boundaries.apply(p.pos[:n], p.vel[:n])
        p.h[:n] = self.h0 * (rho_exact / self.rho0) ** (-self.exponent)
        h_sph = p.h[:n].copy()
        support = np.maximum(self.kappa * h_sph, self.asph.support(p, n))
        box3, per3 = self.geometry.box3, self.geometry.periodic3
        offsets, neighbours = find_neighbours(p.pos[:n], n, support, dim, self.geometry)
        out = {}
        for method in ("sph", "asph"):
            aniso = method == "asph"
            if aniso:
                aniso_density(p.pos, p.mass, p.G, p.det_g, p.rho, p.moment, n, PairList(offsets, neighbours), dim,
                              box3, per3, self.kid, False)
            else:
                density_h(p.pos, p.mass, p.h, p.rho, n, PairList(offsets, neighbours), support, dim, box3, per3,
                          self.kid, h_solve(1.0, 1.0, 1, 0.0, math.inf), np.zeros(n, np.int8))  # one pass at the given h
            rho_smoothed = p.rho[:n].copy()
            # the pressure force with the exact rho and P, no viscosity
            p.rho[:n] = rho_exact
            p.pressure[:n] = pressure
            p.cs[:n] = 1.0
            p.alpha[:n] = 0.0
            hydro_forces(smoothing_group(p, aniso), particle_group(p), force_sums(p),
                         force_settings(dim, box3, per3, self.kid, False, 0.0, 0.01, False, 0.0, 1, 0.0, 0),
                         PairList(offsets, neighbours), n)
            out[method] = (rho_smoothed, p.acc[:n].copy())
            p.h[:n] = h_sph
        return out

    def write(self, out_dir, k, t, state, n_steps):
        p, n = self.p, self.p.n_local
        res = self.smoothed(state)
        exact_force = state["force"][0] if "force" in state else np.zeros((n, self.dim))
        rho_exact = state["rho"][0]
        errors = {m: {"rho": float(np.mean(np.abs(r - rho_exact))),
                      "F_p": float(np.mean(np.sqrt(((f - exact_force) ** 2).sum(axis=1))))}
                  for m, (r, f) in res.items()}
        metrics = {"time": float(t), "errors": errors}
        metrics.update(self.scene.kinematic_metrics(self.cfg, t, self, state, res))
        self.metrics.append(metrics)
        gamma = self.cfg.hydro.gamma
        chosen = res[self.cfg.smoothing.method]
        gas = {
            "Coordinates": p.pos[:n], "Velocities": p.vel[:n], "Masses": p.mass[:n],
            "InternalEnergies": state["P"][0] / ((gamma - 1.0) * rho_exact), "Densities": chosen[0],
            "Pressures": state["P"][0], "SmoothingLengths": p.h[:n], "ParticleIDs": p.ids[:n],
            dataset("H"): p.H[:n], "SmoothingLengthsSPH": p.h[:n],
            "DensitySPH": res["sph"][0], "DensityASPH": res["asph"][0], "DensityExact": rho_exact,
            "PressureForceSPH": res["sph"][1], "PressureForceASPH": res["asph"][1],
            "PressureForceExact": exact_force, "InitialPositions": self.pos0,
        }
        meta = {"pasph_version": __version__, "scene": self.scene.name, "config": self.cfg.to_dict(),
                "time": float(t), "step": int(n_steps), "next_output": k + 1, "kinematic": True,
                "metrics": metrics}
        if self.comm.is_root:
            write_snapshot(os.path.join(out_dir, f"snapshot_{k:04d}.h5"), dimension=self.dim,
                           box_size=self.geometry.box, time=float(t), species={"PartType0": gas},
                           units=self.units, metadata=meta,
                           hydro_scheme={"Adiabatic index": gamma, "Scheme": "pasph kinematic"})
