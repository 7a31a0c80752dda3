"""Distributed real-to-complex FFT of a periodic n^D mesh split into x-planes, and the plane exchange.

Layout.  Rank r owns the x-planes `plane_ranges(n, size)[r]` (numpy.array_split sizes; a rank may
own none when n < size).  2D/3D forward: an r2c transform over the local axes 1..D-1 (the last
axis becomes n//2 + 1 long), an all-to-all transpose after which rank r holds every x for the
columns `columns[r]` of axis 1 (axis 1 is y in 3D, the half-length r2c axis in 2D), then a c2c
transform along x.  The spectrum stays in that layout (axis 0 = kx, all of it); `backward`
retraces the steps.  1D: the mesh is small, so every rank allgathers it and transforms it
whole (redundantly); the spectrum is the full r2c one on every rank.

Transforms are unnormalised both ways (a forward/backward round trip multiplies by n^D): the
caller folds 1/n^D into its multiplier.  pyFFTW plans are built once per object.  Only Comm
methods are used, so on one rank mpi4py is never imported.
"""
import numpy as np

PLANNERS = ("FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE")


def plane_ranges(n, size):
    """(start, stop) of the planes each of `size` ranks owns (numpy.array_split sizes)."""
    q, rem = divmod(n, size)
    starts = [r * q + min(r, rem) for r in range(size + 1)]
    return list(zip(starts[:-1], starts[1:]))


def _plan(in_shape, in_dtype, out_shape, out_dtype, axes, direction, threads, planner):
    import pyfftw        # here, not at import: runs without gravity never load it (~30 MB per rank)

    a = pyfftw.empty_aligned(in_shape, dtype=in_dtype)
    b = pyfftw.empty_aligned(out_shape, dtype=out_dtype)
    return pyfftw.FFTW(a, b, axes=axes, direction=direction, flags=(planner,), threads=threads)


def _run(plan, data):
    plan.input_array[...] = data
    plan.execute()
    return plan.output_array.copy()


class SlabFFT:
    """Forward/backward r2c FFT of the local x-slab of a distributed n^dim mesh (layout: module doc)."""

    def __init__(self, comm, dim, n, threads=1, planner="FFTW_ESTIMATE"):
        self.comm, self.dim, self.n = comm, dim, n
        self.planes = plane_ranges(n, comm.size)
        self.local_planes = self.planes[comm.rank]
        i0, i1 = self.local_planes
        half = n // 2 + 1
        args = (threads, planner)
        if dim == 1:
            self._fwd = _plan((n,), "float64", (half,), "complex128", (0,), "FFTW_FORWARD", *args)
            self._bwd = _plan((half,), "complex128", (n,), "float64", (0,), "FFTW_BACKWARD", *args)
            self.modes = [np.arange(half)]          # integer mode numbers of the (whole) spectrum
            return
        real = (n,) * (dim - 1)
        spec = (n,) * (dim - 2) + (half,)           # local axes 1.. after the r2c transform
        self.columns = plane_ranges(spec[0], comm.size)
        c0, c1 = self.columns[comm.rank]
        self._spec = spec
        self._shape = (n, c1 - c0) + spec[1:]       # shape of the local spectrum
        local_axes = tuple(range(1, dim))
        self._fwd_a = _plan((i1 - i0,) + real, "float64", (i1 - i0,) + spec, "complex128",
                            local_axes, "FFTW_FORWARD", *args)
        self._bwd_a = _plan((i1 - i0,) + spec, "complex128", (i1 - i0,) + real, "float64",
                            local_axes, "FFTW_BACKWARD", *args)
        self._fwd_x = _plan(self._shape, "complex128", self._shape, "complex128", (0,), "FFTW_FORWARD", *args)
        self._bwd_x = _plan(self._shape, "complex128", self._shape, "complex128", (0,), "FFTW_BACKWARD", *args)
        full = np.fft.fftfreq(n, 1.0 / n).round().astype(np.int64)
        axis1 = full if dim == 3 else np.arange(half)
        modes = [full, axis1[c0:c1]] + ([np.arange(half)] if dim == 3 else [])
        # integer mode numbers of the local spectrum, one array per axis, shaped to broadcast
        self.modes = [m.reshape([-1 if a == d else 1 for a in range(dim)]) for d, m in enumerate(modes)]

    def forward(self, local):
        """Spectrum (in this rank's layout) of the mesh whose local x-planes are `local` (real)."""
        if self.dim == 1:
            return _run(self._fwd, np.concatenate(self.comm.allgather(np.asarray(local, dtype=np.float64))))
        a = _run(self._fwd_a, local)
        blocks = [np.ascontiguousarray(a[:, c0:c1]).view(np.float64).ravel() for c0, c1 in self.columns]
        rest = int(np.prod(self._shape[1:]))
        got = self.comm.alltoallv(blocks, [2 * (i1 - i0) * rest for i0, i1 in self.planes])
        cols = np.empty(self._shape, dtype=np.complex128)
        for (i0, i1), data in zip(self.planes, got):
            cols[i0:i1] = data.view(np.complex128).reshape((i1 - i0,) + self._shape[1:])
        return _run(self._fwd_x, cols)

    def backward(self, spectrum):
        """Local x-planes (real) of the inverse transform of a spectrum in this rank's layout."""
        i0, i1 = self.local_planes
        if self.dim == 1:
            return _run(self._bwd, spectrum)[i0:i1]
        b = _run(self._bwd_x, spectrum)
        blocks = [b[j0:j1].view(np.float64).ravel() for j0, j1 in self.planes]
        rest = int(np.prod(self._shape[2:]))
        got = self.comm.alltoallv(blocks, [2 * (i1 - i0) * (c1 - c0) * rest for c0, c1 in self.columns])
        a = np.empty((i1 - i0,) + self._spec, dtype=np.complex128)
        for (c0, c1), data in zip(self.columns, got):
            a[:, c0:c1] = data.view(np.complex128).reshape((i1 - i0, c1 - c0) + self._shape[2:])
        return _run(self._bwd_a, a)


