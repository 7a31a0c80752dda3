"""The driver: sets a scene up, advances it with kick-drift-kick leapfrog, writes output.

One step (global timestep, every particle active):
  kick v, u by dt/2 -> drift x by dt -> boundaries -> predict v, u to the end of the step
  -> [neighbour list check] -> density + h -> EOS -> viscosity switch -> ghost refresh
  -> forces -> kick v, u by dt/2.
The timestep is the global minimum of the Courant, acceleration and
energy-rate limits, clipped to land exactly on output times (`time.stepping
= block`: each particle on its own bin, core/integrator.py).  All
communication goes through `comm` (a no-op on one rank).
"""
import json
import math
import os
import re
import resource
import time as wallclock
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..analysis.norms import l1_errors, relative_change, totals
from ..io.hygiene import remove_stale_temporaries
from ..io.log import RunLog, get_logger, progress_bar
from ..io.snapshot import read_snapshot
from ..io.snapshot_layouts import rank_file, snapshot_layout
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..kernels.steps import count_broken
from ..physics.cosmology import background, make_cosmology
from ..physics.hydro import compute_forces, equation_of_state
from ..physics.modules import PHYSICS_MODULES
from ..physics.smoothing import SPHSmoothing, make_smoothing
from ..physics.viscosity import Viscosity
from . import stop
from .integrator import SimulationError, TimeBins
from .boundaries import Boundaries
from .config import ConfigError
from .neighbour_list import NeighbourList
from .ownership import make_decomposition, owned
from .fields import field_of, optional_on_restart, owned_by, snapshot_datasets
from .particles import ASPH_FIELDS, BLOCK_FIELDS, GHOST_SCALARS, GHOST_TENSORS, Particles, gas_fields
from .preflight import OwnRows, agreed, check_distinct_ids, check_initial_parts, check_memory, check_restart, check_restart_geometry

# Modules whose accelerations block steps take on the top step (`acc_long`)
LONG_RANGE_PHYSICS = {"gravity", "external_gravity"}
# What a scene may declare in `Scene.physics` besides the physics modules (physics/modules.py).
IMPLEMENTED_PHYSICS = {"hydro", "cosmology"}
# run.log: one line per step (io/log.py RunLog); a is 1 without cosmology, the totals include every species
RUN_LOG_COLUMNS = ("step", "time", "scale_factor", "dt", "caustic_flagged", "neighbour_list_rebuilds", "imbalance",
                   "mass", "momentum", "energy")


@dataclass
class Geometry:
    lo: np.ndarray
    box: np.ndarray
    periodic: np.ndarray

    @property
    def box3(self):
        b = np.ones(3)
        b[: len(self.box)] = self.box
        return b

    @property
    def periodic3(self):
        p = np.zeros(3, dtype=np.bool_)
        p[: len(self.periodic)] = self.periodic
        return p


