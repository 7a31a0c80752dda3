"""The HDM transfer-function fit of the hdm2d scene (BBKS 1986) against the CAMB Boltzmann code.

Runs with a Python that has `camb` (bench-only: `python -m venv .venv-camb && .venv-camb/bin/pip install
camb`, then `make bench-hdm-transfer`).  EdS with h = 0.5, Omega_b = 0.0625, Omega_nu = 0.9375 (Omega_c = 0),
n = 1: the neutrino mass from Omega_nu h^2 = sum m / 93.14 eV, as one massive species or as three
degenerate ones.  T(k) from CAMB's linear P(k) / k at z = 0, normalised at the smallest k; the table and
JSON go to bench/hdm_transfer.{md,json}.
"""
import json
import math
import os

import numpy as np

def _field_module():
    """scenes/hdm_field.py alone (numpy only), without the package: CAMB's venv has nothing else."""
    import importlib.util

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pasph", "scenes", "hdm_field.py")
    spec = importlib.util.spec_from_file_location("hdm_field", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_field = _field_module()
cobe_delta_h, dimensionless_power, hdm_transfer = _field.cobe_delta_h, _field.dimensionless_power, _field.hdm_transfer

H, OMEGA_B, OMEGA_NU = 0.5, 0.0625, 0.9375
BOX_MPC = 200.0
MODES = (1, 2, 3, 4, 6, 8, 12)             # dimensionless wavenumbers of the 200 Mpc box


def camb_transfer(k_mpc, species):
    import camb

    pars = camb.CAMBparams()
    mnu = OMEGA_NU * H * H * 93.14
    pars.set_cosmology(H0=100 * H, ombh2=OMEGA_B * H * H, omch2=0.0, mnu=mnu, omk=0.0,
                       num_massive_neutrinos=species, nnu=3.046, neutrino_hierarchy="degenerate")
    pars.InitPower.set_params(ns=1.0, As=2e-9)
    pars.set_matter_power(redshifts=[0.0], kmax=5.0)
    results = camb.get_results(pars)
    kh, _, pk = results.get_matter_power_spectrum(minkh=1e-4, maxkh=4.0, npoints=800)
    k = kh * H                                    # 1/Mpc
    t2 = pk[0] / kh                               # P ~ k T^2 (n = 1); the normalisation cancels
    t = np.sqrt(t2 / t2[0])
    return np.interp(np.log(k_mpc), np.log(k), t), float(results.get_Omega("nu")), mnu


def expected_sigma(transfer_ratio):
    """Expected rms delta at z = 0 of the 2D field over 1 <= |m| <= 32, with T = fit x transfer_ratio(k)."""
    m = np.arange(-32, 33)
    mx, my = np.meshgrid(m, m, indexing="ij")
    norm = np.hypot(mx, my).ravel()
    norm = norm[(norm >= 1) & (norm <= 32)]
    k = 2 * math.pi * norm / BOX_MPC
    power = dimensionless_power(k, cobe_delta_h(1.0, 1.0), 1.0, H, OMEGA_NU) * transfer_ratio(k) ** 2
    return float(np.sqrt(np.sum(power / (2 * math.pi * norm ** 2))))


def main():
    k = 2 * math.pi * np.array(MODES) / BOX_MPC
    fit = hdm_transfer(k, OMEGA_NU * H * H)
    rows, columns = [], {}
    for species in (1, 3):
        columns[species], omega_nu, mnu = camb_transfer(k, species)
    lines = ["| m (box) | k [1/Mpc] | BBKS fit | CAMB, 1 species | fit / CAMB | CAMB, 3 species | fit / CAMB |",
             "|---|---|---|---|---|---|---|"]
    for i, m in enumerate(MODES):
        one, three = columns[1][i], columns[3][i]
        rows.append({"m": m, "k_mpc": k[i], "fit": fit[i], "camb_1": one, "camb_3": three})
        lines.append(f"| {m} | {k[i]:.4f} | {fit[i]:.4g} | {one:.4g} | {fit[i] / one:.3f} | {three:.4g} | "
                     f"{fit[i] / three:.3f} |")
    fine = np.geomspace(2 * math.pi / BOX_MPC, 2 * math.pi * 32 / BOX_MPC, 200)
    camb_fine = camb_transfer(fine, 1)[0]
    sigmas = {"fit": expected_sigma(lambda kk: 1.0),
              "camb_1": expected_sigma(lambda kk: np.interp(kk, fine, camb_fine) / hdm_transfer(kk, OMEGA_NU * H * H))}
    lines.append(f"\nExpected rms delta of the 2D field at z = 0 (1 <= |m| <= 32, COBE delta_H = 1.94e-5): "
                 f"{sigmas['fit']:.3f} with the fit, {sigmas['camb_1']:.3f} with CAMB (1 species).")
    text = "\n".join(lines)
    print(f"sum m_nu = {mnu:.2f} eV, CAMB Omega_nu = {omega_nu:.4f}\n{text}")
    here = os.path.dirname(__file__)
    with open(os.path.join(here, "hdm_transfer.json"), "w") as fh:
        json.dump({"sum_mnu_ev": mnu, "rows": rows, "expected_sigma_z0": sigmas}, fh, indent=2)
    with open(os.path.join(here, "hdm_transfer.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
