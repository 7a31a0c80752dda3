"""The 2D Hot-Dark-Matter universe (hdm2d_small): linear growth before shell crossing on 2 ranks, 1 vs 2
ranks after 20 steps, and the shock-heated gas of SPH against ASPH at z = 0 on 1 and 2 ranks."""
import json

import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph_ok

from pasph.io.snapshot import read_snapshot

SPH = ["smoothing.method=sph", "viscosity.switch=monaghan", "viscosity.caustic_persist=false"]
pytestmark = needs_mpiexec


def run(out, sets, ranks):
    pasph_ok("run", "hdm2d_small", "--out", out, "--quiet", ranks=ranks, sets=sets, timeout=300)
    return json.loads((out / "summary.json").read_text())


def density_modes(path, k_max=3):
    """{(m_x, m_y): delta_m} of the dark matter, exact sums over the particles (no mesh)."""
    snap = read_snapshot(path)
    x = snap.species["PartType1"]["Coordinates"]
    modes = {}
    for mx in range(-k_max, k_max + 1):
        for my in range(0, k_max + 1):
            if (my > 0 or mx > 0) and mx * mx + my * my <= k_max * k_max:
                modes[(mx, my)] = np.mean(np.exp(-2j * np.pi * (mx * x[:, 0] + my * x[:, 1])))
    return modes, snap


def growth(tmp_path, name, sets):
    """(per-mode delta(2 a_i) / delta(a_i), start amplitudes, sigma at the start) of a 2-rank run a_i -> 2 a_i."""
    summary = run(tmp_path / name, ["cosmology.a_end=0.08", "output.snapshots=2"] + sets, 2)
    start, s0 = density_modes(tmp_path / name / "snapshot_0000.h5")
    end, s1 = density_modes(tmp_path / name / "snapshot_0001.h5")
    assert s1.scale_factor / s0.scale_factor == pytest.approx(2.0)
    d0 = np.array([start[k] for k in start])
    d1 = np.array([end[k] for k in start])
    return d1 / d0, d0, summary["diagnostics"]["field"]["sigma_linear_start"]


def test_dark_matter_follows_linear_theory_on_two_ranks(tmp_path):
    """a_i -> 2 a_i, D grows by 2.  At the COBE amplitude the power-weighted growth of the |m| <= 3 modes is 2
    within 3%, phases kept, and the five strongest modes (all well above the second-order coupling,
    |delta| > 4 sigma^2) grow by 2 within 1%; at a hundredth of the amplitude every one of the 14 does within
    0.5% (the weak modes' 5-20% at full amplitude is that coupling, not an error of the linear growth)."""
    ratio, d0, sigma = growth(tmp_path, "cobe", [])
    weighted = np.sum(np.abs(d0) ** 2 * ratio) / np.sum(np.abs(d0) ** 2)
    assert abs(abs(weighted) / 2.0 - 1.0) <= 0.03
    assert abs(np.angle(weighted)) <= 0.02
    strong = np.argsort(np.abs(d0))[-5:]             # the five strongest carry most of the power
    assert np.all(np.abs(d0[strong]) > 4.0 * sigma ** 2)
    assert np.all(np.abs(np.abs(ratio[strong]) / 2.0 - 1.0) <= 0.01), np.abs(ratio)
    assert np.all(np.abs(np.angle(ratio[strong])) <= 0.03)
    faint, _, _ = growth(tmp_path, "faint", ["initial.delta_h=1.94e-7"])
    assert len(faint) == 14
    assert np.all(np.abs(np.abs(faint) / 2.0 - 1.0) <= 0.005), np.abs(faint)
    assert np.all(np.abs(np.angle(faint)) <= 0.01)


