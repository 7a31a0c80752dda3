"""Small symmetric-tensor kernels for ASPH: eigen-decomposition, metric advection, limiter.

All loops are over particles; each works on its own D x D tensors (D <= 3),
so no LAPACK call or temporary array is made per particle.
"""
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from .hydro import add_sym_outer, tensor_components, tensor_times
from .neighbours import min_image
from .sph_kernel import KAPPA, w_dw


@njit(cache=True)
def _small_eig(a, m, vals, vecs, work):
    """Eigenvalues and eigenvectors (columns) of a symmetric m x m matrix (m <= 5), Jacobi rotations."""
    for i in range(m):
        for j in range(m):
            work[i, j] = a[i, j]
            vecs[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(50):
        off = 0.0
        scale = 0.0
        for p in range(m):
            scale += work[p, p] * work[p, p]
            for q in range(p + 1, m):
                off += work[p, q] * work[p, q]
        if off <= 1e-30 * scale or off == 0.0:
            break
        for p in range(m):
            for q in range(p + 1, m):
                if work[p, q] == 0.0:
                    continue
                theta = 0.5 * (work[q, q] - work[p, p]) / work[p, q]
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    wkp = work[k, p]
                    wkq = work[k, q]
                    work[k, p] = c * wkp - s * wkq
                    work[k, q] = s * wkp + c * wkq
                for k in range(m):
                    wpk = work[p, k]
                    wqk = work[q, k]
                    work[p, k] = c * wpk - s * wqk
                    work[q, k] = s * wpk + c * wqk
                for k in range(m):
                    vkp = vecs[k, p]
                    vkq = vecs[k, q]
                    vecs[k, p] = c * vkp - s * vkq
                    vecs[k, q] = s * vkp + c * vkq
    for i in range(m):
        vals[i] = work[i, i]


@njit(cache=True, inline="always")
def _eig2(p, q, r):
    """Eigenvalues (lo, hi) of the symmetric 2 x 2 [[p, q], [q, r]] and (c, s): the eigenvectors are the
    columns (-s, c) for lo and (c, s) for hi."""
    half = 0.5 * (p - r)
    d = math.sqrt(half * half + q * q)
    mean = 0.5 * (p + r)
    big = mean + d if mean >= 0.0 else mean - d      # the larger-magnitude root, without cancellation
    small = (p * r - q * q) / big if big != 0.0 else mean - d
    # (c, s) = (cos t, sin t), t = atan2(q, half) / 2 in (-pi/2, pi/2], without trigonometry: the root at
    # mean + d has the eigenvector (d + half, q), parallel to (q, d - half); each normalised where it is
    # the better conditioned, signed so that c >= 0 as the angle form has it
    if d == 0.0:
        c, s = 1.0, 0.0
    elif half >= 0.0:
        a = d + half
        t = math.sqrt(a * a + q * q)
        c, s = a / t, q / t
    else:
        sign = math.copysign(1.0, q)
        b = d - half
        t = math.sqrt(q * q + b * b)
        c, s = abs(q) / t, sign * b / t
    if mean >= 0.0:
        return small, big, c, s
    return big, small, c, s


@njit(cache=True)
def sym_eig(a, dim, vals, vecs):
    """Eigenvalues (ascending) and eigenvectors (columns) of a symmetric D x D matrix: closed forms in 1D
    and 2D (no allocation or iteration per particle: the ASPH per-particle kernels call this several times
    per particle and step), Jacobi rotations in 3D."""
    if dim == 1:
        vals[0] = a[0, 0]
        vecs[0, 0] = 1.0
        return
    if dim == 2:
        lo, hi, c, s = _eig2(a[0, 0], 0.5 * (a[0, 1] + a[1, 0]), a[1, 1])
        vals[0], vals[1] = lo, hi
        vecs[0, 0], vecs[1, 0] = -s, c
        vecs[0, 1], vecs[1, 1] = c, s
        return
    work = np.empty((3, 3))
    _small_eig(a, dim, vals, vecs, work)
    # sort ascending (insertion sort on <= 3 entries)
    for i in range(1, dim):
        j = i
        while j > 0 and vals[j - 1] > vals[j]:
            vals[j - 1], vals[j] = vals[j], vals[j - 1]
            for k in range(dim):
                vecs[k, j - 1], vecs[k, j] = vecs[k, j], vecs[k, j - 1]
            j -= 1


@njit(cache=True)
def axis_extremes(hten, n, dim, out_min, out_max):
    """Smallest and largest axis of each H."""
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    for i in range(n):
        sym_eig(hten[i], dim, vals, vecs)
        out_min[i] = vals[0]
        out_max[i] = vals[dim - 1]


@njit(cache=True)
def _cayley_inverse(lgrad, dim, dt, out, a, b):
    """F^-1 = (I + L dt/2)^-1 (I - L dt/2) for one step of constant L (`a`, `b`: 3 x 3 scratch)."""
    for i in range(dim):
        for j in range(dim):
            e = 1.0 if i == j else 0.0
            a[i, j] = e + 0.5 * dt * lgrad[i, j]
            b[i, j] = e - 0.5 * dt * lgrad[i, j]
    # solve a X = b by Gaussian elimination with partial pivoting
    for col in range(dim):
        piv = col
        for r in range(col + 1, dim):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if piv != col:
            for k in range(dim):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
                b[col, k], b[piv, k] = b[piv, k], b[col, k]
        for r in range(col + 1, dim):
            f = a[r, col] / a[col, col]
            for k in range(dim):
                a[r, k] -= f * a[col, k]
                b[r, k] -= f * b[col, k]
    for col in range(dim - 1, -1, -1):
        for k in range(dim):
            s = b[col, k]
            for j in range(col + 1, dim):
                s -= a[col, j] * out[j, k]
            out[col, k] = s / a[col, col]


@njit(cache=True, inline="always")
def _cayley_inverse_2d(l00, l01, l10, l11, dt):
    """`_cayley_inverse` in 2D as scalars, the same operations in the same order (the same bits)."""
    h = 0.5 * dt
    a00, a01, a10, a11 = 1.0 + h * l00, 0.0 + h * l01, 0.0 + h * l10, 1.0 + h * l11
    b00, b01, b10, b11 = 1.0 - h * l00, 0.0 - h * l01, 0.0 - h * l10, 1.0 - h * l11
    if abs(a10) > abs(a00):
        a00, a01, a10, a11 = a10, a11, a00, a01
        b00, b01, b10, b11 = b10, b11, b00, b01
    f = a10 / a00
    a11 -= f * a01
    b10 -= f * b00
    b11 -= f * b01
    x10 = b10 / a11
    x11 = b11 / a11
    return (b00 - a01 * x10) / a00, (b01 - a01 * x11) / a00, x10, x11


@njit(cache=True)
def advect_metric(metric, lgrad, n, dim, dts, out):
    """M -> F^-T M F^-1 per particle (F the Cayley deformation of constant L over its own step dts[i])."""
    if dim == 2:
        for i in range(n):
            f00, f01, f10, f11 = _cayley_inverse_2d(lgrad[i, 0, 0], lgrad[i, 0, 1], lgrad[i, 1, 0],
                                                    lgrad[i, 1, 1], dts[i])
            m00, m01, m10, m11 = metric[i, 0, 0], metric[i, 0, 1], metric[i, 1, 0], metric[i, 1, 1]
            t00 = m00 * f00 + m01 * f10
            t01 = m00 * f01 + m01 * f11
            t10 = m10 * f00 + m11 * f10
            t11 = m10 * f01 + m11 * f11
            out[i, 0, 0] = f00 * t00 + f10 * t10
            out[i, 0, 1] = f00 * t01 + f10 * t11
            out[i, 1, 0] = f01 * t00 + f11 * t10
            out[i, 1, 1] = f01 * t01 + f11 * t11
        return
    finv = np.empty((3, 3))
    tmp = np.empty((3, 3))
    lhs = np.empty((3, 3))
    rhs = np.empty((3, 3))
    for i in range(n):
        _cayley_inverse(lgrad[i], dim, dts[i], finv, lhs, rhs)
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += metric[i, a, k] * finv[k, b]
                tmp[a, b] = s
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += finv[k, a] * tmp[k, b]
                out[i, a, b] = s


@njit(cache=True)
def _set_from_metric_2d(metric, n, h_min, h_max, min_ratio, limit, hten, gten, det_g, h, axis_lo, axis_hi):
    """`set_from_metric` in 2D with the tensors as scalars: the same operations in the same order (the
    same bits), 1.6x faster."""
    changed = 0
    for i in range(n):
        lo, hi, c, s = _eig2(metric[i, 0, 0], 0.5 * (metric[i, 0, 1] + metric[i, 1, 0]), metric[i, 1, 1])
        a0 = 1.0 / math.sqrt(lo)             # along (-s, c)
        a1 = 1.0 / math.sqrt(hi)             # along (c, s)
        if limit:
            b0 = min(max(a0, h_min), h_max)
            b1 = min(max(a1, h_min), h_max)
            moved = b0 != a0 or b1 != a1
            a0, a1 = b0, b1
            floor = min_ratio * max(0.0, a0, a1)
            if a0 < floor:
                a0 = floor
                moved = True
            if a1 < floor:
                a1 = floor
                moved = True
            if moved:
                changed += 1
        det = 1.0
        det /= a0
        det /= a1
        det_g[i] = det
        h[i] = math.exp((math.log(a0) + math.log(a1)) / 2)
        axis_lo[i] = min(a0, a1)
        axis_hi[i] = max(a0, a1)
        h00 = -s * a0 * -s + c * a1 * c
        h01 = -s * a0 * c + c * a1 * s
        h11 = c * a0 * c + s * a1 * s
        g00 = -s / a0 * -s + c / a1 * c
        g01 = -s / a0 * c + c / a1 * s
        g11 = c / a0 * c + s / a1 * s
        hten[i, 0, 0], hten[i, 0, 1], hten[i, 1, 0], hten[i, 1, 1] = h00, h01, h01, h11
        gten[i, 0, 0], gten[i, 0, 1], gten[i, 1, 0], gten[i, 1, 1] = g00, g01, g01, g11
    return changed


@njit(cache=True)
def set_from_metric(metric, n, dim, h_min, h_max, min_ratio, limit, hten, gten, det_g, h, axis_lo, axis_hi):
    """H = M^-1/2 (axes clamped by the limiter when `limit`), G = H^-1, det G, the mean h and the
    smallest and largest axes (the timestep's and the neighbour search's lengths).

    Returns the number of particles whose axes the limiter changed.
    """
    if dim == 2:
        return _set_from_metric_2d(metric, n, h_min, h_max, min_ratio, limit, hten, gten, det_g, h, axis_lo,
                                   axis_hi)
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    axes = np.empty(3)
    changed = 0
    for i in range(n):
        sym_eig(metric[i], dim, vals, vecs)
        largest = 0.0
        for k in range(dim):
            axes[k] = 1.0 / math.sqrt(vals[k])
        if limit:
            moved = False
            for k in range(dim):
                a = min(max(axes[k], h_min), h_max)
                if a != axes[k]:
                    moved = True
                axes[k] = a
                largest = max(largest, a)
            for k in range(dim):
                if axes[k] < min_ratio * largest:
                    axes[k] = min_ratio * largest
                    moved = True
            if moved:
                changed += 1
        det = 1.0
        log_sum = 0.0
        lo = axes[0]
        hi = axes[0]
        for k in range(dim):
            det /= axes[k]
            log_sum += math.log(axes[k])
            lo = min(lo, axes[k])
            hi = max(hi, axes[k])
        det_g[i] = det
        h[i] = math.exp(log_sum / dim)
        axis_lo[i] = lo
        axis_hi[i] = hi
        for a in range(dim):
            for b in range(a, dim):          # upper triangle, mirrored: exactly symmetric
                sh = 0.0
                sg = 0.0
                for k in range(dim):
                    sh += vecs[a, k] * axes[k] * vecs[b, k]
                    sg += vecs[a, k] / axes[k] * vecs[b, k]
                hten[i, a, b] = sh
                hten[i, b, a] = sh
                gten[i, a, b] = sg
                gten[i, b, a] = sg
    return changed


@intrinsic
def _fused_multiply_add(typingctx, a, b, c):
    """a b + c rounded once (LLVM's fma), as the BLAS NumPy's matmul calls rounds its products."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fma = cgutils.get_or_insert_function(builder.module, ir.FunctionType(double, [double] * 3), "llvm.fma.f64")
        return builder.call(fma, args)
    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(cache=True)
def start_metrics(gten, rows, dim, out):
    """out[i] = G_i G_i for the slots i in `rows`, rounded as NumPy's `G[rows] @ G[rows]` rounds it where its
    BLAS has a fused kernel, as OpenBLAS has on any x86-64 CPU with FMA (a sum from +0, one fused
    multiply-add per term in term order, a +0 added on the store, so a zero comes out +0): block steps'
    step-start metric M0, whose bits the block runs have always had, without the gather, the matmul's
    call per matrix and the scatter (a third of a millisecond a substep on the tilted pancake)."""
    for k in range(rows.shape[0]):
        i = rows[k]
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for m in range(dim):
                    s = _fused_multiply_add(gten[i, a, m], gten[i, m, b], s)
                out[i, a, b] = s + 0.0


@njit(cache=True)
def finish_metrics(start, start_grad, end_grad, rows, half_steps, due, dim, h_min, h_max, min_ratio, hten, gten,
                   det_g, h, axis_lo, axis_hi):
    """The end of the steps of the slots `rows` (block steps): each one's step-start metric `start[i]`
    advected over half its step with `start_grad[i]` and over the other half with `end_grad[k]` (rows in
    order), then H, G, det G, h and the axes set from it (`set_from_metric`: limited unless `due[k]`, whose
    ideal-H correction follows).  The same operations as advecting and setting the gathered rows (the same
    bits), with no array of rows made outside.  Returns how many the limiter changed."""
    k = rows.shape[0]
    order = np.concatenate((np.flatnonzero(~due), np.flatnonzero(due)))   # the limited rows first, as one block
    metric, grad, steps = np.empty((k, dim, dim)), np.empty((k, dim, dim)), np.empty(k)
    late = np.empty((k, dim, dim))
    for m in range(k):
        i, j = rows[order[m]], order[m]
        steps[m] = half_steps[j]
        for a in range(dim):
            for b in range(dim):
                metric[m, a, b] = start[i, a, b]
                grad[m, a, b] = start_grad[i, a, b]
                late[m, a, b] = end_grad[j, a, b]
    half = np.empty((k, dim, dim))
    advect_metric(metric, grad, k, dim, steps, half)
    advect_metric(half, late, k, dim, steps, metric)
    limited = k - np.count_nonzero(due)
    out_h, out_g = np.empty((k, dim, dim)), np.empty((k, dim, dim))
    out_det, out_mean, out_lo, out_hi = np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    changed = set_from_metric(metric[:limited], limited, dim, h_min, h_max, min_ratio, True, out_h[:limited],
                              out_g[:limited], out_det[:limited], out_mean[:limited], out_lo[:limited],
                              out_hi[:limited])
    set_from_metric(metric[limited:], k - limited, dim, h_min, h_max, min_ratio, False, out_h[limited:],
                    out_g[limited:], out_det[limited:], out_mean[limited:], out_lo[limited:], out_hi[limited:])
    for m in range(k):
        i = rows[order[m]]
        for a in range(dim):
            for b in range(dim):
                hten[i, a, b] = out_h[m, a, b]
                gten[i, a, b] = out_g[m, a, b]
        det_g[i], h[i], axis_lo[i], axis_hi[i] = out_det[m], out_mean[m], out_lo[m], out_hi[m]
    return changed


@njit(cache=True)
def ideal_correction(hten, moment, mass, rho, n, dim, eta_k, weight, out):
    """Metric M of H moved a fraction `weight` (in log space) toward the ideal H.

    Shape: with psi the normalised-frame second moment (trace D), the ideal H is
    sym(H psi^-1/2): psi is isotropic when H matches the spacing in every direction,
    and this fixed-point step converges to the axis ratio of a stretched lattice
    (the damped step, weight < 1, without overshoot).  Size: the geometric-mean axis
    moves toward eta_k (m/rho)^(1/D), the SPH relation.
    """
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    corr = np.empty((3, 3))
    hn = np.empty((3, 3))
    axes = np.empty(3)
    for i in range(n):
        trace = 0.0
        for a in range(dim):
            trace += moment[i, a, a]
        if trace <= 0.0:
            for a in range(dim):
                for b in range(dim):
                    corr[a, b] = 1.0 if a == b else 0.0
        else:
            for a in range(dim):
                for b in range(dim):
                    hn[a, b] = moment[i, a, b] * dim / trace
            sym_eig(hn, dim, vals, vecs)
            for a in range(dim):
                for b in range(dim):
                    s = 0.0
                    for k in range(dim):
                        s += vecs[a, k] * min(max(vals[k], 0.25), 4.0) ** (-0.5 * weight) * vecs[b, k]
                    corr[a, b] = s
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += hten[i, a, k] * corr[k, b]
                hn[a, b] = s
        for a in range(dim):
            for b in range(a + 1, dim):
                m = 0.5 * (hn[a, b] + hn[b, a])
                hn[a, b] = m
                hn[b, a] = m
        sym_eig(hn, dim, vals, vecs)
        log_mean = 0.0
        for k in range(dim):
            axes[k] = vals[k]
            log_mean += math.log(vals[k])
        log_mean /= dim
        target = math.log(eta_k * (mass[i] / rho[i]) ** (1.0 / dim))
        scale = math.exp(weight * (target - log_mean))
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * vecs[b, k] / (axes[k] * scale) ** 2
                out[i, a, b] = s


@njit(cache=True)
def _collapse_rates_2d(vgrad, hten, n, along_axes, out):
    """`collapse_rates` in 2D with the tensors as scalars: the same operations in the same order (the same
    bits)."""
    for i in range(n):
        l00, l01, l10, l11 = vgrad[i, 0, 0], vgrad[i, 0, 1], vgrad[i, 1, 0], vgrad[i, 1, 1]
        s00, s01, s10, s11 = 0.5 * (l00 + l00), 0.5 * (l01 + l10), 0.5 * (l10 + l01), 0.5 * (l11 + l11)
        if not along_axes:
            out[i] = _eig2(s00, 0.5 * (s01 + s10), s11)[0]
            continue
        _, _, c, s = _eig2(hten[i, 0, 0], 0.5 * (hten[i, 0, 1] + hten[i, 1, 0]), hten[i, 1, 1])
        # along the axes (-s, c) and (c, s)
        along0 = -s * s00 * -s + -s * s01 * c + c * s10 * -s + c * s11 * c
        along1 = c * s00 * c + c * s01 * s + s * s10 * c + s * s11 * s
        best = min(math.inf, along0)
        out[i] = min(best, along1)


@njit(cache=True)
def collapse_rates(vgrad, hten, n, dim, along_axes, out):
    """Shrink rate of the fastest-collapsing axis: min_k e_k . S . e_k (S = sym L, e_k the axes of H),
    or the smallest eigenvalue of S when not `along_axes` (isotropic SPH)."""
    if dim == 2:
        _collapse_rates_2d(vgrad, hten, n, along_axes, out)
        return
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    strain = np.empty((3, 3))
    for i in range(n):
        for a in range(dim):
            for b in range(dim):
                strain[a, b] = 0.5 * (vgrad[i, a, b] + vgrad[i, b, a])
        if not along_axes:
            sym_eig(strain, dim, vals, vecs)
            out[i] = vals[0]
            continue
        sym_eig(hten[i], dim, vals, vecs)
        best = math.inf
        for k in range(dim):
            s = 0.0
            for a in range(dim):
                for b in range(dim):
                    s += vecs[a, k] * strain[a, b] * vecs[b, k]
            best = min(best, s)
        out[i] = best


# ---- ideal-H shape estimators (smoothing.ideal_shape, smoothing.ideal_average) --------------------
# Each particle's shape estimate is the log of a unit-determinant H, a traceless symmetric D x D
# tensor ("log shape"); `blend_to_shape` then moves H toward exp(log shape) times the SPH size.

# smoothing.ideal_shape -> kind of `shape_moment` ("normalised_moment", the original step, is `ideal_correction`)
SHAPE_KINDS = {"normalised_newton": 0, "inverse_newton": 1, "real_moment": 2}
_R2 = 1.0 / math.sqrt(2.0)    # the traceless basis's entries (`_traceless_basis`)
_R6 = 1.0 / math.sqrt(6.0)
_ETA_FLOOR2 = 1e-4          # |eta| >= 0.01 in the 1/|eta|^D and 1/|r|^D weights (coincident particles)
RESPONSE_MIN = 0.25         # Newton step: |response eigenvalue| floor (a lattice axis stretch gives ~3, a glass ~1)
STEP_MAX = 0.35             # Newton step: |eigenvalues of delta| cap, a factor 2 in axis ratio per full step
NEWTON_STEP = 0.5           # fraction of the Newton step taken: with neighbour averaging the noise of the
                            # fixed point on a glass grows with the step (median axis ratio 1.054 at 1, 1.044 at 0.5)


@njit(cache=True)
def _pow_half_dim(x, dim):
    """x^(D/2) without a general power."""
    if dim == 2:
        return x
    if dim == 3:
        return x * math.sqrt(x)
    return math.sqrt(x)


@njit(cache=True, inline="always")
def _basis_projections(dim, e0, e1, e2):
    """B_k : e e^T for the basis of `_traceless_basis` (2 components in 2D, 5 in 3D, none in 1D)."""
    if dim == 2:
        return _R2 * (e0 * e0 - e1 * e1), 2.0 * _R2 * e0 * e1, 0.0, 0.0, 0.0
    if dim == 3:
        return (_R2 * (e0 * e0 - e1 * e1), _R6 * (e0 * e0 + e1 * e1 - 2.0 * e2 * e2), 2.0 * _R2 * e0 * e1,
                2.0 * _R2 * e0 * e2, 2.0 * _R2 * e1 * e2)
    return 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def shape_moment(pos, gten, n, offsets, neighbours, dim, box, periodic, kid, kind, out, quartic, inside,
                 row_lo=0, row_hi=-1):
    """The second moment of particle i's neighbours (inside its own support, |eta| < kappa,
    eta = G_i r_ij) that its ideal-H shape is read from, psi = sum_j f(|eta|) e e^T:

    kind 0 (normalised_newton): f = w(|eta|)^2, e = eta_hat   (as `aniso_density` accumulates it)
    kind 1 (inverse_newton):    f = w(|eta|) / |eta|^D, e = eta_hat
    kind 2 (real_moment):       f = w(|eta|) / |r|^D, e = r_hat   (real space, Owen et al. 1998)

    For kinds 0 and 1 also the rank-4 moment sum_j (q f'(q) - 2 f(q)) eta_hat^(x4), q = |eta|, in the
    traceless basis B of `_traceless_basis`: quartic[i, k, l] = sum_j (...) (B_k : e e^T)(B_l : e e^T),
    all that `shape_response` reads of it (3 numbers in 2D instead of the tensor's 16).
    inside[k] = 1 where list entry k lies inside its row's support (|eta| < kappa, coincident included):
    the neighbour means that follow read it instead of measuring every pair again.
    Rows [row_lo, row_hi) only (all n by default: rows are independent, threads may take ranges).
    """
    if row_hi < 0:
        row_hi = n
    kappa = KAPPA[kid]
    y_axis = dim > 1
    z_axis = dim > 2
    floor_dim = _pow_half_dim(_ETA_FLOOR2, dim)
    for i in range(row_lo, row_hi):
        g00, g01, g02, g10, g11, g12, g20, g21, g22 = tensor_components(gten, i, dim)
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        q00 = q01 = q02 = q03 = q04 = q11 = q12 = q13 = q14 = q22 = q23 = q24 = q33 = q34 = q44 = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            dx0 = min_image(pos[i, 0] - pos[j, 0], box, periodic, 0)
            dx1 = min_image(pos[i, 1] - pos[j, 1], box, periodic, 1) if y_axis else 0.0
            dx2 = min_image(pos[i, 2] - pos[j, 2], box, periodic, 2) if z_axis else 0.0
            r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2
            e0, e1, e2 = tensor_times(g00, g01, g02, g10, g11, g12, g20, g21, g22, dx0, dx1, dx2)
            q2 = e0 * e0 + e1 * e1 + e2 * e2
            inside[k] = q2 < kappa * kappa
            if q2 <= 0.0 or q2 >= kappa * kappa:
                continue
            q = math.sqrt(q2)
            w, dw = w_dw(kid, dim, q)
            if kind == 2:
                f = w / (r2 * _pow_half_dim(r2 * max(1.0, _ETA_FLOOR2 / q2), dim))
                m00, m01, m02, m11, m12, m22 = add_sym_outer(m00, m01, m02, m11, m12, m22, f, dx0, dx1, dx2)
                continue
            inv_q2 = 1.0 / q2       # one division per pair: f, df and g below multiply by it
            if kind == 0:
                f = w * w
                df = 2.0 * w * dw
            elif q2 > _ETA_FLOOR2:
                inv_qd = 1.0 / _pow_half_dim(q2, dim) if dim != 2 else inv_q2
                f = w * inv_qd
                df = (dw - dim * w * (q * inv_q2)) * inv_qd
            else:
                f = w / floor_dim
                df = dw / floor_dim
            f *= inv_q2
            g = (q * df - 2.0 * f * q2) * (inv_q2 * inv_q2)
            m00, m01, m02, m11, m12, m22 = add_sym_outer(m00, m01, m02, m11, m12, m22, f, e0, e1, e2)
            p0, p1, p2, p3, p4 = _basis_projections(dim, e0, e1, e2)
            q00 += g * p0 * p0
            q01 += g * p0 * p1
            q11 += g * p1 * p1
            if z_axis:
                q02 += g * p0 * p2
                q03 += g * p0 * p3
                q04 += g * p0 * p4
                q12 += g * p1 * p2
                q13 += g * p1 * p3
                q14 += g * p1 * p4
                q22 += g * p2 * p2
                q23 += g * p2 * p3
                q24 += g * p2 * p4
                q33 += g * p3 * p3
                q34 += g * p3 * p4
                q44 += g * p4 * p4
        _store_symmetric(out, i, dim, m00, m01, m02, m11, m12, m22)
        if kind == 2 or dim == 1:
            continue
        quartic[i, 0, 0] = q00
        quartic[i, 0, 1] = quartic[i, 1, 0] = q01
        quartic[i, 1, 1] = q11
        if z_axis:
            row = (q02, q03, q04, q12, q13, q14, q22, q23, q24, q33, q34, q44)
            c = 0
            for k in range(5):
                for l in range(max(k, 2), 5):
                    quartic[i, k, l] = quartic[i, l, k] = row[c]
                    c += 1


@njit(cache=True, inline="always")
def _store_symmetric(out, i, dim, m00, m01, m02, m11, m12, m22):
    """out[i] = the symmetric D x D matrix of the upper-triangle scalars."""
    out[i, 0, 0] = m00
    if dim > 1:
        out[i, 0, 1] = out[i, 1, 0] = m01
        out[i, 1, 1] = m11
    if dim > 2:
        out[i, 0, 2] = out[i, 2, 0] = m02
        out[i, 1, 2] = out[i, 2, 1] = m12
        out[i, 2, 2] = m22


@njit(cache=True)
def _traceless_basis(dim, basis):
    """Frobenius-orthonormal basis of the traceless symmetric D x D matrices; returns its size."""
    for k in range(5):
        for a in range(3):
            for b in range(3):
                basis[k, a, b] = 0.0
    if dim == 1:
        return 0
    basis[0, 0, 0] = _R2
    basis[0, 1, 1] = -_R2
    if dim == 2:
        basis[1, 0, 1] = _R2
        basis[1, 1, 0] = _R2
        return 2
    basis[1, 0, 0] = _R6
    basis[1, 1, 1] = _R6
    basis[1, 2, 2] = -2.0 * _R6
    k = 2
    for a in range(3):
        for b in range(a + 1, 3):
            basis[k, a, b] = _R2
            basis[k, b, a] = _R2
            k += 1
    return 5


@njit(cache=True)
def real_shape(moment, n, dim, table_x, table_c, out):
    """Real-space estimator (kind 2): the log shape of the ideal H is -c(x) dev(ln psi), x the spread
    of dev(ln psi)'s eigenvalues (each floored at 1e-3 of the largest) and c(x) interpolated in the
    lattice table (table_x, table_c) of `shape_calibration`; an empty moment gives the isotropic shape."""
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    for i in range(n):
        trace = 0.0
        for a in range(dim):
            trace += moment[i, a, a]
        if trace <= 0.0:
            for a in range(dim):
                for b in range(dim):
                    out[i, a, b] = 0.0
            continue
        sym_eig(moment[i], dim, vals, vecs)
        top = vals[dim - 1]
        mean = 0.0
        for k in range(dim):
            vals[k] = math.log(max(vals[k], 1e-3 * top))
            mean += vals[k]
        mean /= dim
        c = np.interp(vals[dim - 1] - vals[0], table_x, table_c)
        for a in range(dim):
            for b in range(a, dim):
                s = 0.0
                for k in range(dim):
                    s -= vecs[a, k] * c * (vals[k] - mean) * vecs[b, k]
                out[i, a, b] = s
                out[i, b, a] = s


@njit(cache=True)
def shape_response(moment, quartic, n, dim, y_out, resp_out):
    """Normalised frames (kinds 0, 1): the ideal H makes P = D psi / tr psi isotropic in the particle's
    own frame, which is exact for any affine image of an isotropic arrangement (lattice or glass).
    Per particle: y = dev ln P (eigenvalues of P clamped to [1/4, 4]) and its response to a change of
    H -> H (I + delta), delta = sum_l c_l B_l traceless symmetric (eta -> (I - delta) eta), in the
    traceless basis B: B_k : dy = sum_l A_kl c_l to first order, with
    A_kl = -(Q_kl + 2 tr(B_k B_l psi)) / (tr psi / D), Q_kl the basis moment of `shape_moment`
    (the rank-4 response -(Q_abcd + I_ac psi_db + psi_ac I_bd) / (tr psi / D), symmetrised in (c, d),
    contracted with B_k and B_l).  A particle with an empty moment gets y = 0 and A = 0."""
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    met = np.empty((3, 3))
    basis = np.empty((5, 3, 3))
    m = _traceless_basis(dim, basis)
    for i in range(n):
        trace = 0.0
        for a in range(dim):
            trace += moment[i, a, a]
        if trace <= 0.0:
            for a in range(dim):
                for b in range(dim):
                    y_out[i, a, b] = 0.0
            for k in range(m):
                for l in range(m):
                    resp_out[i, k, l] = 0.0
            continue
        scale = trace / dim
        for a in range(dim):
            for b in range(dim):
                met[a, b] = moment[i, a, b] / scale
        sym_eig(met, dim, vals, vecs)
        mean = 0.0
        for k in range(dim):
            vals[k] = math.log(min(max(vals[k], 0.25), 4.0))
            mean += vals[k]
        mean /= dim
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * (vals[k] - mean) * vecs[b, k]
                y_out[i, a, b] = s
        for k in range(m):
            for l in range(k, m):
                t = 0.0         # tr(B_k B_l psi)
                for a in range(dim):
                    for b in range(dim):
                        for c in range(dim):
                            t += basis[k, a, b] * basis[l, b, c] * moment[i, c, a]
                r = -(quartic[i, k, l] + 2.0 * t) / scale
                resp_out[i, k, l] = r
                resp_out[i, l, k] = r


def _basis_entries(dim):
    """(a, b) of a nonzero entry of each element of `_traceless_basis` (its size: their number)."""
    basis = np.zeros((5, 3, 3))
    m = _traceless_basis(dim, basis)
    return [tuple(np.argwhere(basis[k] != 0.0)[-1]) for k in range(m)]


def response_buffer(total, dim):
    """Array for `shape_response`'s A (one row per slot, ghosts included, for the neighbour means)."""
    m = len(_basis_entries(dim))
    return np.zeros((total, m, m))


def mirror_response(field, signs):
    """Wall-mirror ghosts of A (`shape_response`): the reflection diag(s) maps B_k to s_a s_b B_k, (a, b)
    any nonzero entry of the basis element (1 for the diagonal ones), so A_kl picks up that factor for k
    and for l (s = the slot's ghost sign; 1 for remote ghosts)."""
    flip = np.ones((len(signs), field.shape[1]))
    for k, (a, b) in enumerate(_basis_entries(signs.shape[1])):
        flip[:, k] = signs[:, a] * signs[:, b]
    field *= flip[:, :, None] * flip[:, None, :]


@njit(cache=True, inline="always")
def _floored_response(a):
    """A response eigenvalue kept at |a| >= RESPONSE_MIN with its sign (`newton_shape`)."""
    if abs(a) < RESPONSE_MIN:
        return RESPONSE_MIN if a >= 0.0 else -RESPONSE_MIN
    return a


@njit(cache=True, inline="always")
def _from_eig2(f_lo, f_hi, c, s):
    """The symmetric 2 x 2 V diag(f_lo, f_hi) V^T for `_eig2`'s eigenvectors (-s, c) and (c, s)."""
    return f_lo * s * s + f_hi * c * c, -f_lo * s * c + f_hi * c * s, f_lo * c * c + f_hi * s * s


@njit(cache=True)
def _newton_shape_2d(gten, y, resp, n, out):
    """`newton_shape` in 2D with every tensor as scalars (B_0 = diag(1, -1) / sqrt 2, B_1 the symmetric
    off-diagonal one): the same step, closed-form eigen-decompositions."""
    for i in range(n):
        rhs0 = _R2 * (y[i, 0, 0] - y[i, 1, 1])
        rhs1 = _R2 * (y[i, 0, 1] + y[i, 1, 0])
        a_lo, a_hi, c, s = _eig2(resp[i, 0, 0], 0.5 * (resp[i, 0, 1] + resp[i, 1, 0]), resp[i, 1, 1])
        coef_lo = -NEWTON_STEP * (c * rhs1 - s * rhs0) / _floored_response(a_lo)
        coef_hi = -NEWTON_STEP * (c * rhs0 + s * rhs1) / _floored_response(a_hi)
        d0 = c * coef_hi - s * coef_lo         # delta = d0 B_0 + d1 B_1
        d1 = c * coef_lo + s * coef_hi
        lo, hi, c, s = _eig2(_R2 * d0, _R2 * d1, -_R2 * d0)
        e00, e01, e11 = _from_eig2(math.exp(-2.0 * min(max(lo, -STEP_MAX), STEP_MAX)),
                                   math.exp(-2.0 * min(max(hi, -STEP_MAX), STEP_MAX)), c, s)
        g00, g01, g10, g11 = gten[i, 0, 0], gten[i, 0, 1], gten[i, 1, 0], gten[i, 1, 1]
        t00, t01 = e00 * g00 + e01 * g10, e00 * g01 + e01 * g11        # exp(-2 delta) G
        t10, t11 = e01 * g00 + e11 * g10, e01 * g01 + e11 * g11
        lo, hi, c, s = _eig2(g00 * t00 + g01 * t10, 0.5 * (g00 * t01 + g01 * t11 + g10 * t00 + g11 * t10),
                             g10 * t01 + g11 * t11)
        half = 0.25 * (math.log(hi) - math.log(lo))       # ln of H's axes are -ln(eigenvalue) / 2, about their mean
        o00, o01, o11 = _from_eig2(half, -half, c, s)
        out[i, 0, 0] = o00
        out[i, 0, 1] = out[i, 1, 0] = o01
        out[i, 1, 1] = o11


@njit(cache=True)
def newton_shape(gten, y, resp, n, dim, out):
    """Log shape of the ideal H from y and its response A (`shape_response`, possibly neighbour means):
    one Newton step delta = -A^-1 y on the traceless symmetric matrices (A in the Frobenius-orthonormal
    basis B), the eigenvalues a of A kept at |a| >= RESPONSE_MIN with their sign
    (a square lattice responds with opposite signs to a stretch along its axes and along its
    diagonals, so any fixed gain runs away along one of them), those of delta capped at STEP_MAX;
    the estimate's metric is G exp(-2 delta) G."""
    if dim == 2:
        _newton_shape_2d(gten, y, resp, n, out)
    else:
        _newton_shape_nd(gten, y, resp, n, dim, out)


@njit(cache=True)
def _newton_shape_nd(gten, y, resp, n, dim, out):
    """`newton_shape` for any D with small arrays and Jacobi rotations (1D and 3D; 2D checks its
    scalar form against it)."""
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    delta = np.empty((3, 3))
    met = np.empty((3, 3))
    tmp = np.empty((3, 3))
    basis = np.empty((5, 3, 3))
    m = _traceless_basis(dim, basis)
    amat = np.empty((5, 5))
    lam = np.empty(5)
    vec = np.empty((5, 5))
    work = np.empty((5, 5))
    rhs = np.empty(5)
    for i in range(n):
        for k in range(m):
            s = 0.0
            for a in range(dim):
                for b in range(dim):
                    s += basis[k, a, b] * y[i, a, b]
            rhs[k] = s
            for l in range(m):
                amat[k, l] = resp[i, k, l]
        _small_eig(amat, m, lam, vec, work)
        for a in range(dim):
            for b in range(dim):
                delta[a, b] = 0.0
        for k in range(m):
            proj = 0.0
            for l in range(m):
                proj += vec[l, k] * rhs[l]
            coef = -NEWTON_STEP * proj / _floored_response(lam[k])
            for l in range(m):
                for a in range(dim):
                    for b in range(dim):
                        delta[a, b] += coef * vec[l, k] * basis[l, a, b]
        sym_eig(delta, dim, vals, vecs)
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * math.exp(-2.0 * min(max(vals[k], -STEP_MAX), STEP_MAX)) * vecs[b, k]
                tmp[a, b] = s
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += tmp[a, k] * gten[i, k, b]
                delta[a, b] = s
        for a in range(dim):
            for b in range(a, dim):
                s = 0.0
                for k in range(dim):
                    s += gten[i, a, k] * delta[k, b]
                met[a, b] = s
                met[b, a] = s
        sym_eig(met, dim, vals, vecs)
        mean = 0.0
        for k in range(dim):
            vals[k] = -0.5 * math.log(vals[k])      # ln of the axes of H
            mean += vals[k]
        mean /= dim
        for a in range(dim):
            for b in range(a, dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * (vals[k] - mean) * vecs[b, k]
                out[i, a, b] = s
                out[i, b, a] = s


@njit(cache=True, nogil=True)
def neighbour_mean(field, n, offsets, neighbours, inside, out, row_lo=0, row_hi=-1):
    """Uniform mean of field (one row of values per slot) over particle i and its neighbours inside
    i's support (`inside`, from `shape_moment`'s pass); rows [row_lo, row_hi) only (all n by default)."""
    if row_hi < 0:
        row_hi = n
    width = field.shape[1]
    for i in range(row_lo, row_hi):
        count = 1.0
        for c in range(width):
            out[i, c] = field[i, c]
        for k in range(offsets[i], offsets[i + 1]):
            if not inside[k]:
                continue
            j = neighbours[k]
            count += 1.0
            for c in range(width):
                out[i, c] += field[j, c]
        for c in range(width):
            out[i, c] /= count


@njit(cache=True)
def _blend_to_shape_2d(hten, log_shape, mass, rho, n, eta_k, weight, out):
    """`blend_to_shape` in 2D with the tensors as scalars and closed-form eigen-decompositions."""
    keep = 1.0 - weight
    for i in range(n):
        lo, hi, c, s = _eig2(hten[i, 0, 0], 0.5 * (hten[i, 0, 1] + hten[i, 1, 0]), hten[i, 1, 1])
        l_lo, l_hi = math.log(lo), math.log(hi)
        mean = 0.5 * (l_lo + l_hi)
        size = keep * mean + weight * math.log(eta_k * math.sqrt(mass[i] / rho[i]))
        d00, d01, d11 = _from_eig2(l_lo - mean, l_hi - mean, c, s)
        lo, hi, c, s = _eig2(keep * d00 + weight * log_shape[i, 0, 0] + size,
                             keep * d01 + weight * 0.5 * (log_shape[i, 0, 1] + log_shape[i, 1, 0]),
                             keep * d11 + weight * log_shape[i, 1, 1] + size)
        m00, m01, m11 = _from_eig2(math.exp(-2.0 * lo), math.exp(-2.0 * hi), c, s)
        out[i, 0, 0] = m00
        out[i, 0, 1] = out[i, 1, 0] = m01
        out[i, 1, 1] = m11


@njit(cache=True)
def blend_to_shape(hten, log_shape, mass, rho, n, dim, eta_k, weight, out):
    """Metric M of H moved a fraction `weight` toward the ideal H, log-Euclidean: the traceless part of
    ln H moves toward `log_shape`, the mean of ln(axes) toward ln(eta_k (m/rho)^(1/D)) (the SPH size)."""
    if dim == 2:
        _blend_to_shape_2d(hten, log_shape, mass, rho, n, eta_k, weight, out)
    else:
        _blend_to_shape_nd(hten, log_shape, mass, rho, n, dim, eta_k, weight, out)


@njit(cache=True)
def _blend_to_shape_nd(hten, log_shape, mass, rho, n, dim, eta_k, weight, out):
    """`blend_to_shape` for any D with small arrays (1D and 3D; 2D checks its scalar form against it)."""
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    logh = np.empty((3, 3))
    for i in range(n):
        sym_eig(hten[i], dim, vals, vecs)
        mean = 0.0
        for k in range(dim):
            vals[k] = math.log(vals[k])
            mean += vals[k]
        mean /= dim
        size = (1.0 - weight) * mean + weight * math.log(eta_k * (mass[i] / rho[i]) ** (1.0 / dim))
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * (vals[k] - mean) * vecs[b, k]
                logh[a, b] = (1.0 - weight) * s + weight * log_shape[i, a, b]
            logh[a, a] += size
        sym_eig(logh, dim, vals, vecs)
        for a in range(dim):
            for b in range(a, dim):
                s = 0.0
                for k in range(dim):
                    s += vecs[a, k] * math.exp(-2.0 * vals[k]) * vecs[b, k]
                out[i, a, b] = s
                out[i, b, a] = s


def moment_buffers(kind, n, dim):
    """Arrays for `shape_moment`: psi, and the rank-4 moment in the traceless basis (a dummy for the
    real-space kind)."""
    quartic_n = n if kind != 2 else 1
    m = max(len(_basis_entries(dim)), 1)
    return np.empty((n, dim, dim)), np.zeros((quartic_n, m, m))


def _lattice_ball(dim, radius):
    """Integer points q != 0 with |q| < radius."""
    r = int(math.ceil(radius))
    axes = [np.arange(-r, r + 1)] * dim
    q = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1).astype(np.float64)
    norm = np.sqrt((q * q).sum(axis=1))
    return q[(norm > 0) & (norm < radius)]


def centre_moment(kind, dim, kid, pos, hten):
    """psi and the basis rank-4 moment (`shape_moment`) of a particle at the origin with neighbours `pos` and tensor `hten`."""
    pts = np.vstack([np.zeros((1, dim)), pos])
    gten = np.zeros((len(pts), dim, dim))
    gten[0] = np.linalg.inv(hten)
    psi, quartic = moment_buffers(kind, 1, dim)
    offsets = np.array([0, len(pos)], dtype=np.int64)
    neighbours = np.arange(1, len(pts), dtype=np.int64)
    shape_moment(pts, gten, 1, offsets, neighbours, dim, np.ones(3), np.zeros(3, dtype=np.bool_), kid, kind,
                 psi, quartic, np.empty(len(pos), dtype=np.bool_))
    return psi[0], quartic[0]


REAL_TABLE_RATIOS = (1.1, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 15.0, 20.0)


def shape_calibration(kind, dim, kid, eta_k):
    """The real-space estimator's calibration for this kernel, eta and dimension: the (hyper)cubic
    lattice stretched uniaxially s:1 (spacing s along the first axis, unit cell volume 1) with its
    exact H (eta_k times the spacings) gives the spread x(s) of the eigenvalues of dev(ln psi), and
    c(x) = ln(s) / x over REAL_TABLE_RATIOS (c(0) from the smallest stretch; beyond the table the
    last c).  Returns (table_x, table_c); the normalised-frame kinds need none (dummies)."""
    if kind != 2 or dim == 1:
        return np.zeros(2), np.zeros(2)
    ball = _lattice_ball(dim, KAPPA[kid] * eta_k * 1.5)
    xs, cs = [0.0], []
    for s in REAL_TABLE_RATIOS:
        spacing = np.ones(dim)
        spacing[0] = s
        spacing /= s ** (1.0 / dim)
        psi, _ = centre_moment(kind, dim, kid, ball * spacing, np.diag(eta_k * spacing))
        y = np.log(np.linalg.eigvalsh(psi))
        xs.append(y[-1] - y[0])
        cs.append(math.log(s) / xs[-1])
    return np.array(xs), np.array([cs[0]] + cs)