class PlaneExchange:
    """Moves a window of x-planes (global planes w0 .. w0 + nw - 1, taken mod n) to and from their owners.

    Every rank states its window (one allgather), so each knows which of its planes go where
    and what it receives; the data then moves in one buffer all-to-all each way."""

    def __init__(self, comm, planes, w0, nw):
        self.comm = comm
        n = planes[-1][1]
        ends = np.array([stop for _, stop in planes])
        i0, i1 = planes[comm.rank]
        self.n_local = i1 - i0
        self.nw = nw

        def owners(first, count):
            g = (first + np.arange(count)) % n
            return g, np.searchsorted(ends, g, side="right")

        _, own = owners(w0, nw)
        self._mine = [np.nonzero(own == r)[0] for r in range(comm.size)]   # my window slots, per owner
        self._theirs = []                                                   # my local planes, per sender
        for first, count in comm.allgather((w0, nw)):
            g, own = owners(first, count)
            self._theirs.append(g[own == comm.rank] - i0)

    def to_owners(self, window):
        """Sum every rank's window (nw, *plane) onto the owners: this rank's planes (n_local, *plane)."""
        plane = window.shape[1:]
        size = int(np.prod(plane))
        got = self.comm.alltoallv([window[idx].ravel() for idx in self._mine],
                                  [len(t) * size for t in self._theirs])
        out = np.zeros((self.n_local,) + plane)
        for t, data in zip(self._theirs, got):
            np.add.at(out, t, data.reshape((len(t),) + plane))
        return out

    def from_owners(self, local):
        """The window (n_comp, nw, *plane) of a field whose local planes are local (n_comp, n_local, *plane)."""
        n_comp, plane = local.shape[0], local.shape[2:]
        size = n_comp * int(np.prod(plane))
        got = self.comm.alltoallv([local[:, t].ravel() for t in self._theirs],
                                  [len(idx) * size for idx in self._mine])
        window = np.empty((n_comp, self.nw) + plane)
        for idx, data in zip(self._mine, got):
            window[:, idx] = data.reshape((n_comp, len(idx)) + plane)
        return window
