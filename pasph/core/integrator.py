"""The time-bin integrator (`Simulation.integrator`): kick-drift-kick leapfrog in the canonical momentum
p = a v, each particle on a power-of-two bin of the top step; global steps (`time.stepping = global`) are
its one-bin case, every particle active at the one substep, the rows of each stage None (every local slot).

A top step starts and ends with every particle synchronised; it is cut into 2^max_bins ticks (one on global
steps), each particle's step a power of two of them within its own limits that starts on a multiple of
itself, so steps nest.  Each substep goes to the next tick at which some particle's step ends:

  drift every particle with its half-step momentum -> predict h and rho of every particle (from div v),
  H (from its step's start), v and u (p_half + a (t - t_mid)) -> density, EOS, switch, forces of the
  particles whose step ends -> their closing half kick and the end of their H's step -> their next step
  (own limits, then the bin limiter of Saitoh & Makino 2009, which wakes neighbours in mid-step) -> their
  opening half kick.

Long-range forces (PM, external gravity) kick on the top step on block steps (`acc_long`); the modules'
own particles (dark matter) are kicked and drifted once per top step; local sources (cooling) act in the
force pass on the rows it computes, at their own steps (`row_steps`).  docs/method.md, "Time integration".
"""
import math
from typing import NamedTuple

import numpy as np

from ..kernels.steps import bin_steps, distinct_intervals, limited_ends, wake_ends
from . import step_limits as limits

HEADROOM_BINS = 2       # bins kept below the shortest step at a top step's start, for limits that shrink in it
CLIPPED_HEADROOM = 0.9   # a top step clipped by the common limit: its shortest step's share of its limit
DISTINCT_INTERVALS = 64    # the tick intervals `row_rates` tells apart by a scan (more: a sort)
BIN_SLACK = 1e-9        # a limit within this of a bin's length takes that bin: round-off never picks the bin


class PassClock(NamedTuple):
    """Where a force pass falls in ASPH's ideal-H correction schedule (physics/smoothing.py): the step count,
    and on block steps the tick the pass ends at (None: every particle's step ends), the shortest step ending
    there, the top step's end and whether some rank's corrections fall due at that end (`plan`)."""
    step: int
    tick: int = None
    stride_step: int = 1
    top_end: int = 0
    due_at_top_end: bool = False


