"""The ideal-H shape estimators (smoothing.ideal_shape, smoothing.ideal_average) at their fixed point.

The driver's own ASPHSmoothing steps (begin_steps, predict, density, finish with no flow, so H moves only toward
its ideal) are iterated on periodic particle sets:
- a relaxed 2D (and 3D) glass, generated here from a seed: uniform random points moved apart by the
  repulsion dx_i = alpha h sum_j w(r_ij / h) r_hat_ij (cubic spline shape, h = eta dx), alpha falling
  linearly from 0.4 to 0.04 over the steps (a weighted-Voronoi-style relaxation; 150 steps of 32^2
  particles leave an SPH density scatter of 0.75% and local hexagonal order |psi_6| = 0.72, no
  long-range order: |<psi_6>| = 0.18). Its ideal H is isotropic;
- rectangular lattices stretched s:1, whose ideal H has exactly that axis ratio;
- the glass stretched s:1, whose ideal H has that ratio on average.
"""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from pasph.core.config import BASE_SCHEMA, resolve
from pasph.core.integrator import PassClock
from pasph.core.particles import Particles
from pasph.kernels.neighbours import neighbour_pairs
from pasph.kernels.sph_kernel import KAPPA, KERNEL_IDS
from pasph.kernels.tensors import NEWTON_STEP, SHAPE_KINDS, moment_buffers, shape_calibration, shape_moment
from pasph.physics.smoothing import ASPHSmoothing

KID = KERNEL_IDS["cubic_spline"]
ETA = 1.2348


def glass(dim, n_side, seed, steps=150):
    """Relaxed glass of n_side^dim particles in the periodic unit box (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = n_side ** dim
    pos = rng.uniform(0.0, 1.0, (n, dim))
    h = ETA / n_side
    periodic = np.ones(dim, dtype=bool)
    for step in range(steps):
        offsets, neighbours = neighbour_pairs(pos, n, np.full(n, 2.0 * h), dim, np.zeros(dim), np.ones(dim),
                                              periodic)
        owner = np.repeat(np.arange(n), np.diff(offsets))
        dx = pos[owner] - pos[neighbours]
        dx -= np.round(dx)
        r = np.sqrt((dx * dx).sum(axis=1))
        q = r / h
        w = np.where(q < 1.0, 1.0 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2.0, 0.25 * (2.0 - q) ** 3, 0.0))
        alpha = 0.4 * (1.0 - 0.9 * step / steps)
        push = np.zeros((n, dim))
        np.add.at(push, owner, (alpha * h * w / np.maximum(r, 1e-300))[:, None] * dx)
        pos = (pos + push) % 1.0
    return pos


def rectangular_lattice(dim, ratio):
    """Periodic lattice with spacing `ratio` along axis 0 and 1 along the others (unit cell volume 1),
    the box just large enough for the driver's cap on H (0.45 box / (kappa (1 + skin))) to allow
    the long axis eta * spacing_0."""
    spacing = lattice_spacing(dim, ratio)
    box_needed = ETA * spacing[0] * KAPPA[KID] * 1.1 / 0.45
    counts = [8] + [int(math.ceil(box_needed / spacing[k])) for k in range(1, dim)]
    grids = np.meshgrid(*[(np.arange(c) + 0.5) * s for c, s in zip(counts, spacing)], indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1), np.array(counts) * spacing


def lattice_spacing(dim, ratio):
    spacing = np.ones(dim)
    spacing[0] = ratio
    return spacing / ratio ** (1.0 / dim)


class LatticeCentre:
    """One particle of an infinite stretched lattice: every particle of a perfect lattice is the same,
    so the driver's steps on the centre particle alone (its neighbours as ghosts that copy its shape
    estimate) are the whole lattice's fixed-point iteration, at any stretch, in 2D and 3D."""

    def __init__(self, dim, ratio, shape, average, weight=1.0, min_axis_ratio=0.05):
        self.dim = dim
        self.spacing = lattice_spacing(dim, ratio)
        cfg = resolve(BASE_SCHEMA, {"smoothing": {
            "method": "asph", "h_evolution": "evolve_correct", "ideal_weight": weight, "ideal_every": 1,
            "ideal_shape": shape,
            "ideal_average": average, "min_axis_ratio": min_axis_ratio}})
        self.smoothing = ASPHSmoothing(cfg, dim, KID, math.inf)
        self.p = Particles(dim, 1, capacity=1)
        self.p.mass[0] = 1.0
        self.set_h(np.eye(dim) * ETA)

    def set_h(self, hten):
        g = np.linalg.inv(hten)
        self.smoothing.set_metric(self.p, (g @ g)[None], limit=False)

    def ratio(self):
        axes = np.linalg.eigvalsh(self.p.H[0])
        return axes[-1] / axes[0]

    def refresh(self, names, mirrored=True):
        for name in names:
            self.p.arrays[name][1:self.p.n_total] = self.p.arrays[name][0]

    def step(self):
        p = self.p
        self.smoothing.begin_steps(p, None)
        self.smoothing.predict(p, 1.0, 1.0)
        reach = KAPPA[KID] * np.linalg.eigvalsh(p.H[0])[-1] * 1.1
        counts = [int(reach / s) + 1 for s in self.spacing]
        grids = np.meshgrid(*[np.arange(-c, c + 1) * s for c, s in zip(counts, self.spacing)], indexing="ij")
        pts = np.stack([g.ravel() for g in grids], axis=1)
        r = np.sqrt((pts * pts).sum(axis=1))
        pts = pts[(r > 0) & (r < reach)]
        p.resize(len(pts) + 1)
        p.n_ghost = len(pts)
        p.pos[1:len(pts) + 1] = pts
        p.mass[1:len(pts) + 1] = 1.0
        nlist = SimpleNamespace(offsets=np.array([0, len(pts)]), neighbours=np.arange(1, len(pts) + 1))
        box3, per3 = np.ones(3), np.zeros(3, dtype=np.bool_)
        self.smoothing.density(SimpleNamespace(p=p, nlist=nlist, geometry3=(box3, per3), refresh=self.refresh,
                                               threads=1, active_rows=lambda: None), PassClock(0))
        self.smoothing.finish(p, None, 1.0)

    def iterate(self, steps):
        for _ in range(steps):
            self.step()
        return self

    def axes(self):
        """Axes of H along the lattice axes (H stays diagonal), in units of the isotropic h."""
        return np.diag(self.p.H[0]) / ETA


