"""ASPH tensor kernels: eigen-decomposition, metric advection, limiter."""
import numpy as np
import pytest
from scipy.linalg import expm

from pasph.kernels.tensors import advect_metric, axis_extremes, set_from_metric, sym_eig


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_sym_eig_matches_numpy(dim):
    rng = np.random.default_rng(dim)
    vals, vecs = np.empty(3), np.empty((3, 3))
    for _ in range(50):
        a = rng.normal(size=(dim, dim))
        a = a + a.T
        sym_eig(a, dim, vals, vecs)
        assert np.allclose(vals[:dim], np.linalg.eigvalsh(a), atol=1e-12)
        v = vecs[:dim, :dim]
        assert np.allclose(v @ np.diag(vals[:dim]) @ v.T, a, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_metric_advection_follows_the_deformation(dim):
    """Many small Cayley steps of constant L give M = F^-T M0 F^-1 with F = expm(L t)."""
    rng = np.random.default_rng(4)
    lgrad = rng.normal(size=(1, dim, dim))
    m0 = np.eye(dim)[None] * 4.0
    m = m0.copy()
    out = np.empty_like(m)
    steps, t = 400, 0.5
    for _ in range(steps):
        advect_metric(m, lgrad, 1, dim, np.full(1, t / steps), out)
        m = out.copy()
    finv = np.linalg.inv(expm(lgrad[0] * t))
    ref = finv.T @ m0[0] @ finv
    assert np.abs(m[0] - ref).max() <= 1e-5 * np.abs(ref).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_limiter_bounds_hold_and_are_counted(dim):
    rng = np.random.default_rng(9)
    n = 200
    axes = np.exp(rng.uniform(np.log(1e-4), np.log(10.0), (n, dim)))
    q = np.linalg.qr(rng.normal(size=(n, dim, dim)))[0]
    metric = np.einsum("nij,nj,nkj->nik", q, axes ** -2.0, q)
    hten, gten = np.empty((n, dim, dim)), np.empty((n, dim, dim))
    det_g, h = np.empty(n), np.empty(n)
    h_min, h_max, ratio = 1e-3, 2.0, 0.1
    kept_lo, kept_hi = np.empty(n), np.empty(n)
    changed = set_from_metric(metric, n, dim, h_min, h_max, ratio, True, hten, gten, det_g, h, kept_lo, kept_hi)
    lo, hi = np.empty(n), np.empty(n)
    axis_extremes(hten, n, dim, lo, hi)
    assert np.allclose(kept_lo, lo, rtol=1e-12) and np.allclose(kept_hi, hi, rtol=1e-12)
    assert lo.min() >= h_min * (1 - 1e-12) and hi.max() <= h_max * (1 + 1e-12)
    assert np.all(lo >= ratio * hi * (1 - 1e-12))
    untouched = np.all((axes >= h_min) & (axes <= h_max), axis=1) & (axes.min(1) >= ratio * axes.max(1))
    assert changed == n - untouched.sum() > 0
    assert np.allclose(np.einsum("nij,njk->nik", hten, gten), np.eye(dim), atol=1e-9)
    assert np.allclose(det_g, 1.0 / np.linalg.det(hten))
