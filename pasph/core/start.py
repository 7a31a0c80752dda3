"""Setting a run up: a fresh start from the scene's initial conditions, or a restart from any snapshot,
and the gas fields the run carries."""
import math
import os

import numpy as np

from ..io.snapshot import read_snapshot
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..physics.modules import PHYSICS_MODULES
from ..physics.viscosity import Viscosity
from .config import ConfigError
from .fields import optional_on_restart, owned_by, snapshot_datasets
from .output import CHECKPOINT_NAME, global_totals
from .ownership import owned
from .particles import ASPH_FIELDS, BLOCK_FIELDS, Particles, gas_fields
from .preflight import (OwnRows, agreed, check_distinct_ids, check_initial_parts, check_memory, check_restart,
                        check_restart_geometry)

# Modules whose accelerations block steps take on the top step (`acc_long`)
LONG_RANGE_PHYSICS = {"gravity", "external_gravity"}


def fresh(cls, scene, cfg, comm):
    """A fresh start of a run of `cls` (Simulation): every rank builds its share of the initial conditions
    (by global index), and the particles then move to the ranks whose slabs hold them."""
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
    sim.initial_totals = global_totals(sim)
    return sim


def restart(cls, path, comm, overrides=None, user_scene=None):
    """A restart of a run of `cls` (Simulation) from any snapshot: configuration and full particle state
    come from the file.  A user scene's snapshot needs that scene registered (`user_scene`: the class the
    caller loaded from a file the user named); the file the snapshot's metadata names is never imported."""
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
    for dataset, name in snapshot_datasets(p.arrays).items():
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
        sim.output.resumed_checkpoint = (os.path.abspath(path), int(meta.get("ranks", 1)))
    if rows.own("PartType0"):
        sim.decomposition.restore_edges(meta.get("slab_edges"))
    for module in sim.modules:
        module.restart_state(sim, snap, path)
    check_schedule(sim, path)
    sim.units = snap.units            # the run keeps the units it was written in
    if comm.is_root:
        sim.viscous_loss = float(meta.get("viscous_loss", 0.0))
    if sim.smoothing.method == "asph" and "LargestHAxes" not in gas:
        sim.smoothing.refresh_axes(p)
    return sim


def check_schedule(sim, path):
    """A restart runs forward: its time lies before the end, and its next output after its time."""
    cfg, t = sim.cfg, sim.t
    if not (sim.t_start * (1 - 1e-12) <= t < sim.t_end * (1 - 1e-12)):
        raise ConfigError(sim.cosmology.end_key, f"{path} is at {sim.cosmology.describe(t)} (raise it, "
                          "and output.snapshots, to go on)")
    if sim.next_output >= cfg.output.snapshots:
        raise ConfigError("output.snapshots", f"{path} is snapshot {sim.next_output - 1} of "
                          f"{cfg.output.snapshots}: raise output.snapshots to write more")
    if not sim.output_time(sim.next_output) > t:
        raise ConfigError("output.snapshots", f"{path}: with these settings its next output ({sim.next_output}) "
                          "falls at or before its own time: a restart keeps the output schedule of the run "
                          f"(change the end time and output.snapshots together so that output "
                          f"{sim.next_output} comes later)")


def global_extent(comm, x):
    """(min, max) of x over every rank's values (a rank with none adds nothing)."""
    return (comm.min(float(x.min()) if len(x) else math.inf), comm.max(float(x.max()) if len(x) else -math.inf))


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
