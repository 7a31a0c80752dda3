"""What a run checks before its first step, so that bad input ends with one line and exit 2 on every rank:
the initial conditions a scene built, a restart's snapshot against its scene, and the memory a run needs."""
import math
import os

import numpy as np

from ..io.datasets import FIELDS as DATASETS
from ..io.snapshot import SnapshotError
from ..io.snapshot_writer import WRITTEN_GROUPS
from ..physics.modules import PHYSICS_MODULES
from .config import ConfigError
from .fields import restart_checks
from .health import SimulationError
from .step_limits import shortest_step

BUDGET_MARGIN = 4     # check_step_budget: how far a run's estimated step count may exceed time.max_steps


def check_restart_geometry(path, snap, scene, cfg):
    """A snapshot's dimension and box against the scene's (before anything reads its particles)."""
    if snap.dimension != scene.dimension:
        raise ConfigError("restart", f"{path}: a {snap.dimension}D snapshot, but {scene.name} is {scene.dimension}D")
    lo, hi = scene.box(cfg)
    if not np.allclose(np.asarray(snap.box_size)[: scene.dimension], hi - lo, rtol=1e-12):
        raise ConfigError("restart", f"{path}: box {np.asarray(snap.box_size)[: scene.dimension].tolist()} is not "
                          f"{scene.name}'s {(hi - lo).tolist()} with these parameters")


def check_restart(path, snap, scene, cfg):
    """What a restart reads, checked against the scene before the first step: the time and step finite and
    valid (`start.check_schedule` then checks them against the run's clock), the metadata's totals,
    and each restart field's length, finiteness and sign, ids distinct."""
    meta = snap.metadata
    time, step, next_output = meta.get("time"), meta.get("step"), meta.get("next_output")
    if not (isinstance(time, (int, float)) and math.isfinite(time)):
        raise ConfigError("restart", f"{path}: its time {time!r} is not a finite number")
    if not (isinstance(step, int) and step >= 0 and isinstance(next_output, int) and next_output >= 1):
        raise ConfigError("restart", f"{path}: its step {step!r} / next output {next_output!r} are not valid")
    tot = meta.get("initial_totals")
    if not (isinstance(tot, dict) and all(isinstance(tot.get(k), (int, float)) and math.isfinite(tot[k])
                                          for k in ("mass", "energy"))
            and isinstance(tot.get("momentum"), (list, int, float))):
        raise ConfigError("restart", f"{path}: its metadata's initial_totals are missing or not numbers")
    loss = meta.get("viscous_loss", 0.0)
    if not (isinstance(loss, (int, float)) and math.isfinite(loss)):
        raise ConfigError("restart", f"{path}: its metadata's viscous_loss is not a finite number")
    check_restart_contents(path, snap, scene)
    checks = restart_checks()        # each declared field's (core/fields.py): finite, or finite and > 0
    for species in ("PartType0", "PartType1"):
        fields = snap.species.get(species)
        if fields is None:
            continue
        n = len(fields.get("ParticleIDs", ()))
        for dataset, rule in checks.items():
            if dataset not in fields:
                continue
            values = fields[dataset]
            if len(values) != n:
                raise ConfigError("restart", f"{path}: {species}/{dataset} has {len(values)} rows for {n} particles")
            if not np.all(np.isfinite(values)) or (rule == "positive" and not np.all(values > 0)):
                what = "finite and > 0" if rule == "positive" else "finite"
                raise ConfigError("restart", f"{path}: {species}/{dataset} must be {what}")
        if n and len(np.unique(fields["ParticleIDs"])) != n:
            raise ConfigError("restart", f"{path}: {species}/ParticleIDs has duplicate ids")
        check_inside_box(path, species, fields.get("Coordinates"), scene, cfg)