class TimeBins:
    """The tick line of the current top step, the step limits and the counts `summary.json` reports."""

    def __init__(self, cfg):
        tc = cfg.time
        self.cfg = cfg
        self.binned = tc.stepping == "block"
        bins = tc.max_bins if self.binned else 0
        self.ticks = 1 << bins               # ticks per top step
        self.factor = 1 << tc.bin_limiter
        self.headroom = min(HEADROOM_BINS, bins)
        self.tick_dt = 0.0
        self.t0 = 0.0
        self.end = self.ticks                # the current top step's end (earlier when it is ended early)
        self.tick_next = None                # the tick the current substep advances to (None between)
        self.rate = 0.0                      # int dt / a of the current substep (0 before the first)
        self.last_dt = 0.0                   # the current (or last) substep's length
        self.pass_rates = None               # block steps: the rate steps of the force pass's rows (`rates`)
        self.plan = None                     # block steps: what the next substep needs of every rank (`read_plan`)
        self.long_range = False              # whether modules' forces kick on the top step (acc_long)
        self.long_current = False            # whether acc_long holds them at the particles' positions
        self.counts = {"top_steps": 0, "substeps": 0, "particle_updates": 0, "woken": 0, "deepest_bin": 0,
                       "below_own_limit": 0}

    # ---- the active set --------------------------------------------------------------------
    def active_rows(self, p):
        """The local slots whose step ends at the current substep (ascending); None between substeps and on
        global steps (every local slot)."""
        if self.tick_next is None or not self.binned:
            return None
        return np.flatnonzero(p.tick_end[: p.n_local] == self.tick_next)

    def pass_clock(self, step):
        """The current pass's `PassClock` (`step`: the run's step count)."""
        if self.tick_next is None or not self.binned:
            return PassClock(step)
        plan = self.plan
        return PassClock(step, self.tick_next, plan["stride_step"], self.end, plan["corrections_due"])

    def row_steps(self, p, rows):
        """The step lengths (time) of slots `rows` (None: the one bin's step, a number)."""
        if rows is None:
            return self.end * self.tick_dt
        return (p.tick_end[rows] - p.tick_begin[rows]) * self.tick_dt

    def rates(self, sim, rows):
        """(the rate step of each of slots `rows`, the shortest step's) of the current force pass: what H, h and
        the switches advance by, and the step the caustic switch's horizon counts (None: the substep's)."""
        if rows is None:
            return self.rate, self.rate
        self.pass_rates = self.row_rates(sim, sim.p.tick_begin[rows], sim.p.tick_end[rows])
        return self.pass_rates, self.shortest_rate(sim)

    def row_rates(self, sim, begin, end):
        """int dt / a over each [begin, end) of ticks (the comoving rate step of H, h and the switches; the
        time itself without cosmology): one evaluation per distinct interval."""
        if not sim.cosmology.comoving:
            return (end - begin) * self.tick_dt
        width = self.ticks + 1                 # keys < 2^61 (max_bins <= 30)
        keys, inverse = np.empty(DISTINCT_INTERVALS, dtype=np.int64), np.empty(len(begin), dtype=np.int64)
        count = distinct_intervals(begin, end, width, keys, inverse)
        if count < 0:
            keys, inverse = np.unique(begin * width + end, return_inverse=True)
            count = len(keys)
        rates = np.array([sim.cosmology.rate_dt(self.t0 + int(b) * self.tick_dt, int(e - b) * self.tick_dt)
                          for b, e in zip(keys[:count] // width, keys[:count] % width)])
        return rates[inverse.ravel()] if count else np.zeros(0)

    def shortest_rate(self, sim):
        """The rate step (int dt / a) of the shortest step any particle takes now, ending at this substep:
        the step the global scheme would take, which the caustic switch's horizon counts (`plan`)."""
        shortest = self.plan["shortest"]
        return float(self.row_rates(sim, np.array([self.tick_next - shortest]), np.array([self.tick_next]))[0])

    # ---- the plan of the next substep: one collective at each substep's end --------------------------------
    def plan_entries(self, sim):
        """This rank's entries of the next substep's plan (`read_plan`): its earliest step end, the shortest
        of its steps ending then, its shortest step, whether ASPH's corrections fall due at the top step's
        end (asked only when its steps all end there: otherwise the next substep comes earlier)."""
        p = sim.p
        n = p.n_local
        if not n:
            return [self.end, self.ticks, self.ticks, float(sim.smoothing.corrections_due(p))]
        ends = p.tick_end[:n]
        steps = ends - p.tick_begin[:n]
        first = int(ends.min())
        due = float(first == self.end and sim.smoothing.corrections_due(p))
        return [first, int(steps[ends == first].min()), int(steps.min()), due]

    def read_plan(self, columns, stopping=False):
        """The plan from every rank's entries (a row each): the next substep's tick, the shortest step
        ending there (the unit of ASPH's correction stride), the shortest step of all (the caustic switch's
        horizon), whether corrections are due at the top step's end; and whether a rank received a signal
        (the step's end found it, `step_ledger`)."""
        first = columns[:, 0]
        tick_next = first.min()
        self.plan = {"tick_next": int(tick_next), "stride_step": int(columns[first == tick_next, 1].min()),
                     "shortest": int(columns[:, 2].min()), "corrections_due": bool(columns[:, 3].max()),
                     "stop": stopping}

    def replan(self, sim):
        """`read_plan` by a collective of its own (after steps were cut)."""
        self.read_plan(sim.comm.allgather_row(self.plan_entries(sim)))

    def bounds(self, p):
        """(tick_begin, tick_end) of every local slot (global steps: the one bin's, as numbers)."""
        if not self.binned:
            return 0, self.end
        return p.tick_begin[: p.n_local], p.tick_end[: p.n_local]

    def sync_due(self, sim, steps_before):
        """Block steps: must the top step end early, a signal (on any rank, `plan`) or a checkpoint being
        due (`run` acts on either once every particle is synchronised)?"""
        every = self.cfg.output.checkpoint_every
        return self.plan["stop"] or bool(every and sim.step // every > steps_before // every)

    # ---- one top step ----------------------------------------------------------------------
    def advance(self, sim):
        """One top step of `sim` (every particle synchronised at both ends); returns its length.  It spans
        2^k of the shortest step, k up to max_bins - 2 (two bins kept for limits that shrink within it) or the
        range of the particles' limits (global steps: k = 0), clipped to the next output and to the steps
        every particle must take (the expansion's, the modules', and the long-range acceleration's;
        `set_ticks`); a signal or a due checkpoint ends it early, at the next substep (`end_early`; with
        long-range forces, at its end).  On block steps the modules' forces (PM gravity, external gravity) kick
        on the top step: half at its start, half at its end, between them the gas's hydro kicks on its own bins."""
        p, comm, nlist, cosmo = sim.p, sim.comm, sim.nlist, sim.cosmology
        self.long_range = self.binned and "acc_long" in p.arrays
        if self.long_range:
            if not self.long_current:         # a run's first top step: at the positions and in the order the
                sim.long_range_accelerations()    # last top step's end had them (a restart's snapshot's)
            p.acc[: p.n_local] -= p.acc_long[: p.n_local]    # acc: the hydro share, acc_long: the modules'
            self.long_current = False
        if self.binned and nlist.is_stale(p, sim.geometry, comm):      # the limiter reads the neighbours
            sim.rebuild_list()
        n = p.n_local
        own = limits.own_steps(sim)
        due = self.binned and sim.smoothing.corrections_due(p)        # ASPH's, at the top step's end
        shortest, common, longest, due = limits.shortest_steps(sim, own, self.long_range, due)
        self.end = self.ticks
        top = self.set_ticks(longest, shortest, sim.output_time(sim.next_output) - sim.t, common)
        self.t0 = sim.t
        steps_before = sim.step
        rows = None
        if self.binned:
            rows = np.arange(n)
            self.first_bins(sim, own, rows, due if self.one_bin(shortest) else None)
        a0 = cosmo.a(self.t0)
        momentum = p.vel[:n] * a0                           # canonical p = a v
        if self.long_range:
            momentum += 0.5 * top * p.acc_long[:n]
        for module in sim.modules:                          # their own particles: the whole top step at once
            module.first_kick_drift(sim, a0, 0.5 * top, cosmo.drift(self.t0, top))
        self.opening_kick(sim, rows, momentum)
        self.counts["top_steps"] += 1
        tick = 0
        while tick < self.end:
            limits.check_step_count(sim)
            tick_next = self.plan["tick_next"] if self.binned else self.end
            self.substep(sim, tick, tick_next)
            tick = tick_next
            if tick < self.end and not self.long_range and self.sync_due(sim, steps_before):
                self.end_early(sim)
        return tick * self.tick_dt

    def set_ticks(self, longest, shortest, to_output, common):
        """The tick and the end (in ticks) of a top step; returns its length.  It spans 2^k of the shortest
        limit, k up to max_bins - 2 or the range of the limits (global steps: k = 0, one tick), on 2^max_bins
        ticks, and ends at the next output if that comes first.  Clipped by the common limit (the expansion's,
        the modules', the long-range acceleration's) to a length that still holds the shortest particle's bin,
        it keeps the tick of a top step of 2^k times CLIPPED_HEADROOM of the shortest limit and ends at the
        last tick within the common limit: the shortest particle's step is then that share of its limit, where
        cutting 2^max_bins ticks into the clipped length rounded it down by up to 2x (1.3x more substeps than
        global steps on the tilted pancake).  Clipped shorter than that bin (every particle in one bin) or by
        less than the headroom, it is cut into 2^max_bins ticks as it is."""
        spread = math.ceil(math.log2(longest / shortest)) if longest < math.inf else self.ticks
        span = 2.0 ** min(spread, self.ticks.bit_length() - 1 - self.headroom)
        top = min(shortest * span, to_output, common)
        self.tick_dt = top / self.ticks
        if common < min(shortest * span, to_output):
            tick = CLIPPED_HEADROOM * shortest * span / self.ticks
            end = int(common / tick)
            while end and end * tick > common:
                end -= 1
            if self.ticks / span <= end < self.ticks:          # the shortest bin fits, and the tick is shorter
                self.tick_dt, self.end = tick, end
                return end * tick
        return top

    def one_bin(self, shortest):
        """Whether the shortest own limit of all takes the whole top step: every particle's then does, and the
        bin limiter (a step at most a multiple of its neighbours') has nothing to cut."""
        step = np.empty(1, dtype=np.int64)
        bin_steps(np.array([shortest]), 0, self.tick_dt, self.ticks, self.end, BIN_SLACK, step)
        return int(step[0]) == self.end

    def first_bins(self, sim, own, rows, one_bin_due=None):
        """Every particle's first step of the top step (`rows`: every local slot): its own bin, then the bin
        limiter over the whole set until no step shortens.  A top step of one bin (`one_bin_due` not None:
        whether corrections fall due at its end on some rank) needs neither: its plan is its end."""
        p = sim.p
        n = p.n_local
        p.tick_begin[:n] = 0
        p.tick_end[:n] = self.bin_ticks(own, 0)
        if one_bin_due is not None:
            self.read_plan(np.array([[self.end, self.end, self.end, one_bin_due]]))
            return
        while True:
            sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
            capped = self.limited(p, sim.nlist, rows, 0)
            changed = int(np.count_nonzero(capped != p.tick_end[:n]))
            p.tick_end[:n] = capped
            columns = sim.comm.allgather_row([changed] + self.plan_entries(sim))
            if not columns[:, 0].sum():       # the ghosts hold these already, and the plan is the first substep's
                self.read_plan(columns[:, 1:])
                break

    def end_early(self, sim):
        """End the top step at the next substep: every step cut to end there (opening kicks corrected, as the
        wake-up does), so that a checkpoint or a signal's stop falls on a synchronised state."""
        p = sim.p
        end = self.plan["tick_next"]
        self.cut_steps(sim, np.flatnonzero(p.tick_end[: p.n_local] > end), end)
        self.end = end
        self.replan(sim)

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
        self.last_dt = dt
        p.pos[:n] += cosmo.drift(t_now, dt) * p.vel_half[:n]
        # walls flip the half-step velocity of reflected particles; on N ranks x wraps at the list builds
        sim.boundaries.apply(p.pos[:n], p.vel_half[:n], keep_x=sim.decomposition is not None)
        self.rate = cosmo.rate_dt(t_now, dt)        # int dt / a: the step of comoving shape changes
        begin, end = self.bounds(p)
        elapsed = self.rate                         # since each particle's step began
        if self.binned:
            elapsed = self.row_rates(sim, begin, np.full(n, tick_next))
            p.rho[:n] *= np.exp(-p.divv[:n] * self.rate)      # the inactive particles keep it
        sim.smoothing.predict(p, self.rate, elapsed)
        t_new = self.t0 + tick_next * self.tick_dt
        lag = (tick_next - 0.5 * (begin + end)) * self.tick_dt   # t - t_mid of each step
        np.add(p.vel_half[:n], column(lag) * p.acc[:n], out=p.vel[:n])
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
        sel = slice(0, p.n_local) if rows is None else rows
        half = 0.5 * self.row_steps(p, rows)
        momentum = p.vel_half[sel] + column(half) * p.acc[sel]      # canonical, the hydro kicks closed
        p.u[sel] = p.u_half[sel] + half * p.dudt[sel]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.finish(p, rows, self.rate if rows is None else self.pass_rates)
        self.counts["substeps"] += 1
        self.counts["particle_updates"] += p.n_local if rows is None else len(rows)
        if tick_next < self.end:              # at the top step's end the next top step sets every step
            self.set_velocities(sim, rows, momentum, t_new - self.t0 - 0.5 * self.end * self.tick_dt)
            own_min = self.next_steps(sim, rows, tick_next, momentum)
        else:
            self.close_top_step(sim, momentum)
        for module in sim.modules:
            module.after_step(sim)
        entries = [own_min] + self.plan_entries(sim) if tick_next < self.end else []
        columns, stopping = sim.close_step(dt, entries)
        if entries:                           # the next substep's plan, and the steps just set checked
            self.read_plan(columns[:, 1:], stopping)
            limits.check_step(sim, float(np.min(columns[:, 0])))

    def set_velocities(self, sim, rows, momentum, lag_long):
        """The peculiar velocities of slots `rows` from their canonical momenta, the long-range kick's
        share at `lag_long` from the top step's middle added."""
        p, cosmo = sim.p, sim.cosmology
        velocity = momentum + lag_long * p.acc_long[rows] if self.long_range else momentum.copy()
        cosmo.to_peculiar(velocity, cosmo.a(sim.t))
        p.vel[rows] = velocity

    def close_top_step(self, sim, momentum):
        """Every particle synchronised at the top step's end: the modules' forces there (block steps) and the
        closing half kick of their own particles; acc holds the whole acceleration again."""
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
        their neighbours in mid-step, and the opening kicks from their canonical `momentum`; returns the
        shortest of their own limits (checked against dt_min at the substep's end)."""
        p = sim.p
        n = p.n_local
        own = limits.own_steps(sim)[rows]
        p.tick_begin[rows] = tick
        p.tick_end[rows] = tick + self.bin_ticks(own, tick)
        sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
        p.tick_end[rows] = self.limited(p, sim.nlist, rows, tick)
        sim.refresh_ghosts(["tick_begin", "tick_end"], mirrored=False)
        ends = np.empty(n, dtype=np.int64)
        nlist = sim.nlist
        woken = wake_ends(n, p.n_total, nlist.offsets, nlist.neighbours, *nlist.ghosts_side(p.n_total),
                          p.tick_begin, p.tick_end, tick, self.factor, ends)
        cut = np.flatnonzero(ends != p.tick_end[:n])
        if len(cut):
            self.cut_steps(sim, cut, ends)
            self.counts["woken"] += woken
        self.opening_kick(sim, rows, momentum)
        return float(own.min()) if len(rows) else math.inf

    def opening_kick(self, sim, rows, momentum):
        """The first half kick of the steps that start now (slots `rows`, None: every local one; canonical
        `momentum` before it)."""
        p = sim.p
        sel = slice(0, p.n_local) if rows is None else rows
        half = 0.5 * self.row_steps(p, rows)
        p.vel_half[sel] = momentum + column(half) * p.acc[sel]
        p.u_half[sel] = p.u[sel] + half * p.dudt[sel]
        sim.count_viscous_loss(half, rows)
        sim.smoothing.begin_steps(p, rows)
        if rows is not None and len(rows):
            steps = p.tick_end[rows] - p.tick_begin[rows]
            self.counts["deepest_bin"] = max(self.counts["deepest_bin"],
                                             int(round(math.log2(self.ticks / int(steps.min())))))

    # ---- bins ------------------------------------------------------------------------------
    def bin_ticks(self, own, tick):
        """The longest power-of-two number of ticks within each limit `own` that starts on a multiple of
        itself at `tick`, cut to end by the top step's end (which a clipped top step puts on no power of
        two); at least one tick: a limit below one tick is counted in `below_own_limit`."""
        steps = np.empty(len(own), dtype=np.int64)
        self.counts["below_own_limit"] += bin_steps(np.ascontiguousarray(own, dtype=np.float64), tick, self.tick_dt,
                                                    self.ticks, self.end, BIN_SLACK, steps)
        return steps

    def limited(self, p, nlist, rows, tick):
        """tick_end of slots `rows` after the bin limiter: no step over 2^bin_limiter times a neighbour's
        (cut to a power of two, so that it still nests)."""
        ends = np.empty(len(rows), dtype=np.int64)
        limited_ends(rows, nlist.offsets, nlist.neighbours, p.tick_begin, p.tick_end, self.factor, tick, ends)
        return ends

    def summary(self, comm):
        """summary.json `time_stepping`: the scheme and, for block steps, what it did (collective)."""
        if not self.binned:
            return {"scheme": "global"}
        counts = self.counts
        return {"scheme": "block", "top_steps": counts["top_steps"], "substeps": counts["substeps"],
                "particle_updates": comm.sum(counts["particle_updates"]),
                "woken": comm.sum(counts["woken"]), "deepest_bin": comm.max(counts["deepest_bin"]),
                "below_own_limit": comm.sum(counts["below_own_limit"])}


def column(values):
    """A per-row array as a column (to scale a row's vector), a number as it is."""
    return values[:, None] if np.ndim(values) else values
