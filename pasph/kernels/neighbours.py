"""Cell-list neighbour search with per-particle search radii (periodic or open).

A pair (i, j) is a neighbour pair when |r_ij| < max(s_i, s_j): either support
reaches the other particle.  The result is a CSR list for the local particles
only (ghosts are never owners), holding every such j once.  Each particle p
(local or ghost) scans the cells within its own radius s_p; a hit p -> q is
stored for p when p is local, and for q (as q -> p) when q is local and q's own
scan would miss p (r >= s_q), so no pair is stored twice.

Periodic dimensions use the minimum image, which needs s < L/2.  Dimensions
beyond the problem's are padded to one cell so that every loop is 3-deep.
"""
import math

import numpy as np
from numba import njit

from .rows import run_chunks


@njit(cache=True)
def min_image(dx, box, periodic, d):
    """Minimum-image separation along dimension d (no-op when not periodic)."""
    if periodic[d]:
        half = 0.5 * box[d]
        if dx > half:
            return dx - box[d]
        if dx < -half:
            return dx + box[d]
    return dx


@njit(cache=True)
def _cell_coord(x, lo, cs, n):
    c = int(math.floor((x - lo) / cs))
    if c < 0:
        return 0
    if c >= n:
        return n - 1
    return c


@njit(cache=True)
def assign_cells(pos, n_total, dim, lo, cs, ncell):
    """Counting sort of particles into cells: (cell_start, cell_particles)."""
    n_cells = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n_total, dtype=np.int64)
    counts = np.zeros(n_cells + 1, dtype=np.int64)
    for p in range(n_total):
        c = 0
        for d in range(dim):
            c = c * ncell[d] + _cell_coord(pos[p, d], lo[d], cs[d], ncell[d])
        for d in range(dim, 3):
            c = c * ncell[d]
        cell_of[p] = c
        counts[c + 1] += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    cell_particles = np.empty(n_total, dtype=np.int64)
    for p in range(n_total):
        c = cell_of[p]
        cell_particles[fill[c]] = p
        fill[c] += 1
    return counts, cell_particles


@njit(cache=True)
def _scan_span(x, s, lo, cs, n, periodic):
    """Cells to visit along one axis: (start, stop, wrap), those that [x - s, x + s] overlaps (padded by
    1e-9 of a cell against rounding at a cell edge), taken mod n on a periodic axis.  Only the cells the
    interval reaches: a radius just above the cell size visits 3 or 4 cells, not the 5 of +-ceil(s/cs)."""
    u = (x - lo) / cs
    cells = s / cs
    reach = cells + 1e-9
    first = int(math.floor(u - reach))
    last = int(math.floor(u + reach))
    if periodic:
        if 2 * int(math.ceil(cells)) + 1 >= n:      # a few cells around: all of them, in order
            return 0, n, False
        return first, last + 1, True
    return max(first, 0), min(last + 1, n), False


@njit(cache=True, nogil=True)
def find_pairs(pos, n_total, n_local, radius, dim, box, periodic,
               lo, cs, ncell, cell_start, cell_particles, owner, other, p_lo=0, p_hi=-1):
    """Fill (owner, other) with the neighbour pairs of local owners that the scans of slots
    [p_lo, p_hi) find (all slots by default; disjoint ranges may run in threads at once).

    Returns the number of pairs found; when that exceeds the buffer length the
    caller grows the buffers and calls again (only the count is valid then).
    """
    if p_hi < 0:
        p_hi = n_total
    cap = owner.shape[0]
    count = 0
    for p in range(p_lo, p_hi):
        sp = radius[p]
        sp2 = sp * sp
        a0, b0, w0 = _scan_span(pos[p, 0], sp, lo[0], cs[0], ncell[0], periodic[0])
        a1, b1, w1, a2, b2, w2 = 0, 1, False, 0, 1, False
        if dim > 1:
            a1, b1, w1 = _scan_span(pos[p, 1], sp, lo[1], cs[1], ncell[1], periodic[1])
        if dim > 2:
            a2, b2, w2 = _scan_span(pos[p, 2], sp, lo[2], cs[2], ncell[2], periodic[2])
        for c0 in range(a0, b0):
            i0 = c0 % ncell[0] if w0 else c0
            for c1 in range(a1, b1):
                i1 = c1 % ncell[1] if w1 else c1
                for c2 in range(a2, b2):
                    i2 = c2 % ncell[2] if w2 else c2
                    cell = (i0 * ncell[1] + i1) * ncell[2] + i2
                    for s in range(cell_start[cell], cell_start[cell + 1]):
                        q = cell_particles[s]
                        if q == p:
                            continue
                        r2 = 0.0
                        for d in range(dim):
                            dx = min_image(pos[p, d] - pos[q, d], box, periodic, d)
                            r2 += dx * dx
                        if r2 >= sp2:
                            continue
                        if p < n_local:
                            if count < cap:
                                owner[count] = p
                                other[count] = q
                            count += 1
                        if q < n_local and r2 >= radius[q] * radius[q]:
                            if count < cap:
                                owner[count] = q
                                other[count] = p
                            count += 1
    return count


