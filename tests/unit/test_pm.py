"""PM gravity on one rank: single Fourier modes, two-body forces against exact periodic ones
(Ewald sums in 2D and 3D, the sheet formula in 1D) for CIC and for TSC with interlacing,
momentum, no self-force, bad input."""
import itertools
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.special import erfc

from pasph.kernels.pm import deposit, plane_range
from pasph.parallel.comm import Comm
from pasph.physics.gravity import PMGravity

SERIAL = Comm(None)


# ---- exact periodic accelerations (G = 1, unit mass at the origin, with the neutralising background) ----
def _fourier_part(r, box, alpha, n_k):
    """-(4 pi / V) sum_k k exp(-k^2 / 4 alpha^2) / k^2 sin(k . r): the long-range half of an Ewald sum."""
    dim = r.shape[1]
    ks = np.array([m for m in itertools.product(range(-n_k, n_k + 1), repeat=dim) if any(m)]) * 2 * math.pi / box
    k2 = (ks ** 2).sum(1)
    return -4 * math.pi / box ** dim * (np.sin(r @ ks.T) * np.exp(-k2 / (4 * alpha ** 2)) / k2) @ ks


def ewald_3d(r, box, n_real=3, n_k=8):
    """Periodic 1/r^2 force: sum over images of (erfc(a r) + 2 a r / sqrt(pi) exp(-a^2 r^2)) r / r^3 + Fourier part."""
    alpha = 2.0 / box
    acc = _fourier_part(r, box, alpha, n_k)
    for image in itertools.product(range(-n_real, n_real + 1), repeat=3):
        rn = r + box * np.array(image)
        d = np.linalg.norm(rn, axis=1)[:, None]
        acc -= (erfc(alpha * d) + 2 * alpha * d / math.sqrt(math.pi) * np.exp(-(alpha * d) ** 2)) * rn / d ** 3
    return acc


def ewald_2d(r, box, n_real=3, n_k=8):
    """Periodic 2D force (potential 2 ln r): sum over images of 2 exp(-a^2 r^2) r / r^2 + Fourier part."""
    alpha = 2.0 / box
    acc = _fourier_part(r, box, alpha, n_k)
    for image in itertools.product(range(-n_real, n_real + 1), repeat=2):
        rn = r + box * np.array(image)
        d2 = (rn ** 2).sum(1)[:, None]
        acc -= 2 * np.exp(-alpha ** 2 * d2) * rn / d2
    return acc


def sheets_1d(x, box):
    """Periodic force between two sheets: -2 pi (sign(x) - 2 x / L)."""
    return -2 * math.pi * (np.sign(x) - 2 * x / box)


def test_ewald_sums_are_converged_and_newtonian_up_close():
    r3 = np.array([[0.03, -0.02, 0.01], [0.3, 0.1, -0.2]])
    assert np.abs(ewald_3d(r3, 1.0) - ewald_3d(r3, 1.0, 5, 12)).max() < 1e-10
    near = r3[:1]
    newton = -near / np.linalg.norm(near) ** 3 + 4 * math.pi / 3 * near      # + the background's pull
    assert np.abs(ewald_3d(near, 1.0) - newton).max() < 1e-5 * np.abs(newton).max()
    r2 = np.array([[0.01, 0.02], [0.3, -0.1]])
    assert np.abs(ewald_2d(r2, 1.0) - ewald_2d(r2, 1.0, 5, 12)).max() < 1e-10
    newton = -2 * r2[:1] / (r2[:1] ** 2).sum() + 2 * math.pi * r2[:1]
    assert np.abs(ewald_2d(r2[:1], 1.0) - newton).max() < 1e-5 * np.abs(newton).max()


# ---- 1. single Fourier mode through the spectral path -------------------------------------------------------
@pytest.mark.parametrize("dim, n, mode", [(1, 32, (3,)), (1, 33, (16,)), (2, 33, (2, 1)), (2, 32, (16, -3)),
                                          (3, 16, (1, 2, 3)), (3, 17, (0, -1, 4))])
