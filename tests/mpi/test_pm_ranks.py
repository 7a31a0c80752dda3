"""PM gravity under mpiexec: 1, 2 and 3 ranks give the serial accelerations and potential to 1e-12
(CIC, and TSC with interlacing)."""
import os

import pytest
from cli_runs import command, launch, needs_mpiexec

HERE = os.path.dirname(os.path.abspath(__file__))


@needs_mpiexec
@pytest.mark.parametrize("ranks", [1, 2, 3])
def test_pm_accelerations_agree_across_rank_counts(ranks):
    done = launch(command(ranks=ranks, script=os.path.join(HERE, "pm_ranks.py")), timeout=120)
    assert done.returncode == 0 and f"ranks {ranks}: PASS" in done.stdout, done.stdout + done.stderr[-2000:]
    assert done.stdout.count("max |a - a_serial|") == 72 and done.stdout.count("potential: error") == 24
    if ranks == 3:
        assert "planes per rank [1, 1, 0]" in done.stdout       # a mesh of 2 planes leaves a rank with none
