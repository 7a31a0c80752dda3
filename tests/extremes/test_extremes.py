"""The extremes suite at 200 particles per unit length (bench/extremes.py; `make bench-extremes` at 400):
Toro's tests 1-5 and Sod-type tubes at pressure ratios 1e3, 1e6 and 1e10, SPH and ASPH.  Each runs to its
end (the per-step health check would stop a non-finite or non-positive state), keeps rho and u positive,
conserves energy within bench.extremes.ENERGY_BOUND and stays within a stated L1(rho) of the exact
solution (bounds 1.5x what was measured, docs/validation.md)."""
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "bench"))
import extremes  # noqa: E402

L1_BOUND = {"toro1": 0.012, "toro2": 0.045, "toro3": 0.085, "toro4": 0.25, "toro5": 0.085,
            "ratio1e3": 0.02, "ratio1e6": 0.02, "ratio1e10": 0.02}


@pytest.mark.parametrize("method", ["sph", "asph"])
@pytest.mark.parametrize("case", sorted(extremes.CASES))
def test_extreme_tube(tmp_path, case, method):
    r = extremes.run_case(case, method, 200, str(tmp_path))
    assert r["rho_min"] > 0 and r["u_min"] > 0
    assert abs(r["energy"]) < extremes.ENERGY_BOUND
    assert r["l1_rho"] < L1_BOUND[case]


def test_toro5_is_toro3_in_a_moving_frame(tmp_path):
    """Galilean invariance: the same density error with the whole tube moving at -19.6."""
    three = extremes.run_case("toro3", "sph", 200, str(tmp_path))
    five = extremes.run_case("toro5", "sph", 200, str(tmp_path))
    assert five["l1_rho"] == pytest.approx(three["l1_rho"], rel=0.02)
