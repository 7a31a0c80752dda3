"""SPH hydrodynamics loops: density with adaptive h, and the momentum / energy equations.

Pure functions on arrays.  Loops run over the local particles [0, n_local) and
read neighbours (local or ghost) through a CSR list; they write only local
entries.  Pair terms use the kernel average W_ij = (W(r, h_i) + W(r, h_j)) / 2,
so each pair force is antisymmetric and momentum and energy are conserved to
round-off (method note, section 3).
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from .neighbours import min_image
from .rows import row_chunks, run_chunks
from .sph_kernel import KAPPA, NORM, w_dw


# The h-density iteration's settings: rho_i h_i^D = m_i eta_k^D to relative `tol` in at most `max_iter`
# steps, h within [h_min, h_max].
HSolve = namedtuple("HSolve", "eta_k tol max_iter h_min h_max")


def h_solve(eta_k, tol, max_iter, h_min, h_max):
    """`HSolve` with each value of one type whatever the caller passed (one compiled kernel)."""
    return HSolve(float(eta_k), float(tol), int(max_iter), float(h_min), float(h_max))


@njit(cache=True, nogil=True)
def density_h(pos, mass, h, rho, n_local, pairs, list_radius, dim, box, periodic, kid, solve, outside, row_lo=0,
              row_hi=-1, rows=None):
    """Solve rho_i(h_i) h_i^D = m_i eta_k^D per local particle by safeguarded Newton (`solve`: `HSolve`).

    rho_i = sum_j m_j W(r_ij, h_i) (gather, own h, self term included).  h is
    capped so that its support stays inside the particle's list radius; a
    particle whose root lies beyond it is counted in the return value (the
    caller rebuilds the list with a larger radius and calls again); `outside[i]` marks them.
    The distances of the neighbours that the capped support can reach are found once per particle;
    each Newton iteration then sums kernel values only.  Once a sum is within `tol`, one more Newton
    step puts h at the root to ~tol^2 (so runs whose sums differ only in round-off, 1 vs N ranks, agree
    far below tol), and rho is taken from the constraint rho_i = m_i (eta_k / h_i)^D it then satisfies
    to ~tol^2, without summing again (as Phantom defines it); a step that a bound clips is summed again.
    Rows [row_lo, row_hi) only (all local rows by default; rows are independent, so threads may take
    disjoint ranges); with `rows` (block steps: the active slots, ascending) positions [row_lo, row_hi)
    of it.  Returns (n_outside_list, max_iterations_used).
    """
    if row_hi < 0:
        row_hi = n_local if rows is None else rows.shape[0]
    offsets, neighbours = pairs.offsets, pairs.neighbours
    eta_k, tol, max_iter, h_min, h_max = solve.eta_k, solve.tol, solve.max_iter, solve.h_min, solve.h_max
    kappa = KAPPA[kid]
    norm = NORM[kid, dim - 1]
    w0, _ = w_dw(kid, dim, 0.0)
    n_outside = 0
    worst = 0
    longest = 0
    for ii in range(row_lo, row_hi):
        i = ii if rows is None else rows[ii]
        longest = max(longest, offsets[i + 1] - offsets[i])
    r_near = np.empty(longest)
    m_near = np.empty(longest)
    for ii in range(row_lo, row_hi):
        i = ii if rows is None else rows[ii]
        outside[i] = 0
        target = mass[i] * eta_k ** dim
        hi_cap = min(h_max, list_radius[i] / kappa)
        reach2 = (kappa * hi_cap) ** 2
        n_near = 0
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            r2 = 0.0
            for d in range(dim):
                dx = min_image(pos[i, d] - pos[j, d], box, periodic, d)
                r2 += dx * dx
            if r2 < reach2:
                r_near[n_near] = math.sqrt(r2)
                m_near[n_near] = mass[j]
                n_near += 1
        hh = min(max(h[i], h_min), hi_cap)
        lo_b = 0.0
        hi_b = math.inf
        r_i = 0.0
        it = 0
        polished = False
        while True:
            it += 1
            inv_h = 1.0 / hh
            s = mass[i] * w0          # sum m_j w(q)
            ds = 0.0                  # sum m_j q w'(q)
            for k in range(n_near):
                q = r_near[k] * inv_h
                if q < kappa:
                    w, dw = w_dw(kid, dim, q)
                    s += m_near[k] * w
                    ds += m_near[k] * q * dw
            # rho h^D = norm * s ;  d(rho h^D)/dh = -norm * ds / h
            f = norm * s - target
            r_i = norm * s * inv_h ** dim
            if polished or it >= max_iter:
                break
            converged = abs(f) <= tol * target
            if f == 0.0:
                break
            if f < 0.0:
                lo_b = hh
                if hh >= hi_cap:
                    if hi_cap < h_max and not converged:
                        n_outside += 1
                        outside[i] = 1
                    break
            else:
                hi_b = hh
                if hh <= h_min:
                    break
            fp = -norm * ds * inv_h
            new = hh - f / fp if fp > 0.0 else -1.0
            if not (lo_b < new < hi_b):
                if converged:          # converged already: only a Newton polish, never a bisection
                    break
                new = 0.5 * (lo_b + hi_b) if hi_b < math.inf else 1.5 * hh
            hh = min(max(new, h_min), hi_cap)
            if converged:
                if hh == new:
                    r_i = target / hh ** dim
                    break
                polished = True       # the polish was clipped: sum once more at the bound
        worst = max(worst, it)
        h[i] = hh
        rho[i] = r_i
    return n_outside, worst


@njit(cache=True, inline="always")
def inverse_small(a, dim, out):
    """Inverse of a 1x1, 2x2 or 3x3 matrix into `out` (adjugate / determinant); returns det."""
    if dim == 1:
        det = a[0, 0]
        out[0, 0] = 1.0 / det
        return det
    if dim == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        out[0, 0] = a[1, 1] / det
        out[0, 1] = -a[0, 1] / det
        out[1, 0] = -a[1, 0] / det
        out[1, 1] = a[0, 0] / det
        return det
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    out[0, 0] = c00 / det
    out[1, 0] = c01 / det
    out[2, 0] = c02 / det
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) / det
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) / det
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) / det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det
    return det


@njit(cache=True, inline="always")
def inverse_times(a00, a01, a02, a10, a11, a12, a20, a21, a22, dim, x0, x1, x2):
    """A^-1 x of a D x D matrix and a vector held as scalars: `inverse_small`'s adjugate / determinant
    and the product in the same order (the same bits), without the arrays."""
    if dim == 1:
        return 0.0 + 1.0 / a00 * x0, 0.0, 0.0
    if dim == 2:
        det = a00 * a11 - a01 * a10
        i00, i01, i10, i11 = a11 / det, -a01 / det, -a10 / det, a00 / det
        return 0.0 + i00 * x0 + i01 * x1, 0.0 + i10 * x0 + i11 * x1, 0.0
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    i00, i10, i20 = c00 / det, c01 / det, c02 / det
    i01 = (a02 * a21 - a01 * a22) / det
    i11 = (a00 * a22 - a02 * a20) / det
    i21 = (a01 * a20 - a00 * a21) / det
    i02 = (a01 * a12 - a02 * a11) / det
    i12 = (a02 * a10 - a00 * a12) / det
    i22 = (a00 * a11 - a01 * a10) / det
    return (0.0 + i00 * x0 + i01 * x1 + i02 * x2, 0.0 + i10 * x0 + i11 * x1 + i12 * x2,
            0.0 + i20 * x0 + i21 * x1 + i22 * x2)


@njit(cache=True)
def aniso_value(kid, dim, g, det_g, dx):
    """W(r, G) = det(G) C w(|G r|)."""
    q2 = 0.0
    for a in range(dim):
        e = 0.0
        for b in range(dim):
            e += g[a, b] * dx[b]
        q2 += e * e
    w, _ = w_dw(kid, dim, math.sqrt(q2))
    return NORM[kid, dim - 1] * det_g * w


@njit(cache=True)
def metric_squares(gten, n, dim, out):
    """M = G G per slot (G symmetric): |G r|^2 = r . M r and the kernel gradient's direction M r."""
    for i in range(n):
        for a in range(dim):
            for b in range(dim):
                s = 0.0
                for k in range(dim):
                    s += gten[i, a, k] * gten[i, k, b]
                out[i, a, b] = s


