"""ASPH in shear (issue 23; docs/validation.md, "ASPH in shear"): in the Gresho vortex ASPH's v_phi error
falls with resolution and stays at or below SPH's, and H stays about as round as the particles'
arrangement (the inverse_newton estimator alone stretched it to a median 6.7:1 at 48^2, and the error
rose with resolution)."""
import numpy as np
import pytest

from pasph.io.snapshot import read_snapshot


def median_axis_ratio(out):
    snap = read_snapshot(out / "snapshot_0001.h5")
    pos, hten = snap.gas["Coordinates"][:, :2], snap.gas["HTensor"][:, :2, :2]
    inner = np.hypot(*(pos - 0.5).T) < 0.4
    w = np.linalg.eigvalsh(hten[inner])
    return float(np.median(w[:, 1] / w[:, 0]))


def test_gresho_asph_converges_and_keeps_h_round(run_scenes):
    cases = [(n, method) for n in (48, 32) for method in ("asph", "sph")]       # the longest first
    runs = run_scenes(*[("gresho2d", [f"initial.n_side={n}", f"smoothing.method={method}", "output.snapshots=2"],
                         f"{method}{n}") for n, method in cases])
    errors = {}
    for (n, method), (summary, out) in zip(cases, runs):
        errors[method, n] = summary["diagnostics"]["vphi_l1"]
        if method == "asph":
            assert median_axis_ratio(out) < 1.4, n
    assert errors["asph", 48] < errors["asph", 32]
    for n in (32, 48):
        assert errors["asph", n] <= errors["sph", n], (n, errors)
    assert errors["asph", 48] == pytest.approx(0.30, abs=0.03)      # docs/validation.md: 0.299
