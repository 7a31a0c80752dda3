"""Periodic particle-mesh (PM) gravity: lap(phi) = 4 pi G (rho - rho_mean), a = -grad(phi).

Scheme.  CIC (default) or TSC assignment onto an n^dim mesh of cell centres (conventions in
pasph/kernels/pm.py), a distributed r2c FFT (pasph/parallel/slab_fft.py), phi_k = G(k) rho_k with
the k = 0 mode dropped (that is the subtraction of rho_mean = total mass / box volume, which the
assignment conserves exactly), the spectral gradient a_k = -i D(k) phi_k with D = k except
D_d = 0 on a Nyquist plane of an even mesh (so the operator stays real and odd), and
interpolation of the dim force components with the assignment's weights.  Assignment and
interpolation use the same weights and the force operator is an odd convolution, so a particle
feels no force of its own and sum m a = 0 to round-off.  (On a mesh of 2 cells every mode is 0
or Nyquist, so the force vanishes.)  With interlacing the whole solve is repeated on the mesh
shifted by half a cell along every axis and the two accelerations are averaged: an alias pair
(j, j') (below) picks up (-1)^sum(j - j') on the shifted mesh, so the pairs with odd
sum(j - j') cancel, at twice the cost.

Particle Green's function.  The plain -4 pi G / k^2 with the ik gradient rings at the mesh
scale: a particle near a mesh node sees errors that grow along the mesh axes (over 100% at 8
cells on a 32^3 mesh), and dividing by the window W^2 makes that worse.  So the target is
the force between two S2 spheres (Hockney & Eastwood 1988, sec. 8-3) of diameter
a = softening_cells max(dx), which is exactly Newtonian beyond a (and softened inside it, by
design; a smaller a aliases more, and below about 3 cells the errors grow everywhere; TSC with
interlacing on a = 3.5 cells is the most accurate choice beyond 3 cells, see tests/unit/test_pm.py):
    S(k) = 12 (2 - 2 cos u - u sin u) / u^4,  u = k a / 2.
Without deconvolution G(k) = -4 pi G S^2(k) / k^2.  With deconvolution (default) G is Hockney &
Eastwood's optimal influence function, which undoes both assignment passes including their
aliases:
    G(k) = -4 pi G  sum_j U^2(k_j) (D . k_j) S^2(k_j) / k_j^2  /  (|D|^2 sum_(j,j') U^2(k_j) U^2(k_j')),
with k_j = k + 2 pi j / dx, U(k) = prod_d sinc^p(k_d dx_d / 2) the window (p = 2 CIC, 3 TSC),
j in {-1, 0, 1}^dim in the numerator (the next shell changes G by < 1e-9) and, in the
denominator, the pairs the scheme keeps, in closed form with s_d = sin(k_d dx_d / 2):
A = sum_j U^2(k_j) = prod_d (1 - 2/3 s_d^2) (CIC) or prod_d (1 - s_d^2 + 2/15 s_d^4) (TSC), and
B = sum_j (-1)^sum(j) U^2(k_j) = prod_d c_d (1 - s_d^2 / 6) (CIC) or
prod_d c_d (1 - s_d^2 / 2 + s_d^4 / 120) (TSC), c_d = cos(k_d dx_d / 2); the denominator sum is
A^2 for every pair, (A^2 + B^2) / 2 for the pairs of even sum(j - j') that interlacing keeps.
`potential_from_density` works on a mesh density, which nothing smoothed, so it uses the plain
-4 pi G / k^2 (exact for a single mesh mode).
"""
import itertools
import math

import numpy as np

from pasph.core.config import P, Param, pos_float, pos_int
from pasph.kernels.pm import deposit, interpolate, plane_range
from pasph.parallel.slab_fft import PLANNERS, PlaneExchange, SlabFFT
from pasph.physics.modules import PhysicsModule, physics_module

ORDERS = {"cic": 2, "tsc": 3}      # assignment scheme -> stencil points per axis


def _inverse(x):
    """1 / x, and 0 where x = 0."""
    out = np.zeros(np.shape(x))
    np.divide(1.0, x, out=out, where=x != 0)
    return out