@njit(cache=True, inline="always")
def tensor_components(gten, i, dim):
    """Slot i's D x D tensor as nine scalars (row by row), 0 beyond `dim`: registers, not memory."""
    y_axis = dim > 1
    z_axis = dim > 2
    return (gten[i, 0, 0], gten[i, 0, 1] if y_axis else 0.0, gten[i, 0, 2] if z_axis else 0.0,
            gten[i, 1, 0] if y_axis else 0.0, gten[i, 1, 1] if y_axis else 0.0, gten[i, 1, 2] if z_axis else 0.0,
            gten[i, 2, 0] if z_axis else 0.0, gten[i, 2, 1] if z_axis else 0.0, gten[i, 2, 2] if z_axis else 0.0)


@njit(cache=True, inline="always")
def tensor_times(t00, t01, t02, t10, t11, t12, t20, t21, t22, x0, x1, x2):
    """T x of a tensor and a vector held as scalars (registers: a helper taking arrays would pay a
    reference count per pair)."""
    return (t00 * x0 + t01 * x1 + t02 * x2, t10 * x0 + t11 * x1 + t12 * x2, t20 * x0 + t21 * x1 + t22 * x2)


@njit(cache=True, inline="always")
def add_sym_outer(m00, m01, m02, m11, m12, m22, f, a0, a1, a2):
    """The upper triangle of m + f a a^T, held as scalars (the moment sums of the density and shape passes)."""
    return (m00 + f * a0 * a0, m01 + f * a0 * a1, m02 + f * a0 * a2, m11 + f * a1 * a1, m12 + f * a1 * a2,
            m22 + f * a2 * a2)


@njit(cache=True, inline="always")
def gradient_factor(kid, dim, norm, det_g, q2, kappa2):
    """f with grad_r W(r, G) = f M r: det(G) C w'(q) / q, q^2 = r . M r; 0 outside the support."""
    if q2 <= 0.0 or q2 >= kappa2:
        return 0.0
    q = math.sqrt(q2)
    _, dw = w_dw(kid, dim, q)
    return norm * det_g * dw / q


@njit(cache=True)
def aniso_gradient(kid, dim, norm, g, det_g, dx, out, eta):
    """grad_r W(r, G) = det(G) C w'(|eta|) G eta / |eta|, eta = G r, into `out`; returns |eta|.

    Zero outside the support and at r = 0.  G is symmetric; `eta` is scratch space.
    """
    q2 = 0.0
    for a in range(dim):
        e = 0.0
        for b in range(dim):
            e += g[a, b] * dx[b]
        eta[a] = e
        q2 += e * e
    q = math.sqrt(q2)
    for a in range(dim):
        out[a] = 0.0
    if q <= 0.0 or q >= KAPPA[kid]:
        return q
    _, dw = w_dw(kid, dim, q)
    f = norm * det_g * dw / q
    for a in range(dim):
        s = 0.0
        for b in range(dim):
            s += g[a, b] * eta[b]
        out[a] = f * s
    return q


# What a pair with no heated member does with its viscosity (the caustic switch's `caustic_energy`).
UNHEATED_LOST, UNHEATED_TO_CLOSER, UNHEATED_INVISCID = 0, 1, 2


@njit(cache=True, inline="always")
def sph_pair_factors(kid, dim, norm, r, inv_r, r2, hi, hj, inv_hi, inv_hj, gfac_i, gfac_j, si2, sj2,
                     tensor_average):
    """(f_i, f_j, f_ij): grad W(r, h_i) = f_i r and grad W(r, h_j) = f_j r (each member's own kernel) and
    the pair's mean gradient f_ij r, the average
    of both kernels' or, with `tensor_average`, that of W(r, (h_i + h_j) / 2).  `gfac` = C_D / h^(D+1)
    and 1/h come per slot (`sph_slot_terms`), so a pair costs no power and one division.  Scalars in and
    out: a pair function that took arrays would pay a reference count per array and pair (2.5x on the
    force loop)."""
    fi = 0.0
    if r2 < si2:
        _, dwi = w_dw(kid, dim, r * inv_hi)
        fi = gfac_i * dwi * inv_r
    fj = 0.0
    if r2 < sj2:
        _, dwj = w_dw(kid, dim, r * inv_hj)
        fj = gfac_j * dwj * inv_r
    if tensor_average:
        hm = 0.5 * (hi + hj)
        _, dwm = w_dw(kid, dim, r / hm)
        return fi, fj, norm * dwm / (hm ** (dim + 1) * r)
    return fi, fj, 0.5 * (fi + fj)


@njit(cache=True)
def sph_slot_terms(h, pressure, rho, dim, norm, out):
    """Per slot, once per force pass instead of once per pair: 1/h, C_D / h^(D+1), P / rho^2 (0 in
    the store's unused slots, where h and rho are 0) and h."""
    for s in range(out.shape[0]):
        if h[s] > 0.0 and rho[s] > 0.0:
            inv_h = 1.0 / h[s]
            out[s, 0] = inv_h
            out[s, 1] = norm * inv_h ** (dim + 1)
            out[s, 2] = pressure[s] / (rho[s] * rho[s])
        else:
            out[s, 0] = out[s, 1] = out[s, 2] = 0.0
        out[s, 3] = h[s]


