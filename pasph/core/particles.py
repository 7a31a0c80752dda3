"""Particle data as a structure of arrays.

Slots [0, n_local) hold the particles this rank owns, slots
[n_local, n_local + n_ghost) hold read-only ghost copies (mirror images at
walls now, remote particles later).  Every array has the same leading
capacity; `resize` grows all of them together.  Each ghost records where it
came from (`ghost_src`) and the affine map it went through
(x_g = sign * x_src + offset, v_g = sign * v_src), so refreshing ghost fields
between passes is one vectorised copy.
"""
import ctypes
import ctypes.util

import numpy as np

from .fields import STORE_FIELDS, ghost_fields, optional_fields, owned_by

# name -> (trailing shape as a function of D, dtype), of every declared field (core/fields.py; a physics
# module's fields join when it is imported)
GAS_FIELDS = STORE_FIELDS
# ASPH's tensors and axes and the block steps' ticks: carried only by the runs that read them (`gas_fields`;
# plain SPH in 3D carries 31 numbers per particle instead of 94)
ASPH_FIELDS = owned_by("asph")
BLOCK_FIELDS = ("tick_begin", "tick_end")


def gas_fields(wanted=()):
    """The declared fields without the optional ones that are not `wanted`."""
    optional = optional_fields()
    return {name: spec for name, spec in GAS_FIELDS.items() if name not in optional or name in wanted}


# Collisionless (dark-matter) particles: gravity only, no hydro arrays.
COLLISIONLESS_FIELDS = {name: GAS_FIELDS[name] for name in ("pos", "vel", "acc", "mass", "ids", "vel_half")}

# Fields a ghost copies from its source (vectors are mapped by the ghost's sign, tensors as S T S with
# S = diag(sign)); a ghost holds these and its position, and the kernels read no other.
GHOST_SCALARS = ghost_fields("scalar")
GHOST_VECTORS = ghost_fields("vector")
GHOST_TENSORS = ghost_fields("tensor")
GHOST_FIELDS = ("pos",) + GHOST_SCALARS + GHOST_VECTORS + GHOST_TENSORS


def _malloc_trim():
    """glibc's malloc_trim, or None elsewhere."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


MALLOC_TRIM = _malloc_trim()


def release_freed_memory():
    """Hand the heap pages that freed arrays left behind back to the system.  glibc keeps freed arrays below
    its mmap threshold (up to 32 MB) in the heap: the old store of a resize, the migration and ghost
    buffers and the passes' temporaries would stay resident and add to the list build's peak."""
    if MALLOC_TRIM is not None:
        MALLOC_TRIM(0)


def grown_capacity(needed):
    """Capacity for `needed` slots when the store must grow: 5% headroom (ghost counts move a little from
    build to build; every slot costs all fields, so a larger margin is memory held for nothing)."""
    return int(1.05 * needed) + 64


class Particles:
    """Structure-of-arrays particle store: n_local real particles, then ghosts."""

    def __init__(self, dim, n_local, fields=GAS_FIELDS, capacity=None):
        if dim not in (1, 2, 3):
            raise ValueError(f"dimension must be 1, 2 or 3, not {dim}")
        self.dim = dim
        self.fields = dict(fields)
        self.n_local = int(n_local)
        self.n_ghost = 0
        cap = int(capacity if capacity is not None else max(n_local, 1))
        self.arrays = {}
        for name, (shape, dtype) in self.fields.items():
            self.arrays[name] = np.zeros((cap,) + shape(dim), dtype=dtype)
        self.ghost_src = np.zeros(cap, dtype=np.int64)
        self.ghost_sign = np.ones((cap, dim))
        self.ghost_offset = np.zeros((cap, dim))

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def capacity(self):
        return self.ghost_src.shape[0]

    @property
    def n_total(self):
        return self.n_local + self.n_ghost

    def resize(self, capacity):
        """Grow (never shrink below n_total) every array, keeping contents."""
        capacity = max(int(capacity), self.n_total, 1)
        if capacity == self.capacity:
            return

        def grown(a):
            b = np.zeros((capacity,) + a.shape[1:], dtype=a.dtype)
            n = min(a.shape[0], capacity)
            b[:n] = a[:n]
            return b

        for name in self.arrays:
            self.arrays[name] = grown(self.arrays[name])
        self.ghost_src = grown(self.ghost_src)
        sign = grown(self.ghost_sign)
        sign[self.n_total:] = 1.0
        self.ghost_sign = sign
        self.ghost_offset = grown(self.ghost_offset)

    def optional(self, name):
        """The field, or, where this run does not carry it, an empty array of its shape: the argument of a
        kernel that takes it but in this run never reads it."""
        if name in self.arrays:
            return self.arrays[name]
        shape, dtype = GAS_FIELDS[name]
        return np.zeros((0,) + shape(self.dim), dtype=dtype)

    def carried(self, names):
        """The fields of `names` this store holds (an optional field it does not carry is left out)."""
        missing = [name for name in names if name not in self.arrays and name not in optional_fields()]
        if missing:
            raise KeyError(f"no particle field {missing[0]!r}")
        return [name for name in names if name in self.arrays]

    def local(self, name):
        """View of a field over the local particles only."""
        return self.arrays[name][: self.n_local]

    def clear_ghosts(self):
        self.n_ghost = 0

    def add_ghosts(self, src, sign, offset):
        """Append ghosts of particles `src` (indices < n_total) under x -> sign * x + offset."""
        n_new = len(src)
        if n_new == 0:
            return
        start = self.n_total
        if start + n_new > self.capacity:
            self.resize(grown_capacity(start + n_new))
        stop = start + n_new
        # A ghost of a ghost maps to the original local source, composing the maps.
        root = self.ghost_src[src].copy()
        is_local = src < self.n_local
        root[is_local] = src[is_local]
        prev_sign = np.where(is_local[:, None], 1.0, self.ghost_sign[src])
        prev_off = np.where(is_local[:, None], 0.0, self.ghost_offset[src])
        self.ghost_src[start:stop] = root
        self.ghost_sign[start:stop] = sign * prev_sign
        self.ghost_offset[start:stop] = sign * prev_off + offset
        self.n_ghost += n_new
        self.refresh_ghosts(GHOST_FIELDS, start=start)

    def refresh_ghosts(self, names, start=None, mirrored=True):
        """Copy fields from their sources into the ghost slots [start, n_total): positions, vectors and
        D x D tensors mapped by each wall mirror's signs, other fields (and all, with `mirrored=False`)
        as they are."""
        start = self.n_local if start is None else start
        stop = self.n_total
        if stop <= start:
            return
        src = self.ghost_src[start:stop]
        sign = self.ghost_sign[start:stop]
        for name in self.carried(names):
            a = self.arrays[name]
            if name == "pos":
                a[start:stop] = sign * a[src] + self.ghost_offset[start:stop]
            elif not mirrored:
                a[start:stop] = a[src]
            elif a.ndim == 3:
                a[start:stop] = sign[:, :, None] * a[src] * sign[:, None, :]
            elif a.ndim == 2:
                a[start:stop] = sign * a[src]
            else:
                a[start:stop] = a[src]
