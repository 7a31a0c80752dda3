"""Pairwise antisymmetry of the SPH forces: momentum and energy conserved to round-off."""
import numpy as np
import pytest

from pasph.core.particles import Particles
from pasph.kernels.hydro import (UNHEATED_INVISCID, UNHEATED_LOST, UNHEATED_TO_CLOSER, PairList, aniso_density,
                                 density_h, force_settings, h_solve, hydro_forces)
from pasph.kernels.neighbours import neighbour_pairs
from pasph.kernels.sph_kernel import KAPPA, KERNEL_IDS, kernel_gradient_factor
from pasph.physics.hydro import equation_of_state, force_sums, particle_group, smoothing_group


def evaluate(p, n_local, kid, eta_k, symmetric=False, alpha_u=0.0, gamma=5.0 / 3.0, aniso=False,
             tensor_average=False, want_gradient=2, unheated=0):
    """Neighbours, density, EOS and forces of a periodic unit box, as the driver runs them.

    SPH iterates h; ASPH (aniso) takes the tensors in p.H / p.G / p.det_g as they are."""
    dim, n = p.dim, p.n_total
    per = np.zeros(3, dtype=np.bool_)
    per[:dim] = True
    reach = np.linalg.eigvalsh(p.H[:n])[:, -1] if aniso else p.h[:n]
    radius = KAPPA[kid] * reach * 1.5
    offsets, neighbours = neighbour_pairs(p.pos[:n], n_local, radius, dim, np.zeros(dim), np.ones(dim), per[:dim])
    if aniso:
        aniso_density(p.pos, p.mass, p.G, p.det_g, p.rho, p.moment, n_local, PairList(offsets, neighbours),
                      dim, np.ones(3), per, kid)
    else:
        density_h(p.pos, p.mass, p.h, p.rho, n_local, PairList(offsets, neighbours), radius, dim, np.ones(3), per,
                  kid, h_solve(eta_k, 1e-12, 100, 0.0, np.inf), np.zeros(n_local, np.int8))
    equation_of_state(gamma, p.rho[:n_local], p.u[:n_local], p.pressure[:n_local], p.cs[:n_local])
    settings = force_settings(dim, np.ones(3), per, kid, tensor_average, 2.0, 0.01, symmetric, alpha_u,
                              want_gradient, 0.0, unheated)
    hydro_forces(smoothing_group(p, aniso), particle_group(p), force_sums(p), settings, PairList(offsets, neighbours),
                 n_local)


def set_tensors(p, n, h_axes, angles):
    """H = R diag(h_axes) R^T per particle (2D rotations by `angles`; isotropic if h_axes equal)."""
    dim = p.dim
    for i in range(n):
        if dim == 2:
            c, s = np.cos(angles[i]), np.sin(angles[i])
            rot = np.array([[c, -s], [s, c]])
        else:
            rot = np.eye(dim)
        p.H[i] = rot @ np.diag(h_axes[i]) @ rot.T
        p.G[i] = np.linalg.inv(p.H[i])
        p.det_g[i] = np.linalg.det(p.G[i])


def random_gas(dim, n, seed, kid):
    """A disordered gas with random velocities, masses and temperatures."""
    rng = np.random.default_rng(seed)
    p = Particles(dim, n)
    p.pos[:n] = rng.random((n, dim))
    p.vel[:n] = rng.normal(size=(n, dim))
    p.mass[:n] = rng.uniform(0.5, 1.5, n) / n
    p.u[:n] = rng.uniform(0.5, 2.0, n)
    p.h[:n] = 2.4 / KAPPA[kid] * n ** (-1.0 / dim)
    p.alpha[:n] = 1.0
    p.balsara[:n] = 1.0
    p.heat[:n] = 1.0
    return p