def test_single_mode_potential(dim, n, mode):
    lo, size = np.array([-0.2, 0.1, 0.3])[:dim], np.array([1.0, 1.3, 0.7])[:dim]
    g = PMGravity(SERIAL, dim, n, lo, size, G=0.8)
    centres = [lo[d] + (np.arange(n) + 0.5) * size[d] / n for d in range(dim)]
    x = np.meshgrid(*centres, indexing="ij")
    k = 2 * math.pi * np.array(mode) / size
    phase = sum(k[d] * x[d] for d in range(dim))
    phi = g.potential_from_density(2.0 + 0.3 * np.cos(phase))
    exact = -4 * math.pi * 0.8 * 0.3 * np.cos(phase) / (k @ k)
    assert np.abs(phi - exact).max() <= 1e-10 * np.abs(exact).max()


# ---- 2. two bodies against the exact periodic force ---------------------------------------------------------
def _relative_errors(g, reference, seps, dirs, sources):
    """|a_PM - a_exact| / |a_exact| of zero-mass tracers at seps (cells) x dirs from a unit mass at each source."""
    r = (seps[:, None, None] * dirs[None] * g.dx).reshape(-1, g.dim)
    exact = reference(r, 1.0)
    errors = []
    for src in sources:
        acc = g.accelerations([(src[None], np.ones(1)), (src + r, np.zeros(len(r)))])[1]
        errors.append((np.linalg.norm(acc - exact, axis=1) / np.linalg.norm(exact, axis=1)).reshape(len(seps), -1))
    return np.concatenate(errors, axis=1)          # (separation, direction x source)


def _directions(dim, n_random, rng):
    fixed = {2: [[1, 0], [0, 1], [1, 1], [2, -1]],
             3: [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 1, 1], [1, -2, 0.5]]}
    dirs = np.vstack([fixed[dim], rng.normal(size=(n_random, dim))])
    return dirs / np.linalg.norm(dirs, axis=1)[:, None]


def _sources(dim, n, rng):
    """A mesh node, a point midway between nodes, and random points (on a 1-box)."""
    return [np.full(dim, 0.5 + 0.5 / n), np.full(dim, 0.5)] + list(rng.random((4, dim)))


def _report(label, seps, errors):
    print(f"\n{label}: separation (cells) -> max / rms relative error (%)")
    for s, e in zip(seps, errors):
        print(f"  {s:6.2f}  {100 * e.max():7.2f}  {100 * np.sqrt((e ** 2).mean()):7.2f}")


N_MESH = 32
SEPS = np.array([2.0, 3.0, 4.0, 6.0, 8.0, N_MESH / 3])


def test_two_body_force_3d_matches_ewald():
    rng = np.random.default_rng(11)
    dirs, sources = _directions(3, 12, rng), _sources(3, N_MESH, rng)
    err = {}
    for deconvolve in (True, False):
        g = PMGravity(SERIAL, 3, N_MESH, np.zeros(3), np.ones(3), G=1.0, deconvolve=deconvolve)
        err[deconvolve] = _relative_errors(g, ewald_3d, SEPS, dirs, sources)
        _report(f"3D, {N_MESH}^3, deconvolve={deconvolve}", SEPS, err[deconvolve])
    far = SEPS >= 6
    on = err[True]
    rms = {key: np.sqrt((e ** 2).mean(axis=1)) for key, e in err.items()}
    assert on[far].max() <= 0.035 and on[-1].max() <= 0.015 and rms[True][far].max() <= 0.01
    assert on[SEPS == 4].max() <= 0.08 and on[0].max() <= 0.25        # mesh-scale softening, bounded
    assert err[False][far].max() > 1.15 * on[far].max() and rms[False][0] > 2 * rms[True][0]   # deconvolution pays


def test_two_body_force_2d_matches_ewald():
    rng = np.random.default_rng(12)
    dirs, sources = _directions(2, 12, rng), _sources(2, N_MESH, rng)
    g = PMGravity(SERIAL, 2, N_MESH, np.zeros(2), np.ones(2), G=1.0)
    err = _relative_errors(g, ewald_2d, SEPS, dirs, sources)
    _report(f"2D, {N_MESH}^2, deconvolve=True", SEPS, err)
    assert err[SEPS >= 6].max() <= 0.015 and err[SEPS >= 4].max() <= 0.03 and err[0].max() <= 0.1


def test_two_sheets_1d_match_the_exact_force():
    rng = np.random.default_rng(13)
    g = PMGravity(SERIAL, 1, N_MESH, np.zeros(1), np.ones(1), G=1.0)
    dirs = np.array([[1.0], [-1.0]])
    err = _relative_errors(g, sheets_1d, SEPS, dirs, _sources(1, N_MESH, rng))
    _report(f"1D, {N_MESH} cells, deconvolve=True", SEPS, err)
    assert err[0].max() <= 0.025 and err[1:].max() <= 0.01