class Box:
    """A periodic particle set with the driver's ASPH smoothing, iterated toward its ideal H."""

    def __init__(self, pos, box, shape, average, weight=1.0, min_axis_ratio=0.05, every=1):
        n, dim = pos.shape
        self.dim, self.n, self.box = dim, n, np.asarray(box, dtype=float)
        self.p = p = Particles(dim, n)
        p.pos[:n] = pos
        p.mass[:n] = np.prod(self.box) / n          # unit density
        cfg = resolve(BASE_SCHEMA, {"smoothing": {
            "method": "asph", "h_evolution": "evolve_correct", "ideal_weight": weight, "ideal_every": every,
            "ideal_shape": shape,
            "ideal_average": average, "min_axis_ratio": min_axis_ratio}})
        # the driver's periodic-box cap on every axis (skin 0.1)
        self.smoothing = ASPHSmoothing(cfg, dim, KID, 0.45 * self.box.min() / (KAPPA[KID] * 1.1))
        box3 = np.ones(3)
        box3[:dim] = self.box
        per3 = np.zeros(3, dtype=np.bool_)
        per3[:dim] = True
        self.sim = SimpleNamespace(p=p, geometry3=(box3, per3), refresh=lambda names, mirrored=True: None, threads=1,
                                   active_rows=lambda: None)
        self.steps = 0
        self.set_h(np.eye(dim) * ETA * (np.prod(self.box) / n) ** (1.0 / dim))

    def set_h(self, hten):
        """Every particle's H (one D x D tensor, or one per particle)."""
        hten = np.broadcast_to(hten, (self.n, self.dim, self.dim))
        g = np.linalg.inv(hten)
        self.smoothing.set_metric(self.p, g @ g, limit=False)

    def neighbours(self):
        p, n = self.p, self.n
        reach = KAPPA[KID] * np.linalg.eigvalsh(p.H[:n])[:, -1]
        offsets, neighbours = neighbour_pairs(p.pos[:n], n, reach, self.dim, np.zeros(self.dim), self.box,
                                              np.ones(self.dim, dtype=bool))
        self.sim.nlist = SimpleNamespace(offsets=offsets, neighbours=neighbours)

    def step(self):
        """One step of a static gas: H moves `weight` of the way to its ideal H."""
        self.smoothing.begin_steps(self.p, None)
        self.smoothing.predict(self.p, 1.0, 1.0)
        self.neighbours()
        self.smoothing.density(self.sim, PassClock(self.steps))
        self.smoothing.finish(self.p, None, 1.0)
        self.steps += 1

    def iterate(self, steps):
        for _ in range(steps):
            self.step()
        return self

    def ratios(self):
        """Largest over smallest axis of every H."""
        axes = np.linalg.eigvalsh(self.p.H[: self.n])
        return axes[:, -1] / axes[:, 0]

    def long_axis_ratio(self):
        """Median of H_00 / H_11 per particle's axes along the box axes (sign of the stretch kept)."""
        axes = np.linalg.eigvalsh(self.p.H[: self.n])
        vecs = np.linalg.eigh(self.p.H[: self.n])[1]
        along_x = np.abs(vecs[:, 0, -1]) > np.abs(vecs[:, 1, -1])
        return np.median(np.where(along_x, axes[:, -1] / axes[:, 0], axes[:, 0] / axes[:, -1]))