@njit(cache=True, inline="always")
def sph_mu(visc_length, hi, hj, vr_h, r2, eps2):
    """mu_ij = h_ij v.r / (r^2 + eps^2 h_ij^2) of an approaching pair, h_ij = visc_length x the mean h."""
    hij = 0.5 * visc_length * (hi + hj)
    return hij * vr_h / (r2 + eps2 * hij * hij)


@njit(cache=True, inline="always")
def monaghan_pi(mu, alpha_i, alpha_j, balsara_i, balsara_j, cs_i, cs_j, rho_i, rho_j, alpha_beta_ratio):
    """Pi_ij = f_ij (-a_ij c_ij mu + b_ij mu^2) / rho_ij: mean alpha, Balsara factor, sound speed, density."""
    aij = 0.5 * (alpha_i + alpha_j) * 0.5 * (balsara_i + balsara_j)
    cij = 0.5 * (cs_i + cs_j)
    return (-aij * cij * mu + alpha_beta_ratio * aij * mu * mu) / (0.5 * (rho_i + rho_j))


@njit(cache=True, inline="always")
def heating_shares(heat_i, heat_j, inversion_i, inversion_j, unheated, visc):
    """(share of the pair's viscous dissipation that i takes, j's share, whether it is lost): 2 heat_i /
    (heat_i + heat_j) for i when either is heated; with neither, all to the member closer to inversion
    (halves on a tie) or none (lost, when the pair has viscosity).  j takes 2 minus i's share, so the
    shares sum to exactly 2 (one division per pair)."""
    heat_sum = heat_i + heat_j
    if heat_sum > 0.0:
        share_i = 2.0 * heat_i / heat_sum
        return share_i, 2.0 - share_i, False
    if unheated == UNHEATED_TO_CLOSER:
        share_i = 2.0 if inversion_i > inversion_j else (1.0 if inversion_i == inversion_j else 0.0)
        return share_i, 2.0 - share_i, False
    return 0.0, 0.0, visc != 0.0


@njit(cache=True, inline="always")
def pair_energy(own_term, q_press, symmetric_energy, share, visc, gv, gv_h):
    """One member's du/dt from a pair, per unit mass of the other: the pressure work (its own P/rho^2, or
    half the pair's with `symmetric_energy`) on v_ij . grad W, and its share of the viscous heating."""
    return (0.5 * q_press if symmetric_energy else own_term) * gv + share * 0.5 * visc * gv_h


@njit(cache=True, inline="always")
def conduction(alpha_u, rho_i, rho_j, p_i, p_j, du_ij, gr, r):
    """Price (2008) artificial conductivity of a pair, per unit mass of the other member, for i (j takes
    minus it): alpha_u v_u (u_i - u_j) / rho_ij (r . grad W) / r with v_u = sqrt(|P_i - P_j| / rho_ij)."""
    if alpha_u <= 0.0:
        return 0.0
    rho_ij = 0.5 * (rho_i + rho_j)
    v_u = math.sqrt(abs(p_i - p_j) / rho_ij)
    return alpha_u * v_u * du_ij / rho_ij * gr / r


# The force pass's inputs, in named groups (a kernel of ~40 positional arguments was the alternative).
# `Particles`, the per-slot fields the pairs read; the smoothing, `ScalarSmoothing` (SPH) or
# `TensorSmoothing` (ASPH), whose type selects the pair geometry at compile time; `ForceSums`, what the
# pass writes; `ForceSettings`, its scalars; `PairList`, the CSR neighbour list.
Particles = namedtuple("Particles", "pos vel mass u rho pressure cs alpha balsara heat inversion")
ScalarSmoothing = namedtuple("ScalarSmoothing", "h")
TensorSmoothing = namedtuple("TensorSmoothing", "hten gten mten det_g")
ForceSums = namedtuple("ForceSums", "acc dudt divv curlv vsig vgrad vcorr dudt_lost")
PairSums = namedtuple("PairSums", "acc dudt divv curl vsig vgrad vcorr dudt_lost")
ForceSettings = namedtuple("ForceSettings", "dim box periodic kid tensor_average alpha_beta_ratio eps2 visc_length "
                                            "symmetric_energy alpha_u want_gradient hubble unheated")
PairList = namedtuple("PairList", "offsets neighbours")


def force_settings(dim, box, periodic, kid, tensor_average, alpha_beta_ratio, eps2, symmetric_energy, alpha_u,
                   want_gradient, hubble, unheated, visc_length=None):
    """`ForceSettings` with every scalar of one type whatever the caller passed (one compiled loop), and
    mu_ij's length `visc_length` x the pair's mean h (None: kappa / 2, half the support)."""
    return ForceSettings(int(dim), box, periodic, int(kid), bool(tensor_average), float(alpha_beta_ratio),
                         float(eps2), 0.5 * KAPPA[kid] if visc_length is None else float(visc_length),
                         bool(symmetric_energy), float(alpha_u), int(want_gradient), float(hubble), int(unheated))


