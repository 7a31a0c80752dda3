"""The 3D linear density field of a cosmological box, and its Zel'dovich map (`cosmo3d`, `hdm3d`).

Spectrum (`LinearPower`, P(k) at z = 0 in Mpc^3, k in 1/Mpc, no little-h): the no-wiggle CDM + baryon
transfer function of Eisenstein & Hu (1998, ApJ 496, 605, eqs. 26, 28-31: the sound horizon s and the baryon
suppression alpha_Gamma in Gamma_eff), P = A k^n T^2 with A set by `sigma8` (the rms of the z = 0 field in
top-hat spheres of 8 Mpc/h).
Modes: every integer wavevector m of the box (k = 2 pi m / L) with |m_i| below the lattice's Nyquist index
and k_min <= |m| <= k_max gets delta_m = sqrt(P(k) / V) z_m, z_m a unit complex Gaussian (<|z|^2> = 1)
drawn from a counter-based hash of (seed, m) (`unit_gaussians`), its conjugate at -m: the field is the same
on any number of ranks and at any resolution (a coarser lattice drops only the modes it cannot carry).
Zel'dovich: psi_m = i k delta_m / k^2 (delta = -div psi), x = q + D(a) psi(q) with D(1) = 1 (the field is
the z = 0 linear one), peculiar v = a H f D psi.
"""
import math

import numpy as np

MASK64 = (1 << 64) - 1
THETA_CMB = 2.7255 / 2.7          # T_CMB / 2.7 K (Fixsen 2009)


def _splitmix(x):
    """SplitMix64's finaliser on uint64 arrays (wrapping arithmetic)."""
    with np.errstate(over="ignore"):
        x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(MASK64)
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def unit_gaussians(seed, m):
    """One unit complex Gaussian per wavevector row of `m` (N, 3), a pure function of (seed, m)."""
    key = _splitmix(np.full(len(m), seed, dtype=np.uint64))
    for axis in range(3):
        key = _splitmix(key ^ (m[:, axis].astype(np.int64).view(np.uint64) + np.uint64(1 << 32)))
    u1 = ((key >> np.uint64(11)).astype(np.float64) + 1.0) / 2.0 ** 53          # (0, 1]
    u2 = (_splitmix(key) >> np.uint64(11)).astype(np.float64) / 2.0 ** 53       # [0, 1)
    return np.sqrt(-np.log(u1)) * np.exp(2j * math.pi * u2)


def eisenstein_hu_transfer(k_mpc, omega_m, omega_b, h):
    """Eisenstein & Hu (1998) no-wiggle transfer function at k in 1/Mpc."""
    om, fb = omega_m * h * h, omega_b / omega_m
    s = 44.5 * math.log(9.83 / om) / math.sqrt(1.0 + 10.0 * (omega_b * h * h) ** 0.75)
    alpha = 1.0 - 0.328 * math.log(431.0 * om) * fb + 0.38 * math.log(22.3 * om) * fb * fb
    k = np.asarray(k_mpc, dtype=float)
    gamma = omega_m * h * (alpha + (1.0 - alpha) / (1.0 + (0.43 * k * s) ** 4))
    q = k / h * THETA_CMB ** 2 / gamma
    l0 = np.log(2.0 * math.e + 1.8 * q)
    c0 = 14.2 + 731.0 / (1.0 + 62.5 * q)
    return l0 / (l0 + c0 * q * q)


def top_hat_sigma(k_mpc, power, radius_mpc):
    """sigma(R) of a tabulated P(k) (log-spaced k) in top-hat spheres of radius R."""
    x = k_mpc * radius_mpc
    window = 3.0 * (np.sin(x) - x * np.cos(x)) / x ** 3
    integrand = k_mpc ** 3 * power / (2.0 * math.pi ** 2) * window ** 2
    return math.sqrt(np.trapezoid(integrand, np.log(k_mpc)))


class LinearPower:
    """P(k) of the z = 0 linear field (Mpc^3, k in 1/Mpc): A k^n_s T(k)^2, Eisenstein & Hu's no-wiggle T,
    A such that the top-hat rms at 8 Mpc/h is sigma8."""

    def __init__(self, omega_m, omega_b, h, n_s, sigma8):
        self.omega_m, self.omega_b, self.h, self.n_s, self.sigma8 = omega_m, omega_b, h, n_s, sigma8
        self.amplitude = 1.0
        k = np.logspace(-5, 3, 4000)
        self.amplitude = (sigma8 / top_hat_sigma(k, self(k), 8.0 / h)) ** 2

    def __call__(self, k_mpc):
        k = np.asarray(k_mpc, dtype=float)
        return self.amplitude * k ** self.n_s * eisenstein_hu_transfer(k, self.omega_m, self.omega_b, self.h) ** 2


def wavevectors(n_side, k_min, k_max):
    """Integer wavevectors of one half of k-space (m_z > 0, or m_z = 0 and m_y > 0, or m_z = m_y = 0 and
    m_x > 0), |m_i| < n_side / 2, k_min <= |m| <= k_max, in a fixed order."""
    r = (n_side - 1) // 2 if n_side % 2 else n_side // 2 - 1
    r = min(r, int(math.floor(k_max)))
    axis = np.arange(-r, r + 1)
    m = np.stack(np.meshgrid(axis, axis, np.arange(0, r + 1), indexing="ij"), axis=-1).reshape(-1, 3)
    mx, my, mz = m[:, 0], m[:, 1], m[:, 2]
    half = (mz > 0) | ((mz == 0) & (my > 0)) | ((mz == 0) & (my == 0) & (mx > 0))
    norm = np.sqrt((m * m).sum(axis=1))
    return m[half & (norm >= k_min) & (norm <= k_max)]


def mode_amplitudes(power, seed, box_mpc, n_side, k_min, k_max):
    """(m (N, 3), delta_m): the z = 0 linear density modes of one half of k-space."""
    m = wavevectors(n_side, k_min, k_max)
    k = 2.0 * math.pi * np.sqrt((m * m).sum(axis=1)) / box_mpc
    return m, np.sqrt(power(k) / box_mpc ** 3) * unit_gaussians(seed, m)


def lattice_fields(m, delta, n_side, offset):
    """psi (n^3, 3) and d psi_a / d q_b (n^3, 3, 3) at the lattice q = (i + offset) / n_side (box side 1,
    x index slowest)."""
    grid = np.zeros((n_side,) * 3, dtype=complex)
    shift = np.exp(2j * math.pi * offset * m.sum(axis=1) / n_side)
    k = 2.0 * math.pi * m.astype(float)
    k2 = (k * k).sum(axis=1)
    index, mirror = tuple((m % n_side).T), tuple((-m % n_side).T)

    def synthesise(coeff):
        grid[:] = 0.0
        grid[index] = coeff * shift
        grid[mirror] = np.conj(coeff * shift)
        return np.fft.ifftn(grid).real.ravel() * n_side ** 3

    psi = np.empty((n_side ** 3, 3))
    grad = np.empty((n_side ** 3, 3, 3))
    for a in range(3):
        psi_a = 1j * k[:, a] * delta / k2
        psi[:, a] = synthesise(psi_a)
        for b in range(a, 3):
            grad[:, a, b] = grad[:, b, a] = synthesise(1j * k[:, b] * psi_a)
    return psi, grad
