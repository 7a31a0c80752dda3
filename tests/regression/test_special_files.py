"""Special files where a regular file is expected (issue 26, item 7): a FIFO would block its reader for
ever and a directory is not a file; each input path is refused in one line, exit 2, before it is opened:
a snapshot or IC file, a TOML or Python scene file, an initial.file, a fronts file, a run directory's
snapshot or summary, on 1 and 2 ranks."""
import os

import pytest

from cli_runs import MPIEXEC, pasph, refused


@pytest.fixture
def fifos(tmp_path):
    for name in ("a.h5", "a.toml", "a.py", "fronts.json"):
        os.mkfifo(tmp_path / name)
    (tmp_path / "run").mkdir()
    os.mkfifo(tmp_path / "run" / "snapshot_0000.h5")
    (tmp_path / "listed").mkdir()
    os.mkfifo(tmp_path / "listed" / "summary.json")
    (tmp_path / "listed" / "snapshot_0000.h5").write_bytes(b"")
    (tmp_path / "dir.h5").mkdir()
    return tmp_path


CASES = {
    "snapshot": (["run", "a.h5"], "a.h5", "FIFO"),
    "directory": (["run", "dir.h5"], "dir.h5", "a directory"),
    "toml": (["run", "./a.toml"], "a.toml", "FIFO"),
    "python": (["run", "a.py"], "a.py", "FIFO"),
    "initial.file": (["run", "from_file", "--set", "initial.file='a.h5'"], "initial.file", "FIFO"),
    "fronts": (["advise", "sod2d", "--target", "0.01", "--fronts", "fronts.json"], "fronts.json", "FIFO"),
    "plot": (["plot", "run"], "snapshot_0000.h5", "FIFO"),
    "plot file": (["plot", "a.h5"], "a.h5", "FIFO"),
    "summary": (["plot", "listed"], "summary.json", "FIFO"),
    "export": (["export", "xdmf", "run"], "snapshot_0000.h5", "FIFO"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_special_file_is_refused_before_it_is_opened(fifos, case):
    args, *words = CASES[case]
    refused(pasph(*args, cwd=fifos, timeout=20), *words)


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_a_fifo_snapshot_ends_every_rank(fifos):
    refused(pasph("run", "a.h5", cwd=fifos, timeout=30, ranks=2), "a.h5", "FIFO")