class Simulation:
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
        self.geometry3 = (self.geometry.box3, self.geometry.periodic3)
        self.kid = kernel_id(cfg.kernel.name)
        self.kappa = float(KAPPA[self.kid])
        self.smoothing = make_smoothing(cfg, self.dim, self.kid, self._h_max())
        self.viscosity = Viscosity(cfg, self.dim)
        # the full velocity gradient costs ~1.5x in the SPH force loop: only where something reads it
        self.needs_gradient = gradient_level(cfg, self.viscosity)
        self.threads = cfg.parallel.threads
        self.nlist = NeighbourList(cfg.neighbours.skin, cfg.neighbours.rebuild_every, self.smoothing.support,
                                   self.decomposition, cfg.parallel.balance_threshold, cfg.parallel.threads)
        self.units = scene.unit_system(cfg)
        self.initial_totals = initial_totals
        self.snapshots_written = []
        self.snapshot_layout = snapshot_layout(comm, comm.size > 1 and use_collective_hdf5(cfg.output.parallel_hdf5))
        self.step_log = []        # (step, t, dt, caustic flags, list rebuilds, imbalance) per step
        self.run_log = None       # run.log while run() goes
        self.step_max = {}        # the scene's per-step counts, their maximum over the run
        self.id_sums = None
        self.viscous_loss = 0.0   # this rank's share of the viscous heat the caustic gate dropped so far
        self.last_checkpoint = None   # the newest complete checkpoint file of this run
        self.resumed_checkpoint = None    # (path, ranks) of the checkpoint a restart came from
        self.diagnostics_failure = None   # what the scene's diagnostics raised (summary.json is written first)
        self.restart_rows = None      # a restart's OwnRows: which snapshot rows this rank read
        self.modules = [PHYSICS_MODULES[name](cfg, self.dim) for name in scene.physics if name in PHYSICS_MODULES]
        for module in self.modules:
            module.attach(self)
        self.snapshot_fields = snapshot_fields(scene, particles.arrays)

    def module(self, name):
        """The physics module `name` of this run, or None."""
        return next((m for m in self.modules if m.name == name), None)

    # ---- set-up -------------------------------------------------------------------------
    @classmethod
    def from_scene(cls, scene, cfg, comm):
        """Fresh start: every rank builds its share of the initial conditions (by global index), and the
        particles then move to the ranks whose slabs hold them."""
        check_memory(scene, cfg, comm)
        state = agreed(comm, scene.initial_part, cfg, comm.rank, comm.size)
        check_initial_parts(comm, state, scene.dimension)
        p = Particles(scene.dimension, len(state.ids), fields=run_gas_fields(scene, cfg))
        n = p.n_local
        p.pos[:n] = state.pos
        p.vel[:n] = state.vel
        p.mass[:n] = state.mass
        p.u[:n] = state.u
        p.ids[:n] = state.ids
        kappa = float(KAPPA[kernel_id(cfg.kernel.name)])
        p.h[:n] = 2.0 * cfg.kernel.eta / kappa * state.spacing
        sim = cls(scene, cfg, comm, p, x_extent=global_extent(comm, state.pos[:, 0]))
        sim.boundaries.apply(p.pos[:n], p.vel[:n])
        if sim.decomposition is not None:
            sim.decomposition.migrate(p, count_empty=False)       # not a list build
        for module in sim.modules:
            module.initial_state(sim, state)
        del state                        # copied: the first list build is this rank's peak on N ranks
        sim.viscosity.initialise(p)
        if sim.smoothing.method == "asph":
            sim.start_asph()
        sim.compute_forces()
        for module in sim.modules:
            module.start(sim)
        sim.initial_totals = sim.global_totals()
        return sim

    @classmethod
    def from_snapshot(cls, path, comm, overrides=None, user_scene=None):
        """Restart from any snapshot: configuration and full particle state come from the file.  A user
        scene's snapshot needs that scene registered (`user_scene`: the class the caller loaded from a file
        the user named); the file the snapshot's metadata names is never imported."""
        from ..scenes import snapshot_scene

        rows = OwnRows(comm)
        snap = agreed(comm, read_snapshot, path, rows)
        meta = snap.metadata
        name, config = snapshot_scene(meta, path, "restart", user_scene)
        if meta.get("part_of"):
            raise ConfigError("restart", f"{path} is one rank's part of {meta['part_of']}: restart from that file")
        for section in ("initial", "scene"):
            if section in (overrides or {}):
                raise ConfigError(section, f"{path}: a restart takes its particles and scene from the snapshot; "
                                  f"{section}.* cannot change")
        scene = restart_scene(path, name, config, meta, snap)
        cfg = scene_config_from_values(scene, config, overrides or {})
        check_restart_geometry(path, snap, scene, cfg)
        gas = snap.species["PartType0"]
        mine = slice(None) if rows.own("PartType0") else owned(scene, cfg, comm, gas["Coordinates"])
        p = Particles(scene.dimension, len(gas["ParticleIDs"][mine]), fields=run_gas_fields(scene, cfg))
        fields = snapshot_fields(scene, p.arrays)
        for dataset, name in fields.items():
            if dataset in gas:
                p.arrays[name][: p.n_local] = gas[dataset][mine]
            elif dataset not in optional_on_restart():
                raise ConfigError("restart", f"{path}: dataset PartType0/{dataset} is missing")
        agreed(comm, check_restart, path, snap, scene, cfg)
        if rows.own("PartType0"):
            check_distinct_ids(comm, path, [s["ParticleIDs"] for s in snap.species.values() if "ParticleIDs" in s])
        totals0 = dict(meta["initial_totals"], momentum=np.asarray(meta["initial_totals"]["momentum"]))
        sim = cls(scene, cfg, comm, p, t=meta["time"], step=meta["step"], next_output=meta["next_output"],
                  initial_totals=totals0, x_extent=global_extent(comm, gas["Coordinates"][:, 0]))
        sim.restart_rows = rows
        if CHECKPOINT_NAME.fullmatch(os.path.basename(path)):
            sim.resumed_checkpoint = (os.path.abspath(path), int(meta.get("ranks", 1)))
        if rows.own("PartType0"):
            sim.decomposition.restore_edges(meta.get("slab_edges"))
        for module in sim.modules:
            module.restart_state(sim, snap, path)
        sim.check_schedule(path)
        sim.units = snap.units            # the run keeps the units it was written in
        if comm.is_root:
            sim.viscous_loss = float(meta.get("viscous_loss", 0.0))
        if sim.smoothing.method == "asph" and "LargestHAxes" not in gas:
            sim.smoothing.refresh_axes(p)
        return sim

    def remove_resumed_checkpoint(self):
        """A run resumed from a checkpoint, now complete, holds all of it: the checkpoint (and its rank files)
        goes, with the unfinished writes its killed run left beside it."""
        if self.resumed_checkpoint is None:
            return
        path, ranks = self.resumed_checkpoint
        remove_state_files(path, ranks)
        remove_stale_temporaries(os.path.dirname(path))
        self.resumed_checkpoint = None

    def check_schedule(self, path):
        """A restart runs forward: its time lies before the end, and its next output after its time."""
        cfg, t = self.cfg, self.t
        if not (self.t_start * (1 - 1e-12) <= t < self.t_end * (1 - 1e-12)):
            raise ConfigError(self.cosmology.end_key, f"{path} is at {self.cosmology.describe(t)} (raise it, "
                              "and output.snapshots, to go on)")
        if self.next_output >= cfg.output.snapshots:
            raise ConfigError("output.snapshots", f"{path} is snapshot {self.next_output - 1} of "
                              f"{cfg.output.snapshots}: raise output.snapshots to write more")
        if not self.output_time(self.next_output) > t:
            raise ConfigError("output.snapshots", f"{path}: with these settings its next output ({self.next_output}) "
                              "falls at or before its own time: a restart keeps the output schedule of the run "
                              f"(change the end time and output.snapshots together so that output "
                              f"{self.next_output} comes later)")

    def preflight(self):
        """Before any file is written: the first timestep must be possible and the scene's exact solution
        must hold at the end time (the summary compares with it there); either failure is bad input."""
        try:
            dt = self.integrator.shortest_step(self)
        except SimulationError as exc:
            raise ConfigError(exc.field, str(exc).split(": ", 1)[1]) from None
        self.integrator.check_step_budget(self, dt)
        try:
            self.scene.reference(self.cfg, self.t_end, self.p.pos[: min(self.p.n_local, 1)])
        except (ValueError, RuntimeError) as exc:
            raise ConfigError(self.cosmology.end_key, f"the exact solution does not hold at the end "
                              f"({self.cosmology.clock_unit} = {self.cosmology.clock(self.t_end):g}): "
                              f"{exc}") from None

    def _h_max(self):
        h_max = self.cfg.smoothing.h_max or math.inf
        for d in range(self.dim):
            if self.boundaries.periodic[d]:
                h_max = min(h_max, 0.45 * self.geometry.box[d] / (self.kappa * (1.0 + self.cfg.neighbours.skin)))
        return h_max

    # ---- physics ------------------------------------------------------------------------
    def start_asph(self):
        """ASPH starts from H = h S: h from one SPH density iteration, S the scene's initial shape of
        the local particles (after the first build's migration), or I."""
        sph = SPHSmoothing(self.cfg, self.dim, self.kid, self.smoothing.h_max)
        self.nlist.support = sph.support
        self.nlist.build(self.p, self.geometry, self.boundaries, self.comm)
        sph.density(self)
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
        self.refresh_ghosts(["pos"] + list(GHOST_TENSORS) + ["h", "det_g", "h_lo", "h_hi"])
        if nlist.is_stale(p, self.geometry, comm):
            self.rebuild_list()
        self.smoothing.density(self)
        n = p.n_local
        rows, flags = self.active_rows(), None
        if rows is not None:
            flags = np.zeros(p.n_total, dtype=np.int8)
            flags[rows] = 1
        dt, horizon = self.integrator.rates(self, rows)   # the caustic switch counts the global scheme's steps
        equation_of_state(self.cfg.hydro.gamma, p.rho[:n], p.u[:n], p.pressure[:n], p.cs[:n])
        self.viscosity.update(p, self.smoothing, horizon, rows)
        self.refresh_ghosts(["vel"] + list(GHOST_SCALARS + GHOST_TENSORS))
        box3, per3 = self.geometry3
        compute_forces(p, nlist, box3, per3, self.kid, self.smoothing.method == "asph",
                       self.cfg.smoothing.pair_average == "tensor", self.viscosity,
                       self.cfg.hydro.energy_equation == "symmetric", self.needs_gradient,
                       self.cosmology.viscous_hubble(self.t), self.threads, rows, flags)
        self.cosmology.expansion_rates(p, n, self.t, self.cfg.hydro.gamma, rows)
        for module in self.modules:
            module.sources(self, rows)
        if rows is None:                  # block steps: the modules' forces act on the top step (block_steps.py)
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

    def close_step(self, dt):
        """The end of a step (block steps: of a substep) of length dt: health checks, the step's log line."""
        p = self.p
        self.step += 1
        self.check_state()
        if self.cfg.output.check_ids:
            self.check_particle_set()
        flags, imbalance = self.step_statistics()
        self.step_log.append((self.step, self.t, dt, flags, int(self.nlist.rebuilds), imbalance))
        if self.run_log is not None:
            tot = self.global_totals()
            self.run_log.write((self.step, self.t, self.cosmology.a(self.t), dt, flags, int(self.nlist.rebuilds),
                                f"{imbalance:.4f}", tot["mass"], float(np.linalg.norm(tot["momentum"])),
                                tot["energy"]))
        for key, value in self.scene.step_counts(self.cfg, p).items():
            self.step_max[key] = max(self.step_max.get(key, 0), self.comm.sum(value))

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

    def step_statistics(self):
        """(caustic-flagged particles, work imbalance) of this step in one collective: the work of a
        rank is its particles plus its neighbour pairs, the imbalance max / mean over ranks."""
        n = self.p.n_local
        work = n + int(self.nlist.offsets[n]) if n else 0
        rows = self.comm.allgather((int(self.p.caustic[:n].sum()), work))
        works = [w for _, w in rows]
        mean = sum(works) / len(works)
        return sum(f for f, _ in rows), (max(works) / mean if mean > 0 else 1.0)

    def check_particle_set(self):
        """Debug check after migration: the global count and the id sums are unchanged (no particle
        lost or duplicated)."""
        ids = self.p.ids[: self.p.n_local].astype(np.float64)
        count = self.comm.sum(self.p.n_local)
        sums = (self.comm.sum(float(ids.sum())), self.comm.sum(float((ids * ids).sum())))
        if self.id_sums is None:
            self.id_sums = (count, sums)
        elif (count, sums) != self.id_sums:
            raise SimulationError("output.check_ids", f"particle set changed at step {self.step}: "
                                  f"{count} particles (expected {self.id_sums[0]})")

    def unhealthy(self):
        """{field: mask} of the local particles whose state is broken: u, rho and h not finite and > 0,
        v or x not finite, and (ASPH) H not positive definite (its smallest axis)."""
        p = self.p
        n = p.n_local
        checks = {"u": ~(np.isfinite(p.u[:n]) & (p.u[:n] > 0)),
                  "rho": ~(np.isfinite(p.rho[:n]) & (p.rho[:n] > 0)),
                  "h": ~(np.isfinite(p.h[:n]) & (p.h[:n] > 0)),
                  "vel": ~np.isfinite(p.vel[:n]).all(axis=1),
                  "pos": ~np.isfinite(p.pos[:n]).all(axis=1)}
        if self.smoothing.method == "asph":
            checks["H"] = ~(np.isfinite(p.h_lo[:n]) & (p.h_lo[:n] > 0) & np.isfinite(p.H[:n]).all(axis=(1, 2)))
        return checks

    def check_state(self):
        """The per-step health check (collective): any broken particle on any rank ends the run."""
        p = self.p
        tensors = self.smoothing.method == "asph"
        bad = count_broken(p.u, p.rho, p.h, p.vel, p.pos, p.n_local, p.dim, p.optional("h_lo"), p.optional("H"),
                           tensors)
        total = int(self.comm.sum(bad))
        if total:
            fields = sorted({name for name, mask in self.unhealthy().items() if mask.any()})
            raise SimulationError("hydro", f"broken state at t = {self.t:.6g} (step {self.step}): "
                                  f"{total} particles with {', '.join(fields) or 'fields'} "
                                  "non-finite or non-positive")

    def write_failure(self, out_dir, error):
        """A diagnostic snapshot of the broken step and failure.txt naming the particles, their fields and
        values (rank 0 writes the report); returns the two paths."""
        path = os.path.join(out_dir, f"failed_step_{self.step:08d}.h5")
        self.write_state(path, self.next_output)
        p = self.p
        rows = []
        for name, mask in self.unhealthy().items():
            for k in np.nonzero(mask)[0][:20]:
                value = p.arrays[name][k] if name != "H" else p.h_lo[k]
                rows.append(f"rank {self.comm.rank} id {int(p.ids[k])} at {p.pos[k].tolist()}: {name} = "
                            f"{np.asarray(value).tolist()}")
        everything = self.comm.gather(rows)
        report = os.path.join(out_dir, "failure.txt")
        if self.comm.is_root:
            lines = [f"pasph: {error}", f"step {self.step}, t = {self.t!r}, last dt = {self.integrator.last_dt!r}, "
                     f"{self.comm.size} ranks; diagnostic snapshot {os.path.basename(path)}",
                     "the last good snapshot is the newest snapshot_NNNN.h5", "broken particles (first 20 per field "
                     "and rank):"] + [row for part in everything for row in part]
            with open(report, "w") as fh:
                fh.write("\n".join(lines) + "\n")
        return path, report

    # ---- diagnostics and output ---------------------------------------------------------
    def global_totals(self):
        p = self.p
        n = p.n_local
        tot = totals(p.mass[:n], p.vel[:n], p.u[:n])
        for module in self.modules:
            other = module.totals(self)
            if other is not None:
                tot = {k: tot[k] + other[k] for k in tot}
        tot["energy"] += sum(module.potential_energy(self) for module in self.modules)
        keys = ("mass", "energy", "momentum_scale")
        summed = self.comm.sum(np.concatenate(([tot[k] for k in keys], tot["momentum"])))   # one collective
        return dict({k: float(v) for k, v in zip(keys, summed)}, momentum=summed[3:])

    def output_time(self, k):
        """Snapshots evenly spaced in t (comoving runs: in a)."""
        return self.cosmology.output_time(k, self.cfg.output.snapshots - 1)

    def snapshot_path(self, out_dir, k):
        return os.path.join(out_dir, f"snapshot_{k:04d}.h5")

    def gathered(self, names, particles=None):
        """{name: array over all particles} on rank 0 (rank order), None elsewhere: only for the
        scene's end-of-run diagnostics."""
        p = self.p if particles is None else particles
        local = {name: p.arrays[name][: p.n_local] for name in names}
        parts = self.comm.gather(local)
        if not self.comm.is_root:
            return None
        return {name: np.concatenate([part[name] for part in parts]) for name in names}

    def write_snapshot(self, out_dir):
        """The next output, snapshot_NNNN.h5 (`write_state`)."""
        path = self.snapshot_path(out_dir, self.next_output)
        self.write_state(path, self.next_output + 1)
        self.snapshots_written.append(path)
        self.next_output += 1

    def write_checkpoint(self, out_dir):
        """checkpoint_SSSSSSSS.h5 (S the step): the full state without advancing the outputs; the previous
        checkpoint is removed only once this one is complete, so a kill at any moment leaves one."""
        path = os.path.join(out_dir, f"checkpoint_{self.step:08d}.h5")
        self.write_state(path, self.next_output)
        if self.comm.is_root and self.last_checkpoint and self.last_checkpoint != path:
            remove_state_files(self.last_checkpoint, self.comm.size)
        self.last_checkpoint = path
        return path

    def wrap_x(self):
        """Every local particle's x back in the box (on N ranks it wraps only at list builds:
        `Boundaries.apply`), as a snapshot holds it; the list is rebuilt after a snapshot anyway."""
        if self.decomposition is not None:
            for q in [self.p] + [m.collisionless for m in self.modules if m.collisionless is not None]:
                self.boundaries.wrap_x(q.pos[: q.n_local])

    def write_state(self, path, next_output):
        """The run's state as a snapshot at `path`, in this run's layout (`io/snapshot_layouts.py`: one
        file, rank files and a virtual master, or one file through MPI-IO).  A restart from it continues
        with output `next_output`."""
        p = self.p
        n = p.n_local
        self.wrap_x()
        self.integrator.long_current = False   # x moved by a box: the next top step recomputes what a restart would
        gas = {ds: p.arrays[name][:n] for ds, name in self.snapshot_fields.items()}
        gas.update(self.smoothing.tensor_datasets(p, n))
        temperature = self.scene.temperature(self.cfg, p.u[:n])
        if temperature is not None:
            gas["Temperatures"] = temperature
        species = {"PartType0": gas}
        for module in self.modules:
            species.update(module.particle_types(self))
        counts = {name: self.comm.allgather(len(fields["ParticleIDs"])) for name, fields in species.items()}
        tot0 = dict(self.initial_totals)
        tot0["momentum"] = np.asarray(tot0["momentum"]).tolist()
        meta = {"pasph_version": __version__, "scene": self.scene.name, "config": self.cfg.to_dict(),
                "scene_file": getattr(self.scene, "source_file", ""),
                "time": self.t, "step": self.step, "next_output": next_output,
                "initial_totals": tot0, "ranks": self.comm.size,
                "viscous_loss": self.comm.sum(self.viscous_loss),
                "periodic": int(bool(np.all(self.boundaries.periodic))),
                "rank_counts": counts,
                "slab_edges": self.decomposition.edges.tolist() if self.decomposition is not None else None}
        common = dict(dimension=self.dim, box_size=self.boundaries.box, time=self.t, units=self.units,
                      metadata=meta, scale_factor=self.cosmology.a(self.t), cosmology=self.background(),
                      hydro_scheme={"Adiabatic index": self.cfg.hydro.gamma,
                                    "Scheme": f"pasph {self.cfg.smoothing.method}",
                                    "Kernel function": self.cfg.kernel.name,
                                    "Viscosity switch": self.cfg.viscosity.switch})
        self.snapshot_layout.write(path, species, counts, common)
        self.nlist.forget()   # a restart from this file starts with no list: the same build, the same slabs

    def background(self):
        """A comoving run's background for the snapshot's Cosmology block (collective), else None: Omega_b
        is the gas's share of the matter, h from H0 in the code's units."""
        if not self.cosmology.comoving:
            return None
        n = self.p.n_local
        gas = self.comm.sum(float(self.p.mass[:n].sum()))
        dark = self.comm.sum(sum(float(m.collisionless.mass[: m.collisionless.n_local].sum())
                                 for m in self.modules if m.collisionless is not None))
        return background(self.cfg.cosmology, self.units, gas, gas + dark)

    def run(self, out_dir):
        """Advance to t_end writing snapshots; return the summary (also written to summary.json)."""
        n_global = self.comm.sum(self.p.n_local)
        if self.comm.is_root:
            remove_stale_temporaries(out_dir)       # a killed run's unfinished writes (the lock is ours)
        if self.next_output == 0:
            self.write_snapshot(out_dir)
        start_step = self.step
        t0 = wallclock.perf_counter()
        clock = self.cosmology.clock
        bar = progress_bar(self.comm, self.cfg.output.progress, clock(self.t_end), clock(self.t), self.scene.name,
                           unit=self.cosmology.clock_unit)
        self.run_log = RunLog(os.path.join(out_dir, "run.log"), self.comm, RUN_LOG_COLUMNS)
        every = self.cfg.output.checkpoint_every
        try:
            while self.next_output < self.cfg.output.snapshots:
                self.integrator.check_step_count(self)
                try:
                    stop.check(self.comm)
                except stop.Interrupted as exc:
                    exc.checkpoint = self.write_checkpoint(out_dir)
                    raise
                steps_before = self.step
                try:
                    dt = self.integrator.advance(self)
                except SimulationError as exc:
                    if exc.field == "hydro":
                        snapshot, report = self.write_failure(out_dir, exc)
                        raise SimulationError("hydro", f"{str(exc).split(': ', 1)[1]}; see {report} and "
                                              f"{os.path.basename(snapshot)}") from None
                    raise
                bar.update(clock(self.t), self.step, dt)
                if self.t >= self.output_time(self.next_output) * (1 - 1e-12):
                    self.t = self.output_time(self.next_output)
                    self.write_snapshot(out_dir)
                elif every and self.step // every > steps_before // every:
                    self.write_checkpoint(out_dir)
        finally:
            self.run_log.close()
            self.run_log = None
            bar.close()
        if self.comm.is_root and self.last_checkpoint:
            remove_state_files(self.last_checkpoint, self.comm.size)     # the last snapshot holds it all
        self.last_checkpoint = None
        wall = wallclock.perf_counter() - t0
        steps = self.step - start_step
        self.wrap_x()
        summary = self.summary(n_global, steps, wall)
        if self.comm.is_root:
            write_json_atomic(os.path.join(out_dir, "summary.json"), summary)
            self.remove_resumed_checkpoint()
        if self.diagnostics_failure is not None:       # written first, marked in summary.json's `failed`
            failure, self.diagnostics_failure = self.diagnostics_failure, None
            if isinstance(failure, SystemExit):
                raise ConfigError("scene", f"{type(self.scene).__name__}.diagnostics called sys.exit"
                                  f"({failure.code!r}); summary.json is written without its numbers")
            raise failure
        self.log.info("%s: %d steps, t = %.4g, %.2f s wall, %.3g particle updates/s",
                      self.scene.name, steps, self.t, wall, summary["particle_updates_per_s"])
        return summary

    def final_diagnostics(self):
        """The scene's end-of-run numbers, computed on rank 0 over all particles."""
        fields = self.gathered(list(self.p.arrays))
        extra = {}
        for module in self.modules:
            extra.update(module.diagnostic_inputs(self))
        if fields is None:
            return {}
        everyone = Particles(self.dim, len(fields["ids"]))
        for name, values in fields.items():
            everyone.arrays[name][: everyone.n_local] = values
        for dataset, values in self.smoothing.tensor_datasets(everyone, everyone.n_local).items():
            everyone.arrays[field_of(dataset)][:] = values
        try:
            result = self.scene.diagnostics(self.cfg, self.t, everyone, **extra)
        except (Exception, SystemExit) as exc:      # the scene's code: the summary is written without them
            self.diagnostics_failure = exc
            return {}
        if not isinstance(result, dict):
            self.diagnostics_failure = TypeError(f"{type(self.scene).__name__}.diagnostics returned "
                                                 f"{type(result).__name__}, not a dict")
            return {}
        return result

    def summary(self, n_global, steps, wall):
        p = self.p
        n = p.n_local
        errors = None
        ref = self.scene.reference(self.cfg, self.t, p.pos[:n])
        if ref is not None:
            local = l1_errors(p.rho[:n], p.vel[:n], p.pressure[:n], ref)
            errors = {k: self.comm.sum(v * n) / n_global for k, v in local.items()}
        final = self.global_totals()
        return {
            "scene": self.scene.name,
            "parameters": self.cfg.to_dict(),
            "n_particles": int(n_global),
            "n_ranks": self.comm.size,
            "n_steps": int(steps),
            "final_time": self.t,
            "final_scale_factor": self.cosmology.a(self.t),
            "wall_s": wall,
            "peak_memory_mb_per_rank": self.comm.allgather(peak_memory_mb()),
            "particle_updates_per_s": self.comm.sum(self.integrator.counts["particle_updates"]) / wall
            if wall > 0 else 0.0,
            "time_stepping": self.integrator.summary(self.comm),
            "errors": errors,
            "conservation": dict(relative_change(self.initial_totals, final),
                                 viscous_loss=self.comm.sum(self.viscous_loss) / abs(self.initial_totals["energy"])),
            "neighbour_list_rebuilds": self.nlist.rebuilds,
            "max_h_iterations": self.smoothing.iterations,
            "limiter_actions": self.comm.sum(self.smoothing.limiter.actions),
            "caustic_flags_total": int(sum(row[3] for row in self.step_log)),
            "smoothing_method": self.smoothing.method,
            "imbalance": {"max": max((row[5] for row in self.step_log), default=1.0),
                          "mean": float(np.mean([row[5] for row in self.step_log])) if self.step_log else 1.0,
                          "rebalances": self.decomposition.rebalances if self.decomposition else 0,
                          "empty_rank_builds": self.decomposition.empty_builds if self.decomposition else 0},
            "viscosity_switch": self.viscosity.switch.name,
            **{m.summary_key: m.summary(self) for m in self.modules if m.summary_key},
            "diagnostics": dict(self.final_diagnostics(), **self.step_max),
            "snapshots": [os.path.basename(s) for s in self.snapshots_written],
            "failed": {} if self.diagnostics_failure is None else {"diagnostics": failure_text(self.diagnostics_failure)},
        }