def hydro_forces(smoothing, particles, sums, settings, pairs, n_local, threads=1, rows=None, active=None):
    """Momentum and energy equations with Monaghan artificial viscosity, SPH or ASPH.

    dv_i/dt = -sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2 + Pi_ij) grad W_ij
    du_i/dt = sum_j m_j (P_i/rho_i^2 + s_ij Pi_ij / 2) v_ij . grad W_ij        (compatible form)
         or   1/2 sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2 + s_ij Pi_ij) v_ij . grad W_ij  (symmetric)
    with s_ij = 2 heat_i / (heat_i + heat_j): 1 when every particle is heated; a pair's dissipation
    goes to whichever members are heated (the caustic switch's gate).  A pair with no heated member
    (`unheated`): 0 loses its dissipation (s_ij = 0; the rate per unit mass of i is summed in
    `dudt_lost`), 1 gives all of it to the member closer to inversion (larger `inversion` = 1/tau;
    halves on a tie), 2 feels no viscosity at all; 1 and 2 conserve energy exactly.
    Both conserve total energy exactly with the antisymmetric momentum equation;
    the compatible form makes du_i proportional to P_i, so pdV work can never
    drive a cold particle's u negative next to a hot one (the symmetric form can).
    grad W_ij is the kernel average (grad W(r, h_i) + grad W(r, h_j)) / 2, or with
    `tensor_average` the gradient of W(r, (h_i + h_j)/2) (ASPH: W(r, (G_i + G_j)/2)).
    `ScalarSmoothing` (SPH) uses the scalar h; `TensorSmoothing` (ASPH) uses the tensors
    G = H^-1 (`gten`, `det_g`; `mten` = G G, from `metric_squares`, so that a candidate outside both
    ellipses costs two quadratic forms) and, for the viscosity, eta_ij = Hbar^-1 r with
    Hbar = (H_i + H_j)/2, so an isotropic H = h I gives the SPH numbers.
    Artificial conductivity (Price 2008), when alpha_u > 0, adds
    du_i += sum_j m_j alpha_u v_u (u_i - u_j) / rho_ij  r_hat . grad W_ij, v_u = sqrt(|P_i - P_j| / rho_ij):
    it diffuses u only across pressure jumps (the start-up blip at a contact), antisymmetrically.
    Pi_ij = f_ij (-a_ij c_ij mu_ij + b_ij mu_ij^2) / rho_ij for approaching pairs, mu_ij's length h_ij
    `visc_length` times the pair's mean h (ASPH: Hbar; kappa / 2 is half the support, the same length
    for every kernel at equal support; 1: the kernel's own h, as Monaghan writes it for the Gaussian),
    a_ij = (alpha_i + alpha_j)/2, b_ij = alpha_beta_ratio * a_ij, f_ij the mean Balsara factor.
    Also returns, per particle, the velocity gradient L_i = -(1/rho_i) sum_j m_j v_ij (x) grad W(r, h_i)
    (own kernel) when `want_gradient` >= 1 (ASPH and the switches that read L; otherwise `vgrad` is left
    alone), the matrix C_i = -(1/rho_i) sum_j m_j r_ij (x) grad W(r, h_i) (= I for an exact estimate;
    L C^-1 is the linearly corrected gradient) when it is 2, div v = tr L, |curl v|, and the
    largest signal velocity c_i + c_j - 3 min(v_ij . r_hat, 0) for the Courant condition.
    Each pair of rows in one range [row_lo, row_hi) is visited once, from its lower slot, and both members
    are updated (half the pair work of a gather loop); a pair with a ghost, or with a row of another range,
    updates only the member in this range (the ghost's owner rank, or the other range, computes the other
    half), so a range writes its own rows only.
    With `threads` > 1 the rows are split into that many ranges of about equal list length, run at once
    (the kernels release the GIL) with no copies to add up: only the pairs across a range boundary are
    computed twice.  The result then differs from one thread's in round-off only, and is the same for the
    same thread count.
    Comoving runs pass peculiar velocities and `hubble` = a H: the viscosity, its heating and the
    signal speed then see the physical velocity difference v_ij + a H r_ij (Hubble flow included);
    the pdV term and the velocity gradient stay peculiar (the driver adds the expansion terms).
    Block steps: `rows`, the active slots in ascending order, and `active` (1 on them, over every
    slot) compute those rows only; every other row keeps its values.
    """
    s, p, dim = sums, particles, settings.dim
    if isinstance(smoothing, TensorSmoothing) and settings.want_gradient < 1:
        raise ValueError("ASPH sums the velocity gradient (H evolves with it): want_gradient must be 1 or 2")
    zero_force_outputs(n_local, dim, p.cs, settings.want_gradient, s.acc, s.dudt, s.divv, s.vsig, s.vgrad, s.vcorr,
                       s.dudt_lost, rows)
    curl = np.zeros((n_local, 3))      # |curl v| needs its components summed first
    pair_sums = PairSums(s.acc, s.dudt, s.divv, curl, s.vsig, s.vgrad, s.vcorr, s.dudt_lost)
    slot = slot_table(smoothing, p, settings)          # once per pass, shared by the threads' ranges
    chunks = row_chunks(pairs.offsets, n_local, threads, rows)
    run_chunks(lambda c: pair_forces(smoothing, p, pair_sums, settings, pairs, slot, *chunks[c], rows, active),
               len(chunks))
    finish_velocity_derivatives(n_local, dim, p.rho, settings.want_gradient, s.divv, curl, s.curlv, s.vgrad,
                                s.vcorr, rows)


@njit(cache=True)
def zero_force_outputs(n_local, dim, cs, want_gradient, acc, dudt, divv, vsig, vgrad, vcorr, dudt_lost, rows=None):
    """The sums both members of a pair add to start at zero (the signal speed at 2 c_i); slots `rows` only
    when given."""
    for ii in range(n_local if rows is None else rows.shape[0]):
        i = ii if rows is None else rows[ii]
        for a in range(dim):
            acc[i, a] = 0.0
        dudt[i] = 0.0
        dudt_lost[i] = 0.0
        divv[i] = 0.0
        vsig[i] = 2.0 * cs[i]
        if want_gradient > 0:
            for a in range(dim):
                for b in range(dim):
                    vgrad[i, a, b] = 0.0
                    if want_gradient > 1:
                        vcorr[i, a, b] = 0.0


@njit(cache=True)
def finish_velocity_derivatives(n_local, dim, rho, want_gradient, divv, curl, curlv, vgrad, vcorr, rows=None):
    """Divide the summed derivatives by rho_i; div v and |curl v| from the gradient where it was summed
    (slots `rows` only when given)."""
    for ii in range(n_local if rows is None else rows.shape[0]):
        i = ii if rows is None else rows[ii]
        inv_rho = 1.0 / rho[i]
        if want_gradient > 0:
            div_sum = 0.0
            for a in range(dim):
                div_sum += vgrad[i, a, a]
                for b in range(dim):
                    vgrad[i, a, b] *= inv_rho
                    if want_gradient > 1:
                        vcorr[i, a, b] *= inv_rho
            divv[i] = div_sum * inv_rho
            if dim == 2:
                curl[i, 2] = vgrad[i, 1, 0] - vgrad[i, 0, 1]
            elif dim == 3:
                curl[i, 0] = vgrad[i, 2, 1] - vgrad[i, 1, 2]
                curl[i, 1] = vgrad[i, 0, 2] - vgrad[i, 2, 0]
                curl[i, 2] = vgrad[i, 1, 0] - vgrad[i, 0, 1]
            curlv[i] = math.sqrt(curl[i, 0] ** 2 + curl[i, 1] ** 2 + curl[i, 2] ** 2)
        else:
            divv[i] *= inv_rho
            curlv[i] = math.sqrt(curl[i, 0] ** 2 + curl[i, 1] ** 2 + curl[i, 2] ** 2) * inv_rho


@njit(cache=True, inline="always")
def range_slots(rows, row_lo, row_hi):
    """The slots [j_lo, j_hi) that a force pass's range [row_lo, row_hi) covers: the rows themselves, or
    (block steps, `rows` the active slots in ascending order) the slots of those positions."""
    if rows is None:
        return row_lo, row_hi
    return rows[row_lo], rows[row_hi - 1] + 1


@njit(cache=True, inline="always")
def range_member(j, j_lo, j_hi, active):
    """Whether slot j's sums are this range's to write: within its slots and (block steps) active."""
    return j_lo <= j < j_hi and (active is None or active[j] != 0)


# The pair geometry, the one thing SPH and ASPH do differently in the force pass: a stub per piece and
# its two implementations, chosen at compile time by the type of the smoothing group (per pass and row)
# or of the row's terms (per pair).  A pair piece reads its partner from one array, the pass's `slot`
# table, and is inlined by Numba: a piece that took the group's arrays paid a reference count per array
# and pair, and one left to LLVM a call per pair (each 2-5x on ASPH's loop).
SLOT_P = 2          # P / rho^2, both schemes
SLOT_H = 3          # SPH: h
SLOT_DET = 3        # ASPH: det G, then M = G G, H and G, each D x D row-major (`slot_offsets`)
SLOT_M = 4


