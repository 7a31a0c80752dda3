"""The driver: builds a run's parts (particles, smoothing, viscosity, physics modules, neighbour list, slab
decomposition, integrator, output) and orchestrates them.  `run` advances to the end writing snapshots,
one top step of the integrator at a time (core/integrator.py: kick-drift-kick on time bins, global steps
its one-bin case); `compute_forces` is everything between two kicks.  A run starts fresh or from a snapshot
(core/start.py), checks itself each step (core/health.py) and writes through core/output.py.  All
communication goes through `comm` (a no-op on one rank).
"""
import os
import time as wallclock

import numpy as np

from ..io.hygiene import remove_stale_temporaries
from ..io.log import RunLog, get_logger, progress_bar
from ..kernels.rows import every_row
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..physics.cosmology import make_cosmology
from ..physics.hydro import Hydro
from ..physics.modules import PHYSICS_MODULES
from ..physics.smoothing import SPHSmoothing, make_smoothing
from ..physics.viscosity import Viscosity
from . import start, stop
from .boundaries import Boundaries, Geometry
from .config import ConfigError
from .health import SimulationError, check_particle_set, step_ledger
from .integrator import TimeBins
from .neighbour_list import NeighbourList, PassView
from .output import Output
from .ownership import make_decomposition
from .fields import fixed_fields
from .particles import GHOST_SCALARS, GHOST_TENSORS
from .step_limits import check_step_count

# What a scene may declare in `Scene.physics` besides the physics modules (physics/modules.py).
IMPLEMENTED_PHYSICS = {"hydro", "cosmology"}
# run.log: one line per step (io/log.py RunLog); a is 1 without cosmology, the totals include every species
RUN_LOG_COLUMNS = ("step", "time", "scale_factor", "dt", "caustic_flagged", "neighbour_list_rebuilds", "imbalance",
                   "mass", "momentum", "energy")
__all__ = ["Simulation", "SimulationError"]