def global_extent(comm, x):
    """(min, max) of x over every rank's values (a rank with none adds nothing)."""
    return (comm.min(float(x.min()) if len(x) else math.inf), comm.max(float(x.max()) if len(x) else -math.inf))


def snapshot_fields(scene, carried):
    """Dataset <- particle field of a run's snapshots, everything a restart needs to continue bit for bit:
    the declared fields (core/fields.py) the run carries (`carried`; SPH adds H from h as it writes,
    `SPHSmoothing.tensor_datasets`)."""
    return snapshot_datasets(carried)


def gradient_level(cfg, viscosity):
    """What the force pass computes of the velocity gradient: 0 (div v and |curl v| only), 1 the full
    gradient (ASPH, and the switches that read it: ~1.5x in the SPH force loop), 2 also its
    linear-correction matrix."""
    level = int(cfg.smoothing.method == "asph" or viscosity.needs_gradient)
    return 2 if level and cfg.smoothing.velocity_gradient == "corrected" else level


def run_gas_fields(scene, cfg):
    """The gas fields this run carries: ASPH's tensors only in ASPH, the velocity gradient only where
    something reads it, a physics module's fields only with the module (core/particles.py)."""
    wanted = set(ASPH_FIELDS) if cfg.smoothing.method == "asph" else set()
    level = gradient_level(cfg, Viscosity(cfg, scene.dimension))
    wanted |= {"vgrad"} if level else set()
    wanted |= {"vcorr"} if level == 2 else set()
    if cfg.time.stepping == "block":
        wanted |= set(BLOCK_FIELDS) | ({"uncorrected"} if cfg.smoothing.method == "asph" else set())
        wanted |= {"acc_long"} if set(scene.physics) & LONG_RANGE_PHYSICS else set()
    for name in scene.physics:
        if name in PHYSICS_MODULES:
            wanted |= set(owned_by(name))
    return gas_fields(wanted)


