"""Cosmological pancakes: Zel'dovich before the caustic, the accretion shocks after it (docs/validation.md)."""
import glob

import numpy as np
import pytest

from pasph.analysis.pancake import shock_profile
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
    bound = {"pancake1d": 0.02, "pancake2d_tilted": 0.04}[scene]     # 2D: the cusp (docs/validation.md)
    assert z["density_l1_relative"] <= bound
    for species in ("gas", "dark_matter"):
        assert z[f"{species}_position_error_max"] < 0.01          # of the displacement amplitude
        assert z[f"{species}_velocity_error_max"] < 0.05
    assert summary["conservation"]["mass"] == 0.0
    assert summary["conservation"]["momentum"] < 1e-12             # gas + dark matter, PM is symmetric
    # cold gas stays adiabatic: no particle heated before the caustic
    assert summary["diagnostics"]["T_max"] < 100.0
    snap = last_snapshot(out)
    assert snap.scale_factor == pytest.approx(0.9 * A_C, rel=1e-12)
    assert "PartType1" in snap.species and "Temperatures" in snap.gas