@njit(cache=True)
def pairs_to_csr(owner, other, count, n_local):
    """Group pairs by owner: (offsets[n_local + 1], neighbours)."""
    offsets = np.zeros(n_local + 1, dtype=np.int64)
    for k in range(count):
        offsets[owner[k] + 1] += 1
    for i in range(n_local):
        offsets[i + 1] += offsets[i]
    fill = offsets[:-1].copy()
    neighbours = np.empty(count, dtype=np.int32)
    for k in range(count):
        i = owner[k]
        neighbours[fill[i]] = other[k]
        fill[i] += 1
    return offsets, neighbours


@njit(cache=True)
def ghost_rows(offsets, neighbours, n_local, n_total):
    """The list read from the ghosts' side: (offsets[n_total - n_local + 1], rows), the local rows whose
    list holds ghost slot n_local + g at rows[offsets[g]:offsets[g + 1]] (a ghost has no row of its own;
    local pairs are symmetric already)."""
    n_ghost = n_total - n_local
    counts = np.zeros(n_ghost + 1, dtype=np.int64)
    for k in range(offsets[n_local]):
        j = neighbours[k]
        if j >= n_local:
            counts[j - n_local + 1] += 1
    for g in range(n_ghost):
        counts[g + 1] += counts[g]
    fill = counts[:-1].copy()
    rows = np.empty(counts[n_ghost], dtype=np.int32)
    for i in range(n_local):
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            if j >= n_local:
                rows[fill[j - n_local]] = i
                fill[j - n_local] += 1
    return counts, rows


class CellGrid:
    """Cell geometry for a search: origin, cell size and count per dimension (padded to 3)."""

    def __init__(self, pos, radius, dim, box_lo, box, periodic, max_cells_factor=2.0):
        n = pos.shape[0]
        self.lo = np.zeros(3)
        self.cs = np.ones(3)
        self.ncell = np.ones(3, dtype=np.int64)
        if n == 0:
            return
        extent = np.empty(dim)
        for d in range(dim):
            if periodic[d]:
                self.lo[d] = box_lo[d]
                extent[d] = box[d]
            else:
                self.lo[d] = pos[:, d].min()
                extent[d] = max(pos[:, d].max() - self.lo[d], 0.0)
        size = max(float(radius.min()), 1e-300)
        # Bound the cell count so memory stays O(N) when radii span decades.
        max_cells = max_cells_factor * n + 8
        while np.prod(np.maximum(np.floor(extent / size), 1.0)) > max_cells:
            size *= 1.5
        for d in range(dim):
            nd = max(int(math.floor(extent[d] / size)), 1)
            self.ncell[d] = nd
            self.cs[d] = extent[d] / nd if extent[d] > 0 else 1.0