def _s2(k2, a):
    """S^2(k) of the S2 sphere of diameter a (its Taylor series below u = 1/2, where the closed form cancels)."""
    u = 0.5 * a * np.sqrt(k2)
    s = np.empty_like(u)
    small = u < 0.5
    v = u[small] ** 2
    s[small] = 1.0 - v / 15.0 + v * v / 560.0 - v ** 3 / 37800.0 + v ** 4 / 3991680.0 - v ** 5 / 605404800.0
    w = u[~small]
    s[~small] = 12.0 * (2.0 - 2.0 * np.cos(w) - w * np.sin(w)) / w ** 4
    return s * s


def _vector(value, dim, name, positive=False):
    arr = np.asarray(value, dtype=np.float64).ravel()
    if arr.shape != (dim,) or not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        need = "positive finite" if positive else "finite"
        raise ValueError(f"{name} must be {dim} {need} numbers, got {value!r}")
    return arr


class PMGravity:
    """Periodic PM solver: CIC or TSC both ways, optionally interlaced, FFT Poisson solve, ik gradient,
    optional deconvolution (module doc)."""

    def __init__(self, comm, dim, n_mesh, box_lo, box_size, G, deconvolve=True, fft_threads=1,
                 planner="FFTW_ESTIMATE", assignment="cic", interlace=False, softening_cells=3.0):
        if dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
        if isinstance(n_mesh, bool) or not isinstance(n_mesh, (int, np.integer)) or n_mesh < 2:
            raise ValueError(f"n_mesh must be an integer >= 2, got {n_mesh!r}")
        if not (np.isscalar(G) and np.isfinite(G) and G > 0):
            raise ValueError(f"G must be a positive finite number, got {G!r}")
        if isinstance(fft_threads, bool) or not isinstance(fft_threads, (int, np.integer)) or fft_threads < 1:
            raise ValueError(f"fft_threads must be an integer >= 1, got {fft_threads!r}")
        if planner not in PLANNERS:
            raise ValueError(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
        if assignment not in ORDERS:
            raise ValueError(f"assignment must be one of {', '.join(ORDERS)}, got {assignment!r}")
        if not isinstance(interlace, (bool, np.bool_)):
            raise ValueError(f"interlace must be True or False, got {interlace!r}")
        if isinstance(softening_cells, bool) or not (np.isscalar(softening_cells) and np.isfinite(softening_cells)
                                                     and softening_cells > 0):
            raise ValueError(f"softening_cells must be a positive finite number, got {softening_cells!r}")
        self.order, self.interlace = ORDERS[assignment], bool(interlace)
        self.comm, self.dim, self.n = comm, dim, int(n_mesh)
        self.box_lo = _vector(box_lo, dim, "box_lo")
        self.box_size = _vector(box_size, dim, "box_size", positive=True)
        self.dx = self.box_size / self.n
        self._fft = SlabFFT(comm, dim, self.n, int(fft_threads), planner)
        self.local_planes = self._fft.local_planes
        self._pad = (self.n,) * (dim - 1) + (1,) * (3 - dim)     # plane shape of the 3-deep kernel arrays

        modes = self._fft.modes
        k = [2.0 * math.pi * m / L for m, L in zip(modes, self.box_size)]
        norm = -4.0 * math.pi * G / float(self.n) ** dim            # 1/n^D: the unnormalised FFT pair
        self._green_mesh = norm * _inverse(sum(kd * kd for kd in k))
        dk = [np.where(2 * np.abs(m) == self.n, 0.0, kd) for m, kd in zip(modes, k)]   # the gradient's k
        a = float(softening_cells) * self.dx.max()
        if deconvolve:
            numerator = 0.0
            for j in itertools.product((-1, 0, 1), repeat=dim):
                kj = [kd + 2.0 * math.pi * jd / h for kd, jd, h in zip(k, j, self.dx)]
                u2 = math.prod(np.sinc(m / self.n + jd) ** (2 * self.order) for m, jd in zip(modes, j))
                kj2 = sum(x * x for x in kj)
                numerator = numerator + u2 * sum(g * x for g, x in zip(dk, kj)) * _s2(kj2, a) * _inverse(kj2)
            self._green_particles = norm * numerator * _inverse(sum(g * g for g in dk)) / self._aliases(modes)
        else:
            k2 = sum(kd * kd for kd in k)
            self._green_particles = norm * _s2(k2, a) * _inverse(k2)
        self._grad = [-1j * g for g in dk]

    def _aliases(self, modes):
        """The denominator's alias-pair sum: A^2, or (A^2 + B^2) / 2 with interlacing (module doc)."""
        s2 = [np.sin(math.pi * m / self.n) ** 2 for m in modes]
        if self.order == 2:
            total = math.prod(1.0 - 2.0 / 3.0 * s for s in s2)
        else:
            total = math.prod(1.0 - s + 2.0 / 15.0 * s * s for s in s2)
        if not self.interlace:
            return total ** 2
        c = [np.cos(math.pi * m / self.n) for m in modes]
        if self.order == 2:
            odd = math.prod(cd * (1.0 - s / 6.0) for cd, s in zip(c, s2))
        else:
            odd = math.prod(cd * (1.0 - s / 2.0 + s * s / 120.0) for cd, s in zip(c, s2))
        return 0.5 * (total ** 2 + odd ** 2)

    def potential_from_density(self, rho_local):
        """phi on this rank's x-planes from a mesh density on them (shape (i1 - i0,) + (n,) * (dim - 1))."""
        i0, i1 = self.local_planes
        shape = (i1 - i0,) + (self.n,) * (self.dim - 1)
        rho = np.asarray(rho_local, dtype=np.float64)
        if rho.shape != shape or not np.all(np.isfinite(rho)):
            raise ValueError(f"rho_local must be a finite array of shape {shape}, got shape {rho.shape}")
        return self._fft.backward(self._fft.forward(rho) * self._green_mesh)

    def accelerations(self, species):
        """-grad phi at this rank's particles: species = [(pos (N, dim), mass (N,)), ...] -> [acc (N, dim)].

        Collective: every rank calls it, with its own particles (anywhere: positions outside the box are
        taken periodically)."""
        parts = self._checked(species)
        if not self.interlace:
            return self._solve(parts, self.box_lo)
        shifted = self._solve(parts, self.box_lo + 0.5 * self.dx)    # the mesh shifted by half a cell
        return [0.5 * (a + b) for a, b in zip(self._solve(parts, self.box_lo), shifted)]

    def _solve(self, parts, lo):
        """Accelerations of the checked species on the mesh whose cells start at lo."""
        dx, order = self.dx, self.order
        ranges = [plane_range(pos, lo, dx, order) for pos, _ in parts if len(pos)]
        first = min((f for f, _ in ranges), default=0)
        nw = max(l for _, l in ranges) - first + 1 if ranges else 0
        window = np.zeros((nw,) + self._pad)
        for pos, mass in parts:
            deposit(pos, mass, lo, dx, order, first, window)
        exchange = PlaneExchange(self.comm, self._fft.planes, first, nw)
        i0, i1 = self.local_planes
        rho = exchange.to_owners(window).reshape((i1 - i0,) + (self.n,) * (self.dim - 1)) / np.prod(dx)
        phi_k = self._fft.forward(rho) * self._green_particles
        acc = np.stack([self._fft.backward(phi_k * g) for g in self._grad]).reshape((self.dim, i1 - i0) + self._pad)
        field = exchange.from_owners(acc)
        return [interpolate(pos, lo, dx, order, first, field) for pos, _ in parts]

    def _checked(self, species):
        """Species as contiguous float64 (wrapped positions, masses); bad input on any rank raises on all."""
        try:
            if not isinstance(species, (list, tuple)):
                raise ValueError(f"species must be a list of (pos, mass) pairs, got {type(species).__name__}")
            parts, problem = [self._one_species(s, item) for s, item in enumerate(species)], None
        except ValueError as err:
            parts, problem = [], str(err)
        if not self.comm.all(problem is None):
            raise ValueError(problem or "species: invalid particles on another rank")
        return parts

    def _one_species(self, s, item):
        if not (isinstance(item, (list, tuple)) and len(item) == 2):
            raise ValueError(f"species[{s}] must be a (pos, mass) pair")
        pos = np.asarray(item[0], dtype=np.float64)
        mass = np.asarray(item[1], dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != self.dim:
            raise ValueError(f"species[{s}] positions must have shape (N, {self.dim}), got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            raise ValueError(f"species[{s}] positions must be finite")
        if mass.shape != (len(pos),) or not np.all(np.isfinite(mass)) or np.any(mass < 0):
            raise ValueError(f"species[{s}] masses must be {len(pos)} finite non-negative numbers, "
                             f"got shape {mass.shape}")
        wrapped = self.box_lo + np.mod(pos - self.box_lo, self.box_size)
        # the window's x-planes are taken mod the mesh, so an x up to a box outside stays as it is (on N
        # ranks x wraps only at list builds, and wrapping it here would stretch the window over the mesh)
        x = pos[:, 0]
        near = (x >= self.box_lo[0] - self.box_size[0]) & (x < self.box_lo[0] + 2.0 * self.box_size[0])
        wrapped[near, 0] = x[near]
        return np.ascontiguousarray(wrapped), np.ascontiguousarray(mass)


SCHEMA = {
    "mesh": Param(int, 128, "PM mesh cells per side (periodic)", bounds=(4, 65536)),
    "deconvolve": P(bool, True, "Hockney-Eastwood optimal influence function for CIC (aliasing and the "
                                "CIC window corrected towards the force of S2 spheres 3 cells across); "
                                "false: the S2-softened -4 pi G S^2 / k^2 alone"),
    "assignment": P(str, "cic", "mass assignment and force interpolation (the same both ways): "
                    "cloud-in-cell or triangular-shaped cloud", choices=("cic", "tsc")),
    "interlace": P(bool, False, "average with a second solve on the mesh shifted by half a cell "
                   "(cancels the odd aliases; twice the cost)"),
    "softening_cells": pos_float(3.0, "diameter of the S2 target shape of the force, in mesh cells "
                                 "(Newtonian beyond it)", low=0.1, high=1000.0),
    "fft_threads": pos_int(1, "threads of each pyFFTW plan", high=4096),
    "fft_planner": P(str, "estimate", "pyFFTW planner effort (plans are built once per run)",
                     choices=("estimate", "measure", "patient")),
}
FFT_PLANNERS = {"estimate": "FFTW_ESTIMATE", "measure": "FFTW_MEASURE", "patient": "FFTW_PATIENT"}


@physics_module("gravity", SCHEMA)
class SelfGravity(PhysicsModule):
    """The physics module `gravity`: PM self-gravity of the gas and of every collisionless species another
    module holds (`PhysicsModule.collisionless`), solved together on one mesh.  The accelerations are
    g = -grad phi~; the canonical kick takes g / a (a = 1 without cosmology)."""

    def attach(self, sim):
        g = self.cfg.gravity
        self.solver = PMGravity(sim.comm, self.dimension, g.mesh, sim.boundaries.lo, sim.boundaries.box,
                                sim.scene.gravitational_constant(self.cfg), deconvolve=g.deconvolve,
                                fft_threads=g.fft_threads, planner=FFT_PLANNERS[g.fft_planner],
                                assignment=g.assignment, interlace=g.interlace, softening_cells=g.softening_cells)

    def accelerations(self, sim):
        p, n, a = sim.p, sim.p.n_local, sim.cosmology.a(sim.t)
        others = [m.collisionless for m in sim.modules if m.collisionless is not None]
        species = [(p.pos[:n], p.mass[:n])] + [(q.pos[: q.n_local], q.mass[: q.n_local]) for q in others]
        accs = self.solver.accelerations(species)
        p.acc[:n] += accs[0] / a
        for q, acc in zip(others, accs[1:]):
            q.acc[: q.n_local] = acc / a
