"""Checkpoints (issue 12): SIGKILL at random moments never corrupts a snapshot or a checkpoint, and the run
resumed from the newest complete one ends equal, bit for bit, to the uninterrupted run (which wrote the same
checkpoints); SIGTERM writes a checkpoint and names it."""
import glob
import os
import random
import signal
import subprocess
import time

import numpy as np
import pytest
from cli_runs import command, launch, needs_mpiexec, pasph_ok

from pasph.io.snapshot import SnapshotError, read_snapshot

SETS = ["initial.n_side=48", "time.t_end=0.03", "output.checkpoint_every=10", "output.snapshots=4"]


def sedov(out):
    """argv of the checkpointed Sedov run into `out`."""
    return command("run", "sedov2d", "--out", out, "--quiet", sets=SETS)


def gas(path):
    snap = read_snapshot(path)
    order = np.argsort(snap.gas["ParticleIDs"])
    return {k: v[order] for k, v in snap.gas.items()}, snap


def newest_complete(out):
    """The latest checkpoint or snapshot that reads whole (a kill may have stopped one being written)."""
    candidates = sorted(glob.glob(str(out / "checkpoint_*.h5")), key=lambda p: read_step(p), reverse=True)
    candidates += sorted(glob.glob(str(out / "snapshot_[0-9][0-9][0-9][0-9].h5")), reverse=True)
    for path in candidates:
        if read_step(path) is not None:
            return path
    return None


def read_step(path):
    try:
        return read_snapshot(path).metadata["step"]
    except SnapshotError:
        return None


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    assert launch(sedov(out), timeout=120).returncode == 0
    assert not glob.glob(str(out / "checkpoint_*"))          # removed at the end: the last snapshot has it all
    return gas(out / "snapshot_0003.h5")


# one kill moment in the default, three in the slow set (make bench-extremes kills 20 times)
@pytest.mark.parametrize("seed", [pytest.param(1, marks=pytest.mark.slow), 2, pytest.param(3, marks=pytest.mark.slow)])
def test_sigkill_then_resume_equals_the_uninterrupted_run(tmp_path, uninterrupted, seed):
    out = tmp_path / "killed"
    proc = subprocess.Popen(sedov(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "run.log").exists():
        time.sleep(0.01)
    time.sleep(random.Random(seed).uniform(0.1, 1.0))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for path in glob.glob(str(out / "snapshot_[0-9][0-9][0-9][0-9].h5")):
        read_snapshot(path)                                    # every snapshot that exists is complete
    start = newest_complete(out)
    assert start is not None
    if os.path.basename(start) == "snapshot_0003.h5":
        final = gas(start)
    else:
        pasph_ok("run", start, "--out", tmp_path / "resumed", "--quiet", timeout=120)
        final = gas(tmp_path / "resumed" / "snapshot_0003.h5")
    expected, snap = uninterrupted
    assert final[1].metadata["step"] == snap.metadata["step"]
    for name in ("Coordinates", "Velocities", "InternalEnergies", "Densities", "SmoothingLengths"):
        assert np.array_equal(final[0][name], expected[name]), name


def test_sigterm_writes_a_checkpoint_and_names_it(tmp_path):
    out = tmp_path / "term"
    proc = subprocess.Popen(sedov(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "snapshot_0001.h5").exists():
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    named = err.strip().split("continue with: pasph run ")[-1]
    assert os.path.basename(named).startswith("checkpoint_") and os.path.exists(named)
    assert len(glob.glob(str(out / "checkpoint_*.h5"))) == 1
    stale, live = out / ".snapshot_0002.h5.tmp-999999999", out / f".snapshot_0003.h5.tmp-{os.getpid()}"
    stale.write_bytes(b"a killed run's unfinished write")
    live.write_bytes(b"a live process's write")
    pasph_ok("run", named, "--out", tmp_path / "more", "--quiet", timeout=120)
    # the resumed run, complete, supersedes its checkpoint; the dead process's temporary goes with it
    assert not glob.glob(str(out / "checkpoint_*")) and not stale.exists() and live.exists()


@needs_mpiexec
@pytest.mark.parametrize("scene,extra", [("gresho2d", ("initial.n_side=32", "time.t_end=0.2")),
                                         pytest.param("sod1d", ("initial.boundary=reflecting", "time.t_end=0.1"),
                                                      marks=pytest.mark.slow)])
def test_two_rank_resume_from_a_checkpoint_equals_the_uninterrupted_run_bit_for_bit(tmp_path, scene, extra):
    """On the rank count that wrote it, each rank reads back its own rows and the slab edges: the run that
    time.max_steps stopped after its step-20 checkpoint, resumed, ends equal to the whole run bit for bit.
    The Gresho vortex carries particles across the slab edge at x = 1/2 both ways, so at the checkpoint some
    sit outside the slab of the rank that holds them (they move at the next list build); the walled Sod tube
    (outer slab edges at +-inf) holds 8x more particles on one side, so its slabs were rebalanced and only
    the recorded edges continue it."""
    sets = extra + ("neighbours.skin=0.5", "output.checkpoint_every=10", "output.snapshots=4")
    whole = tmp_path / "whole"
    pasph_ok("run", scene, "--out", whole, "--quiet", ranks=2, sets=sets, timeout=240)
    cut = tmp_path / "cut"
    stopped = launch(command("run", scene, "--out", cut, "--quiet", ranks=2, sets=sets + ("time.max_steps=25",)),
                     timeout=240)
    assert stopped.returncode == 3, stopped.stderr
    checkpoint = cut / "checkpoint_00000020.h5"
    assert checkpoint.exists()
    pasph_ok("run", checkpoint, "--out", tmp_path / "on", "--quiet", ranks=2, sets=["time.max_steps=100000"],
             timeout=240)
    resumed, snap = gas(tmp_path / "on" / "snapshot_0003.h5")
    expected, reference = gas(whole / "snapshot_0003.h5")
    assert snap.metadata["step"] == reference.metadata["step"]
    for name in expected:
        assert np.array_equal(resumed[name], expected[name]), name
