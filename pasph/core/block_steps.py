"""Block (hierarchical) timesteps, `time.stepping = block`.

A top step starts with every particle synchronised and ends synchronised (at an output time, or after
the longest step any particle may take).  It is cut into 2^max_bins ticks; each particle takes steps
of a power of two of ticks, the largest within its own Courant, acceleration and energy-rate limits,
that starts on a multiple of itself (so steps nest: a particle can lengthen its step only where the
longer step's boundary falls).  Each substep advances to the next tick at which some particle's step
ends:

  drift every particle with its half-step velocity -> predict h and rho of every particle (from div v),
  ASPH's H (from its step's start) and v, u (v_half + a (t - t_mid)) -> density, EOS, switch, forces of
  the particles whose step ends (the others' values stay; pairs with them update the active member only)
  -> closing half kick of those and the end of their H's step -> their next step (own limits, then the
  bin limiter) -> wake-up -> their opening half kick.

The bin limiter (Saitoh & Makino 2009; SWIFT's time-step limiter): a particle's step is at most
2^bin_limiter times its neighbours', and a particle in mid-step whose neighbour starts a step more
than that many times shorter ends its own within 2^bin_limiter of the neighbour's, its opening kick
corrected to the shorter step (its drift so far is not redone).  This is what lets a blast wave reach
cold gas on long steps.  Momentum and energy are conserved only to the integration error: a pair
with one member inactive acts on the active member only.  The per-tick state lives in the particle
fields `tick_begin` and `tick_end`, which travel with a particle across ranks; snapshots fall on top
step ends, so a restart needs nothing more.
"""
import math

import numpy as np

from ..kernels.steps import neighbour_step_cap, own_steps, wake_ends
from .config import ConfigError

HEADROOM_BINS = 2       # bins kept below the shortest step at a top step's start, for limits that shrink in it
BIN_SLACK = 1e-9        # a limit within this of a bin's length takes that bin: round-off never picks the bin


def check_block_support(scene, cfg):
    """Block steps cover hydrodynamics (SPH and ASPH): refuse what they do not (one line naming it)."""
    if cfg.time.stepping != "block":
        return
    others = [name for name in scene.physics if name != "hydro"]
    if others:
        raise ConfigError("time.stepping", f"block steps run hydrodynamics alone in this release; {scene.name} "
                          f"has {', '.join(others)}: use time.stepping = global")


