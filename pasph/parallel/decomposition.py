"""Slab decomposition along x: ownership, migration, ghost exchange and refresh, load balance.

Rank r owns the particles with edges[r] <= x < edges[r + 1].  The outer edges
are the box walls on a periodic axis and +-inf on an open one, so every
position has an owner.

Ghosts (the pair rule).  A pair (p, q) interacts when |r_pq| < max(s_p, s_q),
s the search radius (kappa x the largest H axis, times 1 + skin).  Rank r
therefore needs q as a ghost when q lies a gap g outside a face of r's slab
with g < max(s_q, R_r), R_r = max over r's particles p of s_p - (distance of p
to that face): since |r_pq| >= |x_p - x_q| = g + (distance of p to the face),
R_r bounds how far past the face any support on r reaches (exchanged every
build, per face).  This covers both q's support reaching r's particles and
their supports reaching q, for any shape of H (s bounds the ellipsoid's extent
in every direction), and is far tighter than the largest radius on r when the
big supports sit away from the faces (the voids of a pancake).
Every rank within that reach gets a copy, not only the neighbours, so slabs
thinner than a support are handled (no multi-hop forwarding is needed).  On a
periodic x axis the copy is shifted by +-L when the short way round crosses
the box edge; with one rank the minimum image does the same job.

The send lists are kept, so refreshing ghost fields between passes sends the
same particles in the same order (`refresh`).
"""
import math

import numpy as np

from ..core.particles import GHOST_FIELDS, grown_capacity


class SlabDecomposition:
    def __init__(self, comm, box_lo, box_hi, periodic_x, lo_estimate, hi_estimate):
        self.comm = comm
        self.periodic = bool(periodic_x)
        self.length = float(box_hi - box_lo)
        if self.periodic:
            self.edges = np.linspace(box_lo, box_hi, comm.size + 1)
        else:
            self.edges = np.linspace(lo_estimate, hi_estimate, comm.size + 1)
            self.edges[0], self.edges[-1] = -np.inf, np.inf
        self.send_index = np.empty(0, dtype=np.int64)    # the last ghost exchange's sent slots, in rank order
        self.send_shift = np.empty(0)                    # each sent row's x shift
        self.send_counts = [0] * comm.size               # rows sent to each rank
        self.recv_counts = [0] * comm.size   # ghosts received from each rank in the last exchange
        self.ghost_start = 0     # remote ghosts occupy slots [ghost_start, ghost_stop)
        self.ghost_stop = 0
        self.rebalances = 0
        self.empty_builds = 0    # list builds after which some rank owned no particle

    def restore_edges(self, edges):
        """The slab edges a snapshot recorded (a restart on the rank count that wrote it), when they fit."""
        edges = np.asarray(edges if edges is not None else [], dtype=float)
        if (edges.shape == self.edges.shape and np.all(np.isfinite(edges[1:-1])) and np.all(np.diff(edges) >= 0)
                and edges[0] == self.edges[0] and edges[-1] == self.edges[-1]):     # the box walls, or +-inf
            self.edges = edges

    def owner(self, x):
        """Rank owning each x."""
        return np.clip(np.searchsorted(self.edges, x, side="right") - 1, 0, self.comm.size - 1)

    # ---- migration ---------------------------------------------------------------
    def migrate(self, p, count_empty=True):
        """Send every local particle outside this slab to its owner; returns how many left.
        `count_empty`: count this build in `empty_builds` when some rank is left with none.
        Every field travels bit for bit in one float64 buffer per destination (no pickling)."""
        n = p.n_local
        dest = self.owner(p.pos[:n, 0])
        leaving = dest != self.comm.rank
        layout = row_layout(p)
        sends = [np.nonzero(dest == r)[0] if r != self.comm.rank else np.empty(0, dtype=np.int64)
                 for r in range(self.comm.size)]
        counts = self.comm.exchange_counts([len(s) for s in sends])
        width = layout_width(layout)
        incoming = self.comm.alltoallv([pack_rows(p, s, layout).ravel() for s in sends],
                                       [c * width for c in counts])
        keep = np.nonzero(~leaving)[0]
        n_keep = len(keep)
        n_new = n_keep + int(sum(counts))
        p.clear_ghosts()
        if n_new > p.capacity:
            p.resize(grown_capacity(n_new))
        if n_keep < n:
            for name, arr in p.arrays.items():
                arr[:n_keep] = arr[keep]
        unpack_rows(np.concatenate(incoming).reshape(-1, width), layout, p, n_keep)
        p.n_local = n_new
        if count_empty and self.comm.min(n_new) == 0:
            self.empty_builds += 1
        return int(leaving.sum())

    # ---- ghosts --------------------------------------------------------------------
    def exchange_ghosts(self, p, radius):
        """Append remote ghosts after the local particles (radius: search radius of each local one)."""
        comm = self.comm
        n = p.n_local
        x = p.pos[:n, 0]
        a, b = self.edges[comm.rank], self.edges[comm.rank + 1]
        # how far past each face of this slab some local support reaches (0 when none does)
        inward = (max(0.0, float(np.max(radius - (x - a)))) if n else 0.0,
                  max(0.0, float(np.max(radius - (b - x)))) if n else 0.0)
        reaches = comm.allgather(inward)
        shifts = (0.0, -self.length, self.length) if self.periodic else (0.0,)
        blocks = []                        # (slots, x shift), rank by rank
        self.send_counts = [0] * comm.size
        for r in range(comm.size):
            if r == comm.rank and not (self.periodic and comm.size == 1):
                continue
            lo_r, hi_r = self.edges[r], self.edges[r + 1]
            for shift in shifts:
                if r == comm.rank and shift == 0.0:
                    continue
                xs = x + shift
                below, above = lo_r - xs, xs - hi_r
                need = (((below > 0) & (below < np.maximum(radius, reaches[r][0])))
                        | ((above > 0) & (above < np.maximum(radius, reaches[r][1])))
                        | ((below <= 0) & (above <= 0)))
                idx = np.nonzero(need)[0]
                if len(idx):
                    blocks.append((idx, shift))
                    self.send_counts[r] += len(idx)
        self.send_index = np.concatenate([idx for idx, _ in blocks] or [np.empty(0, np.int64)])
        self.send_shift = np.concatenate([np.full(len(idx), shift) for idx, shift in blocks] or [np.empty(0)])
        self.recv_counts = [int(c) for c in comm.exchange_counts(self.send_counts)]
        start = p.n_total
        total = sum(self.recv_counts)
        if start + total > p.capacity:
            p.resize(grown_capacity(start + total))
        slots = np.arange(start, start + total)
        p.ghost_src[slots] = slots         # remote ghosts are their own source (refreshed by MPI)
        p.ghost_sign[slots] = 1.0
        p.ghost_offset[slots] = 0.0
        p.n_ghost += total
        self.ghost_start = start
        self.ghost_stop = start + total
        self.refresh(p, GHOST_FIELDS)      # a ghost's other fields are never read

    def refresh(self, p, names):
        """Resend `names` for the ghosts of the last exchange (same particles, same order).

        The rows for every destination are packed side by side into one float64 buffer (a column block
        per field, filled by one gather over the kept send list) and moved by one buffer Alltoallv with
        the sizes the exchange fixed; ids and other integer fields are exact below 2^53."""
        layout = [(name, p.arrays[name].shape[1:], math.prod(p.arrays[name].shape[1:]))
                  for name in p.carried(names)]
        width = sum(w for *_, w in layout)
        if width == 0:          # only empty fields (ASPH's 1D shape response has no components)
            return
        m_send = len(self.send_index)
        send = np.empty((m_send, width))
        col = 0
        for name, _, w in layout:
            send[:, col:col + w] = p.arrays[name][self.send_index].reshape(m_send, w)
            if name == "pos":
                send[:, col] += self.send_shift
            col += w
        recv = self.comm.alltoallv_buffer(send, [c * width for c in self.send_counts],
                                          [c * width for c in self.recv_counts])
        block = recv.reshape(-1, width)
        m = len(block)
        start = self.ghost_start
        col = 0
        for name, shape, w in layout:
            p.arrays[name][start:start + m] = block[:, col:col + w].reshape((m,) + shape)
            col += w

    # ---- load balance ----------------------------------------------------------------
    def imbalance(self, work):
        """max / mean of the per-rank work."""
        totals = self.comm.allgather(float(work))
        mean = sum(totals) / len(totals)
        return max(totals) / mean if mean > 0 else 1.0

    def rebalance(self, p, weights, threshold):
        """Move the inner edges to the weighted x-quantiles when max/mean work exceeds `threshold`
        (hysteresis: balanced enough slabs stay put).  Returns the imbalance measured before."""
        comm = self.comm
        n = p.n_local
        before = self.imbalance(weights[:n].sum())
        if comm.size == 1 or before <= threshold:
            return before
        x = p.pos[:n, 0]
        samples = comm.allgather((x.copy(), weights[:n].copy()))
        xs = np.concatenate([s[0] for s in samples])
        ws = np.concatenate([s[1] for s in samples])
        order = np.argsort(xs, kind="stable")
        cum = np.cumsum(ws[order])
        targets = cum[-1] * np.arange(1, comm.size) / comm.size
        cut = np.searchsorted(cum, targets)
        xo = xs[order]
        inner = 0.5 * (xo[np.clip(cut, 0, len(xo) - 1)] + xo[np.clip(cut + 1, 0, len(xo) - 1)])
        self.edges[1:-1] = np.maximum.accumulate(inner)
        self.rebalances += 1
        return before