@njit(cache=True, inline="always")
def slot_offsets(dim):
    """ASPH's columns of M, H and G in the slot table: D^2 each, packed (a partner's row in few cache lines)."""
    return SLOT_M, SLOT_M + dim * dim, SLOT_M + 2 * dim * dim


def smoothing_slot_terms(smoothing, particles, dim, norm, tensor_average):
    """The pass's per-slot table (once per pass instead of once per pair): P / rho^2 and SPH's 1/h,
    C_D / h^(D+1) and h, or ASPH's det G, M, H and (`tensor_average`) G."""


def smoothing_row_terms(smoothing, slot, i, dim, kappa):
    """Row i's smoothing as scalars: SPH h_i, (kappa h_i)^2, 1/h_i, C_D / h_i^(D+1); ASPH M_i, H_i, det G_i."""


def pair_gradients(row, slot, i, j, dx0, dx1, dx2, r2, dim, kid, norm, kappa, tensor_average):
    """(inside, r, 1/r, s, b, s_i, g_i, s_j, g_j): whether the pair is inside either support, and the
    pair's mean kernel gradient s b, i's own s_i g_i and j's own s_j g_j (j's at r_ji is minus it), each
    a scale times a vector (SPH: f times r; ASPH: 1 times the gradient) so that SPH keeps its products.
    ASPH's `tensor_average` comes after, from `averaged_gradient`."""


def averaged_gradient(row, slot, scratch, i, j, dx0, dx1, dx2, dim, kid, norm, sb, b0, b1, b2):
    """`tensor_average`: the pair's mean gradient as that of one kernel of the mean smoothing (SPH has
    it from its pair factors; ASPH: W(r, (G_i + G_j) / 2), in the scratch arrays)."""


def pair_mu(row, slot, j, dx0, dx1, dx2, dv0, dv1, dv2, r2, vr_h, hubble, visc_length, eps2, dim):
    """mu_ij of an approaching pair: h_ij v.r / (r^2 + eps^2 h_ij^2) (SPH) or v . eta / (|eta|^2 + eps^2),
    eta = Hbar^-1 r (ASPH)."""


def approach_speed(row, vr_h, r, inv_r):
    """3 v_ij . r_hat (negative when approaching), in each scheme's own product order."""


def correction_products(row, w, dx0, dx1, dx2, g0, g1, g2):
    """The nine terms w r (x) g of the correction matrix C (SPH: g = r, the symmetric products once)."""


def pair_scratch(smoothing):
    """Scratch arrays of the tensor-averaged ASPH kernel (none for SPH)."""


def is_scalar(smoothing):
    return smoothing.instance_class is ScalarSmoothing


def is_scalar_row(row):
    """SPH's row terms are four floats; ASPH's are two 9-tuples and det G."""
    return isinstance(row, types.UniTuple) and isinstance(row.dtype, types.Float)


@overload(smoothing_slot_terms)
def _slot_terms(smoothing, particles, dim, norm, tensor_average):
    if is_scalar(smoothing):
        def scalar(smoothing, particles, dim, norm, tensor_average):
            out = np.empty((particles.rho.shape[0], 4))
            sph_slot_terms(smoothing.h, particles.pressure, particles.rho, dim, norm, out)
            return out
        return scalar

    def tensor(smoothing, particles, dim, norm, tensor_average):
        rho, pressure = particles.rho, particles.pressure
        # the slots that hold particles (M has a row per local and ghost slot; the store's arrays are longer)
        out = np.empty((smoothing.mten.shape[0], SLOT_M + 3 * dim * dim))
        tensor_slot_terms(smoothing.mten, smoothing.hten, smoothing.gten, smoothing.det_g, pressure, rho, dim,
                          tensor_average, out)
        return out
    return tensor


@njit(cache=True)
def tensor_slot_terms(mten, hten, gten, det_g, pressure, rho, dim, with_g, out):
    """ASPH's slot table (zeros beyond `dim`; G only `with_g`)."""
    m_at, h_at, g_at = slot_offsets(dim)
    for s in range(out.shape[0]):
        out[s, 0] = out[s, 1] = 0.0
        out[s, SLOT_P] = pressure[s] / (rho[s] * rho[s]) if rho[s] > 0.0 else 0.0
        out[s, SLOT_DET] = det_g[s]
        for a in range(dim):
            for b in range(dim):
                out[s, m_at + dim * a + b] = mten[s, a, b]
                out[s, h_at + dim * a + b] = hten[s, a, b]
                out[s, g_at + dim * a + b] = gten[s, a, b] if with_g else 0.0


@overload(smoothing_row_terms)
def _row_terms(smoothing, slot, i, dim, kappa):
    if is_scalar(smoothing):
        def scalar(smoothing, slot, i, dim, kappa):
            hi = slot[i, SLOT_H]
            return hi, (kappa * hi) ** 2, slot[i, 0], slot[i, 1]
        return scalar

    def tensor(smoothing, slot, i, dim, kappa):
        m_at, h_at, _ = slot_offsets(dim)
        return (slot_tensor(slot, i, m_at, dim), slot_tensor(slot, i, h_at, dim), slot[i, SLOT_DET])
    return tensor


@njit(cache=True, inline="always")
def slot_tensor(slot, i, start, dim):
    """The D x D tensor stored from column `start` of row i, as nine components (zeros beyond D)."""
    y_axis = dim > 1
    z_axis = dim > 2
    return (slot[i, start], slot[i, start + 1] if y_axis else 0.0, slot[i, start + 2] if z_axis else 0.0,
            slot[i, start + dim] if y_axis else 0.0, slot[i, start + dim + 1] if y_axis else 0.0,
            slot[i, start + 5] if z_axis else 0.0, slot[i, start + 6] if z_axis else 0.0,
            slot[i, start + 7] if z_axis else 0.0, slot[i, start + 8] if z_axis else 0.0)


