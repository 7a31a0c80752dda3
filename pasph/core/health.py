"""The per-step health checks of a run: every particle's state, the particle set (output.check_ids), and
the step's statistics for run.log."""
import numpy as np

from ..kernels.steps import count_broken


class SimulationError(Exception):
    """The run cannot go on (timestep underflow, non-finite state); `field` names the cause."""

    def __init__(self, field_name, message):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def check_state(sim):
    """The per-step health check (collective): any broken particle on any rank ends the run."""
    p = sim.p
    tensors = sim.smoothing.method == "asph"
    bad = count_broken(p.u, p.rho, p.h, p.vel, p.pos, p.acc, p.dudt, p.vsig, p.n_local, p.dim, p.optional("h_lo"),
                       p.optional("H"), tensors)
    total = int(sim.comm.sum(bad))
    if total:
        fields = sorted({name for name, mask in unhealthy(sim).items() if mask.any()})
        raise SimulationError("hydro", f"broken state at t = {sim.t:.6g} (step {sim.step}): "
                              f"{total} particles with {', '.join(fields) or 'fields'} "
                              "non-finite or non-positive")


def unhealthy(sim):
    """{field: mask} of the local particles whose state is broken: u, rho and h not finite and > 0,
    v, x, a, du/dt or v_sig not finite (the last three set the step), and (ASPH) H not positive definite
    (its smallest axis)."""
    p = sim.p
    n = p.n_local
    checks = {"u": ~(np.isfinite(p.u[:n]) & (p.u[:n] > 0)),
              "rho": ~(np.isfinite(p.rho[:n]) & (p.rho[:n] > 0)),
              "h": ~(np.isfinite(p.h[:n]) & (p.h[:n] > 0)),
              "vel": ~np.isfinite(p.vel[:n]).all(axis=1),
              "pos": ~np.isfinite(p.pos[:n]).all(axis=1),
              "acc": ~np.isfinite(p.acc[:n]).all(axis=1),
              "dudt": ~np.isfinite(p.dudt[:n]),
              "vsig": ~np.isfinite(p.vsig[:n])}
    if sim.smoothing.method == "asph":
        checks["H"] = ~(np.isfinite(p.h_lo[:n]) & (p.h_lo[:n] > 0) & np.isfinite(p.H[:n]).all(axis=(1, 2)))
    return checks


def check_particle_set(sim):
    """Debug check after migration: the global count and the id sums are unchanged (no particle
    lost or duplicated)."""
    ids = sim.p.ids[: sim.p.n_local].astype(np.float64)
    count = sim.comm.sum(sim.p.n_local)
    sums = (sim.comm.sum(float(ids.sum())), sim.comm.sum(float((ids * ids).sum())))
    if sim.id_sums is None:
        sim.id_sums = (count, sums)
    elif (count, sums) != sim.id_sums:
        raise SimulationError("output.check_ids", f"particle set changed at step {sim.step}: "
                              f"{count} particles (expected {sim.id_sums[0]})")


def step_statistics(sim):
    """(caustic-flagged particles, work imbalance) of this step in one collective: the work of a
    rank is its particles plus its neighbour pairs, the imbalance max / mean over ranks."""
    n = sim.p.n_local
    work = n + int(sim.nlist.offsets[n]) if n else 0
    rows = sim.comm.allgather((int(sim.p.caustic[:n].sum()), work))
    works = [w for _, w in rows]
    mean = sum(works) / len(works)
    return sum(f for f, _ in rows), (max(works) / mean if mean > 0 else 1.0)