NEW = [("normalised_newton", "none"), ("inverse_newton", "none"), ("real_moment", "none"),
       ("normalised_newton", "neighbours"), ("inverse_newton", "neighbours"), ("real_moment", "neighbours")]
AVERAGED = [("normalised_newton", "neighbours"), ("inverse_newton", "neighbours")]
ALL = [("normalised_moment", "none")] + NEW


@pytest.fixture(scope="module")
def glass2d():
    return glass(2, 32, seed=7)


def test_shape_moment_kind_0_is_the_density_pass_moment(glass2d):
    """normalised_newton reads the moment aniso_density accumulates: shape_moment kind 0 equals it."""
    b = Box(glass2d, np.ones(2), "normalised_moment", "none")
    b.set_h(np.diag([0.05, 0.03]))
    b.neighbours()
    b.smoothing.density(b.sim, PassClock(0))
    out, quartic = moment_buffers(0, b.n, 2)
    box3, per3 = b.sim.geometry3
    nlist = b.sim.nlist
    inside = np.zeros(len(nlist.neighbours), dtype=np.bool_)
    shape_moment(b.p.pos, b.p.G, b.n, nlist.offsets, nlist.neighbours, 2, box3, per3, KID, 0, out, quartic, inside)
    assert np.allclose(out, b.p.moment[: b.n], rtol=1e-12, atol=0.0)
    # `inside` marks the list entries within the row's support, as the neighbour means read it
    rows = np.repeat(np.arange(b.n), np.diff(nlist.offsets))
    sep = (b.p.pos[rows] - b.p.pos[nlist.neighbours] + 0.5) % 1.0 - 0.5
    eta = np.einsum("kab,kb->ka", b.p.G[rows], sep)
    expected = (eta * eta).sum(axis=1) < KAPPA[KID] ** 2
    assert 0 < expected.sum() < len(expected)
    assert np.array_equal(inside, expected)


@pytest.mark.parametrize("dim", [2, 3])
def test_real_moment_calibration_table_rises(dim):
    """The real-space table: x(s) rises monotonically with the stretch (the interpolation needs it)."""
    xs, cs = shape_calibration(SHAPE_KINDS["real_moment"], dim, KID, 2.0 * ETA / KAPPA[KID])
    assert np.all(np.diff(xs) > 0) and np.all(cs > 0)


