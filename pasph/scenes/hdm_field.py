"""The 2D Hot-Dark-Matter Gaussian random field of the paper's sec. 6, and its Zel'dovich map.

Linear spectrum at z = 0 (3D, dimensionless): Delta^2(k) = k^3 P(k) / (2 pi^2) = delta_H^2 (c k / H0)^(3+n) T(k)^2
with
  - T(k) the adiabatic massive-neutrino (HDM) fit of Bardeen, Bond, Kaiser & Szalay (1986, ApJ 304, 15,
    Appendix G; after Bond & Szalay 1983): T = exp(-3.9 q - 2.1 q^2), q = k / (Omega_nu h^2 Mpc^-1), the
    neutrinos' density setting their mass and so their free-streaming length (Omega_nu = 1 - Omega_b);
    checked against CAMB in bench/hdm_transfer.py (docs/validation.md);
  - delta_H the COBE 4-year normalisation of Bunn & White (1997, ApJ 480, 6, eq. 29):
    1.94e-5 Omega^(-0.785 - 0.05 ln Omega) exp(-0.95 (n - 1) - 0.169 (n - 1)^2), 1.94e-5 for EdS and n = 1.
In 2D each integer wavevector m of the periodic box (k = 2 pi |m| / L) gets <|delta_m|^2> = Delta^2(k) /
(2 pi |m|^2): the variance per ln k equals the 3D one ("equal rms delta rho / rho for equal fluctuation
scale length"), which is 2 |m| times the 3D <|delta_m|^2> = Delta^2 / (4 pi |m|^3), the paper's "times 2k".

Random numbers are drawn per wavevector: each m of the upper half plane draws its complex Gaussian from
its own stream seeded by (seed, m_x, m_y), the lower half is its conjugate.  So the field is the same on
any number of ranks and at any lattice resolution (a lattice drops only the modes at or above its Nyquist
wavenumber per axis).  The growing mode of EdS has D = a: x = q + a psi(q), peculiar v = a^2 H psi =
a^(1/2) H0 psi, with psi_m = i k delta_m / k^2 (so delta = -div psi).
"""
import math

import numpy as np

C_KM_S = 299792.458
SEED_OFFSET = 1 << 20          # SeedSequence entropy must be non-negative


def hdm_transfer(k_mpc, omega_h2):
    """BBKS (1986) adiabatic HDM transfer function at k in 1/Mpc (no little-h)."""
    q = np.asarray(k_mpc, dtype=float) / omega_h2
    return np.exp(-3.9 * q - 2.1 * q * q)


def cobe_delta_h(omega, n):
    """Bunn & White (1997) eq. 29: the COBE-normalised amplitude of the density field at the horizon scale."""
    ln_omega = math.log(omega)
    return 1.94e-5 * omega ** (-0.785 - 0.05 * ln_omega) * math.exp(-0.95 * (n - 1) - 0.169 * (n - 1) ** 2)


def dimensionless_power(k_mpc, delta_h, n, hubble_h, omega_nu=1.0):
    """Delta^2(k) of the linear 3D density field at z = 0 (k in 1/Mpc; Omega_nu sets the transfer function)."""
    hubble_radius = C_KM_S / (100.0 * hubble_h)            # c / H0 in Mpc
    k = np.asarray(k_mpc, dtype=float)
    return delta_h ** 2 * (k * hubble_radius) ** (3 + n) * hdm_transfer(k, omega_nu * hubble_h ** 2) ** 2


def wavevectors(k_min, k_max, nyquist=None):
    """Integer wavevectors (m_x, m_y) of the upper half plane with k_min <= |m| <= k_max (and |m_x|, |m_y|
    below `nyquist`), in a fixed order."""
    r = int(math.floor(k_max))
    if nyquist is not None:
        r = min(r, nyquist - 1)
    mx, my = np.meshgrid(np.arange(-r, r + 1), np.arange(0, r + 1), indexing="ij")
    mx, my = mx.ravel(), my.ravel()
    norm = np.hypot(mx, my)
    keep = (norm >= k_min) & (norm <= k_max) & ((my > 0) | (mx > 0))
    if nyquist is not None:
        keep &= (np.abs(mx) < nyquist) & (my < nyquist)
    return mx[keep], my[keep]


def gaussian_modes(seed, mx, my):
    """Unit complex Gaussians (<|z|^2> = 1), one stream per wavevector: independent of order and resolution."""
    z = np.empty(len(mx), dtype=complex)
    for i, (a, b) in enumerate(zip(mx, my)):
        g = np.random.default_rng([seed, int(a) + SEED_OFFSET, int(b) + SEED_OFFSET]).standard_normal(2)
        z[i] = (g[0] + 1j * g[1]) / math.sqrt(2.0)
    return z


def mode_amplitudes(seed, k_min, k_max, box_mpc, delta_h, n, hubble_h, nyquist=None, omega_nu=1.0):
    """(m_x, m_y, delta_m): the linear z = 0 density modes of the upper half plane."""
    mx, my = wavevectors(k_min, k_max, nyquist)
    m = np.hypot(mx, my)
    k_mpc = 2.0 * math.pi * m / box_mpc
    sigma = np.sqrt(dimensionless_power(k_mpc, delta_h, n, hubble_h, omega_nu) / (2.0 * math.pi * m * m))
    return mx, my, sigma * gaussian_modes(seed, mx, my)


def rms_contrast(delta):
    """rms delta of a field from its upper-half-plane modes (each stands for itself and its conjugate)."""
    return float(np.sqrt(2.0 * np.sum(np.abs(delta) ** 2)))


def lattice_fields(mx, my, delta, n_side):
    """psi (n_side^2, 2) and its Lagrangian gradient d psi_a / d q_b (n_side^2, 2, 2) at the cell-centred
    lattice q = (i + 1/2) / n_side (box side 1, x index slowest, as scenes.base.lattice orders it)."""
    grid = np.zeros((n_side, n_side), dtype=complex)
    shift = np.exp(1j * math.pi * (mx + my) / n_side)        # the half-cell offset of the lattice
    k = 2.0 * math.pi * np.stack([mx, my], axis=1).astype(float)
    k2 = (k * k).sum(axis=1)
    psi = np.empty((n_side * n_side, 2))
    grad = np.empty((n_side * n_side, 2, 2))

    def synthesise(coeff):
        grid[:] = 0.0
        grid[mx % n_side, my % n_side] = coeff * shift
        grid[(-mx) % n_side, (-my) % n_side] = np.conj(coeff * shift)
        return np.fft.ifft2(grid).real.ravel() * (n_side * n_side)

    for a in range(2):
        psi_a = 1j * k[:, a] * delta / k2
        psi[:, a] = synthesise(psi_a)
        for b in range(2):
            grad[:, a, b] = synthesise(1j * k[:, b] * psi_a)
    return psi, grad
