"""Sod shock tubes against the exact Riemann solution (thresholds: docs/validation.md)."""
import pytest


def check_conservation(summary, periodic=True):
    c = summary["conservation"]
    assert c["mass"] == 0.0
    if periodic:
        assert c["momentum"] <= 1e-12
    assert c["energy"] <= 1e-3


def test_sod1d_default_resolution_and_convergence(run_scenes):
    (fine, _), (base, _) = run_scenes(("sod1d", ["initial.n_dense=3200", "output.snapshots=2"], "fine"),
                                      ("sod1d", ["output.snapshots=2"], "base"))
    assert base["n_particles"] == 900
    assert base["final_time"] == pytest.approx(0.2, abs=1e-14)
    assert base["errors"]["rho"] <= 0.005
    check_conservation(base)
    assert fine["n_particles"] == 3600
    assert base["errors"]["rho"] / fine["errors"]["rho"] >= 2.0
    assert fine["errors"]["v"] < base["errors"]["v"] and fine["errors"]["P"] < base["errors"]["P"]
    check_conservation(fine)


def test_sod1d_between_reflecting_walls(run_scene):
    s, _ = run_scene("sod1d", 'initial.boundary="reflecting"', "output.snapshots=2")
    assert s["errors"]["rho"] <= 0.003
    check_conservation(s, periodic=False)


def test_sod2d_matches_the_1d_solution_and_converges(run_scene):
    coarse, _ = run_scene("sod2d", "initial.n_dense=64", "initial.rows_dense=24", "output.snapshots=2")
    base, _ = run_scene("sod2d", "output.snapshots=2", name="base")
    assert base["errors"]["rho"] <= 0.008
    assert coarse["errors"]["rho"] / base["errors"]["rho"] >= 1.5
    check_conservation(coarse)
    check_conservation(base)


def test_vacuum1d_expansion_matches_the_exact_rarefaction_and_converges(run_scene):
    base, _ = run_scene("vacuum1d", "output.snapshots=2")
    fine, _ = run_scene("vacuum1d", "initial.n_gas=1600", "output.snapshots=2", name="fine")
    assert base["errors"]["rho"] <= 0.002
    assert base["errors"]["rho"] / fine["errors"]["rho"] >= 3.0
    check_conservation(base)
    check_conservation(fine)
