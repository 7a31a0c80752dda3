"""Shock-heated gas, tracked per particle (paper eq. 10): a particle is shocked once T > threshold x T_ad,
T_ad = T_i (rho / rho_i)^(gamma - 1) with its own initial density and temperature.

The physical density of a comoving run is rho / a^3 (the third dimension expands with the others, as the
energy equation's -3 H (gamma - 1) u assumes), and T is proportional to u, so
  T / T_ad = (u / u_i) ((rho_i / a_i^3) / (rho / a^3))^(gamma - 1).
Each step compares it with the threshold; the flag and the scale factor of the first crossing stay for the
rest of the run (fields `shocked`, `shock_a`; the start's `u0` and physical density per D-volume `rho0`,
rho_i a_i^-D, which snapshots store as physical values).
"""
import numpy as np

from ..core.config import Param
from ..core.fields import Field, declare
from .modules import PhysicsModule, physics_module

SCHEMA = {"threshold": Param(float, 10.0, "a gas particle is shocked once T > threshold x T_ad (paper eq. 10)",
                             bounds=(1.0, 1e6, True, False))}

# the start's physical density and energy (T_ad's reference), the flag and the scale factor of shocking
declare(
    Field("rho0", "InitialDensities", units={"mass": 1, "length_per_dim": -1}, physical=True, optional=True,
          owner="shock_tracking",
          description="Physical density (per D-volume) at the start (shock tracking's rho_i; restart state)"),
    Field("u0", "InitialInternalEnergies", units={"length": 2, "time": -2}, physical=True, optional=True,
          owner="shock_tracking",
          description="Thermal energy per unit mass at the start (shock tracking's T_i; restart state)"),
    Field("shocked", "ShockedFlags", dtype=np.int8, optional=True, owner="shock_tracking",
          description="1 once T > threshold x T_ad (paper eq. 10), else 0"),
    Field("shock_a", "ShockScaleFactors", optional=True, owner="shock_tracking",
          description="Scale factor at which the particle was first shocked (0: never)"),
)


@physics_module("shock_tracking", SCHEMA)
class ShockTracker(PhysicsModule):
    summary_key = "shock_heating"

    def __init__(self, cfg, dimension):
        super().__init__(cfg, dimension)
        self.gamma = cfg.hydro.gamma
        self.threshold = cfg.shock_tracking.threshold
        self.a_start = cfg.cosmology.a_start if "cosmology" in cfg.values else 1.0

    def start(self, sim):
        self.record(sim.p)

    def after_step(self, sim):
        self.update(sim.p, sim.cosmology.a(sim.t))

    def record(self, p):
        """Record every particle's initial density and energy (after the first density estimate)."""
        n = p.n_local
        p.rho0[:n] = p.rho[:n] * self.a_start ** -self.dimension
        p.u0[:n] = p.u[:n]
        p.shocked[:n] = 0
        p.shock_a[:n] = 0.0

    def heating(self, p, a):
        """T / T_ad of the local particles."""
        n = p.n_local
        rho_start = p.rho0[:n] * self.a_start ** self.dimension        # comoving
        expansion = (a / self.a_start) ** 3
        return p.u[:n] / p.u0[:n] * (rho_start * expansion / p.rho[:n]) ** (self.gamma - 1.0)

    def update(self, p, a):
        """Flag the particles whose temperature exceeds threshold x T_ad for the first time."""
        n = p.n_local
        new = (p.shocked[:n] == 0) & (self.heating(p, a) > self.threshold)
        p.shocked[:n][new] = 1
        p.shock_a[:n][new] = a

    def summary(self, sim):
        """Fraction of the gas (by number) shocked so far, and the median scale factor of first shocking."""
        p, comm = sim.p, sim.comm
        n = p.n_local
        counts = comm.allgather((int(p.shocked[:n].sum()), n))
        first = comm.gather(p.shock_a[:n][p.shocked[:n] == 1])
        shocked = sum(c for c, _ in counts)
        total = sum(m for _, m in counts)
        out = {"threshold": self.threshold, "shocked": shocked, "gas": total,
               "shocked_fraction": shocked / total if total else 0.0, "median_shock_scale_factor": None}
        if comm.is_root:
            first = np.concatenate(first)
            if len(first):
                out["median_shock_scale_factor"] = float(np.median(first))
        return out
