"""Cases a hostile review found (one line, exit 2, no traceback, no hang, on 1 and 2 ranks)."""
import os

import h5py
import numpy as np
import pytest

from cli_runs import MPIEXEC, pasph, refused


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_bad_initial_state_on_one_rank_ends_both(tmp_path):
    """A subnormal pressure on the right (one rank's slab) once gave u = 0 there only; its bounds now refuse
    it before any state is built, on both ranks with one line."""
    done = pasph("run", "sod1d", "--out", str(tmp_path / "x"), "--quiet", "--set", "hydro.gamma=10",
                 "--set", "initial.P_right=5e-324", "--set", "initial.rho_right=1", ranks=2)
    refused(done, "initial.P_right", "must be in [1e-20, 1e+20]")


def test_restart_never_steps_back_through_a_new_schedule(tmp_path):
    run = tmp_path / "r"
    assert pasph("run", "sod1d", "--out", str(run), "--quiet", "--set", "time.t_end=0.02").returncode == 0
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(tmp_path / "a"), "--set", "time.t_end=0.008"),
            "output.snapshots")
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(tmp_path / "b"), "--set", "initial.n_dense=10"),
            "initial")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_a_rank_file_is_not_a_snapshot_to_restart_from(tmp_path):
    run = tmp_path / "r"
    assert pasph("run", "sod1d", "--out", str(run), "--quiet", "--set", "time.t_end=0.02", ranks=2).returncode == 0
    refused(pasph("run", str(run / "snapshot_0002.rank0001.h5"), "--out", str(tmp_path / "a")), "one rank's part",
            "snapshot_0002.h5")


def test_user_scene_errors_and_argument_errors_are_one_line(tmp_path):
    src = open(os.path.join(os.path.dirname(__file__), "..", "..", "docs", "tutorial", "blob2d.py")).read()
    bad = tmp_path / "bad_scene.py"
    bad.write_text(src.replace("        r2 = ((pos - 0.5) ** 2).sum(axis=1)", "        raise RuntimeError('boom')"))
    refused(pasph("run", str(bad), "--out", str(tmp_path / "a")), "scene:", "bad_scene.py", "boom")
    shape = tmp_path / "shape_scene.py"
    shape.write_text(src.replace("mass=np.full(n, 1.0 / n)", "mass=np.full(n + 1, 1.0 / n)"))
    refused(pasph("run", str(shape), "--out", str(tmp_path / "b")), "mass has shape")
    refused(pasph("plot", str(tmp_path), "--snapshot", "x"), "--snapshot")


def test_plot_to_an_unwritable_output_and_complex_ic(tmp_path):
    run = tmp_path / "r"
    assert pasph("run", "sod1d", "--out", str(run), "--quiet", "--set", "time.t_end=0.01").returncode == 0
    refused(pasph("plot", str(run), "--output", str(tmp_path / "missing" / "x.png")), "--output")
    ic = tmp_path / "ic.hdf5"
    with h5py.File(ic, "w") as fh:
        fh.create_group("Header").attrs.update({"BoxSize": np.array([1.0]), "Dimension": np.array([1])})
        g = fh.create_group("PartType0")
        g["Coordinates"] = (np.linspace(0.05, 0.95, 10) + 0j)[:, None]
        g["Velocities"] = np.zeros((10, 1))
        g["Masses"] = np.full(10, 0.1)
        g["InternalEnergy"] = np.ones(10)
    refused(pasph("run", str(ic), "--out", str(tmp_path / "c")), "Coordinates must hold real numbers")


@pytest.mark.parametrize("args", [("scenes",), ("scenes", "sod2d")])
def test_a_reader_that_closes_the_pipe_gets_no_traceback(args):
    """`pasph scenes | head -1`: the reader goes away before pasph writes; exit 141 (SIGPIPE's), stderr empty."""
    import subprocess

    from cli_runs import command

    child = subprocess.Popen(command(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child.stdout.close()            # before the child has imported anything: its first write finds no reader
    err = child.stderr.read().decode()
    assert child.wait(timeout=120) == 141, err
    assert err == ""
