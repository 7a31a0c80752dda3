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
step ends, so a restart needs nothing more.  The physics modules' forces (PM and external gravity) kick
on the top step: half at its start, half at its end (`acc_long`), their own particles (dark matter)
kicked and drifted once per top step; kicks are in the canonical momentum p = a v (docs/method.md).
"""
import math

import numpy as np

from ..kernels.steps import neighbour_step_cap, own_steps, wake_ends

HEADROOM_BINS = 2       # bins kept below the shortest step at a top step's start, for limits that shrink in it
BIN_SLACK = 1e-9        # a limit within this of a bin's length takes that bin: round-off never picks the bin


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
        self.long_range = False              # whether modules' forces kick on the top step (acc_long)
        self.long_current = False            # whether acc_long holds them at the particles' positions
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

    def row_rates(self, sim, begin, end):
        """int dt / a over each [begin, end) of ticks (the comoving rate step of H, h and the switches; the
        time itself without cosmology): one evaluation per distinct interval."""
        if not sim.cosmology.comoving:
            return (end - begin) * self.tick_dt
        keys, inverse = np.unique(begin * (self.ticks + 1) + end, return_inverse=True)   # < 2^61 (max_bins <= 30)
        rates = np.array([sim.cosmology.rate_dt(self.t0 + int(b) * self.tick_dt, int(e - b) * self.tick_dt)
                          for b, e in zip(keys // (self.ticks + 1), keys % (self.ticks + 1))])
        return rates[inverse.ravel()] if len(rates) else np.zeros(0)

    def shortest_rate(self, sim):
        """The rate step (int dt / a) of the shortest step any particle takes now, ending at this substep:
        the step the global scheme would take, which the caustic switch's horizon counts (collective)."""
        p = sim.p
        n = p.n_local
        shortest = int(sim.comm.min(int((p.tick_end[:n] - p.tick_begin[:n]).min()) if n else self.ticks))
        return float(self.row_rates(sim, np.array([self.tick_next - shortest]), np.array([self.tick_next]))[0])

    # ---- one top step ----------------------------------------------------------------------
    def advance(self, sim):
        """One top step of `sim` (every particle synchronised at both ends); returns its length.  It spans
        2^k of the shortest step, k up to max_bins - 2 (two bins kept for limits that shrink within it) or the
        range of the particles' limits, clipped to the next output and to the steps every particle must take
        (the expansion's, the modules', and the long-range acceleration's); a signal or a due checkpoint ends
        it early, at the next substep (`end_early`; with long-range forces, at its end).  The modules' forces
        (PM gravity, external gravity) kick on the top step: half at its start, half at its end, between
        them the gas's hydro kicks on its own bins and the modules' own particles drift once."""
        p, comm, nlist, cosmo = sim.p, sim.comm, sim.nlist, sim.cosmology
        self.long_range = "acc_long" in p.arrays
        if self.long_range:
            if not self.long_current:         # a run's first top step: at the positions and in the order the
                sim.long_range_accelerations()    # last top step's end had them (a restart's snapshot's)
            p.acc[: p.n_local] -= p.acc_long[: p.n_local]    # acc: the hydro share, acc_long: the modules'
            self.long_current = False
        if nlist.is_stale(p, sim.geometry, comm):            # the limiter reads the neighbours
            sim.rebuild_list()
        n = p.n_local
        own = self.own_steps(sim)
        shortest = comm.min(float(own.min()) if n else math.inf)
        longest = comm.max(float(own.max()) if n else 0.0)
        sim.check_step(shortest)
        spread = math.ceil(math.log2(longest / shortest)) if longest < math.inf else self.ticks
        top = min(shortest * 2.0 ** min(spread, self.ticks.bit_length() - 1 - self.headroom),
                  sim.output_time(sim.next_output) - sim.t, self.common_limit(sim))
        self.tick_dt = top / self.ticks
        self.end = self.ticks
        self.t0 = sim.t
        steps_before = sim.step
        p.tick_begin[:n] = 0
        p.tick_end[:n] = self.bin_ticks(own, 0)
        if "uncorrected" in p.arrays:
            p.uncorrected[:n] = 0
        rows = np.arange(n)
        while True:                           # the limiter over the whole set: until no step shortens
            sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
            capped = self.limited(p, nlist, rows, 0)
            changed = comm.sum(int(np.count_nonzero(capped != p.tick_end[:n])))
            p.tick_end[:n] = capped
            if not changed:                   # the ghosts hold these already
                break
        a0 = cosmo.a(self.t0)
        momentum = p.vel[:n] * a0                           # canonical p = a v
        if self.long_range:
            momentum += 0.5 * top * p.acc_long[:n]
            for module in sim.modules:                      # their own particles: the whole top step at once
                module.first_kick_drift(sim, a0, 0.5 * top, cosmo.drift(self.t0, top))
        self.opening_kick(sim, rows, momentum)
        self.counts["top_steps"] += 1
        tick = 0
        while tick < self.end:
            sim.check_step_count()
            n = p.n_local
            tick_next = int(comm.min(int(p.tick_end[:n].min()) if n else self.end))
            self.substep(sim, tick, tick_next)
            tick = tick_next
            if tick < self.end and not self.long_range and sim.sync_due(steps_before):
                self.end_early(sim)
        return tick * self.tick_dt

    def common_limit(self, sim):
        """The step every particle must keep to: the expansion's, the modules' (the dark matter's mesh
        limit), and accel_factor sqrt(h / |a_long|) of the long-range acceleration (collective)."""
        p, tc, cosmo = sim.p, sim.cfg.time, sim.cosmology
        n = p.n_local
        dt = cosmo.dt_limit(sim.t)
        for module in sim.modules:
            dt = min(dt, module.dt_limit(sim))
        if self.long_range and n:
            length = cosmo.physical_length(sim.smoothing.smallest_h(p, n), sim.t)
            a_long = np.sqrt((p.acc_long[:n] ** 2).sum(axis=1))
            with np.errstate(divide="ignore"):
                dt = min(dt, float(np.min(tc.accel_factor * np.sqrt(length / a_long))))
        return sim.comm.min(dt)

    def end_early(self, sim):
        """End the top step at the next substep: every step cut to end there (opening kicks corrected, as the
        wake-up does), so that a checkpoint or a signal's stop falls on a synchronised state."""
        p, comm = sim.p, sim.comm
        n = p.n_local
        end = int(comm.min(int(p.tick_end[:n].min()) if n else self.end))
        self.cut_steps(sim, np.flatnonzero(p.tick_end[:n] > end), end)
        self.end = end

    def cut_steps(self, sim, cut, end):
        """Steps of slots `cut` end at tick `end` (or, an array over the local slots, at theirs) instead: the
        excess of their opening half kicks taken back (the drift they made with it is not redone)."""
        p = sim.p
        ends = end[cut] if np.ndim(end) else np.full(len(cut), end, dtype=np.int64)
        shorten = 0.5 * (ends - p.tick_end[cut]) * self.tick_dt       # < 0: the opening kick's excess
        p.vel_half[cut] += shorten[:, None] * p.acc[cut]
        p.u_half[cut] += shorten * p.dudt[cut]
        sim.count_viscous_loss(shorten, cut)
        p.tick_end[cut] = ends

    def substep(self, sim, tick, tick_next):
        """Advance every particle from `tick` to `tick_next`; compute and kick those whose step ends there."""
        p, cosmo = sim.p, sim.cosmology
        n = p.n_local
        t_now = self.t0 + tick * self.tick_dt
        dt = (tick_next - tick) * self.tick_dt
        sim.last_dt = dt
        p.pos[:n] += cosmo.drift(t_now, dt) * p.vel_half[:n]
        sim.boundaries.apply(p.pos[:n], p.vel_half[:n], keep_x=sim.decomposition is not None)
        rate = cosmo.rate_dt(t_now, dt)
        sim.smoothing.predict_block(p, rate, self.row_rates(sim, p.tick_begin[:n], np.full(n, tick_next)))
        p.rho[:n] *= np.exp(-p.divv[:n] * rate)
        t_new = self.t0 + tick_next * self.tick_dt
        lag = (tick_next - 0.5 * (p.tick_begin[:n] + p.tick_end[:n])) * self.tick_dt   # t - t_mid of each step
        np.add(p.vel_half[:n], lag[:, None] * p.acc[:n], out=p.vel[:n])
        if self.long_range:
            p.vel[:n] += (t_new - self.t0 - 0.5 * self.end * self.tick_dt) * p.acc_long[:n]
        cosmo.to_peculiar(p.vel[:n], cosmo.a(t_new))
        np.add(p.u_half[:n], lag * p.dudt[:n], out=p.u[:n])
        sim.t = t_new
        self.tick_next = tick_next
        try:
            sim.compute_forces()              # active rows only; may migrate particles between ranks
            rows = self.active_rows(p)
        finally:
            self.tick_next = None
        half = 0.5 * self.row_steps(p, rows)
        momentum = p.vel_half[rows] + half[:, None] * p.acc[rows]      # canonical, the hydro kicks closed
        p.u[rows] = p.u_half[rows] + half * p.dudt[rows]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.finish_rows(p, rows, self.row_rates(sim, p.tick_begin[rows], p.tick_end[rows]))
        self.counts["substeps"] += 1
        self.counts["particle_updates"] += len(rows)
        if tick_next < self.end:              # at the top step's end the next top step sets every step
            self.set_velocities(sim, rows, momentum, t_new - self.t0 - 0.5 * self.end * self.tick_dt)
            self.next_steps(sim, rows, tick_next, momentum)
        else:
            self.close_top_step(sim, momentum)
        for module in sim.modules:
            module.after_step(sim)
        sim.close_step(dt)

    def set_velocities(self, sim, rows, momentum, lag_long):
        """The peculiar velocities of slots `rows` from their canonical momenta, the long-range kick's
        share at `lag_long` from the top step's middle added."""
        p, cosmo = sim.p, sim.cosmology
        velocity = momentum + lag_long * p.acc_long[rows] if self.long_range else momentum.copy()
        cosmo.to_peculiar(velocity, cosmo.a(sim.t))
        p.vel[rows] = velocity

    def close_top_step(self, sim, momentum):
        """Every particle synchronised at the top step's end: the modules' forces there and their closing
        half kick (of the gas and of their own particles); acc holds the whole acceleration again."""
        p, cosmo = sim.p, sim.cosmology
        n = p.n_local
        half = 0.5 * self.end * self.tick_dt
        if self.long_range:
            sim.long_range_accelerations()
            self.long_current = True          # the next top step starts from these
            momentum += half * p.acc_long[:n]
            p.acc[:n] += p.acc_long[:n]
            for module in sim.modules:
                module.closing_kick(sim, cosmo.a(sim.t), half)
        cosmo.to_peculiar(momentum, cosmo.a(sim.t))
        p.vel[:n] = momentum

    def next_steps(self, sim, rows, tick, momentum):
        """The next step of the particles in `rows` (their own limits, then the bin limiter), the wake-up of
        their neighbours in mid-step, and the opening kicks from their canonical `momentum`."""
        p, comm = sim.p, sim.comm
        n = p.n_local
        own = self.own_steps(sim)[rows]
        sim.check_step(comm.min(float(own.min()) if len(rows) else math.inf))
        p.tick_begin[rows] = tick
        p.tick_end[rows] = tick + self.bin_ticks(own, tick)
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
        self.opening_kick(sim, rows, momentum)

    def opening_kick(self, sim, rows, momentum):
        """The first half kick of the steps that start now (slots `rows`, canonical `momentum` before it)."""
        p = sim.p
        half = 0.5 * self.row_steps(p, rows)
        p.vel_half[rows] = momentum + half[:, None] * p.acc[rows]
        p.u_half[rows] = p.u[rows] + half * p.dudt[rows]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.begin_steps(p, rows)
        steps = p.tick_end[rows] - p.tick_begin[rows]
        if len(steps):
            self.counts["deepest_bin"] = max(self.counts["deepest_bin"],
                                             int(round(math.log2(self.ticks / int(steps.min())))))

    # ---- bins ------------------------------------------------------------------------------
    def own_steps(self, sim):
        """Each local particle's own step limit (time): the global step's limits per particle, of the hydro
        acceleration (the long-range one bounds the top step, `common_limit`)."""
        p, tc = sim.p, sim.cfg.time
        n = p.n_local
        out = np.empty(n)
        own_steps(sim.cosmology.physical_length(sim.smoothing.smallest_h(p, n), sim.t), p.vsig, p.acc, p.u, p.dudt,
                  n, p.dim, tc.courant, tc.accel_factor, tc.energy_factor, out)
        return out

    def bin_ticks(self, own, tick):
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