@pytest.mark.parametrize("symmetric", [False, True])
@pytest.mark.parametrize("kernel", sorted(KERNEL_IDS))
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_momentum_and_energy_are_conserved_to_round_off(dim, kernel, symmetric):
    n = {1: 200, 2: 400, 3: 600}[dim]
    kid = KERNEL_IDS[kernel]
    p = random_gas(dim, n, dim, kid)
    evaluate(p, n, kid, 2.4 / KAPPA[kid], symmetric=symmetric, alpha_u=1.0)
    force = p.mass[:n, None] * p.acc[:n]
    assert np.abs(force.sum(axis=0)).max() <= 1e-13 * np.abs(force).sum()
    work = (force * p.vel[:n]).sum(axis=1)
    heating = p.mass[:n] * p.dudt[:n]
    assert abs(work.sum() + heating.sum()) <= 1e-13 * (np.abs(work).sum() + np.abs(heating).sum())


@pytest.mark.parametrize("unheated", [UNHEATED_LOST, UNHEATED_TO_CLOSER, UNHEATED_INVISCID])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_the_caustic_gates_energy_budget_closes(dim, unheated):
    """Half the particles heated: the work, the heating and the dropped heat (`dudt_lost`) sum to zero,
    and the conservative variants drop nothing."""
    n = {1: 200, 2: 400, 3: 600}[dim]
    kid = KERNEL_IDS["cubic_spline"]
    p = random_gas(dim, n, 10 + dim, kid)
    rng = np.random.default_rng(dim)
    p.heat[:n] = rng.integers(0, 2, n)
    p.inversion[:n] = rng.random(n)
    evaluate(p, n, kid, 2.4 / KAPPA[kid], unheated=unheated)
    work = (p.mass[:n, None] * p.acc[:n] * p.vel[:n]).sum(axis=1)
    heating = p.mass[:n] * p.dudt[:n]
    dropped = p.mass[:n] * p.dudt_lost[:n]
    scale = np.abs(work).sum() + np.abs(heating).sum()
    assert abs(work.sum() + heating.sum() + dropped.sum()) <= 1e-13 * scale
    if unheated == UNHEATED_LOST:
        assert dropped.sum() > 1e-3 * scale          # random velocities: many unheated approaching pairs
    else:
        assert np.all(dropped == 0.0)


def test_density_iteration_converges_to_the_h_rho_relation():
    kid = KERNEL_IDS["cubic_spline"]
    p = random_gas(2, 400, 3, kid)
    eta_k = 2.4 / KAPPA[kid]
    evaluate(p, 400, kid, eta_k)
    assert np.allclose(p.h[:400], eta_k * (p.mass[:400] / p.rho[:400]) ** 0.5, rtol=1e-9)


def test_a_uniform_lattice_feels_no_force():
    side = 20
    kid = KERNEL_IDS["wendland_c2"]
    n = side * side
    p = Particles(2, n)
    g = (np.arange(side) + 0.5) / side
    p.pos[:n] = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    p.mass[:n] = 1.0 / n
    p.u[:n] = 1.0
    p.h[:n] = 2 * 1.2348 / KAPPA[kid] / side
    p.alpha[:n] = 1.0
    p.balsara[:n] = 1.0
    evaluate(p, n, kid, 2 * 1.2348 / KAPPA[kid], gamma=1.4)
    assert np.ptp(p.rho[:n]) <= 1e-12 * p.rho[0]
    assert np.abs(p.acc[:n]).max() <= 1e-10 * p.pressure[0] / p.rho[0] * side


def test_kernels_never_write_ghost_slots():
    kid = KERNEL_IDS["cubic_spline"]
    n, n_local = 300, 200
    p = random_gas(2, n, 11, kid)
    p.n_local, p.n_ghost = n_local, n - n_local     # the last 100 act as ghosts
    p.rho[:n] = 1.0
    equation_of_state(1.4, p.rho[:n], p.u[:n], p.pressure[:n], p.cs[:n])
    for name in ("acc", "dudt", "divv", "curlv", "vsig"):
        p.arrays[name][n_local:] = -12345.0
    before = {k: v.copy() for k, v in p.arrays.items()}
    evaluate(p, n_local, kid, 2.4 / KAPPA[kid])
    for name, arr in p.arrays.items():
        assert np.array_equal(arr[n_local:], before[name][n_local:]), name


