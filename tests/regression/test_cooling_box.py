"""The cooling module in a run (`cooling_box`: gas at rest cooling from 1e6 K): the box's temperature
against the ODE's exact solution, whatever the hydro step and on block steps; energy, thermal plus
radiated, conserved; the same answer on 2 ranks and after a restart; refused where the units are not
physical."""
import json

import h5py
import numpy as np
import pytest
from cli_runs import needs_mpiexec, pasph, pasph_ok, refused

SETS = ["output.snapshots=3"]


def run(out, *sets, ranks=0):
    pasph_ok("run", "cooling_box", "--out", out, "--quiet", ranks=ranks, sets=[*SETS, *sets])
    return json.loads((out / "summary.json").read_text())


def test_the_box_follows_the_exact_cooling_curve_at_any_step(tmp_path):
    """T(18 Myr) from 1e6 K at n_H = 0.1 (2e5 K, on the steep fall past the He+ peak): within 1e-5 of
    LSODA at the particles' density on the global step at the default Courant factor (11 steps), at a
    sixth of it (60) and on block steps (measured 6.4e-7, 1.8e-7, 3.1e-7: the sub-cycling, not the hydro
    step, sets the accuracy); uniform to round-off; the energy radiated is the thermal energy lost."""
    runs = {"default": run(tmp_path / "a"), "short steps": run(tmp_path / "b", "time.courant=0.05"),
            "block": run(tmp_path / "c", "time.stepping=block")}
    for name, summary in runs.items():
        d = summary["diagnostics"]
        assert d["T_exact"] < 3e5 and d["T_error"] < 1e-5, (name, d)
        assert d["T_max"] / d["T_min"] - 1 < 1e-9, name
        assert abs(summary["conservation"]["energy"]) < 1e-6, name
        assert summary["cooling"]["radiated_energy"] > 0
    assert runs["short steps"]["n_steps"] > 4 * runs["default"]["n_steps"]
    with h5py.File(tmp_path / "a" / "snapshot_0002.h5") as fh:
        radiated = fh["PartType0/RadiatedEnergies"][()]
        assert np.all(radiated > 0) and np.ptp(radiated) <= 1e-9 * radiated.max()


def test_a_restart_continues_bit_for_bit(tmp_path):
    run(tmp_path / "a")
    pasph_ok("run", tmp_path / "a" / "snapshot_0001.h5", "--out", tmp_path / "r", "--quiet")
    with h5py.File(tmp_path / "a" / "snapshot_0002.h5") as a, h5py.File(tmp_path / "r" / "snapshot_0002.h5") as r:
        for name in ("InternalEnergies", "RadiatedEnergies"):
            assert np.array_equal(a[f"PartType0/{name}"][()], r[f"PartType0/{name}"][()]), name
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["cooling"]["radiated_energy"] == pytest.approx(
        json.loads((tmp_path / "a" / "summary.json").read_text())["cooling"]["radiated_energy"], rel=1e-12)


@needs_mpiexec
def test_two_ranks_agree_with_one(tmp_path):
    one = run(tmp_path / "n1", ranks=1)
    two = run(tmp_path / "n2", ranks=2)
    assert two["diagnostics"]["T_mean"] == pytest.approx(one["diagnostics"]["T_mean"], rel=1e-10)
    assert two["cooling"]["radiated_energy"] == pytest.approx(one["cooling"]["radiated_energy"], rel=1e-10)


def test_a_scene_without_physical_units_is_refused(tmp_path):
    scene = tmp_path / "cooled_sod.py"
    scene.write_text("from pasph.scenes.sod1d import Sod1D\nimport pasph.physics.cooling\n\n\n"
                     "class CooledSod(Sod1D):\n    name = 'cooled_sod'\n    physics = ('hydro', 'cooling')\n")
    refused(pasph("run", scene, "--out", tmp_path / "x"), "cooling needs physical units")
