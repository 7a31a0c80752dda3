"""The per-step health check: a broken state (here u poisoned after step 3, found by the next step's limits,
whose energy limit turns NaN, before step 4 moves anything) ends the run with exit 3 and one line naming
failure.txt, which lists the particles, fields and values; a diagnostic snapshot of the broken
step is written and the last good snapshot kept."""
import os

import numpy as np
import pytest
from cli_runs import command, launch, needs_mpiexec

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


HERE = os.path.dirname(os.path.abspath(__file__))


def poisoned_run(out, field, ranks, rank):
    """sod1d with `field` of a particle of `rank` set to NaN after step 3 (tests/regression/poison_runner.py)."""
    cmd = command(3, field, rank, "run", "sod1d", "--out", out, "--quiet", ranks=ranks,
                  sets=["initial.n_dense=100", "time.t_end=0.05"], script=os.path.join(HERE, "poison_runner.py"))
    return launch(cmd, timeout=60)


@pytest.mark.parametrize("field", ["dudt", "vsig"])
def test_a_broken_rate_that_sets_the_step_is_reported_like_a_broken_state(tmp_path, field):
    """du/dt or v_sig NaN (the step's energy and Courant limits): the next step's limit is NaN, and the run
    ends with the health check's report naming the field, not with a dt_min underflow (nor runs on)."""
    done = poisoned_run(tmp_path / "run", field, 0, 0)
    assert done.returncode == 3 and "failure.txt" in done.stderr, done.stderr
    assert f"{field} = nan" in (tmp_path / "run" / "failure.txt").read_text()


@needs_mpiexec
@pytest.mark.parametrize("rank", [0, 1])
def test_a_nan_step_limit_on_one_rank_ends_both(tmp_path, rank):
    """A NaN limit on one rank is NaN on every rank (MPI's MIN of a NaN answered the ranks differently, and
    one waited in the health check while the other went on): both end with exit 3 and the report."""
    done = poisoned_run(tmp_path / "run", "u", 2, rank)
    assert done.returncode == 3 and "failure.txt" in done.stderr, done.stderr[-2000:]
    assert "u = nan" in (tmp_path / "run" / "failure.txt").read_text()
