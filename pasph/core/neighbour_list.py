"""Verlet-style neighbour list: built out to (1 + skin) x support, reused while valid.

The list holds every pair within max(s_i, s_j) of the search radii at build
time.  It stays complete while, for every particle, its current support plus
twice the largest displacement since the build is inside its build radius:
then no pair that interacts now can be missing.  It is also rebuilt every
`rebuild_every` steps if asked, and after a snapshot (so a restart rebuilds
the same list and continues bit for bit).
"""
import math
from typing import Callable, NamedTuple

import numpy as np

from ..kernels.neighbours import PairBuffers, ghost_rows, neighbour_pairs
from ..kernels.steps import slot_displacements
from .particles import release_freed_memory
from .config import ConfigError

ROUND_OFF = 1e-12   # of the radii: past this the one-gather staleness decision is the exact one


def find_neighbours(pos, n_local, radius, dim, geometry, hint=0, threads=1, buffers=None):
    """neighbour_pairs, with a support too large for the periodic box reported as bad input."""
    try:
        return neighbour_pairs(pos, n_local, radius, dim, geometry.lo, geometry.box, geometry.periodic, hint,
                               threads, buffers)
    except ValueError as exc:
        raise ConfigError("kernel.eta", f"{exc} (or lower kernel.eta)") from None


class PassView(NamedTuple):
    """What a pass over the particles reads besides the particles themselves: their neighbour list, the box
    (`geometry`, the walls of `boundaries`), the communicator, the threads a pass may use, the driver's
    ghost refresh, `refresh(names, mirrored=True)` (remote ghosts first, then the wall mirrors), and
    `active_rows()`, the local slots the pass computes (None: every one; block steps: those whose step ends
    now), asked again after a list build, which may migrate particles."""
    p: object
    nlist: "NeighbourList"
    geometry: object
    boundaries: object
    comm: object
    threads: int
    refresh: Callable
    active_rows: Callable

    @property
    def geometry3(self):
        """(box, periodic) padded to three axes, as the kernels take them."""
        return self.geometry.box3, self.geometry.periodic3


class NeighbourList:
    """`support(particles, n)` gives the kernel support radius of slots [0, n) (kappa h for SPH,
    kappa times the largest axis of H for ASPH)."""

    def __init__(self, skin, rebuild_every, support, decomposition=None, balance_threshold=1.1, threads=1):
        self.skin = skin
        self.threads = threads
        self.rebuild_every = rebuild_every
        self.support = support
        self.decomposition = decomposition      # MPI slabs: migrate, rebalance, remote ghosts at each build
        self.balance_threshold = balance_threshold
        self.imbalance = 1.0
        self.offsets = None
        self.neighbours = None
        self.ghost_index = None     # the list from the ghosts' side (`ghosts_side`), made when first asked
        self.radius = None
        self.usable = None       # the largest support each slot may have now (set by is_stale / build)
        self.pos_at_build = None
        self.steps_since_build = 0
        self.rebuilds = 0
        self.force_rebuild = True
        self.pair_buffers = PairBuffers()

    def build(self, particles, geometry, boundaries, comm):
        """Make the wall ghosts and the list for the current positions and h."""
        particles.clear_ghosts()
        if self.decomposition is not None:
            boundaries.wrap_x(particles.pos[: particles.n_local])     # deferred to the build: Boundaries.apply
            self.rebalance_and_migrate(particles)
        n_loc = particles.n_local
        reach = (1.0 + self.skin) * self.support(particles, n_loc)
        if self.decomposition is not None:
            self.decomposition.exchange_ghosts(particles, reach)
        cutoff = comm.max(float(reach.max()) if n_loc else 0.0)
        for d in range(particles.dim):
            # on N ranks x is split into slabs and its images come as remote ghosts: check the box itself,
            # collectively, so that a run refused on one rank is refused on any number
            if boundaries.periodic[d] and cutoff >= 0.5 * boundaries.box[d]:
                raise ConfigError("kernel.eta", f"a kernel support ({cutoff:.4g}) reaches half the periodic box "
                                  f"along axis {d} ({boundaries.box[d]:.4g}): use more particles or a larger box "
                                  "(or lower kernel.eta)")
        boundaries.add_wall_ghosts(particles, cutoff)
        n = particles.n_total
        self.radius = (1.0 + self.skin) * self.support(particles, n)
        hint = 0 if self.neighbours is None else int(1.1 * len(self.neighbours))
        self.offsets = self.neighbours = None        # the old list goes before the new one is built
        release_freed_memory()
        self.offsets, self.neighbours = find_neighbours(particles.pos[:n], n_loc, self.radius, particles.dim,
                                                        geometry, hint, self.threads, self.pair_buffers)
        self.ghost_index = None
        self.pos_at_build = particles.pos[:n].copy()
        self.usable = self.radius.copy()
        self.steps_since_build = 0
        self.rebuilds += 1
        self.force_rebuild = False

    def ghosts_side(self, n_total):
        """(offsets, rows) of the local rows whose list holds each ghost slot (`kernels.neighbours.ghost_rows`),
        made once per build, when the block steps' wake-up first reads it."""
        if self.ghost_index is None:
            self.ghost_index = ghost_rows(self.offsets, self.neighbours, len(self.offsets) - 1, n_total)
        return self.ghost_index

    def forget(self):
        """Start over as a restart does: the next pass builds a new list, and its rebalance weighs every
        particle alike (no previous list), so that a run continued from a snapshot equals the run that wrote
        it bit for bit on any rank count (the old list's length still sizes the new one's buffers)."""
        self.force_rebuild = True
        self.offsets = None

    def rebalance_and_migrate(self, particles):
        """Work per particle = its neighbour count in the previous list (1 before the first)."""
        n = particles.n_local
        if self.offsets is not None and len(self.offsets) == n + 1:
            weights = np.diff(self.offsets).astype(float) + 1.0
        else:
            weights = np.ones(n)
        self.imbalance = self.decomposition.rebalance(particles, weights, self.balance_threshold)
        self.decomposition.migrate(particles)

    def is_stale(self, particles, geometry, comm):
        """Collective decision: must the list be rebuilt before the next density pass?  Also refreshes
        `usable` for the density pass.  The list stays complete while every slot's support s_i is within
        R_i - d_i - d_max (R the build radii, d the displacements since the build, d_max the largest of all
        ranks'): a pair the list lacks was at least max(R_i, R_j) apart at the build and has closed in by at
        most d_i + d_j since.  One gather of each rank's d_max and margin min(R_i - d_i - s_i) decides it
        unless d_max is within round-off of the margin; then a second collective decides it exactly."""
        if self.force_rebuild or self.offsets is None:
            return True
        if self.rebuild_every > 0 and self.steps_since_build >= self.rebuild_every:
            return True
        n = particles.n_total
        disp = np.empty(n)
        largest = slot_displacements(particles.pos, self.pos_at_build, n, particles.dim,
                                     np.asarray(geometry.box, dtype=float), np.asarray(geometry.periodic), disp)
        room = self.radius - disp
        support = self.support(particles, n)
        margin = float(np.min(room - support)) if n else math.inf
        scale = float(self.radius.max()) if n else 0.0
        columns = comm.allgather_row([largest, margin, scale])
        d_max = columns[:, 0].max()
        self.usable = room - d_max
        margin = columns[:, 1].min()
        slack = ROUND_OFF * max(columns[:, 2].max(), abs(d_max), abs(margin))
        if d_max < margin - slack:
            return False
        if d_max > margin + slack:
            return True
        return not comm.all(not np.any(support > self.usable))
