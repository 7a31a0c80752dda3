"""The HDM initial field (scenes/hdm_field.py) and per-particle shock tracking (physics/shock_heating.py)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from pasph.core.particles import Particles
from pasph.physics.shock_heating import ShockTracker
from pasph.scenes.hdm_field import (cobe_delta_h, dimensionless_power, gaussian_modes, hdm_transfer,
                                    lattice_fields, mode_amplitudes, rms_contrast, wavevectors)


def test_cobe_normalisation_and_transfer_function():
    assert cobe_delta_h(1.0, 1.0) == pytest.approx(1.94e-5)
    assert cobe_delta_h(1.0, 0.9) == pytest.approx(1.94e-5 * math.exp(0.095 - 0.169e-2))
    assert hdm_transfer(0.0, 0.25) == 1.0
    q = 0.5
    assert hdm_transfer(q * 0.25, 0.25) == pytest.approx(math.exp(-3.9 * q - 2.1 * q * q))
    # Delta^2 = delta_H^2 (c k / H0)^4 T^2 for n = 1
    k = 0.05
    assert dimensionless_power(k, 2e-5, 1.0, 0.5) == pytest.approx(
        4e-10 * (k * 299792.458 / 50.0) ** 4 * hdm_transfer(k, 0.25) ** 2)


def test_mode_variance_is_the_2d_spectrum():
    """Over 400 seeds, <|delta_m|^2> = Delta^2(k) / (2 pi |m|^2) (each mode's |z|^2 has mean 1, sd 1)."""
    box, h = 200.0, 0.5
    ratios = []
    for seed in range(400):
        mx, my, delta = mode_amplitudes(seed, 1.0, 4.0, box, 1.94e-5, 1.0, h)
        m = np.hypot(mx, my)
        expected = dimensionless_power(2 * math.pi * m / box, 1.94e-5, 1.0, h) / (2 * math.pi * m * m)
        ratios.append(np.abs(delta) ** 2 / expected)
    ratios = np.concatenate(ratios)
    assert abs(ratios.mean() - 1.0) <= 4.0 / math.sqrt(len(ratios))


def test_modes_are_drawn_per_wavevector():
    """A mode's random number depends on (seed, m) alone: a lattice that drops modes above its Nyquist
    keeps every other mode's value, and a different seed changes them."""
    full = mode_amplitudes(3, 1.0, 32.0, 200.0, 1.94e-5, 1.0, 0.5)
    cut = mode_amplitudes(3, 1.0, 32.0, 200.0, 1.94e-5, 1.0, 0.5, nyquist=16)
    index = {(a, b): d for a, b, d in zip(*full)}
    assert len(cut[0]) < len(full[0])
    assert all(index[(a, b)] == d for a, b, d in zip(*cut))
    mx, my = wavevectors(1.0, 3.0)
    assert not np.allclose(gaussian_modes(3, mx, my), gaussian_modes(4, mx, my))


def test_lattice_fields_match_a_direct_sum():
    """psi and d psi / d q by FFT at the cell-centred lattice equal the direct mode sums, and -div psi is
    the density field, whose variance is rms_contrast^2."""
    mx, my, delta = mode_amplitudes(7, 1.0, 6.0, 200.0, 1.94e-5, 1.0, 0.5)
    n = 32
    psi, grad = lattice_fields(mx, my, delta, n)
    q = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) + 0.5) / n
    k = 2 * math.pi * np.stack([mx, my], axis=1)
    phase = np.exp(1j * q @ k.T)                                # (sites, modes)
    delta_direct = 2.0 * np.real(phase @ delta)
    psi_direct = 2.0 * np.real(phase @ (1j * k * (delta / (k * k).sum(axis=1))[:, None]))
    assert np.allclose(psi, psi_direct, atol=1e-12 * np.abs(psi).max())
    assert np.allclose(-(grad[:, 0, 0] + grad[:, 1, 1]), delta_direct, atol=1e-12 * np.abs(delta_direct).max())
    assert np.allclose(grad, np.swapaxes(grad, 1, 2), atol=1e-14)
    assert delta_direct.std() == pytest.approx(rms_contrast(delta), rel=1e-10)


def test_shock_tracker_flags_heating_not_adiabatic_compression():
    cfg = SimpleNamespace(hydro=SimpleNamespace(gamma=5.0 / 3.0), shock_tracking=SimpleNamespace(threshold=10.0),
                          cosmology=SimpleNamespace(a_start=0.1), values={"cosmology": {}})
    tracker = ShockTracker(cfg, 2)
    p = Particles(2, 3)
    p.rho[:3] = 1.0
    p.u[:3] = 2.0
    tracker.record(p)
    a = 0.2                       # the physical density fell by 8 at fixed comoving rho: u_ad = u_i / 4
    p.rho[:3] = [1.0, 27.0, 1.0]  # particle 1: comoving compression by 27
    p.u[:3] = [0.5 * 1.01, 0.5 * 9.0 * 5.0, 0.5 * 10.5]
    tracker.update(p, a)
    assert p.shocked[:3].tolist() == [0, 0, 1] and p.shock_a[:3].tolist() == [0.0, 0.0, 0.2]
    p.u[:3] = 0.5
    tracker.update(p, 0.3)
    assert p.shocked[2] == 1 and p.shock_a[2] == 0.2            # the flag stays, with its first time
