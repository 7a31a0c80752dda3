"""Collisionless dark matter (the physics module `dark_matter`): particles that feel only gravity.

The module owns them: this rank's share of the scene's `InitialState.dark_matter` (or of a snapshot's
PartType1), their slab migration, the kick-drift-kick in the canonical momentum p = a v as the gas's,
their timestep limit, their share of the conserved totals and their snapshot datasets.  Their
accelerations come from the `gravity` module, which solves for every species together.
"""
import math

import numpy as np

from ..analysis.norms import totals
from ..core.config import ConfigError
from ..core.output import gathered
from ..core.ownership import owned
from ..core.particles import COLLISIONLESS_FIELDS, Particles
from .modules import PhysicsModule, physics_module

# PartType1 dataset <- collisionless particle field: everything a restart needs.
DARK_MATTER_FIELDS = {"Coordinates": "pos", "Velocities": "vel", "Masses": "mass", "ParticleIDs": "ids",
                      "Accelerations": "acc"}


@physics_module("dark_matter")
class DarkMatter(PhysicsModule):
    species = {"PartType1": tuple(DARK_MATTER_FIELDS)}

    def __init__(self, cfg, dimension):
        super().__init__(cfg, dimension)
        if "gravity" not in cfg.values:
            raise ConfigError("scene.name", "the scene has dark matter but no gravity to move it")
        self.collisionless = Particles(dimension, 0, fields=COLLISIONLESS_FIELDS)

    def initial_state(self, sim, state):
        """This rank's share of the scene's dark matter, moved to the ranks whose slabs hold it."""
        cold = state.dark_matter
        dm = self.collisionless = Particles(self.dimension, len(cold.ids), fields=COLLISIONLESS_FIELDS)
        for name in ("pos", "vel", "mass", "ids"):
            dm.arrays[name][: dm.n_local] = getattr(cold, name)
        sim.boundaries.apply(dm.pos[: dm.n_local], dm.vel[: dm.n_local])
        self.after_rebuild(sim)

    def restart_state(self, sim, snapshot, path):
        cold = snapshot.species.get("PartType1")
        if cold is None:
            raise ConfigError("restart", f"{path}: the scene has dark matter but PartType1 is missing")
        missing = [ds for ds in DARK_MATTER_FIELDS if ds not in cold]
        if missing:
            raise ConfigError("restart", f"{path}: dataset PartType1/{missing[0]} is missing")
        if sim.restart_rows.own("PartType1"):
            mine = slice(None)           # this rank read its own rows of the snapshot
        else:
            mine = owned(sim.scene, sim.cfg, sim.comm, cold["Coordinates"], snapshot.species["PartType0"]["Coordinates"])
        dm = self.collisionless = Particles(self.dimension, len(cold["ParticleIDs"][mine]), fields=COLLISIONLESS_FIELDS)
        for dataset, name in DARK_MATTER_FIELDS.items():
            dm.arrays[name][: dm.n_local] = cold[dataset][mine]

    def after_rebuild(self, sim):
        if sim.decomposition is not None:
            sim.boundaries.wrap_x(self.collisionless.pos[: self.collisionless.n_local])
            sim.decomposition.migrate(self.collisionless, count_empty=False)

    def dt_limit(self, sim):
        """A dark-matter particle moves at most a fraction of a mesh cell per step (Courant and
        acceleration factors of [time])."""
        dm, tc = self.collisionless, self.cfg.time
        m = dm.n_local
        if not m:
            return math.inf
        a_now = sim.cosmology.a(sim.t)
        cell = float(np.min(sim.boundaries.box)) / self.cfg.gravity.mesh
        speed = np.sqrt((dm.vel[:m] ** 2).sum(axis=1)).max() / a_now
        acc = np.sqrt((dm.acc[:m] ** 2).sum(axis=1)).max() / a_now ** 2
        dt = math.inf
        if speed > 0:
            dt = min(dt, tc.courant * cell / speed)
        if acc > 0:
            dt = min(dt, tc.accel_factor * math.sqrt(cell / acc))
        return dt

    def first_kick_drift(self, sim, a0, half, drift):
        """Nothing reads the velocity of these particles before the closing kick, so none is predicted."""
        dm = self.collisionless
        m = dm.n_local
        dm.vel_half[:m] = a0 * dm.vel[:m] + half * dm.acc[:m]
        dm.pos[:m] += drift * dm.vel_half[:m]
        sim.boundaries.apply(dm.pos[:m], dm.vel_half[:m], keep_x=sim.decomposition is not None)

    def closing_kick(self, sim, a1, half):
        dm = self.collisionless
        m = dm.n_local
        dm.vel[:m] = (dm.vel_half[:m] + half * dm.acc[:m]) / a1

    def totals(self, sim):
        dm = self.collisionless
        m = dm.n_local
        return totals(dm.mass[:m], dm.vel[:m], np.zeros(m))

    def particle_types(self, sim):
        dm = self.collisionless
        return {"PartType1": {ds: dm.arrays[name][: dm.n_local] for ds, name in DARK_MATTER_FIELDS.items()}}

    def diagnostic_inputs(self, sim):
        cold = gathered(sim.comm, self.collisionless, list(self.collisionless.arrays))
        if cold is None:
            return {}
        dark = Particles(self.dimension, len(cold["ids"]), fields=COLLISIONLESS_FIELDS)
        for name, values in cold.items():
            dark.arrays[name][: dark.n_local] = values
        return {"dark_matter": dark}
