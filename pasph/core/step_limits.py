"""The limits a run's steps keep to (core/integrator.py takes its steps within them): each particle's own
limit (Courant, acceleration, cooling), the common limit every particle keeps to (the expansion's, the
modules', the long-range acceleration's), and the checks that end a run (time.dt_min, time.max_steps)."""
import math

import numpy as np

from ..kernels.steps import own_steps as own_step_limits
from .health import SimulationError, check_state


def own_steps(sim):
    """Each local particle's own step limit (time): Courant h a / v_sig, sqrt(h a^2 / |F|) of the canonical
    force F and u / |du/dt| of cooling gas, times their factors (block steps with long-range forces: of the
    hydro acceleration; the long-range one is in the common limit)."""
    p, tc = sim.p, sim.cfg.time
    n = p.n_local
    out = np.empty(n)
    own_step_limits(sim.cosmology.physical_length(sim.smoothing.smallest_h(p, n), sim.t), p.vsig, p.acc, p.u,
                    p.dudt, n, p.dim, tc.courant, tc.accel_factor, tc.energy_factor, out)
    return out


def local_common_limit(sim, long_range):
    """This rank's share of the step every particle must keep to: the expansion's (d ln a <=
    cosmology.max_dlna), the modules' (the dark matter's mesh limit), and (`long_range`: block steps with the
    modules' forces on the top step) accel_factor sqrt(h / |a_long|) of the long-range acceleration."""
    p, cosmo = sim.p, sim.cosmology
    n = p.n_local
    dt = cosmo.dt_limit(sim.t)
    for module in sim.modules:
        dt = min(dt, module.dt_limit(sim))
    if long_range and n:
        length = cosmo.physical_length(sim.smoothing.smallest_h(p, n), sim.t)
        a_long = np.sqrt((p.acc_long[:n] ** 2).sum(axis=1))
        with np.errstate(divide="ignore"):
            dt = min(dt, float(np.min(sim.cfg.time.accel_factor * np.sqrt(length / a_long))))
    return dt


def shortest_steps(sim, own, long_range=False, flag=False):
    """(the shortest and the longest of the particles' own limits `own`, the common limit, whether `flag` is
    true on some rank) over every rank in one collective (a NaN anywhere is NaN everywhere), the step they
    allow checked against dt_min."""
    n = len(own)
    row = [float(own.min()) if n else math.inf, local_common_limit(sim, long_range), float(own.max()) if n else 0.0,
           float(flag)]
    table = sim.comm.allgather_row(row)
    shortest, common, longest = float(np.min(table[:, 0])), float(np.min(table[:, 1])), float(np.max(table[:, 2]))
    check_step(sim, math.nan if math.isnan(shortest) or math.isnan(common) else min(shortest, common))
    return shortest, common, longest, bool(table[:, 3].max())


def shortest_step(sim):
    """The shortest step any particle must take now: the global step, before the clip to the next output
    (collective)."""
    shortest, common, *_ = shortest_steps(sim, own_steps(sim))
    return min(shortest, common)


def check_step(sim, dt):
    """A step (the global one, or block steps' shortest) must be finite and at least dt_min of the run."""
    span = sim.t_end - sim.t_start
    if dt != dt:              # a NaN limit comes from a broken state: reported as the health check does
        check_state(sim)
    if not math.isfinite(dt) or dt < sim.cfg.time.dt_min * span:
        raise SimulationError("time.dt_min", f"timestep {dt:.3e} at t = {sim.t:.6g} (step {sim.step}) "
                              f"fell below dt_min * (run length) = {sim.cfg.time.dt_min * span:.3e}")


def check_step_count(sim):
    """time.max_steps ends the run."""
    if sim.step >= sim.cfg.time.max_steps:
        raise SimulationError("time.max_steps", f"reached {sim.cfg.time.max_steps} steps at t = {sim.t:.6g}")
