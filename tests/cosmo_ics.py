"""Cosmological initial-condition files as generators write them, for the tests: a flat Lambda-CDM box of
gas and dark matter on two interleaved cubic lattices, displaced by one long-wavelength Zel'dovich mode
along x (exact in planar symmetry until shell crossing, so each species' displacement grows as D(a)), in
GADGET's convention (Header cosmology, kpc/h, 1e10 Msun/h, velocities / sqrt(a), no Units group) or in
SWIFT's (a Cosmology group and a Units group, no h-factors, peculiar velocities)."""
import math

import h5py
import numpy as np

from pasph.io.initial_conditions import GADGET_UNITS
from pasph.physics.cosmology import FlatLambdaCDM

OMEGA_M, OMEGA_B, HUBBLE_H = 0.3, 0.05, 0.7
BOX_MPC_H = 64.0           # comoving side, Mpc/h


def background(omega_m=OMEGA_M, a_start=0.02):
    """The Lambda-CDM clock in GADGET's units without h (kpc, 1e10 Msun, km/s): H0 = 0.1 h."""
    return FlatLambdaCDM(0.1 * HUBBLE_H, a_start, 1.0, 0.01, True, omega_m, 1.0 - omega_m)


def lattice(n, offset):
    """n^3 cubic-lattice sites in the unit box, in id order (x slowest)."""
    i = (np.arange(n) + offset) / n
    return np.stack(np.meshgrid(i, i, i, indexing="ij"), axis=-1).reshape(-1, 3)


def mode_displacement(q, amplitude, box):
    """psi (the z = 0 linear Zel'dovich displacement, D(1) = 1) of the mode delta = amplitude cos(k q_x)."""
    k = 2.0 * math.pi / box
    psi = np.zeros_like(q)
    psi[:, 0] = -amplitude / k * np.sin(k * q[:, 0])
    return psi


def write_lcdm_ic(path, n=16, a_start=0.02, amplitude=0.2, style="gadget", temperature=100.0, extra=None):
    """An IC file of n^3 gas and n^3 dark-matter particles (ids 1.. and n^3 + 1..) at a_start, the mode's
    linear density contrast `amplitude` at a = 1; `extra(fh)` may change it before it closes.  Returns the
    Lagrangian sites (gas, dark matter) in the run's cleaned units (kpc, no h)."""
    cosmo = background(a_start=a_start)
    h = HUBBLE_H
    box = BOX_MPC_H * 1e3 / h                                # kpc
    rho_crit = 3.0 * cosmo.H0 ** 2 / (8.0 * math.pi * GADGET_UNITS.gravitational_constant)
    mass_total = OMEGA_M * rho_crit * box ** 3
    d1 = cosmo.growth(1.0)
    growth = cosmo.growth(a_start) / d1
    velocity = a_start * cosmo.hubble(cosmo.t_of_a(a_start)) * cosmo.growth_rate(a_start) * growth
    species, sites = {}, []
    for index, (offset, share) in enumerate(((0.5, OMEGA_B), (0.5, OMEGA_M - OMEGA_B))):
        q = lattice(n, offset) * box
        psi = mode_displacement(q, amplitude, box)
        pos = np.mod(q + growth * psi, box)
        vel = velocity * psi
        species[f"PartType{index}"] = (pos, vel, np.full(n ** 3, mass_total * share / OMEGA_M / n ** 3))
        sites.append(q)
    u = 1.380649e-16 * temperature / (2.0 / 3.0 * 1.22 * 1.67262192e-24) / 1e10         # (km/s)^2
    gadget = style == "gadget"
    length, mass_h, vel_f = (h, h, 1.0 / math.sqrt(a_start)) if gadget else (1.0, 1.0, 1.0)
    with h5py.File(path, "w") as fh:
        header = fh.create_group("Header")
        count = np.array([n ** 3, n ** 3, 0, 0, 0, 0], dtype=np.uint32)
        header.attrs["NumPart_ThisFile"] = count
        header.attrs["NumPart_Total"] = count
        header.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint32)
        header.attrs["MassTable"] = np.zeros(6)
        header.attrs["NumFilesPerSnapshot"] = 1
        header.attrs["BoxSize"] = box * length
        header.attrs["Flag_Entropy_ICs"] = 0
        if gadget:
            header.attrs["Time"] = a_start
            header.attrs["Redshift"] = 1.0 / a_start - 1.0
            header.attrs["Omega0"] = OMEGA_M
            header.attrs["OmegaLambda"] = 1.0 - OMEGA_M
            header.attrs["OmegaBaryon"] = OMEGA_B
            header.attrs["HubbleParam"] = h
        else:
            header.attrs["Dimension"] = 3
            header.attrs["Scale-factor"] = a_start
            header.attrs["Redshift"] = 1.0 / a_start - 1.0
            group = fh.create_group("Cosmology")
            for key, value in (("Omega_m", OMEGA_M), ("Omega_lambda", 1.0 - OMEGA_M), ("Omega_b", OMEGA_B),
                               ("h", h), ("Omega_r", 0.0), ("w_0", -1.0)):
                group.attrs[key] = value
            units = fh.create_group("Units")
            for key, value in GADGET_UNITS.as_swift_units().items():
                units.attrs[key] = value
        for index, (name, (pos, vel, mass)) in enumerate(species.items()):
            group = fh.create_group(name)
            group["Coordinates"] = pos * length
            group["Velocities"] = vel * vel_f
            group["Masses"] = mass * mass_h
            group["ParticleIDs"] = np.arange(n ** 3, dtype=np.uint64) + 1 + index * n ** 3
            if index == 0:
                group["InternalEnergy"] = np.full(n ** 3, u)
        if extra is not None:
            extra(fh)
    return sites


def mode_amplitude(pos, sites, box):
    """The fitted linear amplitude of the mode's x displacement from the Lagrangian sites."""
    k = 2.0 * math.pi / box
    d = pos[:, 0] - sites[:, 0]
    d -= box * np.round(d / box)
    basis = -np.sin(k * sites[:, 0]) / k
    return float(np.dot(d, basis) / np.dot(basis, basis))