def test_initial_particles_carry_the_field(tmp_path):
    """At 1/1000 of the COBE amplitude (linear to 1e-3): the dark matter's density modes at a_i are a_i delta_m
    of the field (sign, phase and the 2D spectrum's amplitude), and every particle's velocity is the
    growing mode's a_i^(1/2) psi(q) at its Lagrangian site."""
    from pasph.core.config import build_schema, resolve
    from pasph.scenes import get_scene

    run(tmp_path / "ic", ["cosmology.a_end=0.0405", "output.snapshots=2", "initial.delta_h=1.94e-8"], 1)
    scene = get_scene("hdm2d_small")
    cfg = resolve(build_schema(scene), {"initial": {"delta_h": 1.94e-8}})
    mx, my, delta = scene.modes(cfg)
    measured, snap = density_modes(tmp_path / "ic" / "snapshot_0000.h5")
    a0 = snap.scale_factor
    strong = [(k, delta[i]) for i, k in enumerate(zip(mx, my)) if k in measured]
    assert len(strong) == 14
    for k, d in strong:
        assert abs(measured[k] / (a0 * d) - 1.0) <= 1e-3, k
    psi = scene.field(cfg)[0]
    for species in ("PartType0", "PartType1"):
        fields = snap.species[species]
        expected = np.sqrt(a0) * psi[scene.site_of_ids(cfg, fields["ParticleIDs"])]
        assert np.allclose(fields["Velocities"], expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_one_and_two_ranks_agree_after_twenty_steps(tmp_path):
    """Every field of both species (shock tracking included) to 1e-10 relative, matched by ParticleIDs."""
    sets = ["cosmology.a_end=0.0488", "output.snapshots=2"]
    one = run(tmp_path / "n1", sets, 1)
    two = run(tmp_path / "n2", sets, 2)
    assert one["n_steps"] == two["n_steps"] >= 20
    a = read_snapshot(tmp_path / "n1" / "snapshot_0001.h5")
    b = read_snapshot(tmp_path / "n2" / "snapshot_0001.h5")
    for species in ("PartType0", "PartType1"):
        fa, fb = a.species[species], b.species[species]
        oa, ob = np.argsort(fa["ParticleIDs"]), np.argsort(fb["ParticleIDs"])
        assert set(fa) == set(fb)
        for name in fa:
            x, y = fa[name][oa], fb[name][ob]
            scale = float(np.max(np.abs(x))) or 1.0
            assert np.max(np.abs(x - y)) <= 1e-10 * scale, f"{species}/{name}"


def test_shock_heated_gas_asph_against_sph_at_z0(tmp_path):
    """To z = 0: ASPH's shocked fractions on 1 and 2 ranks agree within 1% and are at most a third of
    standard SPH's; ASPH's short axes follow the Zel'dovich collapse directions (median < 20 degrees);
    the snapshot's ShockedFlags are what summary.json counts, each with the scale factor it was shocked at."""
    asph = [run(tmp_path / f"asph{r}", [], r) for r in (1, 2)]
    sph = run(tmp_path / "sph", SPH, 2)
    f1, f2 = (s["shock_heating"]["shocked_fraction"] for s in asph)
    f_sph = sph["shock_heating"]["shocked_fraction"]
    assert abs(f1 - f2) <= 0.01 * max(f1, f2)
    assert 0 < f2 <= f_sph / 3.0
    assert asph[1]["diagnostics"]["alignment"]["median_angle_deg"] < 20.0
    assert asph[1]["diagnostics"]["alignment"]["collapsed"] > 0
    snap = read_snapshot(tmp_path / "asph2" / "snapshot_0006.h5")
    gas = snap.gas
    flags, when = gas["ShockedFlags"], gas["ShockScaleFactors"]
    assert int(flags.sum()) == asph[1]["shock_heating"]["shocked"]
    assert np.all((when[flags == 1] > 0.04) & (when[flags == 1] <= 1.0)) and np.all(when[flags == 0] == 0)
    # the unshocked gas has stayed on its adiabat: T / T_ad = (u / u_i) (rho_i,phys / rho_phys)^(gamma - 1)
    a, gamma = snap.scale_factor, 5.0 / 3.0
    rho_phys_i = gas["InitialDensities"] * 0.04 ** 2 / 0.04 ** 3          # per D-volume -> the 3D physical
    ratio = gas["InternalEnergies"] / gas["InitialInternalEnergies"] * (
        rho_phys_i / (gas["Densities"] / a ** 3)) ** (gamma - 1.0)
    assert abs(np.median(ratio[flags == 0]) - 1.0) <= 0.05 and ratio[flags == 1].min() > 10.0


def test_restart_keeps_the_shock_history(tmp_path):
    """A restart from a middle snapshot (written on 2 ranks) continues on 1 rank to the same end state,
    shock flags and their scale factors included, as the uninterrupted run."""
    sets = ["cosmology.a_end=0.6", "output.snapshots=3"]
    whole = run(tmp_path / "whole", sets, 2)
    assert whole["shock_heating"]["shocked"] > 0
    pasph_ok("run", tmp_path / "whole" / "snapshot_0001.h5", "--out", tmp_path / "cont", "--quiet", timeout=300)
    a = read_snapshot(tmp_path / "whole" / "snapshot_0002.h5").gas
    b = read_snapshot(tmp_path / "cont" / "snapshot_0002.h5").gas
    oa, ob = np.argsort(a["ParticleIDs"]), np.argsort(b["ParticleIDs"])
    for name in ("ShockedFlags", "ShockScaleFactors", "InitialDensities", "InternalEnergies", "Coordinates"):
        scale = float(np.max(np.abs(a[name]))) or 1.0
        assert np.max(np.abs(a[name][oa] - b[name][ob])) <= 1e-10 * scale, name
