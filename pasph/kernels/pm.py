"""Cloud-in-cell (CIC) assignment and interpolation on a window of x-planes of a periodic mesh.

Convention: mesh cell i along axis d covers [lo_d + i dx_d, lo_d + (i + 1) dx_d) and its value
sits at the cell centre.  A particle at x has u = (x - lo) / dx - 1/2, i = floor(u), f = u - i
and gives weight 1 - f to cell i and f to cell i + 1 on every axis (the weights multiply).
Interpolation uses the same weights, so a particle exerts no force on itself.

Arrays are always 3-deep: a window is (n_planes, n1, n2) with n1 = n2 = 1 beyond the problem's
dimension.  Along x a window holds the global planes w0, w0 + 1, ... (the caller wraps them
onto the periodic mesh); the other axes wrap here.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def _axis(x, lo, dx):
    """Lower cell index and CIC fraction of coordinate x on one axis."""
    u = (x - lo) / dx - 0.5
    i = int(math.floor(u))
    return i, u - i


@njit(cache=True)
def cic_plane_range(pos, lo, dx):
    """(lowest, highest) lower x-plane index over the particles (they touch up to highest + 1)."""
    first = 1 << 62
    last = -(1 << 62)
    for p in range(pos.shape[0]):
        i, _ = _axis(pos[p, 0], lo[0], dx[0])
        first = min(first, i)
        last = max(last, i)
    return first, last


@njit(cache=True)
def cic_deposit(pos, mass, lo, dx, w0, window):
    """Add each particle's mass to the 2^dim cells around it in `window` (x-plane w0 at index 0)."""
    dim = pos.shape[1]
    n1 = window.shape[1]
    n2 = window.shape[2]
    for p in range(pos.shape[0]):
        ix, fx = _axis(pos[p, 0], lo[0], dx[0])
        iy, fy, iz, fz = 0, 0.0, 0, 0.0
        if dim > 1:
            iy, fy = _axis(pos[p, 1], lo[1], dx[1])
        if dim > 2:
            iz, fz = _axis(pos[p, 2], lo[2], dx[2])
        for a in range(2):
            wa = mass[p] * (fx if a else 1.0 - fx)
            for b in range(2 if dim > 1 else 1):
                wb = wa * (fy if b else 1.0 - fy)
                jy = (iy + b) % n1
                for c in range(2 if dim > 2 else 1):
                    window[ix - w0 + a, jy, (iz + c) % n2] += wb * (fz if c else 1.0 - fz)


@njit(cache=True)
def cic_interpolate(pos, lo, dx, w0, field):
    """Each particle's CIC average of every component of field (n_comp, n_planes, n1, n2)."""
    dim = pos.shape[1]
    n_comp = field.shape[0]
    n1 = field.shape[2]
    n2 = field.shape[3]
    out = np.zeros((pos.shape[0], n_comp))
    for p in range(pos.shape[0]):
        ix, fx = _axis(pos[p, 0], lo[0], dx[0])
        iy, fy, iz, fz = 0, 0.0, 0, 0.0
        if dim > 1:
            iy, fy = _axis(pos[p, 1], lo[1], dx[1])
        if dim > 2:
            iz, fz = _axis(pos[p, 2], lo[2], dx[2])
        for a in range(2):
            wa = fx if a else 1.0 - fx
            for b in range(2 if dim > 1 else 1):
                wb = wa * (fy if b else 1.0 - fy)
                jy = (iy + b) % n1
                for c in range(2 if dim > 2 else 1):
                    w = wb * (fz if c else 1.0 - fz)
                    jz = (iz + c) % n2
                    for q in range(n_comp):
                        out[p, q] += w * field[q, ix - w0 + a, jy, jz]
    return out
