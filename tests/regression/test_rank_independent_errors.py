"""Validation does not depend on the rank count: a tube too small for its kernel is refused on 1 and on 2
ranks with the same line (on 2 ranks x is split into slabs, whose images come as remote ghosts)."""
from cli_runs import needs_mpiexec, pasph


@needs_mpiexec
def test_a_two_particle_tube_is_refused_on_any_rank_count(tmp_path):
    lines = []
    for ranks in (1, 2):
        done = pasph("run", "sod1d", "--out", tmp_path / f"n{ranks}", "--quiet", ranks=ranks,
                     sets=["initial.n_dense=2", "initial.rho_right=0.5"])
        assert done.returncode == 2, done.stderr
        lines.append(done.stderr.strip())
        assert not (tmp_path / f"n{ranks}").exists()
    assert lines[0] == lines[1] and lines[0].startswith("pasph: error: kernel.eta:") and "\n" not in lines[0]
