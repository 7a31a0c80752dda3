"""Cosmological pancakes: Zel'dovich before the caustic, the accretion shocks after it (docs/validation.md)."""
import glob
import json

import pytest
from cli_runs import needs_mpiexec, pasph_ok

from pasph.analysis.pancake import postshock_misfit as misfit
from pasph.core.config import build_schema, resolve
from pasph.io.snapshot import read_snapshot
from pasph.scenes import get_scene

A_C = 4.0 / 28.0


def last_snapshot(out):
    return read_snapshot(sorted(glob.glob(str(out / "snapshot_????.h5")))[-1])


@pytest.mark.parametrize("scene", ["pancake1d", "pancake2d_tilted"])
def test_pancake_matches_zeldovich_before_the_caustic(run_scene, scene):
    summary, out = run_scene(scene, f"cosmology.a_end={0.9 * A_C}", "output.snapshots=2")
    z = summary["diagnostics"]["zeldovich"]
    assert summary["final_scale_factor"] == pytest.approx(0.9 * A_C, rel=1e-12)
    assert z["density_l1_relative"] <= 0.02
    for species in ("gas", "dark_matter"):
        assert z[f"{species}_position_error_max"] < 0.01          # of the displacement amplitude
        assert z[f"{species}_velocity_error_max"] < 0.05
    assert summary["conservation"]["mass"] == 0.0
    assert summary["conservation"]["momentum"] < 1e-12             # gas + dark matter, PM is symmetric
    snap = last_snapshot(out)
    assert snap.scale_factor == pytest.approx(0.9 * A_C, rel=1e-12)
    assert "PartType1" in snap.species and "Temperatures" in snap.gas


def postshock_misfit(scene, cfg, snap, ref):
    """Mean |log10| ratios of T and rho to the reference over the resolved postshock gas
    (analysis/pancake.py)."""
    gas = snap.gas
    return misfit(scene.distance(cfg, gas["Coordinates"]), gas["Temperatures"],
                  gas["Densities"] / cfg.initial.omega_b, ref, scene.u_per_kelvin(cfg))


def test_tilted_pancake_after_the_caustic_asph_against_sph_and_the_reference(run_scenes):
    """a / a_c = 1.5 (the paper's Fig. 3): ASPH with the caustic switch keeps the shock to about one
    particle per row and heats (almost) no preshock gas; standard SPH spreads it over several."""
    from pasph.analysis.pancake_reference import run_pancake_reference

    (asph, out_a), (sph, out_s) = run_scenes(
        ("pancake2d_tilted", ["output.snapshots=2"], "asph"),
        ("pancake2d_tilted", ["output.snapshots=2", "smoothing.method='sph'", "viscosity.switch='monaghan'"], "sph"))
    scene = get_scene("pancake2d_tilted")
    cfg = resolve(build_schema(scene), asph["parameters"])
    assert asph["final_scale_factor"] == pytest.approx(1.5 * A_C, rel=1e-12)
    ref = run_pancake_reference(1.5 * A_C, n_cells=1024, n_sheets=4096, u_i=cfg.initial.T_i * scene.u_per_kelvin(cfg))
    a_shock, s_shock = asph["diagnostics"]["shock"], sph["diagnostics"]["shock"]
    sheet = 1.0 / cfg.initial.n_side / 0.87          # preshock sheet spacing along the normal
    for side in ("left", "right"):
        a_side = a_shock[side]
        assert a_side["T_post"] / a_side["T_pre"] > 10 ** 7.5            # the paper's 8 decades
        assert abs(a_side["x_shock"] - ref["x_shock"]) < sheet
    assert a_shock["intermediate_per_row"] <= 2.0
    assert s_shock["intermediate_per_row"] >= 2.0
    assert s_shock["width_max"] >= max(2.0 * a_shock["width_max"], 1.5 * sheet)
    assert a_shock["preshock_heated"] < s_shock["preshock_heated"]
    t_misfit, rho_misfit = postshock_misfit(scene, cfg, last_snapshot(out_a), ref)
    assert t_misfit < 0.35 and rho_misfit < 0.3                         # dex; docs/validation.md


def test_pancake1d_after_the_caustic_matches_the_reference(run_scene):
    """1D, 64 particles, a / a_c = 1.5: the shock within a particle spacing of the reference, one
    particle in the transition, the postshock gas within 0.15 dex (measured 0.06 in T, 0.05 in rho)."""
    from pasph.analysis.pancake_reference import run_pancake_reference

    summary, out = run_scene("pancake1d", "output.snapshots=2")
    scene = get_scene("pancake1d")
    cfg = resolve(build_schema(scene), summary["parameters"])
    ref = run_pancake_reference(1.5 * A_C, n_cells=1024, n_sheets=4096, u_i=cfg.initial.T_i * scene.u_per_kelvin(cfg))
    shock = summary["diagnostics"]["shock"]
    for side in ("left", "right"):
        assert abs(shock[side]["x_shock"] - ref["x_shock"]) < 1.0 / 64
        assert shock[side]["T_post"] / shock[side]["T_pre"] > 10 ** 7.5
    assert shock["intermediate_per_row"] <= 1.0
    t_misfit, rho_misfit = postshock_misfit(scene, cfg, last_snapshot(out), ref)
    assert t_misfit < 0.15 and rho_misfit < 0.15


@needs_mpiexec
@pytest.mark.parametrize("n_side,mesh,bounds", [
    # the fast default's 16^3 on a 32^3 mesh (~15 s); measured: density L1 0.093, positions 0.019 (gas) and
    # 0.015 (dark matter), velocities 0.11 and 0.06 of the maximum
    (16, 32, (0.12, 0.025, 0.14)),
    # the scene's default 40^3 (2-6 minutes on 2 ranks), the tight bounds
    pytest.param(40, None, (0.02, 0.01, 0.05), marks=pytest.mark.slow),
])
def test_pancake3d_matches_zeldovich_before_the_caustic_on_two_ranks(tmp_path, n_side, mesh, bounds):
    """The 3D pancake on 2 ranks to a = 0.9 a_c: the density, positions and velocities of both species
    against Zel'dovich (relative L1, max errors)."""
    out = tmp_path / "p3"
    sets = [f"cosmology.a_end={0.9 * A_C}", "output.snapshots=2", f"initial.n_side={n_side}"]
    pasph_ok("run", "pancake3d", "--out", out, "--quiet", ranks=2,
             sets=sets + ([f"gravity.mesh={mesh}"] if mesh else []), timeout=900)
    summary = json.loads((out / "summary.json").read_text())
    z = summary["diagnostics"]["zeldovich"]
    assert summary["n_particles"] == n_side ** 3 and summary["n_ranks"] == 2
    density, position, velocity = bounds
    assert z["density_l1_relative"] <= density
    for species in ("gas", "dark_matter"):
        assert z[f"{species}_position_error_max"] < position
        assert z[f"{species}_velocity_error_max"] < velocity