def _inside_periodic_box(pos, dim, box_lo, box, periodic):
    """pos, or a copy wrapped into the box on the periodic axes where some coordinate lies outside it (a
    cell holds a coordinate outside at the box's edge, and a scan from the far side, which visits the
    cells its radius overlaps, would miss it there; the minimum image makes the wrap free)."""
    outside = [d for d in range(dim) if periodic[d] and (pos[:, d].min() < box_lo[d]
                                                         or pos[:, d].max() >= box_lo[d] + box[d])]
    if not outside:
        return pos
    pos = pos.copy()
    for d in outside:
        pos[:, d] = box_lo[d] + np.mod(pos[:, d] - box_lo[d], box[d])
    return pos


class PairBuffers:
    """The (owner, other) pair buffers of a search, kept from one search to the next: the scans write them
    at scattered moments, and freshly mapped pages then cost a fault each on first touch (~20% of a
    2D Sod list build).  They only grow; the list build, where a run peaks, holds them either way."""

    def __init__(self):
        self.owner = np.empty(0, dtype=np.int32)
        self.other = np.empty(0, dtype=np.int32)

    def get(self, size):
        """Two int32 buffers of at least `size` entries (new ones when the kept are shorter)."""
        if self.owner.shape[0] < size:
            self.owner = self.other = None
            self.owner = np.empty(size, dtype=np.int32)
            self.other = np.empty(size, dtype=np.int32)
        return self.owner, self.other


def neighbour_pairs(pos, n_local, radius, dim, box_lo, box, periodic, capacity_hint=0, threads=1, buffers=None):
    """CSR neighbour list of the local particles for search radii `radius` (local + ghosts), the slots'
    scans split between `threads` threads; `buffers` (a PairBuffers) keeps the pair buffers for the
    next search (fresh ones each time without it).

    Returns (offsets, neighbours): int64 row offsets, int32 slot indices (half the memory of int64; a
    rank holds far fewer than 2^31 slots long before its memory runs out).
    """
    n_total = pos.shape[0]
    periodic3 = np.zeros(3, dtype=np.bool_)
    periodic3[:dim] = periodic
    box3 = np.ones(3)
    box3[:dim] = box
    if n_total == 0:
        return np.zeros(n_local + 1, dtype=np.int64), np.empty(0, dtype=np.int32)
    for d in range(dim):
        if periodic[d] and radius.max() >= 0.5 * box[d]:
            raise ValueError(
                f"a kernel support ({radius.max():.4g}) reaches half the periodic box "
                f"along axis {d} ({box[d]:.4g}): use more particles or a larger box")
    pos = _inside_periodic_box(pos, dim, box_lo, box, periodic)
    grid = CellGrid(pos, radius, dim, box_lo, box, periodic)
    cell_start, cell_particles = assign_cells(pos, n_total, dim, grid.lo, grid.cs, grid.ncell)
    parts = max(1, min(int(threads), n_total))
    edges = np.linspace(0, n_total, parts + 1).astype(np.int64)
    buffers = PairBuffers() if buffers is None else buffers
    owner, other = buffers.get(max(int(capacity_hint), 32 * n_total))
    starts = owner.shape[0] * edges // n_total       # scan range c fills its own stretch of the buffers
    while True:
        counts = np.zeros(parts, dtype=np.int64)

        def scan(c):
            a, b = starts[c], starts[c + 1]
            counts[c] = find_pairs(pos, n_total, n_local, radius, dim, box3, periodic3, grid.lo, grid.cs,
                                   grid.ncell, cell_start, cell_particles, owner[a:b], other[a:b],
                                   edges[c], edges[c + 1])

        run_chunks(scan, parts)
        if np.all(counts <= np.diff(starts)):
            break
        starts = np.concatenate(([0], np.cumsum(counts)))    # the same scans again find exactly `counts`
        owner, other = buffers.get(starts[-1])
    count = counts[0]
    for c in range(1, parts):            # close the gaps between the stretches
        a = starts[c]
        owner[count:count + counts[c]] = owner[a:a + counts[c]]
        other[count:count + counts[c]] = other[a:a + counts[c]]
        count += counts[c]
    return pairs_to_csr(owner, other, count, n_local)