@pytest.mark.parametrize("tensor_average", [False, True])
@pytest.mark.parametrize("kernel", ["cubic_spline", "wendland_c4"])
def test_asph_conserves_momentum_and_energy_with_stretched_rotated_tensors(kernel, tensor_average):
    kid = KERNEL_IDS[kernel]
    n = 500
    rng = np.random.default_rng(5)
    p = random_gas(2, n, 9, kid)
    base = 2.4 / KAPPA[kid] * n ** -0.5
    axes = base * np.stack([rng.uniform(0.5, 1.0, n), rng.uniform(1.0, 3.0, n)], axis=1)
    set_tensors(p, n, axes, rng.uniform(0, np.pi, n))
    evaluate(p, n, kid, 2.4 / KAPPA[kid], aniso=True, tensor_average=tensor_average, alpha_u=1.0)
    force = p.mass[:n, None] * p.acc[:n]
    assert np.abs(force.sum(axis=0)).max() <= 1e-13 * np.abs(force).sum()
    work = (force * p.vel[:n]).sum(axis=1)
    heating = p.mass[:n] * p.dudt[:n]
    assert abs(work.sum() + heating.sum()) <= 1e-13 * (np.abs(work).sum() + np.abs(heating).sum())


@pytest.mark.parametrize("kernel", sorted(KERNEL_IDS))
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_isotropic_asph_reproduces_sph_to_round_off(dim, kernel):
    """H = h I through the tensor code path gives the SPH density, forces and gradients."""
    kid = KERNEL_IDS[kernel]
    n = {1: 150, 2: 300, 3: 800}[dim]
    sph = random_gas(dim, n, 21, kid)
    evaluate(sph, n, kid, 2.4 / KAPPA[kid], alpha_u=0.5)
    asph = random_gas(dim, n, 21, kid)
    asph.h[:n] = sph.h[:n]              # the converged SPH h, frozen
    set_tensors(asph, n, np.repeat(sph.h[:n, None], dim, axis=1), np.zeros(n))
    evaluate(asph, n, kid, 2.4 / KAPPA[kid], aniso=True, alpha_u=0.5)
    for name in ("rho", "acc", "dudt", "vgrad", "vcorr", "divv", "vsig"):
        a, b = sph.arrays[name][:n], asph.arrays[name][:n]
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(a)), name