def rotation(dim, angle):
    """Rotation by `angle` in the (0, 1) plane."""
    r = np.eye(dim)
    c, s = math.cos(angle), math.sin(angle)
    r[:2, :2] = [[c, -s], [s, c]]
    return r


@pytest.mark.parametrize("shape", ["normalised_newton", "inverse_newton"])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("angle", [0.0, 22.5, 45.0])
def test_newton_step_inverts_the_lattice_response(shape, dim, angle):
    """From H stretched 1.05:1 along an axis, between, or along a diagonal of the square (cubic)
    lattice, a full step goes half the log distance to the isotropic H (NEWTON_STEP = 0.5) to 0.2%:
    the response it inverts is the lattice's own, which has opposite signs along the axes and the
    diagonals (a fixed gain, as in the original step, runs away along the diagonals)."""
    c = LatticeCentre(dim, 1.0, shape, "none")
    r = rotation(dim, math.radians(angle))
    stretch = np.ones(dim)
    stretch[0], stretch[1] = math.sqrt(1.05), 1.0 / math.sqrt(1.05)
    c.set_h(ETA * r @ np.diag(stretch) @ r.T)
    c.step()
    assert math.log(c.ratio()) == pytest.approx((1.0 - NEWTON_STEP) * math.log(1.05), abs=0.002)


@pytest.mark.parametrize("shape", ["normalised_newton", "inverse_newton"])
def test_square_lattice_is_stable_under_small_steps(shape):
    """evolve_correct's small steps (weight 0.05) relax a diagonal perturbation of H on a square
    lattice instead of amplifying it."""
    c = LatticeCentre(2, 1.0, shape, "none", weight=0.05)
    r = rotation(2, math.radians(45.0))
    c.set_h(ETA * r @ np.diag([1.02, 1.0 / 1.02]) @ r.T)
    first = c.ratio()
    c.iterate(150)
    assert c.ratio() - 1.0 < 0.1 * (first - 1.0)


@pytest.mark.parametrize("shape,average", AVERAGED)
@pytest.mark.parametrize("start", [1.0, 2.0])
def test_glass_ideal_h_is_isotropic(glass2d, shape, average, start):
    """Criterion (i): on a relaxed glass the fixed point is isotropic within 5% (median axis ratio),
    from H = h I and from a wrong 2:1 H."""
    b = Box(glass2d, np.ones(2), shape, average)
    h = ETA / 32
    b.set_h(np.diag([h * math.sqrt(start), h / math.sqrt(start)]))
    assert np.median(b.iterate(25).ratios()) <= 1.05


@pytest.mark.parametrize("shape,average", ALL)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("ratio", [2.0, 4.0, 10.0])
def test_stretched_lattice_ratio_is_recovered(shape, average, dim, ratio):
    """Criterion (ii): from H = h I on a lattice stretched 2:1, 4:1, 10:1 (uniaxially in 3D) the ideal
    H recovers the ratio within 5% (the normalised-frame estimators exactly: their fixed point is
    affine-invariant; the real-space one through its lattice calibration, damped: weight 0.5)."""
    weight = 0.5 if shape == "real_moment" else 1.0
    axes = LatticeCentre(dim, ratio, shape, average, weight).iterate(30).axes()
    assert axes[0] / axes[1] == pytest.approx(ratio, rel=0.05)
    assert axes[1:] == pytest.approx(axes[1], rel=0.01)


def test_lattice_centre_is_the_periodic_lattice():
    """The one-particle lattice iteration equals the driver's steps on a periodic stretched lattice (to
    round-off of H's scale: the zero off-diagonals differ at 1e-19)."""
    pos, box = rectangular_lattice(2, 4.0)
    b = Box(pos, box, "inverse_newton", "neighbours", weight=0.5).iterate(6)
    c = LatticeCentre(2, 4.0, "inverse_newton", "neighbours", weight=0.5).iterate(6)
    assert np.allclose(b.p.H[: b.n], c.p.H[0], rtol=0.0, atol=1e-9 * np.abs(c.p.H[0]).max())
    assert c.p.H[0, 0, 0] / c.p.H[0, 1, 1] > 2.0        # stretched: not the starting isotropic H


