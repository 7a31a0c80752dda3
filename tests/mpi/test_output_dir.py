"""An output directory that cannot be made ends every rank with one line and exit 2, never a hang."""
import pytest
from cli_runs import MPIEXEC, pasph


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("where", ["file", "under_file"])
def test_an_unusable_output_directory_ends_every_rank(tmp_path, ranks, where):
    if ranks > 1 and MPIEXEC is None:
        pytest.skip("no mpiexec")
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("")
    out = blocker if where == "file" else blocker / "run"
    done = pasph("run", "sod1d", "--quiet", "--out", out, ranks=ranks if ranks > 1 else 0,
                 sets=["initial.n_dense=50", "time.t_end=0.001"])
    assert done.returncode == 2, done.stderr[-2000:]
    assert "Traceback" not in done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("pasph: error:")]
    assert len(errors) == 1 and "--out" in errors[0] and str(out) in errors[0]
    assert blocker.read_text() == ""
