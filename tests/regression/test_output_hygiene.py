"""A run into a directory that holds another run's files (issue 26, item 7): refused in one line without
--force, so a shorter run never leaves the old run's later snapshots beside its own; with --force that run's
files go first.  A restart into its own run directory keeps its meaning (overwrite the later outputs)."""
import json
import os

from cli_runs import needs_mpiexec, pasph, refused

from pasph.cli import main

SETS = ["time.t_end=0.01", "initial.n_dense=50"]


def run(out, capsys, *extra, snapshots=4):
    args = ["run", "sod1d", "--out", str(out), "--quiet", "--set", f"output.snapshots={snapshots}", *extra]
    for s in SETS:
        args += ["--set", s]
    code = main(args)
    return code, capsys.readouterr().err.strip().splitlines()


def test_a_second_run_into_a_folder_is_refused_and_force_clears_the_first(tmp_path, capsys):
    out = tmp_path / "out"
    assert run(out, capsys)[0] == 0
    before = {name: (out / name).stat().st_mtime_ns for name in os.listdir(out)}
    code, lines = run(out, capsys, snapshots=2)
    assert code == 2 and len(lines) == 1 and "another run's files" in lines[0] and "--force" in lines[0], lines
    assert {name: (out / name).stat().st_mtime_ns for name in os.listdir(out)} == before
    assert run(out, capsys, "--force", snapshots=2)[0] == 0
    assert sorted(n for n in os.listdir(out) if n.startswith("snapshot_")) == ["snapshot_0000.h5", "snapshot_0001.h5"]
    assert json.loads((out / "summary.json").read_text())["snapshots"][-1].endswith("snapshot_0001.h5")


def test_restarts_into_another_runs_folder_are_refused_and_into_their_own_keep_force(tmp_path, capsys):
    first, other = tmp_path / "first", tmp_path / "other"
    assert run(first, capsys)[0] == 0 and run(other, capsys)[0] == 0
    start = str(first / "snapshot_0001.h5")
    assert main(["run", start, "--out", str(other), "--quiet"]) == 2
    assert "another run's files" in capsys.readouterr().err
    assert main(["run", start, "--out", str(first), "--quiet", "--force"]) == 0      # its own: later outputs
    capsys.readouterr()
    assert (first / "snapshot_0001.h5").exists() and (first / "snapshot_0003.h5").exists()


@needs_mpiexec
def test_refused_on_two_ranks_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    assert run(out, capsys)[0] == 0
    done = pasph("run", "sod1d", "--out", out, "--quiet", ranks=2, sets=SETS)
    refused(done, "--out", "another run's files")


def test_the_python_api_keeps_the_same_rule(tmp_path, capsys):
    """Simulation.run(out): a folder holding another run's files is refused (ConfigError, the files kept);
    force=True removes them first; a restart into its own run still overwrites its later outputs."""
    import pytest

    from pasph.api import Simulation
    from pasph.core.config import ConfigError

    out = tmp_path / "out"
    assert run(out, capsys)[0] == 0
    later = (out / "snapshot_0003.h5").read_bytes()
    short = ["time.t_end=0.005", "initial.n_dense=50", "output.snapshots=2"]
    with pytest.raises(ConfigError, match="another run's files"):
        Simulation.from_scene("sod1d", sets=short).run(str(out))
    assert (out / "snapshot_0003.h5").read_bytes() == later
    Simulation.from_scene("sod1d", sets=short).run(str(out), force=True)
    assert sorted(n for n in os.listdir(out) if n.startswith("snapshot_")) == ["snapshot_0000.h5", "snapshot_0001.h5"]
    restart = Simulation.from_snapshot(str(out / "snapshot_0000.h5"))
    restart.run(str(out), force=True)           # its own run: overwrites snapshot_0001 only
    assert (out / "snapshot_0001.h5").exists()
