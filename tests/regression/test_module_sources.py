"""A physics module's local source term (`PhysicsModule.sources`: heating, cooling) acts on every particle's
own step, on global and on block steps (issue 24: block substeps skipped the modules' hooks, so a module's
heating was lost there).  A uniform gas at rest heated at a constant rate: u(t) = u0 + rate t exactly."""
import numpy as np
import pytest

import pasph
from pasph.core.config import pos_float
from pasph.physics.modules import PHYSICS_MODULES, PhysicsModule, physics_module
from pasph.scenes.base import InitialState, Scene, lattice

RATE = 3.0
U0 = 1.5

if "test_heating" not in PHYSICS_MODULES:
    @physics_module("test_heating", {"rate": pos_float(RATE, "heating per unit mass and time")})
    class ConstantHeating(PhysicsModule):
        def sources(self, sim, rows):
            sel = slice(0, sim.p.n_local) if rows is None else rows
            sim.p.dudt[sel] += sim.cfg.test_heating.rate


class HeatedBox(Scene):
    name = "test_heated_box"
    dimension = 2
    physics = ("hydro", "test_heating")
    defaults = {"time": {"t_end": 0.05}}

    def box(self, cfg):
        return np.zeros(2), np.ones(2)

    def initial_conditions(self, cfg):
        pos = lattice((16, 16), np.zeros(2), np.ones(2))
        n = len(pos)
        return InitialState(pos=pos, vel=np.zeros_like(pos), mass=np.full(n, 1.0 / n), u=np.full(n, U0),
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, 1.0 / 16))


@pytest.mark.parametrize("stepping", ["global", "block"])
def test_a_module_heats_every_particle_on_its_own_step(tmp_path, stepping):
    sim = pasph.Simulation.from_scene(HeatedBox, time={"stepping": stepping}, output={"progress": False,
                                                                                       "snapshots": 2})
    summary = sim.run(out=str(tmp_path / stepping))
    assert summary["final_time"] == pytest.approx(0.05, rel=1e-12)
    assert np.allclose(sim.gas["u"], U0 + RATE * 0.05, rtol=1e-12, atol=0)