# TSC with interlacing on a 3.5-cell S2 target: the most accurate option beyond 3 cells (measured on 32^3
# in 3D: max 0.37 / 0.22 / 0.10 / 0.07 / 0.08% at 3 / 4 / 6 / 8 / 10.7 cells; 18% at 2 cells, inside the target)
BEST = dict(assignment="tsc", interlace=True, softening_cells=3.5)


@pytest.mark.parametrize("dim, reference, seed, bounds", [
    (3, ewald_3d, 11, (0.2, 0.005, 0.003, 0.0015)), (2, ewald_2d, 12, (0.1, 0.0025, 0.001, 0.0005))])
def test_two_body_force_tsc_interlaced_matches_ewald_and_beats_cic(dim, reference, seed, bounds):
    rng = np.random.default_rng(seed)
    dirs, sources = _directions(dim, 12, rng), _sources(dim, N_MESH, rng)
    best = PMGravity(SERIAL, dim, N_MESH, np.zeros(dim), np.ones(dim), G=1.0, **BEST)
    err = _relative_errors(best, reference, SEPS, dirs, sources)
    _report(f"{dim}D, {N_MESH}^{dim}, {BEST}", SEPS, err)
    cic = _relative_errors(PMGravity(SERIAL, dim, N_MESH, np.zeros(dim), np.ones(dim), G=1.0),
                           reference, SEPS, dirs, sources)
    at_two, beyond_three, beyond_four, far = bounds
    assert err[0].max() <= at_two and err[SEPS >= 3].max() <= beyond_three
    assert err[SEPS >= 4].max() <= beyond_four and err[SEPS >= 6].max() <= far
    assert np.all(cic[SEPS >= 3].max(axis=1) > 5 * err[SEPS >= 3].max(axis=1))


def test_two_sheets_1d_tsc_interlaced():
    g = PMGravity(SERIAL, 1, N_MESH, np.zeros(1), np.ones(1), G=1.0, **BEST)
    sources = _sources(1, N_MESH, np.random.default_rng(13))
    err = _relative_errors(g, sheets_1d, SEPS, np.array([[1.0], [-1.0]]), sources)
    _report(f"1D, {N_MESH} cells, {BEST}", SEPS, err)
    assert err[0].max() <= 0.03 and err[1:].max() <= 0.001


# ---- 3. momentum, self-force, periodicity, mass ---------------------------------------------------------------
OPTIONS = [dict(), dict(assignment="tsc"), dict(interlace=True), BEST]


@pytest.mark.parametrize("options", OPTIONS)
@pytest.mark.parametrize("dim, n", [(1, 33), (2, 32), (3, 17)])
def test_total_momentum_and_self_force_vanish(dim, n, options):
    rng = np.random.default_rng(dim)
    size = np.array([1.0, 1.3, 0.8])[:dim]
    g = PMGravity(SERIAL, dim, n, np.zeros(dim), size, G=1.0, **options)
    species = [(rng.random((300, dim)) * size, rng.uniform(0.5, 1.5, 300)),
               (rng.random((100, dim)) * size, rng.uniform(0.1, 0.2, 100))]
    accs = g.accelerations(species)
    momentum = sum((m[:, None] * a).sum(0) for (_, m), a in zip(species, accs))
    scale = sum((m[:, None] * np.abs(a)).sum(0) for (_, m), a in zip(species, accs))
    assert np.all(np.abs(momentum) <= 1e-13 * scale)
    for p in rng.random((5, dim)) * size:
        alone, = g.accelerations([(p[None], np.ones(1))])
        assert np.abs(alone).max() <= 1e-12 / g.dx.min() ** (dim - 1)


@pytest.mark.parametrize("options", OPTIONS)
def test_positions_outside_the_box_are_periodic_images(options):
    rng = np.random.default_rng(5)
    g = PMGravity(SERIAL, 2, 16, np.array([0.5, -1.0]), np.array([2.0, 1.0]), G=1.0, **options)
    pos, mass = 0.5 + rng.random((50, 2)) * [2.0, 1.0] - [0.0, 1.0], rng.random(50)
    shifted = pos + np.array([2.0, 1.0]) * rng.integers(-2, 3, (50, 2))
    a, = g.accelerations([(pos, mass)])
    b, = g.accelerations([(shifted, mass)])
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