class BlockSteps:
    """The tick line of the current top step and the counts `summary.json` reports."""

    def __init__(self, cfg):
        tc = cfg.time
        self.ticks = 1 << tc.max_bins        # ticks per top step
        self.factor = 1 << tc.bin_limiter
        self.headroom = min(HEADROOM_BINS, tc.max_bins)
        self.tick_dt = 0.0
        self.end = self.ticks                # the current top step's end (earlier when it is ended early)
        self.tick_next = None                # the tick the current substep advances to (None between)
        self.counts = {"top_steps": 0, "substeps": 0, "particle_updates": 0, "woken": 0, "deepest_bin": 0,
                       "below_own_limit": 0}

    # ---- the active set --------------------------------------------------------------------
    def active_rows(self, p):
        """The local slots whose step ends at the current substep (ascending), or None between substeps."""
        if self.tick_next is None:
            return None
        return np.flatnonzero(p.tick_end[: p.n_local] == self.tick_next)

    def row_steps(self, p, rows):
        """The step lengths (time) of slots `rows`."""
        return (p.tick_end[rows] - p.tick_begin[rows]) * self.tick_dt

    # ---- one top step ----------------------------------------------------------------------
    def advance(self, sim):
        """One top step of `sim` (every particle synchronised at both ends); returns its length.  It spans
        2^k of the shortest step, k up to max_bins - 2 (two bins kept for limits that shrink within it) or the
        range of the particles' limits, clipped to the next output; a signal or a due checkpoint ends it
        early, at the next substep (`end_early`)."""
        p, comm, nlist = sim.p, sim.comm, sim.nlist
        if nlist.is_stale(p, sim.geometry, comm):            # the limiter reads the neighbours
            nlist.build(p, sim.geometry, sim.boundaries, comm)
        n = p.n_local
        own = self.own_steps(sim)
        shortest = comm.min(float(own.min()) if n else math.inf)
        longest = comm.max(float(own.max()) if n else 0.0)
        sim.check_step(shortest)
        spread = math.ceil(math.log2(longest / shortest)) if longest < math.inf else self.ticks
        top = min(shortest * 2.0 ** min(spread, self.ticks.bit_length() - 1 - self.headroom),
                  sim.output_time(sim.next_output) - sim.t)
        self.tick_dt = top / self.ticks
        self.end = self.ticks
        self.t0 = sim.t
        steps_before = sim.step
        p.tick_begin[:n] = 0
        p.tick_end[:n] = self.bin_ticks(own, 0, p, n)
        if "uncorrected" in p.arrays:
            p.uncorrected[:n] = 0
        rows = np.arange(n)
        while True:                           # the limiter over the whole set: until no step shortens
            sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
            capped = self.limited(p, nlist, rows, 0)
            changed = comm.sum(int(np.count_nonzero(capped != p.tick_end[:n])))
            p.tick_end[:n] = capped
            if not changed:
                break
        sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
        self.opening_kick(sim, rows)
        self.counts["top_steps"] += 1
        tick = 0
        while tick < self.end:
            sim.check_step_count()
            n = p.n_local
            tick_next = int(comm.min(int(p.tick_end[:n].min()) if n else self.end))
            self.substep(sim, tick, tick_next)
            tick = tick_next
            if tick < self.end and sim.sync_due(steps_before):
                self.end_early(sim)
        return tick * self.tick_dt

    def end_early(self, sim):
        """End the top step at the next substep: every step cut to end there (opening kicks corrected, as the
        wake-up does), so that a checkpoint or a signal's stop falls on a synchronised state."""
        p, comm = sim.p, sim.comm
        n = p.n_local
        end = int(comm.min(int(p.tick_end[:n].min()) if n else self.end))
        self.cut_steps(sim, np.flatnonzero(p.tick_end[:n] > end), end)
        self.end = end

    def cut_steps(self, sim, cut, end):
        """Steps of slots `cut` end at tick `end` (or, an array over the local slots, at theirs) instead: the excess of their opening half kicks taken back
        (the drift they made with it is not redone)."""
        p = sim.p
        ends = end[cut] if np.ndim(end) else np.full(len(cut), end, dtype=np.int64)
        shorten = 0.5 * (ends - p.tick_end[cut]) * self.tick_dt       # < 0: the opening kick's excess
        p.vel_half[cut] += shorten[:, None] * p.acc[cut]
        p.u_half[cut] += shorten * p.dudt[cut]
        sim.count_viscous_loss(shorten, cut)
        p.tick_end[cut] = ends

    def substep(self, sim, tick, tick_next):
        """Advance every particle from `tick` to `tick_next`; compute and kick those whose step ends there."""
        p = sim.p
        n = p.n_local
        dt = (tick_next - tick) * self.tick_dt
        sim.last_dt = dt
        p.pos[:n] += dt * p.vel_half[:n]
        sim.boundaries.apply(p.pos[:n], p.vel_half[:n], keep_x=sim.decomposition is not None)
        sim.smoothing.predict_block(p, dt, (tick_next - p.tick_begin[:n]) * self.tick_dt)
        p.rho[:n] *= np.exp(-p.divv[:n] * dt)
        lag = (tick_next - 0.5 * (p.tick_begin[:n] + p.tick_end[:n])) * self.tick_dt   # t - t_mid of each step
        np.add(p.vel_half[:n], lag[:, None] * p.acc[:n], out=p.vel[:n])
        np.add(p.u_half[:n], lag * p.dudt[:n], out=p.u[:n])
        sim.t = self.t0 + tick_next * self.tick_dt
        self.tick_next = tick_next
        try:
            sim.compute_forces()              # active rows only; may migrate particles between ranks
            rows = self.active_rows(p)
        finally:
            self.tick_next = None
        n = p.n_local
        half = 0.5 * self.row_steps(p, rows)
        p.vel[rows] = p.vel_half[rows] + half[:, None] * p.acc[rows]
        p.u[rows] = p.u_half[rows] + half * p.dudt[rows]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.finish_rows(p, rows, 2.0 * half)
        self.counts["substeps"] += 1
        self.counts["particle_updates"] += len(rows)
        if tick_next < self.end:              # at the top step's end the next top step sets every step
            self.next_steps(sim, rows, tick_next)
        sim.close_step(dt)

    def next_steps(self, sim, rows, tick):
        """The next step of the particles in `rows` (their own limits, then the bin limiter), the wake-up of
        their neighbours in mid-step, and the opening kicks."""
        p, comm = sim.p, sim.comm
        n = p.n_local
        own = self.own_steps(sim)[rows]
        sim.check_step(comm.min(float(own.min()) if len(rows) else math.inf))
        p.tick_begin[rows] = tick
        p.tick_end[rows] = tick + self.bin_ticks(own, tick, p, len(rows))
        sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
        p.tick_end[rows] = self.limited(p, sim.nlist, rows, tick)
        sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
        ends = np.empty(n, dtype=np.int64)
        woken = wake_ends(n, sim.nlist.offsets, sim.nlist.neighbours, p.tick_begin, p.tick_end, tick, self.factor,
                          ends)
        cut = np.flatnonzero(ends != p.tick_end[:n])
        if len(cut):
            self.cut_steps(sim, cut, ends)
            self.counts["woken"] += woken
        self.opening_kick(sim, rows)

    def opening_kick(self, sim, rows):
        """The first half kick of the steps that start now (slots `rows`)."""
        p = sim.p
        half = 0.5 * self.row_steps(p, rows)
        p.vel_half[rows] = p.vel[rows] + half[:, None] * p.acc[rows]
        p.u_half[rows] = p.u[rows] + half * p.dudt[rows]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.begin_steps(p, rows)
        steps = p.tick_end[rows] - p.tick_begin[rows]
        if len(steps):
            self.counts["deepest_bin"] = max(self.counts["deepest_bin"],
                                             int(round(math.log2(self.ticks / int(steps.min())))))

    # ---- bins ------------------------------------------------------------------------------
    def own_steps(self, sim):
        """Each local particle's own step limit (time)."""
        p, tc = sim.p, sim.cfg.time
        n = p.n_local
        out = np.empty(n)
        own_steps(sim.smoothing.smallest_h(p, n), p.vsig, p.acc, p.u, p.dudt, n, p.dim, tc.courant,
                  tc.accel_factor, tc.energy_factor, out)
        return out

    def bin_ticks(self, own, tick, p, count):
        """The longest power-of-two number of ticks within each limit `own` that starts on a multiple of
        itself at `tick` and ends by the top step's end (at least one tick: a limit below one tick is
        counted in `below_own_limit`)."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ratio = np.minimum(own * (1.0 + BIN_SLACK) / self.tick_dt, float(self.ticks))
        _, exponent = np.frexp(ratio)              # ratio = m 2^e with m in [0.5, 1): floor(log2) = e - 1
        steps = np.left_shift(np.int64(1), np.clip(exponent - 1, 0, 62).astype(np.int64))
        steps = np.where(ratio >= 1.0, steps, 1)
        self.counts["below_own_limit"] += int(np.count_nonzero(ratio < 1.0))
        if tick:
            aligned = tick & -tick                   # the largest power of two that divides tick
            steps = np.minimum(steps, aligned)
        return np.minimum(steps, self.end - tick)

    def limited(self, p, nlist, rows, tick):
        """tick_end of slots `rows` after the bin limiter: no step over 2^bin_limiter times a neighbour's
        (kept a power of two, so it still nests)."""
        cap = np.empty(len(rows), dtype=np.int64)
        neighbour_step_cap(rows, nlist.offsets, nlist.neighbours, p.tick_begin, p.tick_end, self.factor, cap)
        steps = p.tick_end[rows] - p.tick_begin[rows]
        return tick + np.minimum(steps, power_of_two_floor(cap))


def power_of_two_floor(x):
    """The largest power of two <= x, elementwise, for integers x >= 1 (exact: frexp of a rounded-up float
    can overshoot by one power, which is taken back)."""
    _, exponent = np.frexp(x.astype(np.float64))
    steps = np.left_shift(np.int64(1), (exponent - 1).astype(np.int64))
    return np.where(steps > x, steps >> 1, steps)