CHECKPOINT_NAME = re.compile(r"checkpoint_\d{8}\.h5")


def failure_text(exc):
    """One line for summary.json's `failed`: the exception and where in a user's scene file it was raised."""
    from .preflight import user_scene_frame

    where = user_scene_frame(exc)
    return f"{type(exc).__name__}: {exc}" + (f" (at {where})" if where else "")


def remove_state_files(path, ranks):
    """A snapshot or checkpoint written by write_state: the master first (so none points at missing rank
    files), then the rank files."""
    for name in [path] + [rank_file(path, r) for r in range(ranks if ranks > 1 else 0)]:
        try:
            os.remove(name)
        except FileNotFoundError:
            pass


def peak_memory_mb():
    """This process's peak resident memory so far, MiB (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def restart_scene(path, name, config, meta, snap):
    """The registered scene `name` a snapshot was written by (`snapshot_scene`); a user scene that is not
    registered is refused in one line that names the file its run came from (information only: it is
    never imported)."""
    from ..scenes import SCENES, get_scene

    if name not in SCENES:
        written = meta.get("scene_file")
        source = f" (its run loaded {written!r})" if isinstance(written, str) and written else ""
        raise ConfigError("--scene", f"{path} was written by the scene {name!r}{source}, which is not built in: "
                          "pasph imports scene code only from a file named by the user: pass --scene FILE "
                          "(Python: Simulation.from_snapshot(path, scene=...))")
    return get_scene(name, config, snapshot=snap)


def scene_config_from_values(scene, values, overrides):
    """Rebuild a validated Config for `scene` from stored values plus overrides."""
    from .config import as_written, build_schema, merge, resolve

    return resolve(build_schema(scene), merge(as_written(values), overrides))


def write_json_atomic(path, obj):
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "w") as fh:
            json.dump(_jsonable(obj), fh, indent=2)
            fh.write("\n")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def use_collective_hdf5(choice):
    """Whether snapshots go through MPI-IO: h5py must be built with MPI for `collective`."""
    import h5py

    available = bool(h5py.get_config().mpi)
    if choice == "collective" and not available:
        raise ConfigError("output.parallel_hdf5", "collective needs h5py built with MPI "
                                                  "(make setup-parallel-hdf5); use per_rank or auto")
    return available and choice != "per_rank"
