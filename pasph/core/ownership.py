"""Which rank owns a particle at the start: the slab decomposition along x that the run will use."""
import numpy as np

from ..parallel.decomposition import SlabDecomposition
from .boundaries import Boundaries


def make_decomposition(comm, boundaries, x_range):
    """Slabs along x over the box (periodic) or over the particles' initial x range (walls, open)."""
    return SlabDecomposition(comm, boundaries.lo[0], boundaries.hi[0], boundaries.kinds[0] == "periodic",
                             x_range[0], x_range[1])


def owned(scene, cfg, comm, pos, gas_pos=None):
    """Mask of the particles at `pos` this rank owns at the start: by slab, as the decomposition will
    (whose x range on open boundaries is the gas's: `gas_pos` when `pos` is another species)."""
    if comm.size == 1:
        return np.ones(len(pos), dtype=bool)
    lo, hi = scene.box(cfg)
    boundaries = Boundaries(scene.boundaries(cfg), lo, hi)
    ref = pos if gas_pos is None else gas_pos
    decomposition = make_decomposition(comm, boundaries, (ref[:, 0].min(), ref[:, 0].max()))
    inside = pos.copy()
    boundaries.apply(inside, np.zeros_like(inside))      # the positions the run will start from
    return decomposition.owner(inside[:, 0]) == comm.rank
