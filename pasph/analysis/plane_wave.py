"""Exact growing-mode plane wave (Zel'dovich solution) of the paper's 1D kinematic test (sec. 4.1).

A mass element with Lagrangian (unperturbed, comoving) coordinate q sits at

    x(q, A) = q - A sin(kq) / k,        k = 2 pi / wavelength,

where A = delta(t) = a / a_c is the growth variable of the growing mode in an
Einstein-de Sitter universe.  The map q -> x is monotonic for A < 1; at A = 1
a caustic forms at x = q = 0 (q and x are measured from there: the `plane_wave1d` scenes
put it at their box centre).  Everything follows from dx/dq = 1 - A cos(kq):
density from mass conservation, pressure from the adiabatic law, the pressure
force and the velocity gradient by the chain rule d/dx = (1 / (dx/dq)) d/dq.
The solution is exact until the caustic, however nonlinear the amplitude.

All functions broadcast over q and A.  Rates are taken with respect to A (see
`velocity`): a kinematic test may use A as its time variable, since converting
every rate to t multiplies it by the same dA/dt.
"""

import numpy as np


def _phase(q, A, wavelength):
    """k, cos(kq) and sin(kq), broadcast against A."""
    k = 2.0 * np.pi / wavelength
    kq, A = np.broadcast_arrays(k * np.asarray(q), np.asarray(A))
    return k, np.cos(kq), np.sin(kq), A


def positions(q, A, wavelength=1.0):
    """Comoving position x = q - A sin(kq) / k of the element with Lagrangian coordinate q."""
    k, _, s, A = _phase(q, A, wavelength)
    return np.asarray(q) - A * s / k


def density(q, A, rho_mean, wavelength=1.0):
    """Comoving density rho_mean / (1 - A cos kq), from rho dx = rho_mean dq."""
    _, c, _, A = _phase(q, A, wavelength)
    return rho_mean / (1.0 - A * c)


def velocity(q, A, wavelength=1.0):
    """Velocity in the A time variable, dx/dA = -sin(kq) / k (the same at every A).

    The comoving peculiar velocity is dx/dt = (dx/dA) dA/dt, the proper one
    a dx/dt; in EdS (a ~ t^2/3, a0 = 1) the latter is -H0 a^1/2 / a_c sin(kq)/k,
    the paper's eq. 7.  A kinematic test may run in A because every rate
    (dx/dA, dv/dx, dh/dA) differs from its t-rate by the same factor dA/dt.
    """
    k, _, s, _ = _phase(q, A, wavelength)
    return -s / k


def velocity_gradient(q, A, wavelength=1.0):
    """d(dx/dA)/dx = -cos(kq) / (1 - A cos kq), the rate that drives h along x."""
    _, c, _, A = _phase(q, A, wavelength)
    return -c / (1.0 - A * c)


def pressure(q, A, rho_mean, P_mean, gamma=5.0 / 3.0, wavelength=1.0):
    """Adiabatic pressure P_mean (rho / rho_mean)^gamma (paper eq. 8), P_mean the mean-state pressure at A."""
    return P_mean * (density(q, A, rho_mean, wavelength) / rho_mean) ** gamma


def pressure_force(q, A, rho_mean, P_mean, gamma=5.0 / 3.0, wavelength=1.0):
    """Pressure acceleration F_p = -(1/rho) dP/dx (paper eq. 9).

    With D = 1 - A cos kq = dx/dq, P = P_mean D^-gamma and rho = rho_mean / D:
    dP/dq = -gamma P_mean D^-(gamma+1) A k sin kq and dP/dx = (dP/dq) / D, so

        F_p = -(D / rho_mean) dP/dq / D = gamma (P_mean / rho_mean) A k sin(kq) D^-(gamma+1).
    """
    k, c, s, A = _phase(q, A, wavelength)
    return gamma * (P_mean / rho_mean) * A * k * s * (1.0 - A * c) ** (-(gamma + 1.0))


def lagrangian_coordinate(x, A, wavelength=1.0, tol=1e-13, max_iter=200):
    """Invert x(q, A) for q (|A| < 1, where the map is monotonic), to |dq| <= tol * wavelength.

    Periodicity x(q + wavelength) = x(q) + wavelength brings x into the
    principal cell [-wavelength/2, wavelength/2), where q lies in the same cell.
    Newton's method is safeguarded by bisection on that bracket, because near
    the caustic (A -> 1, q -> 0) dx/dq -> 0 and a bare Newton step overshoots.
    """
    x, A = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(A, dtype=float))
    if np.any(np.abs(A) >= 1.0):
        raise ValueError("lagrangian_coordinate needs |A| < 1 (x(q) is not invertible at or past the caustic)")
    k = 2.0 * np.pi / wavelength
    cell = np.floor(x / wavelength + 0.5)
    xr = x - cell * wavelength
    lo = np.full(x.shape, -0.5 * wavelength)
    hi = np.full(x.shape, 0.5 * wavelength)
    q = xr.copy()
    for _ in range(max_iter):
        f = q - A * np.sin(k * q) / k - xr
        below = f < 0.0
        lo = np.where(below, q, lo)
        hi = np.where(below, hi, q)
        newton = q - f / (1.0 - A * np.cos(k * q))
        inside = (newton > lo) & (newton < hi)
        q_new = np.where(inside, newton, 0.5 * (lo + hi))
        step = np.abs(q_new - q)
        q = q_new
        if np.all(step <= tol * wavelength):
            return q + cell * wavelength
    raise RuntimeError("lagrangian_coordinate did not converge")


def exact_h_ratio(q, A, A0, wavelength=1.0):
    """h(A) / h(A0) along x for a smoothing tensor that follows the flow exactly.

    The axis along x stretches with the element's length dx/dq = 1 - A cos kq,
    i.e. dh/dA = h * velocity_gradient, so the ratio is (1 - A cos kq) / (1 - A0 cos kq).
    """
    _, c, _, A = _phase(q, A, wavelength)
    return (1.0 - A * c) / (1.0 - A0 * c)