class Simulation:
    """One run: its scene, configuration, particles, physics and clock."""

    def __init__(self, scene, cfg, comm, particles, t=None, step=0, next_output=0, initial_totals=None,
                 x_extent=None):
        unknown = set(scene.physics) - IMPLEMENTED_PHYSICS - set(PHYSICS_MODULES)
        if unknown:
            raise ConfigError("scene.name", f"{scene.name} needs physics this release lacks: {sorted(unknown)}")
        self.scene = scene
        self.cfg = cfg
        self.comm = comm
        self.integrator = TimeBins(cfg)
        self.p = particles
        self.dim = scene.dimension
        self.cosmology = make_cosmology(cfg, scene)
        self.t_start, self.t_end = self.cosmology.span()
        self.t = self.t_start if t is None else t
        self.step = step
        self.next_output = next_output
        self.log = get_logger(comm)
        lo, hi = scene.box(cfg)
        self.boundaries = Boundaries(scene.boundaries(cfg), lo, hi)
        periodic = self.boundaries.periodic.copy()
        self.decomposition = None
        if comm.size > 1:
            # x is split into slabs: its periodic images come as shifted remote ghosts instead
            x_range = x_extent if x_extent is not None else (self.boundaries.lo[0], self.boundaries.hi[0])
            self.decomposition = make_decomposition(comm, self.boundaries, x_range)
            periodic[0] = False
        self.geometry = Geometry(self.boundaries.lo, self.boundaries.box, periodic)
        self.kid = kernel_id(cfg.kernel.name)
        self.kappa = float(KAPPA[self.kid])
        self.smoothing = make_smoothing(cfg, self.dim, self.kid, self.boundaries.periodic, self.geometry.box)
        self.ghost_passes = self._ghost_passes()
        self.viscosity = Viscosity(cfg, self.dim)
        # the full velocity gradient costs ~1.5x in the SPH force loop: only where something reads it
        self.needs_gradient = start.gradient_level(cfg, self.viscosity)
        self.hydro = Hydro(cfg, self.dim, self.kid, self.smoothing, self.viscosity, self.needs_gradient)
        self.threads = cfg.parallel.threads
        self.nlist = NeighbourList(cfg.neighbours.skin, cfg.neighbours.rebuild_every, self.smoothing.support,
                                   self.decomposition, cfg.parallel.balance_threshold, cfg.parallel.threads)
        self.view = PassView(self.p, self.nlist, self.geometry, self.boundaries, comm, self.threads,
                             self.refresh_ghosts, self.active_rows)
        self.units = scene.unit_system(cfg)
        self.initial_totals = initial_totals
        self.output = Output(comm, cfg)
        self.step_log = []        # (step, t, dt, caustic flags, list rebuilds, imbalance) per step
        self.run_log = None       # run.log while run() goes
        self.step_max = {}        # the scene's per-step counts, their maximum over the run
        self.id_sums = None
        self.viscous_loss = 0.0   # this rank's share of the viscous heat the caustic gate dropped so far
        self.restart_rows = None      # a restart's OwnRows: which snapshot rows this rank read
        self.modules = [PHYSICS_MODULES[name](cfg, self.dim) for name in scene.physics if name in PHYSICS_MODULES]
        for module in self.modules:
            module.attach(self)

    def module(self, name):
        """The physics module `name` of this run, or None."""
        return next((m for m in self.modules if m.name == name), None)

    # ---- set-up -------------------------------------------------------------------------
    @classmethod
    def from_scene(cls, scene, cfg, comm):
        """A fresh start from the scene's initial conditions (core/start.py)."""
        return start.fresh(cls, scene, cfg, comm)

    @classmethod
    def from_snapshot(cls, path, comm, overrides=None, user_scene=None):
        """A restart from any snapshot (core/start.py); a user scene's needs its class (`user_scene`)."""
        return start.restart(cls, path, comm, overrides, user_scene)

    def _ghost_passes(self):
        """What the ghosts take before the density pass (the predicted positions and smoothing) and before the
        force pass (the rest that changed: the density pass's fields, the predicted v and u, the switches);
        the fixed fields only when they are made."""
        geometry = ("pos",) + GHOST_TENSORS + ("h", "det_g", "h_lo", "h_hi")
        fixed = fixed_fields()
        rest = tuple(name for name in GHOST_SCALARS + GHOST_TENSORS if name not in fixed
                     and (name not in geometry or name in self.smoothing.density_changes))
        return list(geometry), ["vel", *rest]

    # ---- physics ------------------------------------------------------------------------
    def start_asph(self):
        """ASPH starts from H = h S: h from one SPH density iteration, S the scene's initial shape of
        the local particles (after the first build's migration), or I."""
        sph = SPHSmoothing(self.cfg, self.dim, self.kid, self.smoothing.h_max)
        self.nlist.support = sph.support
        self.nlist.build(self.p, self.geometry, self.boundaries, self.comm)
        sph.density(self.view, self.integrator.pass_clock(self.step))
        self.smoothing.initialise(self.p, self.scene.initial_shape(self.cfg, self.p.ids[: self.p.n_local]))
        self.nlist.support = self.smoothing.support
        self.nlist.force_rebuild = True

    def active_rows(self):
        """The local slots a pass computes: None for every one (block steps: those whose step ends now)."""
        return self.integrator.active_rows(self.p)

    def compute_forces(self):
        """Everything between two kicks: list, density (and h), EOS, switch, forces (block steps: of the
        active particles, with their own steps; EOS of every particle, from its predicted u and rho)."""
        p, comm, nlist = self.p, self.comm, self.nlist
        before_density, before_forces = self.ghost_passes
        self.refresh_ghosts(before_density)
        if nlist.is_stale(p, self.geometry, comm):
            self.rebuild_list()
        self.smoothing.density(self.view, self.integrator.pass_clock(self.step))
        n = p.n_local
        rows = self.active_rows()
        force_rows, flags = every_row(rows, n), None
        if force_rows is not None:
            flags = np.zeros(p.n_total, dtype=np.int8)
            flags[rows] = 1
        dt, horizon = self.integrator.rates(self, rows)   # the caustic switch counts the global scheme's steps
        self.hydro.pressures(p)
        self.viscosity.update(p, self.smoothing, horizon, rows)
        self.refresh_ghosts(before_forces)
        self.hydro.forces(self.view, force_rows, flags, self.cosmology.viscous_hubble(self.t))
        self.cosmology.expansion_rates(p, n, self.t, self.cfg.hydro.gamma, rows)
        for module in self.modules:
            module.sources(self, rows)
        if rows is None:                  # block steps: the modules' forces act on the top step (integrator.py)
            for module in self.modules:
                module.accelerations(self)
        self.viscosity.after_forces(p, self.smoothing, dt, rows)
        nlist.steps_since_build += 1

    def rebuild_list(self):
        """A neighbour-list build (it may migrate particles and move the slabs), then the modules' upkeep."""
        self.nlist.build(self.p, self.geometry, self.boundaries, self.comm)
        for module in self.modules:
            module.after_rebuild(self)

    def long_range_accelerations(self):
        """Block steps: the modules' accelerations of the gas (PM or external gravity) into `acc_long`, `acc`
        and `dudt` left as they are (and their own particles' set, as on the global step)."""
        p = self.p
        n = p.n_local
        kept, kept_rates = p.acc[:n].copy(), p.dudt[:n].copy()
        p.acc[:n] = 0.0
        for module in self.modules:
            module.accelerations(self)
        p.acc_long[:n] = p.acc[:n]
        p.acc[:n] = kept
        p.dudt[:n] = kept_rates          # the substeps' rates stand (a module's heating is in `sources`)

    def refresh_ghosts(self, names, mirrored=True):
        """Remote ghosts first (their values come from other ranks), then the wall mirrors after
        them (of local or remote slots; `mirrored=False`: copied as they are, the caller maps them)."""
        if self.decomposition is None:
            self.p.refresh_ghosts(names, mirrored=mirrored)
            return
        self.decomposition.refresh(self.p, names)
        self.p.refresh_ghosts(names, start=max(self.decomposition.ghost_stop, self.p.n_local), mirrored=mirrored)

    def close_step(self, dt, entries=()):
        """The end of a step (block steps: of a substep) of length dt in one collective (`step_ledger`):
        health checks, the step's log line, and the integrator's `entries` for the next substep; returns
        their columns over the ranks and whether a rank received a signal."""
        self.step += 1
        flags, imbalance, tot, counts, stopping, columns = step_ledger(self, entries)
        if self.cfg.output.check_ids:
            check_particle_set(self)
        self.step_log.append((self.step, self.t, dt, flags, int(self.nlist.rebuilds), imbalance))
        if tot is not None:
            self.run_log.write((self.step, self.t, self.cosmology.a(self.t), dt, flags, int(self.nlist.rebuilds),
                                f"{imbalance:.4f}", tot["mass"], float(np.linalg.norm(tot["momentum"])),
                                tot["energy"]))
        for key, value in counts.items():
            self.step_max[key] = max(self.step_max.get(key, 0), value)
        return columns, stopping

    def count_viscous_loss(self, half, rows=None):
        """The heat a half kick would have added had the caustic gate let every pair heat (block steps:
        the kicks of slots `rows`, `half` their half steps)."""
        n = self.p.n_local
        if not self.viscosity.switch.gates_heating or not n:
            return
        if rows is None:
            self.viscous_loss += half * float(np.dot(self.p.mass[:n], self.p.dudt_lost[:n]))
        else:
            self.viscous_loss += float(np.sum(half * self.p.mass[rows] * self.p.dudt_lost[rows]))

    # ---- diagnostics and output ---------------------------------------------------------
    def output_time(self, k):
        """Snapshots evenly spaced in t (comoving runs: in a)."""
        return self.cosmology.output_time(k, self.cfg.output.snapshots - 1)

    def run(self, out_dir):
        """Advance to t_end writing snapshots; return the summary (also written to summary.json)."""
        n_global = self.comm.sum(self.p.n_local)
        if self.comm.is_root:
            remove_stale_temporaries(out_dir)       # a killed run's unfinished writes (the lock is ours)
        if self.next_output == 0:
            self.output.write_snapshot(self, out_dir)
        start_step = self.step
        t0 = wallclock.perf_counter()
        clock = self.cosmology.clock
        bar = progress_bar(self.comm, self.cfg.output.progress, clock(self.t_end), clock(self.t), self.scene.name,
                           unit=self.cosmology.clock_unit)
        self.run_log = RunLog(os.path.join(out_dir, "run.log"), self.comm, RUN_LOG_COLUMNS)
        every = self.cfg.output.checkpoint_every
        try:
            while self.next_output < self.cfg.output.snapshots:
                check_step_count(self)
                try:
                    stop.check(self.comm)
                except stop.Interrupted as exc:
                    exc.checkpoint = self.output.write_checkpoint(self, out_dir)
                    raise
                steps_before = self.step
                try:
                    dt = self.integrator.advance(self)
                except SimulationError as exc:
                    if exc.field == "hydro":
                        snapshot, report = self.output.write_failure(self, out_dir, exc)
                        raise SimulationError("hydro", f"{str(exc).split(': ', 1)[1]}; see {report} and "
                                              f"{os.path.basename(snapshot)}") from None
                    raise
                bar.update(clock(self.t), self.step, dt)
                if self.t >= self.output_time(self.next_output) * (1 - 1e-12):
                    self.t = self.output_time(self.next_output)
                    self.output.write_snapshot(self, out_dir)
                elif every and self.step // every > steps_before // every:
                    self.output.write_checkpoint(self, out_dir)
        finally:
            self.run_log.close()
            self.run_log = None
            bar.close()
        wall = wallclock.perf_counter() - t0
        steps = self.step - start_step
        summary = self.output.finish(self, out_dir, n_global, steps, wall)
        self.log.info("%s: %d steps, t = %.4g, %.2f s wall, %.3g particle updates/s",
                      self.scene.name, steps, self.t, wall, summary["particle_updates_per_s"])
        return summary
