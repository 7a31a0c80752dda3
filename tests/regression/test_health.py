"""The per-step health check: a broken state (here u poisoned after step 3, found by the next step's limits,
whose energy limit turns NaN, before step 4 moves anything) ends the run with exit 3 and one line naming
failure.txt, which lists the particles, fields and values; a diagnostic snapshot of the broken
step is written and the last good snapshot kept."""
import numpy as np

from pasph.cli import main
from pasph.core import integrator
from pasph.io.snapshot import read_snapshot


def test_a_broken_step_writes_a_report_and_exits_3(tmp_path, capsys, monkeypatch):
    advance = integrator.TimeBins.advance

    def poisoned(self, sim):
        dt = advance(self, sim)
        if sim.step == 3:
            sim.p.u[: sim.p.n_local][sim.p.ids[: sim.p.n_local] == 17] = np.nan
        return dt

    monkeypatch.setattr(integrator.TimeBins, "advance", poisoned)
    out = tmp_path / "run"
    code = main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "initial.n_dense=100",
                 "--set", "time.t_end=0.05"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "failure.txt" in err[0] and "(step 3)" in err[0]
    report = (out / "failure.txt").read_text()
    assert "id 17" in report and "u = nan" in report
    broken = read_snapshot(out / "failed_step_00000003.h5")
    assert np.isnan(broken.gas["InternalEnergies"][broken.gas["ParticleIDs"] == 17]).all()
    good = read_snapshot(out / "snapshot_0000.h5")
    assert np.all(np.isfinite(good.gas["InternalEnergies"]))
    assert not (out / "summary.json").exists()