@pytest.mark.parametrize("shape,average", AVERAGED)
def test_stretched_glass_ratio_is_recovered(glass2d, shape, average):
    """An affine image of the glass (stretched 4:1): the averaged normalised-frame estimators find 4:1
    within 5% (a real-space moment does not: see docs/validation.md)."""
    b = Box(glass2d * np.array([4.0, 1.0]), np.array([4.0, 1.0]), shape, average).iterate(50)
    assert b.long_axis_ratio() == pytest.approx(4.0, rel=0.05)


def test_correction_every_k_steps_is_one_step_of_the_compound_weight(glass2d):
    """smoothing.ideal_every = 4: H stays through three steps of a static gas, and the fourth moves it as
    one step of weight 1 - (1 - w)^4 does (the relaxation per step is kept)."""
    h = ETA / 32
    start = np.diag([h * math.sqrt(2.0), h / math.sqrt(2.0)])
    every = Box(glass2d, np.ones(2), "inverse_newton", "neighbours", weight=0.1, every=4)
    every.set_h(start)
    for _ in range(3):
        every.step()
        assert np.allclose(every.p.H[: every.n], start, rtol=1e-12, atol=1e-14 * h)
    every.step()
    once = Box(glass2d, np.ones(2), "inverse_newton", "neighbours", weight=1.0 - 0.9 ** 4)
    once.set_h(start)
    once.step()
    assert not np.allclose(every.p.H[: every.n], start, rtol=1e-3)
    assert np.allclose(every.p.H[: every.n], once.p.H[: once.n], rtol=1e-12, atol=1e-14 * h)


def test_original_step_is_unchanged(glass2d):
    """normalised_moment without averaging is the original ideal_correction step (bit for bit)."""
    from pasph.kernels.tensors import ideal_correction
    b = Box(glass2d, np.ones(2), "normalised_moment", "none", weight=0.3)
    assert not b.smoothing.shape_estimate
    b.smoothing.begin_steps(b.p, None)
    b.smoothing.predict(b.p, 1.0, 1.0)
    b.neighbours()
    b.smoothing.density(b.sim, PassClock(0))
    p, n = b.p, b.n
    expected = np.empty((n, 2, 2))
    h_before = p.H[:n].copy()
    ideal_correction(h_before, p.moment, p.mass, p.rho, n, 2, b.smoothing.eta_k, 0.3, expected)
    b.smoothing.finish(p, None, 1.0)
    g = np.linalg.inv(p.H[:n])
    assert np.allclose(g @ g, expected, rtol=1e-10)


@pytest.mark.parametrize("kind", [0, 1])
@pytest.mark.parametrize("dim", [2, 3])
def test_response_is_the_derivative_of_the_moment(kind, dim):
    """shape_response's A is B_k : d psi / d delta / (tr psi / D) for H -> H (I + delta), delta = sum_l c_l B_l
    traceless (exactly; y = dev ln P responds as its traceless part where P is near I, as at the fixed
    point), by central differences on a random neighbourhood and a stretched, rotated H."""
    from pasph.kernels.tensors import _traceless_basis, centre_moment, response_buffer, shape_response
    rng = np.random.default_rng(3)
    pts = rng.uniform(-6.0, 6.0, (1500 if dim == 2 else 6000, dim))
    r = rotation(dim, 0.4)
    hten = 1.2 * r @ np.diag(np.linspace(0.8, 1.3, dim)) @ r.T
    psi, quartic = centre_moment(kind, dim, KID, pts, hten)
    y = np.zeros((1, dim, dim))
    resp = response_buffer(1, dim)
    shape_response(psi[None], quartic[None], 1, dim, y, resp)
    basis = np.zeros((5, 3, 3))
    m = _traceless_basis(dim, basis)
    basis = basis[:m, :dim, :dim]
    coef = rng.normal(size=m)
    delta = np.einsum("l,lab->ab", coef, basis)
    eps = 1e-6
    plus, _ = centre_moment(kind, dim, KID, pts, hten @ (np.eye(dim) + eps * delta))
    minus, _ = centre_moment(kind, dim, KID, pts, hten @ (np.eye(dim) - eps * delta))
    numeric = np.einsum("kab,ab->k", basis, (plus - minus) / (2.0 * eps) / (np.trace(psi) / dim))
    analytic = resp[0] @ coef
    assert np.allclose(analytic, numeric, rtol=0.0, atol=1e-6 * np.abs(numeric).max())
    assert np.array_equal(resp[0], resp[0].T)