def test_corrected_velocity_gradient_is_exact_for_a_linear_flow():
    """L C^-1 recovers dv/dx = A for every particle of a disordered open set, edges included."""
    from pasph.physics.smoothing import ASPHSmoothing

    kid = KERNEL_IDS["cubic_spline"]
    n = 300
    rng = np.random.default_rng(2)
    p = random_gas(2, n, 4, kid)
    A = np.array([[0.3, -1.2], [2.0, -0.7]])
    p.vel[:n] = p.pos[:n] @ A.T
    p.h[:n] = 2.4 / KAPPA[kid] * n ** -0.5
    set_tensors(p, n, p.h[:n, None] * rng.uniform(0.8, 1.4, (n, 2)), rng.uniform(0, np.pi, n))
    per = np.zeros(3, dtype=np.bool_)
    radius = KAPPA[kid] * np.linalg.eigvalsh(p.H[:n])[:, -1] * 1.2
    offsets, neighbours = neighbour_pairs(p.pos[:n], n, radius, 2, np.zeros(2), np.ones(2), per[:2])
    aniso_density(p.pos, p.mass, p.G, p.det_g, p.rho, p.moment, n, PairList(offsets, neighbours), 2, np.ones(3), per,
                  kid)
    equation_of_state(5.0 / 3.0, p.rho[:n], p.u[:n], p.pressure[:n], p.cs[:n])
    settings = force_settings(2, np.ones(3), per, kid, False, 2.0, 0.01, False, 0.0, 2, 0.0, 0)
    hydro_forces(smoothing_group(p, True), particle_group(p), force_sums(p), settings, PairList(offsets, neighbours), n)
    smoothing = ASPHSmoothing.__new__(ASPHSmoothing)
    smoothing.corrected_gradient = True
    corrected = smoothing.velocity_gradient(p, n)
    assert np.abs(corrected - A).max() <= 1e-10
    assert np.abs(p.vgrad[:n] - A).max() > 1e-3      # the plain SPH estimate is not exact


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_skipping_the_gradient_changes_nothing_else(dim):
    """The cheap SPH path (div v and |curl v| only) matches the full-gradient path."""
    kid = KERNEL_IDS["cubic_spline"]
    n = {1: 150, 2: 300, 3: 800}[dim]
    full = random_gas(dim, n, 8, kid)
    evaluate(full, n, kid, 2.4 / KAPPA[kid])
    cheap = random_gas(dim, n, 8, kid)
    evaluate(cheap, n, kid, 2.4 / KAPPA[kid], want_gradient=0)
    for name in ("acc", "dudt", "rho", "vsig"):
        assert np.array_equal(full.arrays[name][:n], cheap.arrays[name][:n]), name
    for name in ("divv", "curlv"):
        a, b = full.arrays[name][:n], cheap.arrays[name][:n]
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a)) + 1e-300, name
    assert np.allclose(np.trace(full.vgrad[:n], axis1=1, axis2=2), full.divv[:n], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kernel", ["gaussian", "cubic_spline", "wendland_c2"])
@pytest.mark.parametrize("aniso", [False, True])
def test_viscosity_length_sets_h_ij_in_mu(kernel, aniso):
    """Two approaching particles in an open 1D box, no pressure: the acceleration is Monaghan's
    -m Pi_ij grad W written out here, with h_ij = visc_length x the mean h (kappa / 2 by default, half
    the support; 1 for the kernel's own h), for SPH and for isotropic ASPH alike."""
    kid = KERNEL_IDS[kernel]
    p = Particles(1, 2)
    p.pos[:2, 0] = (0.45, 0.55)
    p.vel[:2, 0] = (1.0, -1.0)
    p.mass[:2] = 1.0
    p.rho[:2] = (1.0, 1.2)
    p.cs[:2] = (0.7, 0.9)
    p.h[:2] = (0.08, 0.06)
    p.alpha[:2] = 1.0
    p.balsara[:2] = 1.0
    p.heat[:2] = 1.0
    set_tensors(p, 2, np.array([[0.08], [0.06]]), np.zeros(2))
    offsets, neighbours = np.array([0, 1, 2]), np.array([1, 0], dtype=np.int32)
    f_pair = 0.5 * sum(kernel_gradient_factor(kid, 1, 0.1, h) for h in p.h[:2])    # grad W = f (x_i - x_j)
    for length in (None, 1.0):
        factor = 0.5 * KAPPA[kid] if length is None else length
        hij = factor * 0.5 * (p.h[0] + p.h[1])
        vr = (p.pos[0, 0] - p.pos[1, 0]) * (p.vel[0, 0] - p.vel[1, 0])
        mu = hij * vr / (0.01 + 0.01 * hij * hij)
        pi = (-0.8 * mu + 2.0 * mu * mu) / 1.1                 # mean c 0.8, mean rho 1.1
        expected = -1.0 * pi * f_pair * (p.pos[0, 0] - p.pos[1, 0])
        settings = force_settings(1, np.ones(3), np.zeros(3, dtype=np.bool_), kid, False, 2.0, 0.01, False, 0.0, 1,
                                  0.0, 0, visc_length=length)
        hydro_forces(smoothing_group(p, aniso), particle_group(p), force_sums(p), settings,
                     PairList(offsets, neighbours), 2)
        assert p.acc[0, 0] == pytest.approx(expected, rel=1e-12)
        assert p.acc[1, 0] == pytest.approx(-expected, rel=1e-12)


def test_viscosity_length_reaches_the_force_pass(tmp_path):
    """`viscosity.length = kernel` changes a Gaussian run (h_ij = h, not 1.5 h) and leaves a cubic-spline run
    bit for bit alone (its own h is half its support)."""
    import pasph

    def final(kernel, length):
        sim = pasph.Simulation.from_scene("noh2d", sets=["initial.n_side=16", "time.t_end=0.05",
                                                         "output.snapshots=2", f"kernel.name={kernel}",
                                                         f"viscosity.length={length}"])
        sim.run(str(tmp_path / f"{kernel}-{length}"))
        return sim._driver.p.u[: sim._driver.p.n_local].copy()

    assert np.array_equal(final("cubic_spline", "support"), final("cubic_spline", "kernel"))
    assert not np.allclose(final("gaussian", "support"), final("gaussian", "kernel"), rtol=1e-3)
