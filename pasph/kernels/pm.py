"""Cloud-in-cell (CIC, order 2) and triangular-shaped-cloud (TSC, order 3) assignment and
interpolation on a window of x-planes of a periodic mesh.

Convention: mesh cell i along axis d covers [lo_d + i dx_d, lo_d + (i + 1) dx_d) and its value
sits at the cell centre.  A particle at x has u = (x - lo) / dx - 1/2.  CIC: i = floor(u),
f = u - i, weights 1 - f and f on cells i, i + 1.  TSC: i = round(u), f = u - i in [-1/2, 1/2],
weights (1/2 - f)^2 / 2, 3/4 - f^2, (1/2 + f)^2 / 2 on cells i - 1, i, i + 1.  The weights of the
axes multiply.  Interpolation uses the same weights, so a particle exerts no force on itself.

Arrays are always 3-deep: a window is (n_planes, n1, n2) with n1 = n2 = 1 beyond the problem's
dimension.  Along x a window holds the global planes w0, w0 + 1, ... (the caller wraps them
onto the periodic mesh); the other axes wrap here.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def _axis(x, lo, dx, order, w):
    """First cell index of the stencil of coordinate x on one axis; its `order` weights go in w."""
    u = (x - lo) / dx - 0.5
    if order == 2:
        i = int(math.floor(u))
        f = u - i
        w[0] = 1.0 - f
        w[1] = f
        return i
    i = int(math.floor(u + 0.5))
    f = u - i
    w[0] = 0.5 * (0.5 - f) ** 2
    w[1] = 0.75 - f * f
    w[2] = 0.5 * (0.5 + f) ** 2
    return i - 1


@njit(cache=True)
def plane_range(pos, lo, dx, order):
    """(lowest, highest) x-plane index that the particles' stencils touch."""
    first = 1 << 62
    last = -(1 << 62)
    w = np.empty(3)
    for p in range(pos.shape[0]):
        i = _axis(pos[p, 0], lo[0], dx[0], order, w)
        first = min(first, i)
        last = max(last, i + order - 1)
    return first, last


@njit(cache=True)
def _stencil(pos, lo, dx, order, w0, wx, wy, wz):
    """First window cell (x relative to plane w0, y, z) of one particle's stencil; weights into wx, wy, wz
    (wy, wz stay 1 beyond the problem's dimension)."""
    dim = pos.shape[0]
    ix = _axis(pos[0], lo[0], dx[0], order, wx) - w0
    iy, iz = 0, 0
    if dim > 1:
        iy = _axis(pos[1], lo[1], dx[1], order, wy)
    if dim > 2:
        iz = _axis(pos[2], lo[2], dx[2], order, wz)
    return ix, iy, iz


@njit(cache=True)
def deposit(pos, mass, lo, dx, order, w0, window):
    """Add each particle's mass to the order^dim cells around it in `window` (x-plane w0 at index 0)."""
    dim = pos.shape[1]
    n1 = window.shape[1]
    n2 = window.shape[2]
    wx = np.empty(3)
    wy = np.ones(3)
    wz = np.ones(3)
    ny = order if dim > 1 else 1
    nz = order if dim > 2 else 1
    for p in range(pos.shape[0]):
        ix, iy, iz = _stencil(pos[p], lo, dx, order, w0, wx, wy, wz)
        for a in range(order):
            wa = mass[p] * wx[a]
            for b in range(ny):
                wb = wa * wy[b]
                jy = (iy + b) % n1
                for c in range(nz):
                    window[ix + a, jy, (iz + c) % n2] += wb * wz[c]


@njit(cache=True)
def interpolate(pos, lo, dx, order, w0, field):
    """Each particle's average, with `deposit`'s weights, of every component of field (n_comp, n_planes, n1, n2)."""
    dim = pos.shape[1]
    n_comp = field.shape[0]
    n1 = field.shape[2]
    n2 = field.shape[3]
    out = np.zeros((pos.shape[0], n_comp))
    wx = np.empty(3)
    wy = np.ones(3)
    wz = np.ones(3)
    ny = order if dim > 1 else 1
    nz = order if dim > 2 else 1
    for p in range(pos.shape[0]):
        ix, iy, iz = _stencil(pos[p], lo, dx, order, w0, wx, wy, wz)
        for a in range(order):
            for b in range(ny):
                wb = wx[a] * wy[b]
                jy = (iy + b) % n1
                for c in range(nz):
                    w = wb * wz[c]
                    jz = (iz + c) % n2
                    for q in range(n_comp):
                        out[p, q] += w * field[q, ix + a, jy, jz]
    return out