@overload(pair_gradients, inline="always")
def _pair_gradients(row, slot, i, j, dx0, dx1, dx2, r2, dim, kid, norm, kappa, tensor_average):
    if is_scalar_row(row):
        def scalar(row, slot, i, j, dx0, dx1, dx2, r2, dim, kid, norm, kappa, tensor_average):
            hi, si2, inv_hi, gfac_i = row
            hj = slot[j, SLOT_H]
            sj2 = (kappa * hj) ** 2
            if (r2 >= si2 and r2 >= sj2) or r2 == 0.0:
                return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            fi, fj, fbar = sph_pair_factors(kid, dim, norm, r, inv_r, r2, hi, hj, inv_hi,
                                            slot[j, 0], gfac_i, slot[j, 1], si2, sj2, tensor_average)
            return True, r, inv_r, fbar, dx0, dx1, dx2, fi, dx0, dx1, dx2, fj, dx0, dx1, dx2
        return scalar

    def tensor(row, slot, i, j, dx0, dx1, dx2, r2, dim, kid, norm, kappa, tensor_average):
        if r2 == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        r = math.sqrt(r2)
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = row[0]
        # M r of each member, and |G r|^2 = r . M r (the zeros beyond the dimension drop out)
        mi0, mi1, mi2 = tensor_times(a00, a01, a02, a10, a11, a12, a20, a21, a22, dx0, dx1, dx2)
        qi2 = mi0 * dx0 + mi1 * dx1 + mi2 * dx2
        mj0 = slot[j, SLOT_M] * dx0
        mj1 = 0.0
        mj2 = 0.0
        if dim > 1:
            mj0 += slot[j, SLOT_M + 1] * dx1
            mj1 = slot[j, SLOT_M + dim] * dx0 + slot[j, SLOT_M + dim + 1] * dx1
        if dim > 2:
            mj0 += slot[j, SLOT_M + 2] * dx2
            mj1 += slot[j, SLOT_M + 5] * dx2
            mj2 = slot[j, SLOT_M + 6] * dx0 + slot[j, SLOT_M + 7] * dx1 + slot[j, SLOT_M + 8] * dx2
        qj2 = mj0 * dx0 + mj1 * dx1 + mj2 * dx2
        kappa2 = kappa * kappa
        if qi2 >= kappa2 and qj2 >= kappa2:
            return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        fi = gradient_factor(kid, dim, norm, row[2], qi2, kappa2)
        fj = gradient_factor(kid, dim, norm, slot[j, SLOT_DET], qj2, kappa2)
        gi0, gi1, gi2 = fi * mi0, fi * mi1, fi * mi2
        gj0, gj1, gj2 = fj * mj0, fj * mj1, fj * mj2
        gb0, gb1, gb2 = 0.5 * (gi0 + gj0), 0.5 * (gi1 + gj1), 0.5 * (gi2 + gj2)
        return True, r, 0.0, 1.0, gb0, gb1, gb2, 1.0, gi0, gi1, gi2, 1.0, gj0, gj1, gj2
    return tensor


@overload(averaged_gradient)
def _averaged_gradient(row, slot, scratch, i, j, dx0, dx1, dx2, dim, kid, norm, sb, b0, b1, b2):
    if is_scalar_row(row):
        return lambda row, slot, scratch, i, j, dx0, dx1, dx2, dim, kid, norm, sb, b0, b1, b2: (sb, b0, b1, b2)

    def tensor(row, slot, scratch, i, j, dx0, dx1, dx2, dim, kid, norm, sb, b0, b1, b2):
        dx, gbar, hinv, gmean, eta = scratch
        g_at = slot_offsets(dim)[2]
        dx[0], dx[1], dx[2] = dx0, dx1, dx2
        for a in range(dim):
            for b in range(dim):
                gmean[a, b] = 0.5 * (slot[i, g_at + dim * a + b] + slot[j, g_at + dim * a + b])
        det_mean = inverse_small(gmean, dim, hinv)
        aniso_gradient(kid, dim, norm, gmean, det_mean, dx, gbar, eta)
        return 1.0, gbar[0], gbar[1], gbar[2]
    return tensor


@overload(pair_mu, inline="always")
def _pair_mu(row, slot, j, dx0, dx1, dx2, dv0, dv1, dv2, r2, vr_h, hubble, visc_length, eps2, dim):
    if is_scalar_row(row):
        def scalar(row, slot, j, dx0, dx1, dx2, dv0, dv1, dv2, r2, vr_h, hubble, visc_length, eps2, dim):
            return sph_mu(visc_length, row[0], slot[j, SLOT_H], vr_h, r2, eps2)
        return scalar

    def tensor(row, slot, j, dx0, dx1, dx2, dv0, dv1, dv2, r2, vr_h, hubble, visc_length, eps2, dim):
        # eta_ij = Hbar^-1 r in support-2h units; mu = v . eta / (|eta|^2 + eps^2)
        h00, h01, h02, h10, h11, h12, h20, h21, h22 = row[1]
        at = slot_offsets(dim)[1]
        b00 = 0.5 * (h00 + slot[j, at]) * visc_length
        b01 = b02 = b10 = b11 = b12 = b20 = b21 = b22 = 0.0
        if dim > 1:
            b01 = 0.5 * (h01 + slot[j, at + 1]) * visc_length
            b10 = 0.5 * (h10 + slot[j, at + dim]) * visc_length
            b11 = 0.5 * (h11 + slot[j, at + dim + 1]) * visc_length
        if dim > 2:
            b02 = 0.5 * (h02 + slot[j, at + 2]) * visc_length
            b12 = 0.5 * (h12 + slot[j, at + 5]) * visc_length
            b20 = 0.5 * (h20 + slot[j, at + 6]) * visc_length
            b21 = 0.5 * (h21 + slot[j, at + 7]) * visc_length
            b22 = 0.5 * (h22 + slot[j, at + 8]) * visc_length
        e0, e1, e2 = inverse_times(b00, b01, b02, b10, b11, b12, b20, b21, b22, dim, dx0, dx1, dx2)
        ve = 0.0 + e0 * (dv0 + hubble * dx0)
        eta2 = 0.0 + e0 * e0
        if dim > 1:
            ve += e1 * (dv1 + hubble * dx1)
            eta2 += e1 * e1
        if dim > 2:
            ve += e2 * (dv2 + hubble * dx2)
            eta2 += e2 * e2
        return ve / (eta2 + eps2)
    return tensor


@overload(approach_speed)
def _approach_speed(row, vr_h, r, inv_r):
    if is_scalar_row(row):
        return lambda row, vr_h, r, inv_r: 3.0 * vr_h * inv_r
    return lambda row, vr_h, r, inv_r: 3.0 * vr_h / r


@overload(correction_products)
def _correction_products(row, w, dx0, dx1, dx2, g0, g1, g2):
    if is_scalar_row(row):
        def scalar(row, w, dx0, dx1, dx2, g0, g1, g2):
            p01, p02, p12 = w * dx0 * dx1, w * dx0 * dx2, w * dx1 * dx2
            return w * dx0 * dx0, p01, p02, p01, w * dx1 * dx1, p12, p02, p12, w * dx2 * dx2
        return scalar

    def tensor(row, w, dx0, dx1, dx2, g0, g1, g2):
        return (w * dx0 * g0, w * dx0 * g1, w * dx0 * g2, w * dx1 * g0, w * dx1 * g1, w * dx1 * g2,
                w * dx2 * g0, w * dx2 * g1, w * dx2 * g2)
    return tensor