def check_restart_contents(path, snap, scene):
    """Every group and dataset of a restart's snapshot is one the run reads, or the restart is refused in
    one line naming it (a restart must not drop data): the groups pasph writes, the gas and the particle
    types of the scene's modules (dark matter: PartType1), and in each only datasets pasph declares
    (gas: any particle field of any scheme or module, and the temperatures; a module's own particles: the
    datasets it reads)."""
    own = {"PartType0": set(DATASETS)}
    for name in scene.physics:
        module = PHYSICS_MODULES.get(name)
        if module is not None:
            own.update({species: set(datasets) for species, datasets in module.species.items()})
    for group in snap.extra.get("groups", ()):
        if group.startswith("PartType") and group not in own:
            count = len(snap.species.get(group, {}).get("ParticleIDs", ()))
            held = f"holds {count} particles, which" if count else "is a particle type"
            raise ConfigError("restart", f"{path}: {group} {held} {scene.name} does not carry: a restart would lose "
                              "them")
        if not group.startswith("PartType") and group not in WRITTEN_GROUPS:
            raise ConfigError("restart", f"{path}: group {group} is not one pasph writes or reads: a restart would "
                              "lose it (remove it)")
    for species, datasets in snap.species.items():
        unknown = sorted(set(datasets) - own.get(species, set()))
        if unknown:
            raise ConfigError("restart", f"{path}: {species}/{unknown[0]} is not a field pasph reads: a restart "
                              "would lose it (remove it)")


def check_inside_box(path, species, pos, scene, cfg):
    """Positions inside the scene's box [lo, hi] along every periodic or walled axis (a run keeps them
    there; a snapshot of the same scene written with another box origin would restart shifted)."""
    if pos is None or not len(pos):
        return
    lo, hi = scene.box(cfg)
    for d, kind in enumerate(scene.boundaries(cfg)):
        if kind == "open":
            continue
        slack = 1e-9 * (hi[d] - lo[d])
        x = pos[:, d]
        if x.min() < lo[d] - slack or x.max() > hi[d] + slack:
            raise ConfigError("restart", f"{path}: {species}/Coordinates along axis {d} span [{x.min():.6g}, "
                              f"{x.max():.6g}], outside {scene.name}'s box [{lo[d]:g}, {hi[d]:g}] (a snapshot "
                              "written before boxes started at 0?)")


# The pre-flight memory estimate: a run's peak per particle by scheme (`make bench-memory` measures 1.6 kB
# for 3D SPH, 3.4 kB for 3D ASPH), the initial conditions as a scene builds them (its share on each rank,
# or all of them: `Scene.builds_parts`), and the PM mesh per cell.
BYTES_PER_PARTICLE = {"sph": 1600, "asph": 3500}
BYTES_PER_INITIAL_PARTICLE = 200
BYTES_PER_MESH_CELL = 64


