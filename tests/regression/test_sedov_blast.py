"""2D Sedov-Taylor blast against the exact self-similar solution (thresholds: docs/validation.md)."""
import numpy as np

from pasph.analysis.sedov import SedovSolution
from pasph.io.snapshot import read_snapshot


def shock_radius_of(snapshot):
    """Radius of the density peak from the box centre, averaged over the densest 1% of particles."""
    gas = snapshot.gas
    d = gas["Coordinates"][:, :2] - 0.5 * np.asarray(snapshot.box_size)[:2]
    r = np.hypot(d[:, 0], d[:, 1])
    top = np.argsort(gas["Densities"])[-max(len(r) // 100, 4):]
    return r[top].mean()


def test_sedov2d_blast(run_scene):
    coarse, _ = run_scene("sedov2d", "initial.n_side=32", "output.snapshots=2", name="coarse")
    s, out = run_scene("sedov2d", "output.snapshots=2")
    assert s["errors"]["rho"] <= 0.25
    assert coarse["errors"]["rho"] / s["errors"]["rho"] >= 1.2
    assert s["conservation"]["mass"] == 0.0
    assert s["conservation"]["momentum"] <= 1e-12
    assert s["conservation"]["energy"] <= 2e-3
    snap = read_snapshot(out / "snapshot_0001.h5")
    exact = SedovSolution(1.0, 1.0, 5.0 / 3.0, 2).shock_radius(0.1)
    assert abs(shock_radius_of(snap) / exact - 1) <= 0.05
