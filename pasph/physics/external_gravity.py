"""A uniform external gravitational field, g along one axis (the physics module `external_gravity`):
every gas particle feels g, and its potential energy -m g x_axis joins the conserved total."""
import numpy as np

from ..core.config import Param
from .modules import PhysicsModule, physics_module

SCHEMA = {
    "g": Param(float, -0.5, "acceleration along initial axis `axis` (negative: towards lower coordinates)",
               bounds=(-1e20, 1e20)),
    "axis": Param(int, -1, "the axis g points along (-1: the last one)", bounds=(-3, 2)),
}


@physics_module("external_gravity", SCHEMA)
class ExternalGravity(PhysicsModule):
    def __init__(self, cfg, dimension):
        super().__init__(cfg, dimension)
        self.g = cfg.external_gravity.g
        self.axis = cfg.external_gravity.axis % dimension

    def accelerations(self, sim):
        n = sim.p.n_local
        sim.p.acc[:n, self.axis] += self.g

    def potential_energy(self, sim):
        n = sim.p.n_local
        return float(-self.g * np.dot(sim.p.mass[:n], sim.p.pos[:n, self.axis]))
