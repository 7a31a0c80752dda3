"""Exact 2D kinematic flow with shear and vorticity of the paper's test (sec. 4.2).

    v_x = c1 y + c2 x^2 / 2,    v_y = c3 x,

so div v = c2 x and the vorticity dv_y/dx - dv_x/dy = c3 - c1 (paper: c1 = 1,
c2 = 0.5, c3 = 3).  The particle at the origin never moves and sees the
constant gradient [[0, c1], [c3, 0]], so its density stays constant while its
neighbourhood is sheared and rotated.  Trajectories and deformation gradients
F = dx / dx0 are integrated to round-off accuracy; from F follow the exact
density and the exact smoothing tensor that an ASPH H must reproduce.  x and y are measured from the
flow's fixed point (the `rotational_flow2d` scene puts it at its box centre).
"""

import numpy as np

PAPER_C = (1.0, 0.5, 3.0)


def velocity(pos, c=PAPER_C):
    """Velocity (..., 2) at positions pos (..., 2)."""
    c1, c2, c3 = c
    pos = np.asarray(pos)
    x, y = pos[..., 0], pos[..., 1]
    return np.stack([c1 * y + 0.5 * c2 * x * x, c3 * x], axis=-1)


def velocity_gradient(pos, c=PAPER_C):
    """Velocity gradient L[..., a, b] = dv_a / dx_b at positions pos (..., 2)."""
    c1, c2, c3 = c
    x = np.asarray(pos)[..., 0]
    L = np.zeros(x.shape + (2, 2))
    L[..., 0, 0] = c2 * x
    L[..., 0, 1] = c1
    L[..., 1, 0] = c3
    return L


def trajectories(pos0, times, c=PAPER_C, rtol=1e-12):
    """Positions (n_times, N, 2) and deformation gradients F (n_times, N, 2, 2) at `times`.

    Each particle starts at pos0 (N, 2) at t = 0 with F = I and follows
    dx/dt = v(x), dF/dt = L(x) F; all particles form one ODE system,
    integrated with DOP853.  `times` must be non-decreasing, in [0, t_end], t_end > 0.
    """
    pos0 = np.asarray(pos0, dtype=float)
    times = np.asarray(times, dtype=float)
    n = pos0.shape[0]
    if times.ndim != 1 or times[0] < 0.0 or times[-1] <= 0.0 or np.any(np.diff(times) < 0.0):
        raise ValueError("times must be a non-decreasing 1D array in [0, t_end], t_end > 0")

    def rhs(_t, y):
        pos = y[: 2 * n].reshape(n, 2)
        F = y[2 * n :].reshape(n, 2, 2)
        return np.concatenate([velocity(pos, c).ravel(), (velocity_gradient(pos, c) @ F).ravel()])

    y0 = np.concatenate([pos0.ravel(), np.broadcast_to(np.eye(2), (n, 2, 2)).ravel()])
    from scipy.integrate import solve_ivp     # here: SciPy costs every run ~20 MB and a fifth of a second

    sol = solve_ivp(rhs, (0.0, times[-1]), y0, method="DOP853", t_eval=times, rtol=rtol, atol=1e-3 * rtol)
    if not sol.success:
        raise RuntimeError(f"trajectory integration failed: {sol.message}")
    y = sol.y.T
    return y[:, : 2 * n].reshape(-1, n, 2), y[:, 2 * n :].reshape(-1, n, 2, 2)


def density(F, rho0):
    """Density rho0 / det F from continuity (rho0 the density at t = 0)."""
    return rho0 / np.linalg.det(F)


def _spd_sqrt(M):
    """Symmetric positive-definite square root of the SPD matrices M (..., D, D)."""
    w, V = np.linalg.eigh(0.5 * (M + np.swapaxes(M, -1, -2)))
    return (V * np.sqrt(w)[..., None, :]) @ np.swapaxes(V, -1, -2)


def exact_G(G0, F):
    """Inverse smoothing tensor carried by the flow, G = [F^-T G0^2 F^-1]^1/2 (symmetric).

    The metric M = G^T G of a tensor that follows the fluid obeys
    dM/dt = -(L^T M + M L), solved by M = F^-T M0 F^-1; so a material vector
    F r0 keeps its normalised length, |G F r0| = |G0 r0|.  Batched over the
    leading axes of G0 and F (broadcast).
    """
    Finv = np.linalg.inv(F)
    return _spd_sqrt(np.swapaxes(Finv, -1, -2) @ G0 @ G0 @ Finv)


def exact_H(G0, F):
    """Smoothing tensor H = exact_G(G0, F)^-1 = [F H0^2 F^T]^1/2 with H0 = G0^-1."""
    return np.linalg.inv(exact_G(G0, F))


def axis_ratio(G):
    """Largest over smallest eigenvalue of the symmetric tensors G (...), = h_max / h_min."""
    w = np.linalg.eigvalsh(G)
    return w[..., -1] / w[..., 0]