@overload(pair_scratch)
def _pair_scratch(smoothing):
    if is_scalar(smoothing):
        return lambda smoothing: ()
    return lambda smoothing: (np.zeros(3), np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3))


@njit(cache=True, inline="always")
def add_outer(t, i, dim, w, a0, a1, a2, b0, b1, b2):
    """t[i] += w a (x) b over the first `dim` components (one array argument: a single reference count)."""
    a = (a0, a1, a2)
    b = (b0, b1, b2)
    for p in range(dim):
        for q in range(dim):
            t[i, p, q] += w * a[p] * b[q]


@njit(cache=True)
def slot_table(smoothing, particles, settings):
    """The force pass's per-slot table (`smoothing_slot_terms`), built once per pass."""
    return smoothing_slot_terms(smoothing, particles, settings.dim, NORM[settings.kid, settings.dim - 1],
                                settings.tensor_average)


@njit(cache=True, nogil=True)
def pair_forces(smoothing, particles, sums, settings, pairs, slot, row_lo, row_hi, rows=None, active=None):
    """`hydro_forces` over the rows [row_lo, row_hi), SPH or ASPH by the type of `smoothing`: the pair
    geometry (`pair_gradients`, `pair_mu`, reading the pass's `slot_table`) is the only difference.  Vectors and the sums are held as scalar
    components (registers, not memory: 1.3x on this loop).  Sums the velocity gradient (`want_gradient` >= 1;
    ASPH always) or div v and the curl's components, un-normalised; `finish_velocity_derivatives` divides.
    Block steps: `rows` (the active slots, ascending; [row_lo, row_hi) are positions in it) and `active` (1 on
    those slots): a pair with an inactive member updates the active one only."""
    pos, vel, mass, u, rho, pressure = (particles.pos, particles.vel, particles.mass, particles.u, particles.rho,
                                        particles.pressure)
    cs, alpha, balsara, heat, inversion = (particles.cs, particles.alpha, particles.balsara, particles.heat,
                                           particles.inversion)
    acc, dudt, divv, curl, vsig = sums.acc, sums.dudt, sums.divv, sums.curl, sums.vsig
    vgrad, vcorr, dudt_lost = sums.vgrad, sums.vcorr, sums.dudt_lost
    offsets, neighbours = pairs.offsets, pairs.neighbours
    dim, box, periodic, kid = settings.dim, settings.box, settings.periodic, settings.kid
    tensor_average, want_gradient, hubble = settings.tensor_average, settings.want_gradient, settings.hubble
    symmetric_energy, alpha_u, unheated = settings.symmetric_energy, settings.alpha_u, settings.unheated
    kappa = KAPPA[kid]
    norm = NORM[kid, dim - 1]
    y_axis = dim > 1
    z_axis = dim > 2
    if row_hi <= row_lo:
        return
    scratch = pair_scratch(smoothing)
    j_lo, j_hi = range_slots(rows, row_lo, row_hi)
    for ii in range(row_lo, row_hi):
        i = ii if rows is None else rows[ii]
        mi = mass[i]
        row = smoothing_row_terms(smoothing, slot, i, dim, kappa)
        pi_term = slot[i, SLOT_P]
        xi0, xi1, xi2 = pos[i, 0], (pos[i, 1] if y_axis else 0.0), (pos[i, 2] if z_axis else 0.0)
        vi0, vi1, vi2 = vel[i, 0], (vel[i, 1] if y_axis else 0.0), (vel[i, 2] if z_axis else 0.0)
        ax = 0.0
        ay = 0.0
        az = 0.0
        du = 0.0
        du_lost = 0.0
        div_sum = 0.0
        curl0 = 0.0
        curl1 = 0.0
        curl2 = 0.0
        l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0     # -sum m_j v_ij (x) grad W_i
        c00 = c01 = c02 = c10 = c11 = c12 = c20 = c21 = c22 = 0.0     # -sum m_j r_ij (x) grad W_i
        vs = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            mine_j = range_member(j, j_lo, j_hi, active)
            if mine_j and j < i:
                continue                    # visited from j's row
            dx0 = min_image(xi0 - pos[j, 0], box, periodic, 0)
            dx1 = min_image(xi1 - pos[j, 1], box, periodic, 1) if y_axis else 0.0
            dx2 = min_image(xi2 - pos[j, 2], box, periodic, 2) if z_axis else 0.0
            r2 = dx0 * dx0 + dx1 * dx1 + dx2 * dx2
            # the pair's mean gradient sb b, i's own si (gi0, gi1, gi2) and j's own sj (gj0, gj1, gj2)
            inside, r, inv_r, sb, b0, b1, b2, si, gi0, gi1, gi2, sj, gj0, gj1, gj2 = pair_gradients(
                row, slot, i, j, dx0, dx1, dx2, r2, dim, kid, norm, kappa, tensor_average)
            if not inside:
                continue
            if tensor_average:
                sb, b0, b1, b2 = averaged_gradient(row, slot, scratch, i, j, dx0, dx1, dx2, dim, kid, norm,
                                                   sb, b0, b1, b2)
            dv0 = vi0 - vel[j, 0]
            dv1 = vi1 - vel[j, 1] if y_axis else 0.0
            dv2 = vi2 - vel[j, 2] if z_axis else 0.0
            vr = dx0 * dv0 + dx1 * dv1 + dx2 * dv2
            visc = 0.0
            vr_h = vr + hubble * r2        # physical approach speed x r
            if vr_h < 0.0:
                mu = pair_mu(row, slot, j, dx0, dx1, dx2, dv0, dv1, dv2, r2, vr_h, hubble,
                             settings.visc_length, settings.eps2, dim)
                visc = monaghan_pi(mu, alpha[i], alpha[j], balsara[i], balsara[j], cs[i], cs[j], rho[i], rho[j],
                                   settings.alpha_beta_ratio)
                if unheated == UNHEATED_INVISCID and heat[i] + heat[j] == 0.0:
                    visc = 0.0
                v_sig = cs[i] + cs[j] - approach_speed(row, vr_h, r, inv_r)
            else:
                v_sig = cs[i] + cs[j]
            mj = mass[j]
            pj_term = slot[j, SLOT_P]
            q_press = pi_term + pj_term
            g = (q_press + visc) * sb
            gv = sb * (b0 * dv0 + b1 * dv1 + b2 * dv2)
            gr = sb * (b0 * dx0 + b1 * dx1 + b2 * dx2)
            gv_h = gv + hubble * gr
            # the pair's viscous dissipation goes to its heated members: halves when both are, all to
            # one when only it is (energy is lost only between two unheated particles)
            share_i, share_j, lost = heating_shares(heat[i], heat[j], inversion[i], inversion[j], unheated, visc)
            du_i = pair_energy(pi_term, q_press, symmetric_energy, share_i, visc, gv, gv_h)
            cond = conduction(alpha_u, rho[i], rho[j], pressure[i], pressure[j], u[i] - u[j], gr, r)
            if v_sig > vs:
                vs = v_sig
            ax -= mj * g * b0
            ay -= mj * g * b1
            az -= mj * g * b2
            du += mj * (du_i + cond)
            if lost:
                du_lost += 0.5 * mj * visc * gv_h
            # own-kernel velocity derivatives, -m_j v_ij (x) grad W_i; for j both r and v flip sign
            wi = mj * si
            if want_gradient > 0:
                l00 -= wi * dv0 * gi0
                l01 -= wi * dv0 * gi1
                l02 -= wi * dv0 * gi2
                l10 -= wi * dv1 * gi0
                l11 -= wi * dv1 * gi1
                l12 -= wi * dv1 * gi2
                l20 -= wi * dv2 * gi0
                l21 -= wi * dv2 * gi1
                l22 -= wi * dv2 * gi2
                if want_gradient > 1:
                    p00, p01, p02, p10, p11, p12, p20, p21, p22 = correction_products(row, wi, dx0, dx1, dx2,
                                                                                      gi0, gi1, gi2)
                    c00 -= p00
                    c01 -= p01
                    c02 -= p02
                    c10 -= p10
                    c11 -= p11
                    c12 -= p12
                    c20 -= p20
                    c21 -= p21
                    c22 -= p22
            else:                           # SPH only: ASPH always sums the gradient
                div_sum -= wi * vr
                curl0 -= wi * (dv2 * dx1 - dv1 * dx2)
                curl1 -= wi * (dv0 * dx2 - dv2 * dx0)
                curl2 -= wi * (dv1 * dx0 - dv0 * dx1)
            if not mine_j:
                continue
            du_j = pair_energy(pj_term, q_press, symmetric_energy, share_j, visc, gv, gv_h)
            if v_sig > vsig[j]:
                vsig[j] = v_sig
            acc[j, 0] += mi * g * b0
            if y_axis:
                acc[j, 1] += mi * g * b1
            if z_axis:
                acc[j, 2] += mi * g * b2
            dudt[j] += mi * (du_j - cond)
            if lost:
                dudt_lost[j] += 0.5 * mi * visc * gv_h
            wj = mi * sj
            if want_gradient > 0:
                add_outer(vgrad, j, dim, -wj, dv0, dv1, dv2, gj0, gj1, gj2)
                if want_gradient > 1:
                    add_outer(vcorr, j, dim, -wj, dx0, dx1, dx2, gj0, gj1, gj2)
            else:
                divv[j] -= wj * vr
                curl[j, 0] -= wj * (dv2 * dx1 - dv1 * dx2)
                curl[j, 1] -= wj * (dv0 * dx2 - dv2 * dx0)
                curl[j, 2] -= wj * (dv1 * dx0 - dv0 * dx1)
        # earlier rows have added their pairs with i already; later rows skip it
        if vs > vsig[i]:
            vsig[i] = vs
        acc[i, 0] += ax
        if y_axis:
            acc[i, 1] += ay
        if z_axis:
            acc[i, 2] += az
        dudt[i] += du
        dudt_lost[i] += du_lost
        if want_gradient > 0:
            add_outer(vgrad, i, dim, 1.0, 1.0, 0.0, 0.0, l00, l01, l02)
            add_outer(vgrad, i, dim, 1.0, 0.0, 1.0, 0.0, l10, l11, l12)
            add_outer(vgrad, i, dim, 1.0, 0.0, 0.0, 1.0, l20, l21, l22)
            if want_gradient > 1:
                add_outer(vcorr, i, dim, 1.0, 1.0, 0.0, 0.0, c00, c01, c02)
                add_outer(vcorr, i, dim, 1.0, 0.0, 1.0, 0.0, c10, c11, c12)
                add_outer(vcorr, i, dim, 1.0, 0.0, 0.0, 1.0, c20, c21, c22)
        else:
            divv[i] += div_sum
            curl[i, 0] += curl0
            curl[i, 1] += curl1
            curl[i, 2] += curl2


