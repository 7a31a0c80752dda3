"""What a run writes: snapshots and checkpoints in the run's layout (io/snapshot_layouts.py), the report
of a broken step, and summary.json with the scene's end-of-run diagnostics."""
import json
import os
import re
import resource

import numpy as np

from .. import __version__
from ..analysis.norms import l1_errors, relative_change
from ..io.hygiene import remove_stale_temporaries
from ..io.snapshot_layouts import rank_file, snapshot_layout
from ..physics.cosmology import background as cosmology_background
from .config import ConfigError
from .fields import field_of, snapshot_datasets
from .health import local_totals, totals_of, unhealthy
from .particles import Particles

CHECKPOINT_NAME = re.compile(r"checkpoint_\d{8}\.h5")


class Output:
    """A run's files: the snapshot layout, the snapshots written, the newest checkpoint, the checkpoint a
    restart came from (removed once the run is complete), and what the scene's diagnostics raised."""

    def __init__(self, comm, cfg):
        self.layout = snapshot_layout(comm, comm.size > 1 and use_collective_hdf5(cfg.output.parallel_hdf5))
        self.snapshots_written = []
        self.last_checkpoint = None       # the newest complete checkpoint file of this run
        self.resumed_checkpoint = None    # (path, ranks) of the checkpoint a restart came from
        self.diagnostics_failure = None   # what the scene's diagnostics raised (summary.json is written first)

    def write_snapshot(self, sim, out_dir):
        """The next output, snapshot_NNNN.h5 (`write_state`)."""
        path = snapshot_path(out_dir, sim.next_output)
        self.write_state(sim, path, sim.next_output + 1)
        self.snapshots_written.append(path)
        sim.next_output += 1

    def write_checkpoint(self, sim, out_dir):
        """checkpoint_SSSSSSSS.h5 (S the step): the full state without advancing the outputs; the previous
        checkpoint is removed only once this one is complete, so a kill at any moment leaves one."""
        path = os.path.join(out_dir, f"checkpoint_{sim.step:08d}.h5")
        self.write_state(sim, path, sim.next_output)
        if sim.comm.is_root and self.last_checkpoint and self.last_checkpoint != path:
            remove_state_files(self.last_checkpoint, sim.comm.size)
        self.last_checkpoint = path
        return path

    def write_state(self, sim, path, next_output):
        """The run's state as a snapshot at `path`, in this run's layout (`io/snapshot_layouts.py`: one
        file, rank files and a virtual master, or one file through MPI-IO).  A restart from it continues
        with output `next_output`."""
        p = sim.p
        n = p.n_local
        wrap_x(sim)
        sim.integrator.long_current = False   # x moved by a box: the next top step recomputes what a restart would
        gas = {ds: p.arrays[name][:n] for ds, name in snapshot_datasets(p.arrays).items()}
        gas.update(sim.smoothing.tensor_datasets(p, n))
        temperature = sim.scene.temperature(sim.cfg, p.u[:n])
        if temperature is not None:
            gas["Temperatures"] = temperature
        species = {"PartType0": gas}
        for module in sim.modules:
            species.update(module.particle_types(sim))
        counts = {name: sim.comm.allgather(len(fields["ParticleIDs"])) for name, fields in species.items()}
        tot0 = dict(sim.initial_totals)
        tot0["momentum"] = np.asarray(tot0["momentum"]).tolist()
        meta = {"pasph_version": __version__, "scene": sim.scene.name, "config": sim.cfg.to_dict(),
                "scene_file": getattr(sim.scene, "source_file", ""),
                "time": sim.t, "step": sim.step, "next_output": next_output,
                "initial_totals": tot0, "ranks": sim.comm.size,
                "viscous_loss": sim.comm.sum(sim.viscous_loss),
                "periodic": int(bool(np.all(sim.boundaries.periodic))),
                "rank_counts": counts,
                "slab_edges": sim.decomposition.edges.tolist() if sim.decomposition is not None else None}
        common = dict(dimension=sim.dim, box_size=sim.boundaries.box, time=sim.t, units=sim.units,
                      metadata=meta, scale_factor=sim.cosmology.a(sim.t), cosmology=background(sim),
                      hydro_scheme={"Adiabatic index": sim.cfg.hydro.gamma,
                                    "Scheme": f"pasph {sim.cfg.smoothing.method}",
                                    "Kernel function": sim.cfg.kernel.name,
                                    "Viscosity switch": sim.cfg.viscosity.switch})
        self.layout.write(path, species, counts, common)
        sim.nlist.forget()   # a restart from this file starts with no list: the same build, the same slabs

    def write_failure(self, sim, out_dir, error):
        """A diagnostic snapshot of the broken step and failure.txt naming the particles, their fields and
        values (rank 0 writes the report); returns the two paths."""
        path = os.path.join(out_dir, f"failed_step_{sim.step:08d}.h5")
        self.write_state(sim, path, sim.next_output)
        p = sim.p
        rows = []
        for name, mask in unhealthy(sim).items():
            for k in np.nonzero(mask)[0][:20]:
                value = p.arrays[name][k] if name != "H" else p.h_lo[k]
                rows.append(f"rank {sim.comm.rank} id {int(p.ids[k])} at {p.pos[k].tolist()}: {name} = "
                            f"{np.asarray(value).tolist()}")
        everything = sim.comm.gather(rows)
        report = os.path.join(out_dir, "failure.txt")
        if sim.comm.is_root:
            lines = [f"pasph: {error}", f"step {sim.step}, t = {sim.t!r}, last dt = {sim.integrator.last_dt!r}, "
                     f"{sim.comm.size} ranks; diagnostic snapshot {os.path.basename(path)}",
                     "the last good snapshot is the newest snapshot_NNNN.h5", "broken particles (first 20 per field "
                     "and rank):"] + [row for part in everything for row in part]
            with open(report, "w") as fh:
                fh.write("\n".join(lines) + "\n")
        return path, report

    def remove_resumed_checkpoint(self):
        """A run resumed from a checkpoint, now complete, holds all of it: the checkpoint (and its rank files)
        goes, with the unfinished writes its killed run left beside it."""
        if self.resumed_checkpoint is None:
            return
        path, ranks = self.resumed_checkpoint
        remove_state_files(path, ranks)
        remove_stale_temporaries(os.path.dirname(path))
        self.resumed_checkpoint = None

    def final_diagnostics(self, sim):
        """The scene's end-of-run numbers, computed on rank 0 over all particles."""
        fields = gathered(sim.comm, sim.p, list(sim.p.arrays))
        extra = {}
        for module in sim.modules:
            extra.update(module.diagnostic_inputs(sim))
        if fields is None:
            return {}
        everyone = Particles(sim.dim, len(fields["ids"]))
        for name, values in fields.items():
            everyone.arrays[name][: everyone.n_local] = values
        for dataset, values in sim.smoothing.tensor_datasets(everyone, everyone.n_local).items():
            everyone.arrays[field_of(dataset)][:] = values
        try:
            result = sim.scene.diagnostics(sim.cfg, sim.t, everyone, **extra)
        except (Exception, SystemExit) as exc:      # the scene's code: the summary is written without them
            self.diagnostics_failure = exc
            return {}
        if not isinstance(result, dict):
            self.diagnostics_failure = TypeError(f"{type(sim.scene).__name__}.diagnostics returned "
                                                 f"{type(result).__name__}, not a dict")
            return {}
        return result

    def summary(self, sim, n_global, steps, wall):
        """summary.json (collective; docs/running.md lists its keys)."""
        p = sim.p
        n = p.n_local
        errors = None
        ref = sim.scene.reference(sim.cfg, sim.t, p.pos[:n])
        if ref is not None:
            local = l1_errors(p.rho[:n], p.vel[:n], p.pressure[:n], ref)
            errors = {k: sim.comm.sum(v * n) / n_global for k, v in local.items()}
        final = global_totals(sim)
        return {
            "scene": sim.scene.name,
            "parameters": sim.cfg.to_dict(),
            "n_particles": int(n_global),
            "n_ranks": sim.comm.size,
            "n_steps": int(steps),
            "final_time": sim.t,
            "final_scale_factor": sim.cosmology.a(sim.t),
            "wall_s": wall,
            "peak_memory_mb_per_rank": sim.comm.allgather(peak_memory_mb()),
            "particle_updates_per_s": sim.comm.sum(sim.integrator.counts["particle_updates"]) / wall
            if wall > 0 else 0.0,
            "time_stepping": sim.integrator.summary(sim.comm),
            "errors": errors,
            "conservation": dict(relative_change(sim.initial_totals, final),
                                 viscous_loss=sim.comm.sum(sim.viscous_loss) / abs(sim.initial_totals["energy"])),
            "neighbour_list_rebuilds": sim.nlist.rebuilds,
            "max_h_iterations": sim.smoothing.iterations,
            "limiter_actions": sim.comm.sum(sim.smoothing.limiter.actions),
            "caustic_flags_total": int(sum(row[3] for row in sim.step_log)),
            "smoothing_method": sim.smoothing.method,
            "imbalance": {"max": max((row[5] for row in sim.step_log), default=1.0),
                          "mean": float(np.mean([row[5] for row in sim.step_log])) if sim.step_log else 1.0,
                          "rebalances": sim.decomposition.rebalances if sim.decomposition else 0,
                          "empty_rank_builds": sim.decomposition.empty_builds if sim.decomposition else 0},
            "viscosity_switch": sim.viscosity.switch.name,
            **{m.summary_key: m.summary(sim) for m in sim.modules if m.summary_key},
            "diagnostics": dict(self.final_diagnostics(sim), **sim.step_max),
            "snapshots": [os.path.basename(s) for s in self.snapshots_written],
            "failed": ({} if self.diagnostics_failure is None
                       else {"diagnostics": failure_text(self.diagnostics_failure)}),
        }

    def finish(self, sim, out_dir, n_global, steps, wall):
        """The end of a complete run: its last checkpoint and the one it resumed from removed (the last
        snapshot holds it all), summary.json written; a failure of the scene's diagnostics raised after it
        (marked in its `failed`).  Returns the summary."""
        if sim.comm.is_root and self.last_checkpoint:
            remove_state_files(self.last_checkpoint, sim.comm.size)
        self.last_checkpoint = None
        wrap_x(sim)
        summary = self.summary(sim, n_global, steps, wall)
        if sim.comm.is_root:
            write_json_atomic(os.path.join(out_dir, "summary.json"), summary)
            self.remove_resumed_checkpoint()
        if self.diagnostics_failure is not None:
            failure, self.diagnostics_failure = self.diagnostics_failure, None
            if isinstance(failure, SystemExit):
                raise ConfigError("scene", f"{type(sim.scene).__name__}.diagnostics called sys.exit"
                                  f"({failure.code!r}); summary.json is written without its numbers")
            raise failure
        return summary


