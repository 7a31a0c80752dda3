"""Per-step checks over the local particles in one pass each (the driver ran a NumPy expression and a
temporary per field: ~10% of a 2D SPH step at 3.5e4 particles)."""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def count_broken(u, rho, h, vel, pos, acc, dudt, vsig, n, dim, h_lo, hten, tensors):
    """How many of slots [0, n) have u, rho or h not finite and > 0, v, x, a, du/dt or v_sig not finite, or
    (`tensors`: ASPH) a smallest axis not finite and > 0 or H not finite."""
    bad = 0
    for i in range(n):
        broken = not (u[i] > 0.0 and math.isfinite(u[i]) and rho[i] > 0.0 and math.isfinite(rho[i])
                      and h[i] > 0.0 and math.isfinite(h[i]) and math.isfinite(dudt[i]) and math.isfinite(vsig[i]))
        for d in range(dim):
            if not (math.isfinite(vel[i, d]) and math.isfinite(pos[i, d]) and math.isfinite(acc[i, d])):
                broken = True
        if tensors:
            if not (h_lo[i] > 0.0 and math.isfinite(h_lo[i])):
                broken = True
            for a in range(dim):
                for b in range(dim):
                    if not math.isfinite(hten[i, a, b]):
                        broken = True
        if broken:
            bad += 1
    return bad


@njit(cache=True, inline="always")
def _min_nan(m, x):
    """min(m, x), NaN once either is NaN (Python's min drops a NaN second argument)."""
    if x < m or x != x:
        return x
    return m


@njit(cache=True)
def slot_displacements(pos, pos_at_build, n, dim, box, periodic, out):
    """|x - x_build| of slots [0, n) into `out` (minimum image on periodic axes); returns the largest."""
    largest = 0.0
    for i in range(n):
        d2 = 0.0
        for d in range(dim):
            dx = pos[i, d] - pos_at_build[i, d]
            if periodic[d]:
                dx -= box[d] * round(dx / box[d])
            d2 += dx * dx
        out[i] = math.sqrt(d2)
        largest = max(largest, out[i])
    return largest


@njit(cache=True, error_model="numpy")
def own_steps(length, vsig, acc, u, dudt, n, dim, courant, accel_factor, energy_factor, out):
    """Each of slots [0, n)'s own step (core/integrator.py): min(courant length / v_sig, accel_factor
    sqrt(length / |a|) over a != 0, energy_factor u / -du/dt where it cools) into `out` (inf where nothing
    limits it, NaN where a NaN takes part: the integrator then refuses the step, as it refuses a NaN state).
    Divisions by zero give inf, as in NumPy (a signal speed of 0 before the first force pass: no limit)."""
    for i in range(n):
        dt = courant * (length[i] / vsig[i])
        a2 = 0.0
        for d in range(dim):
            a2 += acc[i, d] * acc[i, d]
        if a2 > 0.0 or a2 != a2:
            dt = _min_nan(dt, accel_factor * math.sqrt(length[i] / math.sqrt(a2)))
        if dudt[i] < 0.0 or dudt[i] != dudt[i]:
            dt = _min_nan(dt, energy_factor * (u[i] / -dudt[i]))
        out[i] = dt


@njit(cache=True, error_model="numpy")
def bin_steps(own, tick, tick_dt, ticks, end, slack, out):
    """out[k]: the longest power-of-two number of ticks within the limit own[k] (times 1 + slack: a limit
    within round-off of a bin takes it) that starts on a multiple of itself at `tick` and ends by `end`;
    at least one tick (a NaN limit too).  Returns how many limits were below one tick."""
    below = 0
    for k in range(own.shape[0]):
        ratio = own[k] * (1.0 + slack) / tick_dt
        if ratio > ticks:
            ratio = float(ticks)
        step = 1
        if ratio >= 1.0:
            step = 1 << (math.frexp(ratio)[1] - 1)     # ratio = m 2^e, m in [0.5, 1): floor(log2) = e - 1
        elif ratio < 1.0:
            below += 1
        if tick:
            step = min(step, tick & -tick)             # the largest power of two that divides tick
        out[k] = min(step, end - tick)
    return below


@njit(cache=True)
def limited_ends(rows, offsets, neighbours, tick_begin, tick_end, factor, tick, out):
    """out[k]: the end of the step of slot rows[k] (begun at `tick`) after the bin limiter: at most the
    largest power of two within `factor` times the shortest step (tick_end - tick_begin) of its neighbours,
    so that steps still nest."""
    for k in range(rows.shape[0]):
        i = rows[k]
        cap = 1 << 62
        for m in range(offsets[i], offsets[i + 1]):
            j = neighbours[m]
            step = tick_end[j] - tick_begin[j]
            if step > 0 and factor * step < cap:
                cap = factor * step
        largest = 1
        while largest <= cap >> 1:
            largest <<= 1
        out[k] = tick + min(tick_end[i] - tick_begin[i], largest)


@njit(cache=True)
def wake_ends(n, n_total, offsets, neighbours, ghost_offsets, ghost_rows, tick_begin, tick_end, tick_now, factor,
              out):
    """The bin limiter's wake-up: for each of slots [0, n) in mid-step (tick_end > tick_now), the tick its
    step must end by, tick_now + factor x the shortest step of a neighbour starting one at tick_now, when
    that is earlier than its own end; else its own end.  Returns how many in mid-step were cut short (a
    step starting at tick_now may be cut too: the bin limiter's one pass over its neighbours' new steps).
    Read from the starting slots' side (local ones by the list's symmetry, ghosts by `ghost_rows`), so
    that a substep visits the neighbours of the steps just set, not every particle's."""
    never = 1 << 62
    shortest = np.full(n, never, dtype=np.int64)
    for j in range(n_total):
        if tick_begin[j] != tick_now:
            continue
        step = tick_end[j] - tick_begin[j]
        if j < n:
            for m in range(offsets[j], offsets[j + 1]):
                k = neighbours[m]
                if k < n and step < shortest[k]:
                    shortest[k] = step
        else:
            for m in range(ghost_offsets[j - n], ghost_offsets[j - n + 1]):
                k = ghost_rows[m]
                if step < shortest[k]:
                    shortest[k] = step
    woken = 0
    for i in range(n):
        out[i] = tick_end[i]
        if tick_end[i] <= tick_now or shortest[i] == never:
            continue
        if tick_end[i] - tick_begin[i] > factor * shortest[i]:
            end = tick_now + factor * shortest[i]
            if end < tick_end[i]:
                out[i] = end
                if tick_begin[i] < tick_now:
                    woken += 1
    return woken


@njit(cache=True)
def distinct_intervals(begin, end, width, keys, inverse):
    """The distinct tick intervals [begin[k], end[k]) as keys begin * width + end, in order of first
    appearance, into `keys`, and each k's position among them into `inverse`; returns their count, or -1
    past len(keys) (the caller then sorts).  Block steps have a few, one per bin: a linear scan, no sort."""
    count = 0
    for k in range(begin.shape[0]):
        key = begin[k] * width + end[k]
        m = 0
        while m < count and keys[m] != key:
            m += 1
        if m == count:
            if count == keys.shape[0]:
                return -1
            keys[count] = key
            count += 1
        inverse[k] = m
    return count