def node_memory_bytes():
    """Physical memory of this node, or the container's limit when lower."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit.isdigit():
            total = min(total, int(limit))
    except OSError:
        pass
    return total


def check_memory(scene, cfg, comm, per_particle=0.0, extra_parameter=None):
    """Refuse, before building anything, a run whose particles and mesh (and `per_particle` more bytes per
    particle: a kinematic run's states at every sub-step) would not fit in 80% of the node's memory (every
    rank on the node counted), naming the parameter that sets the particle count (or `extra_parameter`)."""
    estimate = scene.particle_count(cfg)
    if estimate is None:
        return
    count, parameter = estimate
    mesh = cfg.gravity.mesh ** scene.dimension if "gravity" in scene.physics else 0
    building = count / comm.size if scene.builds_parts else count     # the scene builds only its share, or all
    per_rank = (building * BYTES_PER_INITIAL_PARTICLE + count / comm.size * (BYTES_PER_PARTICLE[cfg.smoothing.method] + per_particle)
                + mesh / comm.size * BYTES_PER_MESH_CELL)
    on_node = comm.ranks_on_node()
    need, have = per_rank * on_node, node_memory_bytes()
    if need > 0.8 * have:
        what = f"{count:.3g} particles" + (f" and a {mesh:.3g}-cell mesh" if mesh else "") + (
            f" with their states at every sub-step ({extra_parameter})" if extra_parameter and per_particle else "")
        ranks = f"{on_node} rank{'s' * (on_node > 1)}"
        raise ConfigError(parameter, f"{what} need about {need / 2 ** 30:.1f} GiB on this node ({ranks}), more "
                          f"than 80% of its {have / 2 ** 30:.1f} GiB")


def agreed(comm, fn, *args):
    """fn(*args) on every rank with one outcome: bad input found on any rank (a ConfigError, or an exception
    raised in a user's scene file) ends every rank with the error of the lowest rank that found it, so
    none waits for the others in a collective.  Anything else is a bug: it propagates (its traceback ends
    that rank, and mpiexec the rest)."""
    failure = None
    try:
        result = fn(*args)
    except SnapshotError as exc:
        failure, result = ("", str(exc)), None
    except ConfigError as exc:
        text = str(exc)
        failure = (exc.field, text[len(exc.field) + 2:] if exc.field and text.startswith(f"{exc.field}: ") else text)
        result = None
    except Exception as exc:
        where = user_scene_frame(exc)
        if where is None:
            raise
        failure = ("scene", f"{where}: {type(exc).__name__}: {exc}")
        result = None
    failures = [f for f in comm.allgather(failure) if f is not None]
    if failures:
        raise ConfigError(*failures[0])
    return result


def user_scene_frame(exc):
    """'file:line' of the innermost frame of a user's scene file in the exception's traceback, or None."""
    found = None
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_globals.get("__name__", "").startswith("pasph_user_scene_"):
            found = f"{tb.tb_frame.f_code.co_filename}:{tb.tb_lineno}"
        tb = tb.tb_next
    return found


class OwnRows:
    """`read_snapshot`'s row choice for a restart: on the rank count that wrote the snapshot (its metadata's
    `rank_counts`), each rank reads only its own rows, the state it had exactly; otherwise every rank reads
    all and keeps its slab.  `own(species)` says which was done."""

    def __init__(self, comm):
        self.comm = comm
        self.split = {}

    def __call__(self, metadata, species, n):
        counts = (metadata.get("rank_counts") or {}).get(species) if isinstance(metadata, dict) else None
        own = (self.comm.size > 1 and isinstance(counts, list) and len(counts) == self.comm.size
               and all(isinstance(c, int) and c >= 0 for c in counts) and sum(counts) == n)
        self.split[species] = own
        rank = self.comm.rank
        return (sum(counts[:rank]), sum(counts[: rank + 1])) if own else (0, n)

    def own(self, species):
        return self.split.get(species, False)


def check_distinct_ids(comm, path, id_arrays):
    """A restart whose ranks read their own rows: ids distinct over every rank (each checked its own)."""
    ids = np.concatenate([np.asarray(a, dtype=np.int64) for a in id_arrays]) if id_arrays else np.empty(0, np.int64)
    if not distinct_everywhere(comm, ids):
        raise ConfigError("restart", f"{path}: ParticleIDs has duplicate ids")


def check_initial_parts(comm, state, dimension):
    """Every rank's share of the initial conditions (`Scene.initial_part`), checked with one outcome:
    `check_initial_state` on each share, then what needs them all: some particles, and ids distinct
    across the shares (gas and dark matter together)."""
    agreed(comm, check_initial_state, state, dimension)
    count = len(state.ids) + (len(state.dark_matter.ids) if state.dark_matter is not None else 0)
    if comm.sum(len(state.ids)) == 0:
        raise ConfigError("initial", "the scene has zero particles")
    ids = state.ids if state.dark_matter is None else np.concatenate([state.ids, state.dark_matter.ids])
    if comm.size > 1 and not distinct_everywhere(comm, ids.astype(np.int64)):
        raise ConfigError("initial", f"duplicate ids: particle ids (gas and dark matter) must be distinct "
                          f"over all {int(comm.sum(count))} particles")


def distinct_everywhere(comm, ids):
    """Whether this rank's `ids` are distinct from each other and from every other rank's (collective):
    each id goes to rank id mod size, which checks its share."""
    dest = ids % comm.size
    order = np.argsort(dest, kind="stable")
    counts = np.bincount(dest, minlength=comm.size)
    blocks = np.split(ids[order].view(np.float64), np.cumsum(counts)[:-1])
    mine = np.concatenate(comm.alltoallv(blocks, comm.exchange_counts(counts))).view(np.int64)
    return comm.all(len(np.unique(mine)) == len(mine))


def check_initial_state(state, dimension):
    """A scene's initial conditions (all particles, or one rank's share of them): real arrays of the right
    shapes, finite positions and velocities, masses, energies and spacings finite and > 0, distinct
    integer ids; the dark matter likewise (`check_initial_parts` adds what needs every share)."""
    species = [("initial", state.pos, state.vel, state.mass, state.ids,
                {"u": state.u, "spacing": state.spacing})]
    if state.dark_matter is not None:
        cold = state.dark_matter
        species.append(("initial (dark matter)", cold.pos, cold.vel, cold.mass, cold.ids, {}))
    for label, pos, vel, mass, ids, scalars in species:
        arrays = dict(pos=pos, vel=vel, mass=mass, ids=ids, **scalars)
        for name, values in arrays.items():
            if not isinstance(values, np.ndarray) or not (np.issubdtype(values.dtype, np.integer) if name == "ids"
                                                          else np.issubdtype(values.dtype, np.floating)):
                raise ConfigError(label, f"{name} must be a numpy array of {'integers' if name == 'ids' else 'reals'}"
                                  f" (got {type(values).__name__} {getattr(values, 'dtype', '')})")
        n = len(ids)
        for name, values in arrays.items():
            expected = (n, dimension) if name in ("pos", "vel") else (n,)
            if values.shape != expected:
                raise ConfigError(label, f"{name} has shape {values.shape}, expected {expected}")
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise ConfigError(label, "positions and velocities must be finite")
        for name in ["mass"] + list(scalars):
            if not np.all(np.isfinite(arrays[name]) & (arrays[name] > 0)):
                raise ConfigError(f"{label}.{name}" if label == "initial" else label, f"{name} must be finite and > 0")
        if len(np.unique(ids)) != n:
            raise ConfigError(label, "particle ids must be distinct")
    if state.dark_matter is not None and np.intersect1d(state.ids, state.dark_matter.ids).size:
        raise ConfigError("initial", "gas and dark-matter ids must be distinct")


def check_run(sim):
    """Before any file is written: the first timestep must be possible and the scene's exact solution
    must hold at the end time (the summary compares with it there); either failure is bad input."""
    try:
        dt = shortest_step(sim)
    except SimulationError as exc:
        raise ConfigError(exc.field, str(exc).split(": ", 1)[1]) from None
    check_step_budget(sim, dt)
    try:
        sim.scene.reference(sim.cfg, sim.t_end, sim.p.pos[: min(sim.p.n_local, 1)])
    except (ValueError, RuntimeError) as exc:
        raise ConfigError(sim.cosmology.end_key, f"the exact solution does not hold at the end "
                          f"({sim.cosmology.clock_unit} = {sim.cosmology.clock(sim.t_end):g}): "
                          f"{exc}") from None


def check_step_budget(sim, dt):
    """A run that cannot reach its end within time.max_steps is refused before it starts, unless it writes
    a checkpoint before that guard ends it (a run in parts). Its steps are estimated from the first one
    held to the end (comoving: the fewer of that count in t and in ln a, as the step grows with the
    expansion), at least one per output still to write; the first step is often the shortest (a blast
    starts hot), so only an estimate above BUDGET_MARGIN times what time.max_steps leaves is refused."""
    cfg, cosmo = sim.cfg, sim.cosmology
    left = cfg.time.max_steps - sim.step
    if 0 < cfg.output.checkpoint_every <= left:
        return
    steps = (sim.t_end - sim.t) / dt
    if cosmo.clock_unit == "a":
        dlna = cosmo.hubble(sim.t) * dt
        if dlna > 0:
            steps = min(steps, math.log(cosmo.clock(sim.t_end) / cosmo.clock(sim.t)) / dlna)
    steps = max(steps, cfg.output.snapshots - max(sim.next_output, 1))
    if steps > BUDGET_MARGIN * left:
        raise ConfigError("time.max_steps", f"this run needs about {steps:.3g} steps (its first, dt = {dt:.3g}, "
                          f"held to the end), more than {BUDGET_MARGIN} x the {left} time.max_steps leaves: "
                          "raise it, set output.checkpoint_every to run in parts, or check what makes the "
                          "first step short (resolution, smoothing.h_max, time.courant)")
