"""The physics-module interface: a module owns its parameters (a [section] of the scene file named after
it), its per-step work and its share of the conserved totals.  A scene asks for a module by name in
`Scene.physics`; the driver builds the ones asked for and calls their hooks at fixed points of the step.
Register a module with `@physics_module(name, schema)` in its own file (docs/method.md, "Physics modules").
"""
import math

from ..core.config import PHYSICS_SCHEMA

PHYSICS_MODULES = {}


def physics_module(name, schema=None):
    """Class decorator: the module `name`, with its parameters `schema` ({key: Param}) as section [name]."""
    def register(cls):
        if name in PHYSICS_MODULES and PHYSICS_MODULES[name] is not cls:
            raise ValueError(f"physics module {name!r} is already registered")
        PHYSICS_MODULES[name] = cls
        if schema is not None:
            PHYSICS_SCHEMA[name] = schema
        cls.name = name
        return cls
    return register


class PhysicsModule:
    """The hooks, each optional.  They see the Simulation (its particles `sim.p`, `sim.cfg`, `sim.comm`,
    its clock `sim.t` and `sim.cosmology`) and act only on local particles.  The fields it adds to the gas
    it declares (`core/fields.py`, owner = its name): a run with the module carries them, writes them to
    every snapshot and reads them back on a restart.  `summary_key` names its entry in summary.json.  A module may hold particles of its
    own (`collisionless`, e.g. dark matter): it then also sets them up, migrates, kicks and drifts them,
    writes them as their own particle type and adds them to the totals, through the hooks below."""
    summary_key = ""
    collisionless = None          # this rank's Particles of a gravity-only species the module owns, or None
    species = {}                  # {"PartTypeN": the datasets a restart reads} of the module's own particles

    def __init__(self, cfg, dimension):
        self.cfg = cfg
        self.dimension = dimension

    def attach(self, sim):
        """Once, when the Simulation is built (fresh start or restart): objects that need the run."""

    def initial_state(self, sim, state):
        """Fresh start: take this rank's share of the scene's initial state (before the first forces)."""

    def restart_state(self, sim, snapshot, path):
        """Restart: take this rank's share of the snapshot's particles (ConfigError if any is missing)."""

    def after_rebuild(self, sim):
        """After the step's neighbour-list build, when there is one (which may have moved the slab boundaries),
        before the forces (the density pass's own rebuilds, while h settles, do not call it)."""

    def first_kick_drift(self, sim, a0, half, drift):
        """The opening half kick and the drift of the module's own particles (canonical p = a v), once per
        top step (global steps: per step), at its start, before the gas's opening kick: `half` is half the
        top step and `drift` its whole drift factor."""

    def closing_kick(self, sim, a1, half):
        """The closing half kick of the module's own particles, at the top step's end, after the gas's."""

    def totals(self, sim):
        """This rank's mass, momentum and kinetic energy of the module's own particles, or None."""
        return None

    def particle_types(self, sim):
        """{"PartTypeN": {dataset: array}} of the module's own particles, for snapshots."""
        return {}

    def diagnostic_inputs(self, sim):
        """Keyword arguments of `Scene.diagnostics` from this module (collective; rank 0's count)."""
        return {}

    def start(self, sim):
        """Once, after the first forces of a fresh start (not on a restart)."""

    def after_step(self, sim):
        """After every step's closing kick."""

    def summary(self, sim):
        """This module's entry in summary.json (collective), or None."""
        return None

    def accelerations(self, sim):
        """Add this module's long-range accelerations of the gas (sim.p.acc), after the forces: every step on
        global steps, on the top step on block steps (`core/integrator.py`).  Heating and cooling go in
        `sources`, which every particle's own step sees."""

    def sources(self, sim, rows):
        """Add this module's local source terms of the gas (sim.p.dudt: heating, cooling) to the slots `rows`
        (None: every local slot), after every force pass: on block steps, those whose step ends now, at the
        rate of their own step."""

    def dt_limit(self, sim):
        """This rank's timestep limit from this module."""
        return math.inf

    def potential_energy(self, sim):
        """This rank's potential energy in this module's field (it joins the conserved total)."""
        return 0.0