def row_layout(p, names=None):
    """(name, trailing shape, dtype, columns) of every field (or of `names`): the columns of a particle row."""
    return [(name, p.arrays[name].shape[1:], p.arrays[name].dtype, math.prod(p.arrays[name].shape[1:]))
            for name in (p.arrays if names is None else names)]


def layout_width(layout):
    return sum(w for *_, w in layout)


def pack_rows(p, idx, layout, shift=0.0):
    """Particles `idx` as float64 rows, bit for bit: float64 as is, int64 reinterpreted (a view of the same
    bits), smaller integers converted (exact); positions shifted by `shift` along x."""
    m = len(idx)
    rows = np.empty((m, layout_width(layout)))
    col = 0
    for name, _, dtype, w in layout:
        values = np.ascontiguousarray(p.arrays[name][idx]).reshape(m, w)
        if dtype == np.float64:
            rows[:, col:col + w] = values
        elif dtype == np.int64:
            rows[:, col:col + w] = values.view(np.float64)
        else:
            rows[:, col:col + w] = values
        if name == "pos" and shift:
            rows[:, col] += shift
        col += w
    return rows


def unpack_rows(rows, layout, p, start):
    """Rows from pack_rows into the slots [start, start + len(rows)) of `p`."""
    m = len(rows)
    col = 0
    for name, shape, dtype, w in layout:
        block = np.ascontiguousarray(rows[:, col:col + w])
        if dtype == np.int64:
            values = block.view(np.int64)
        else:
            values = block.astype(dtype)
        p.arrays[name][start:start + m] = values.reshape((m,) + shape)
        col += w