@njit(cache=True, nogil=True)
def aniso_density(pos, mass, gten, det_g, rho, moment, n_local, pairs, dim, box, periodic, kid, want_moment=True,
                  row_lo=0, row_hi=-1, rows=None):
    """ASPH summation density rho_i = sum_j m_j W(r_ij, G_i) (own tensor, self term included), and with
    `want_moment` the second moment of the neighbours in the particle's normalised frame,
    psi_i = sum_j w(eta_ij)^2 eta_hat eta_hat^T, eta = G_i r_ij: isotropic exactly when H matches the
    local particle spacing in every direction (the original ideal-H step reads it).  G and the vectors as
    scalar components (1.7x faster than small arrays; the same numbers).  Rows [row_lo, row_hi) only (all local
    rows by default; with `rows`, block steps' active slots, positions [row_lo, row_hi) of it)."""
    if row_hi < 0:
        row_hi = n_local if rows is None else rows.shape[0]
    offsets, neighbours = pairs.offsets, pairs.neighbours
    norm = NORM[kid, dim - 1]
    kappa2 = KAPPA[kid] * KAPPA[kid]
    w0, _ = w_dw(kid, dim, 0.0)
    y_axis = dim > 1
    z_axis = dim > 2
    for ii in range(row_lo, row_hi):
        i = ii if rows is None else rows[ii]
        g00, g01, g02, g10, g11, g12, g20, g21, g22 = tensor_components(gten, i, dim)
        xi0, xi1, xi2 = pos[i, 0], (pos[i, 1] if y_axis else 0.0), (pos[i, 2] if z_axis else 0.0)
        s = mass[i] * w0
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            dx0 = min_image(xi0 - pos[j, 0], box, periodic, 0)
            dx1 = min_image(xi1 - pos[j, 1], box, periodic, 1) if y_axis else 0.0
            dx2 = min_image(xi2 - pos[j, 2], box, periodic, 2) if z_axis else 0.0
            e0, e1, e2 = tensor_times(g00, g01, g02, g10, g11, g12, g20, g21, g22, dx0, dx1, dx2)
            q2 = e0 * e0 + e1 * e1 + e2 * e2
            if q2 <= 0.0 or q2 >= kappa2:
                continue
            w, _ = w_dw(kid, dim, math.sqrt(q2))
            s += mass[j] * w
            if want_moment:
                m00, m01, m02, m11, m12, m22 = add_sym_outer(m00, m01, m02, m11, m12, m22, w * w / q2, e0, e1, e2)
        rho[i] = norm * det_g[i] * s
        if want_moment:
            moment[i, 0, 0] = m00
            if y_axis:
                moment[i, 0, 1] = moment[i, 1, 0] = m01
                moment[i, 1, 1] = m11
            if z_axis:
                moment[i, 0, 2] = moment[i, 2, 0] = m02
                moment[i, 1, 2] = moment[i, 2, 1] = m12
                moment[i, 2, 2] = m22
