"""Reflecting walls by mirror ghosts, and the periodic wrap of positions."""
import numpy as np

from pasph.core.boundaries import Boundaries
from pasph.core.particles import Particles
from pasph.kernels.hydro import PairList, density_h, h_solve
from pasph.kernels.neighbours import neighbour_pairs
from pasph.kernels.sph_kernel import KAPPA, KERNEL_IDS


def test_mirror_ghosts_make_a_walled_lattice_uniform_up_to_the_corners():
    side = 16
    kid = KERNEL_IDS["cubic_spline"]
    g = (np.arange(side) + 0.5) / side
    n = side * side
    p = Particles(2, n)
    p.pos[:n] = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    p.mass[:n] = 1.0 / n
    p.h[:n] = 2 * 1.3 / KAPPA[kid] / side
    walls = Boundaries(("reflecting", "reflecting"), [0, 0], [1, 1])
    walls.add_wall_ghosts(p, cutoff=KAPPA[kid] * p.h[0] * 1.2)
    # edges: 4 strips of 3 rows, corners: 4 blocks of 3 x 3
    assert p.n_ghost == 4 * 3 * side + 4 * 9
    ghost_pos = p.pos[n:p.n_total]
    assert np.all(np.any((ghost_pos < 0) | (ghost_pos > 1), axis=1))
    radius = np.full(p.n_total, KAPPA[kid] * p.h[0] * 1.2)
    per = np.zeros(3, dtype=np.bool_)
    offsets, neighbours = neighbour_pairs(p.pos[:p.n_total], n, radius, 2, np.zeros(2), np.ones(2), per[:2])
    density_h(p.pos, p.mass, p.h, p.rho, n, PairList(offsets, neighbours), radius, 2, np.ones(3), per, kid,
              h_solve(2 * 1.3 / KAPPA[kid], 1e-12, 100, 0.0, np.inf), np.zeros(n, np.int8))
    assert np.ptp(p.rho[:n]) <= 1e-10 * p.rho[0]


def test_ghost_velocities_are_mirrored_and_refresh_from_their_source():
    p = Particles(2, 1)
    p.pos[0] = [0.05, 0.5]
    p.vel[0] = [-1.0, 2.0]
    p.h[0] = 0.1
    Boundaries(("reflecting", "periodic"), [0, 0], [1, 1]).add_wall_ghosts(p, cutoff=0.2)
    assert p.n_ghost == 1
    assert np.allclose(p.pos[1], [-0.05, 0.5]) and np.allclose(p.vel[1], [1.0, 2.0])
    p.pos[0] = [0.07, 0.6]
    p.vel[0] = [3.0, -1.0]
    p.refresh_ghosts(["pos", "vel"])
    assert np.allclose(p.pos[1], [-0.07, 0.6]) and np.allclose(p.vel[1], [-3.0, -1.0])


def test_apply_wraps_periodic_axes_and_reflects_walls():
    pos = np.array([[1.25, -0.1], [-0.25, 1.05]])
    vel = np.array([[1.0, -2.0], [-1.0, 3.0]])
    Boundaries(("periodic", "reflecting"), [0, 0], [1, 1]).apply(pos, vel)
    assert np.allclose(pos, [[0.25, 0.1], [0.75, 0.95]])
    assert np.allclose(vel, [[1.0, 2.0], [-1.0, -3.0]])
