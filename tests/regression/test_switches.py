"""Viscosity switches on the Noh implosion and the Gresho vortex, SPH and ASPH (docs/validation.md)."""
import h5py
import numpy as np
import pytest


@pytest.mark.parametrize("method", ["sph", "asph"])
def test_caustic_switch_heats_fewer_preshock_particles_on_noh(run_scene, method):
    sets = ["initial.n_side=32", "time.t_end=0.45", "output.snapshots=2", f"smoothing.method='{method}'"]
    always, _ = run_scene("noh2d", *sets, "viscosity.switch='monaghan'", name="always")
    caustic, _ = run_scene("noh2d", *sets, "viscosity.switch='caustic'", name="caustic")
    assert always["diagnostics"]["preshock_heated"] > 0
    assert caustic["diagnostics"]["preshock_heated"] < always["diagnostics"]["preshock_heated"]
    assert caustic["caustic_flags_total"] > 0                     # the switch does fire in the shock
    assert always["conservation"]["energy"] <= 1e-3               # full viscosity conserves energy
    assert caustic["conservation"]["energy"] > always["conservation"]["energy"]   # gated heating does not
    # ... and the heat its gate drops is what the total lost: the budget closes
    assert always["conservation"]["viscous_loss"] == 0.0
    loss = caustic["conservation"]["viscous_loss"]
    assert loss > 1e-3 and abs(caustic["conservation"]["energy"] - loss) < 0.02 * loss
    for s in (always, caustic):
        assert 0.0 < s["diagnostics"]["origin_density_deficit"] < 0.6


@pytest.mark.parametrize("method, n_side", [("sph", 32), ("asph", 24)])
def test_caustic_switch_never_fires_in_the_gresho_core(run_scene, method, n_side):
    s, out = run_scene("gresho2d", f"initial.n_side={n_side}", "output.snapshots=2",
                       f"smoothing.method='{method}'", "viscosity.switch='caustic'")
    assert s["final_time"] == pytest.approx(2 * 3.141592653589793 * 0.2)   # one turnover at r = 0.2
    assert s["diagnostics"]["caustic_flags_core"] == 0
    assert s["diagnostics"]["vphi_l1"] < 0.7
    log = (out / "run.log").read_text().splitlines()
    assert len(log) == s["n_steps"] + 1 and log[0].startswith("# step")


@pytest.mark.parametrize("energy", ["closer", "inviscid"])
def test_conservative_caustic_variants_conserve_energy_on_noh(run_scene, energy):
    """A pair with no heated member gives its heat to the member closer to inversion (closer) or feels
    no viscosity (inviscid): no energy is lost, and inviscid still heats no preshock gas."""
    s, _ = run_scene("noh2d", "initial.n_side=32", "time.t_end=0.45", "output.snapshots=2",
                     "viscosity.switch='caustic'", f"viscosity.caustic_energy='{energy}'")
    assert s["conservation"]["viscous_loss"] == 0.0
    assert s["conservation"]["energy"] <= 1e-3
    assert s["caustic_flags_total"] > 0
    if energy == "inviscid":
        assert s["diagnostics"]["preshock_heated"] == 0
    assert 0.0 < s["diagnostics"]["origin_density_deficit"] < 0.6


def test_morris_monaghan_balsara_has_both_parts(run_scene):
    """The combined switch evolves Morris & Monaghan's alpha (from alpha_min, up in the shock) and applies
    Balsara's limiter (below 1 where the flow is not a pure compression), conserving energy on Noh."""
    s, out = run_scene("noh2d", "initial.n_side=16", "time.t_end=0.1", "output.snapshots=2",
                       "viscosity.switch='morris_monaghan_balsara'")
    gas = h5py.File(out / "snapshot_0001.h5")["PartType0"]
    alpha, limiter = gas["ViscosityAlpha"][()], gas["BalsaraFactors"][()]
    assert alpha.min() >= 0.1 - 1e-12 and np.median(alpha) < 0.5 < alpha.max()     # measured 0.14 / 0.21 / 0.67
    assert limiter.max() <= 1.0 and limiter.min() < 0.9                              # measured 0.84
    assert s["conservation"]["energy"] < 1e-3


@pytest.mark.slow
def test_morris_monaghan_balsara_beats_either_alone_in_the_gresho_vortex(run_scene):
    """Morris & Monaghan's decaying alpha times Balsara's shear limiter (docs/method.md's worked example of
    a new switch): its v_phi error in the Gresho vortex is below each switch's alone at two resolutions and
    falls with resolution (measured 0.231 / 0.197 / 0.172 at 24^2 / 32^2 / 48^2, against Morris-Monaghan's
    0.244 / 0.210 / 0.195 and Balsara's 0.251 / 0.229 / 0.199); energy is conserved."""
    errors = {}
    for n in (24, 32):
        for switch in ("morris_monaghan", "balsara", "morris_monaghan_balsara"):
            s, _ = run_scene("gresho2d", f"initial.n_side={n}", "output.snapshots=2", f"viscosity.switch='{switch}'",
                             name=f"{switch}-{n}")
            errors[switch, n] = s["diagnostics"]["vphi_l1"]
            assert abs(s["conservation"]["energy"]) < 1e-3, switch
    for n in (24, 32):
        assert errors["morris_monaghan_balsara", n] < min(errors["morris_monaghan", n], errors["balsara", n]), errors
    assert errors["morris_monaghan_balsara", 32] < errors["morris_monaghan_balsara", 24]


def test_snapshots_hold_the_caustic_prediction(run_scene):
    """CausticInversionRates (docs/method.md's worked example of a new output field): 1/tau of each
    particle's fastest-collapsing axis, written with its units. In the Noh inflow v = -r_hat the azimuthal
    axis collapses at exactly 1/r: SPH's rate times r is 0.95-0.99 outside the shock (24^2, t = 0.05),
    and every flagged particle has a positive rate."""
    _, out = run_scene("noh2d", "initial.n_side=24", "time.t_end=0.05", "output.snapshots=2",
                       "viscosity.switch='caustic'")
    with h5py.File(out / "snapshot_0001.h5") as fh:
        gas = fh["PartType0"]
        rate, flag = gas["CausticInversionRates"][()], gas["CausticFlag"][()]
        assert gas["CausticInversionRates"].attrs["U_t exponent"][0] == -1
        offset = gas["Coordinates"][()][:, :2] - 1.0             # from the box centre (L, L), L = 1
    r = np.hypot(offset[:, 0], offset[:, 1])
    outside = (r > 0.25) & (r < 0.5)                             # preshock, inside r_valid
    assert outside.sum() > 50 and np.all(np.abs(rate[outside] * r[outside] - 1.0) < 0.08)
    assert abs(np.median(rate[outside] * r[outside]) - 1.0) < 0.03
    assert flag.sum() > 0 and np.all(rate[flag == 1] > 0)