def test_the_original_step_has_no_average():
    """ideal_average = neighbours (the default) does not apply to the original step, which has no
    estimates to average: the two settings are the same run."""
    runs = []
    for average in ("none", "neighbours"):
        centre = LatticeCentre(2, 2.0, "normalised_moment", average, weight=0.5)
        assert not centre.smoothing.shape_average
        for _ in range(5):
            centre.step()
        runs.append(centre.p.H[0].copy())
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("dim", [2, 3])
def test_mirror_response_is_the_response_of_the_mirror_image(dim):
    """A wall ghost's A (`mirror_response` of its source's) equals the A computed on the mirror image of
    the source's neighbourhood and H, for a reflection in each axis."""
    from pasph.kernels.tensors import centre_moment, mirror_response, response_buffer, shape_response
    rng = np.random.default_rng(5)
    pts = rng.uniform(-6.0, 6.0, (1500 if dim == 2 else 6000, dim))
    r = rotation(dim, 0.4)
    hten = 1.2 * r @ np.diag(np.linspace(0.8, 1.3, dim)) @ r.T

    def response(points, h):
        psi, quartic = centre_moment(1, dim, KID, points, h)
        resp = response_buffer(1, dim)
        shape_response(psi[None], quartic[None], 1, dim, np.zeros((1, dim, dim)), resp)
        return resp

    source = response(pts, hten)
    for axis in range(dim):
        sign = np.ones(dim)
        sign[axis] = -1.0
        mirrored = source.copy()
        mirror_response(mirrored, sign[None])
        image = response(pts * sign, sign[:, None] * hten * sign[None, :])
        assert np.allclose(mirrored, image, rtol=0.0, atol=1e-12 * np.abs(source).max())
        assert not np.allclose(mirrored, source, rtol=0.0, atol=1e-6 * np.abs(source).max())


def test_2d_scalar_shape_kernels_equal_the_general_ones():
    """newton_shape and blend_to_shape in 2D (tensors as scalars, closed-form eigen-decompositions) give
    the general D form's numbers to round-off, on random SPD tensors, responses of either sign (some
    inside the RESPONSE_MIN floor) and steps past STEP_MAX."""
    from pasph.kernels.tensors import (_blend_to_shape_2d, _blend_to_shape_nd, _newton_shape_2d,
                                       _newton_shape_nd)
    rng = np.random.default_rng(11)
    n = 400

    def spd(scale):
        a = rng.normal(size=(n, 2, 2))
        return scale * (a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(2))

    y = rng.normal(scale=0.6, size=(n, 2, 2))
    y = 0.5 * (y + np.swapaxes(y, 1, 2))
    y -= np.trace(y, axis1=1, axis2=2)[:, None, None] * np.eye(2) / 2
    resp = rng.normal(scale=0.5, size=(n, 2, 2))
    resp = 0.5 * (resp + np.swapaxes(resp, 1, 2))
    gten = spd(2.0)
    scalar, general = np.zeros((n, 2, 2)), np.zeros((n, 2, 2))
    _newton_shape_2d(gten, y, resp, n, scalar)
    _newton_shape_nd(gten, y, resp, n, 2, general)
    assert np.abs(general).max() > 0.1
    assert np.allclose(scalar, general, rtol=0.0, atol=1e-12)
    hten, mass, rho = spd(0.1), rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    for weight in (0.0, 0.3, 1.0):
        _blend_to_shape_2d(hten, general, mass, rho, n, 1.2, weight, scalar)
        expected = np.zeros((n, 2, 2))
        _blend_to_shape_nd(hten, general, mass, rho, n, 2, 1.2, weight, expected)
        assert np.allclose(scalar, expected, rtol=1e-12, atol=0.0)