def global_totals(sim):
    """Mass, energy (thermal, kinetic, potential, radiated) and momentum of every species (collective)."""
    return totals_of(sim.comm.sum(local_totals(sim)))     # one collective


def background(sim):
    """A comoving run's background for the snapshot's Cosmology block (collective), else None: Omega_b
    is the gas's share of the matter, h from H0 in the code's units."""
    if not sim.cosmology.comoving:
        return None
    n = sim.p.n_local
    gas = sim.comm.sum(float(sim.p.mass[:n].sum()))
    dark = sim.comm.sum(sum(float(m.collisionless.mass[: m.collisionless.n_local].sum())
                             for m in sim.modules if m.collisionless is not None))
    return cosmology_background(sim.cfg.cosmology, sim.units, gas, gas + dark)


def wrap_x(sim):
    """Every local particle's x back in the box (on N ranks it wraps only at list builds:
    `Boundaries.apply`), as a snapshot holds it; the list is rebuilt after a snapshot anyway."""
    if sim.decomposition is not None:
        for q in [sim.p] + [m.collisionless for m in sim.modules if m.collisionless is not None]:
            sim.boundaries.wrap_x(q.pos[: q.n_local])


def gathered(comm, p, names):
    """{name: array over all particles} on rank 0 (rank order), None elsewhere: only for the
    scene's end-of-run diagnostics."""
    local = {name: p.arrays[name][: p.n_local] for name in names}
    parts = comm.gather(local)
    if not comm.is_root:
        return None
    return {name: np.concatenate([part[name] for part in parts]) for name in names}


def snapshot_path(out_dir, k):
    """Output k's file."""
    return os.path.join(out_dir, f"snapshot_{k:04d}.h5")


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