@pytest.mark.parametrize("order", [2, 3])
def test_deposit_conserves_mass_across_the_seam(order):
    rng = np.random.default_rng(6)
    pos = rng.random((200, 3)) * [1.0, 1.0, 1.0]
    mass = rng.random(200)
    dx = np.full(3, 1.0 / 8)
    first, last = plane_range(pos, np.zeros(3), dx, order)
    assert (first, last) == (-1, 8)          # CIC and TSC both spill one plane past each end of the mesh
    window = np.zeros((last - first + 1, 8, 8))
    deposit(pos, mass, np.zeros(3), dx, order, first, window)
    assert window.sum() == pytest.approx(mass.sum(), rel=1e-14)


def test_tsc_stencil_spans_three_planes_with_quadratic_weights():
    dx, lo = np.ones(1), np.zeros(1)
    for x, planes, weights in [(2.5, (1, 3), [0.125, 0.75, 0.125]), (2.9, (1, 3), [0.005, 0.59, 0.405]),
                               (3.1, (2, 4), [0.405, 0.59, 0.005])]:
        assert plane_range(np.array([[x]]), lo, dx, 3) == planes
        window = np.zeros((5, 1, 1))
        deposit(np.array([[x]]), np.ones(1), lo, dx, 3, 0, window)
        assert np.allclose(window[planes[0]:planes[1] + 1, 0, 0], weights, rtol=0, atol=1e-14)


def test_one_rank_never_imports_mpi4py():
    code = ("import sys, numpy as np; from pasph.parallel.comm import Comm;"
            "from pasph.physics.gravity import PMGravity;"
            "g = PMGravity(Comm.world(), 3, 8, np.zeros(3), np.ones(3), 1.0);"
            "g.accelerations([(np.random.rand(20, 3), np.ones(20))]); assert 'mpi4py' not in sys.modules; print('ok')")
    env = {k: v for k, v in os.environ.items() if k not in ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE",
                                                            "PMIX_RANK", "SLURM_STEP_NUM_TASKS", "PASPH_MPI")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]


# ---- 5. bad input -------------------------------------------------------------------------------------------------
GOOD = dict(comm=SERIAL, dim=2, n_mesh=8, box_lo=[0.0, 0.0], box_size=[1.0, 1.0], G=1.0)


@pytest.mark.parametrize("change, name", [
    ({"n_mesh": 1}, "n_mesh"), ({"n_mesh": 8.0}, "n_mesh"), ({"dim": 4}, "dim"),
    ({"box_size": [1.0, -1.0]}, "box_size"), ({"box_size": [1.0]}, "box_size"), ({"box_lo": [0.0, np.nan]}, "box_lo"),
    ({"G": np.inf}, "G"), ({"G": 0.0}, "G"), ({"fft_threads": 0}, "fft_threads"), ({"planner": "FFTW_FAST"}, "planner"),
    ({"assignment": "ngp"}, "assignment"), ({"interlace": 1}, "interlace"), ({"softening_cells": 0.0}, "softening_cells"),
    ({"softening_cells": np.nan}, "softening_cells"), ({"softening_cells": True}, "softening_cells"),
])
def test_bad_parameters_name_themselves(change, name):
    with pytest.raises(ValueError, match=f"^{name} "):
        PMGravity(**{**GOOD, **change})


@pytest.mark.parametrize("species, words", [
    ([(np.array([[0.1, np.nan]]), np.ones(1))], "positions must be finite"),
    ([(np.zeros((3, 3)), np.ones(3))], r"positions must have shape \(N, 2\)"),
    ([(np.zeros((3, 2)), np.ones(2))], "masses must be 3"),
    ([(np.zeros((3, 2)), -np.ones(3))], "non-negative"),
    ([np.zeros((3, 2))], r"species\[0\] must be a \(pos, mass\) pair"),
    (np.zeros((3, 2)), "species must be a list"),
])
def test_bad_particles_are_refused(species, words):
    with pytest.raises(ValueError, match=words):
        PMGravity(**GOOD).accelerations(species)


def test_bad_mesh_density_is_refused():
    g = PMGravity(**GOOD)
    with pytest.raises(ValueError, match=r"rho_local .* shape \(8, 8\)"):
        g.potential_from_density(np.ones((8, 7)))
