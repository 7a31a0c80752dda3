"""The per-step health checks of a run: every particle's state, the particle set (output.check_ids), and
the step's statistics for run.log."""
import numpy as np

from ..analysis.norms import totals
from ..kernels.steps import count_broken
from . import stop


class SimulationError(Exception):
    """The run cannot go on (timestep underflow, non-finite state); `field` names the cause."""

    def __init__(self, field_name, message):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def check_state(sim):
    """The per-step health check (collective): any broken particle on any rank ends the run."""
    report_broken(sim, int(sim.comm.sum(broken_count(sim))))


def broken_count(sim):
    """How many local particles are broken (`unhealthy`), in one pass."""
    p = sim.p
    return count_broken(p.u, p.rho, p.h, p.vel, p.pos, p.acc, p.dudt, p.vsig, p.n_local, p.dim, p.optional("h_lo"),
                        p.optional("H"), sim.smoothing.method == "asph")


def report_broken(sim, total):
    """End the run when `total` particles over every rank are broken, naming this rank's broken fields."""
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


def step_ledger(sim, extra=()):
    """A step's end in one collective, a row of floats per rank: the health check (a broken particle on any
    rank ends the run), the caustic-flagged particles and the work imbalance (a rank's work: its particles
    plus its neighbour pairs; max / mean over ranks), the totals while run.log is open (None otherwise), the
    scene's step counts, whether a rank received a signal (`stop.requested`), and `extra`, the integrator's
    entries for the next substep, whose columns come back with a row per rank.  Returns (flags, imbalance,
    totals, counts, stop, extra columns)."""
    p = sim.p
    n = p.n_local
    counts = sim.scene.step_counts(sim.cfg, p)
    tot = local_totals(sim) if sim.run_log is not None else np.zeros(0)
    work = n + int(sim.nlist.offsets[n]) if n else 0
    head = [broken_count(sim), int(p.caustic[:n].sum()), work, stop.requested()]
    table = sim.comm.allgather_row(np.concatenate((head, tot, list(counts.values()), extra)))
    report_broken(sim, int(table[:, 0].sum()))
    works = table[:, 2]
    mean = works.sum() / len(works)
    imbalance = float(works.max() / mean) if mean > 0 else 1.0
    at = len(head) + len(tot)
    summed = table[:, len(head):at + len(counts)].sum(axis=0)
    step_counts = {key: int(v) for key, v in zip(counts, summed[len(tot):])}
    return (int(table[:, 1].sum()), imbalance, totals_of(summed[:len(tot)]) if len(tot) else None, step_counts,
            bool(table[:, 3].max()), table[:, at + len(counts):])


TOTAL_KEYS = ("mass", "energy", "momentum_scale")


def local_totals(sim):
    """This rank's share of `global_totals`, as one row: TOTAL_KEYS, then the momentum."""
    p = sim.p
    n = p.n_local
    tot = totals(p.mass[:n], p.vel[:n], p.u[:n])
    for module in sim.modules:
        other = module.totals(sim)
        if other is not None:
            tot = {k: tot[k] + other[k] for k in tot}
    tot["energy"] += sum(module.potential_energy(sim) for module in sim.modules)
    return np.concatenate(([tot[k] for k in TOTAL_KEYS], tot["momentum"]))


def totals_of(summed):
    """{mass, energy, momentum_scale, momentum} from a `local_totals` row summed over the ranks."""
    return dict({k: float(v) for k, v in zip(TOTAL_KEYS, summed)}, momentum=summed[len(TOTAL_KEYS):])
