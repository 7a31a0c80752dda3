"""Restarts that check what they read (issue 12): backwards in time, a wrong dimension, a missing per-rank
file, bad fields and duplicate ids, and clobbering the original run end with one line and exit 2 on 1 and
2 ranks, within the timeout, touching nothing; the default restart directory is a new one."""
import json
import os
import shutil

import h5py
import numpy as np
import pytest

from cli_runs import MPIEXEC, pasph, refused

RANKS = (1, 2) if MPIEXEC else (0,)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A 1D and a 2D run of 3 snapshots (the 2D one on 2 ranks: per-rank files + virtual-dataset master)."""
    root = tmp_path_factory.mktemp("runs")
    one = pasph("run", "sod1d", "--out", str(root / "sod1d"), "--quiet", "--set", "time.t_end=0.02",
                "--set", "output.snapshots=3")
    assert one.returncode == 0, one.stderr
    two = pasph("run", "sod2d", "--out", str(root / "sod2d"), "--quiet", "--set", "initial.n_dense=32",
                "--set", "time.t_end=0.02", "--set", "output.snapshots=3", ranks=2 if MPIEXEC else 0)
    assert two.returncode == 0, two.stderr
    return root


def edit_metadata(snap, **changes):
    """Rewrite the snapshot's /pasph metadata with `changes` (a new scene name relabels its config too)."""
    with h5py.File(snap, "r+") as fh:
        raw = fh["pasph/metadata_json"][()]
        meta = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
        meta.update(changes)
        if "scene" in changes:
            meta["config"]["scene"]["name"] = changes["scene"]
            del meta["config"]["initial"]["boundary"]
        del fh["pasph/metadata_json"]
        fh["pasph/metadata_json"] = json.dumps(meta)


def copy_run(runs, name, tmp_path):
    shutil.copytree(runs / name, tmp_path / name)
    return tmp_path / name


@pytest.mark.parametrize("ranks", RANKS)
def test_a_restart_never_runs_backwards(runs, tmp_path, ranks):
    run = copy_run(runs, "sod1d", tmp_path)
    before = sorted(os.listdir(run))
    done = pasph("run", str(run / "snapshot_0002.h5"), "--set", "time.t_end=0.01", "--out", str(tmp_path / "x"),
                 ranks=ranks)
    refused(done, "time.t_end", "runs forward")
    for bad_time in (-5.0, float("nan")):
        snap = run / "snapshot_0001.h5"
        edit_metadata(snap, time=bad_time)
        refused(pasph("run", str(snap), "--out", str(tmp_path / "y"), ranks=ranks),
                "not a finite number" if bad_time != bad_time else "runs forward")
    assert sorted(os.listdir(run)) == before and not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


@pytest.mark.parametrize("ranks", RANKS)
def test_a_snapshot_of_another_dimension_is_refused(runs, tmp_path, ranks):
    run = copy_run(runs, "sod1d", tmp_path)
    snap = run / "snapshot_0001.h5"
    edit_metadata(snap, scene="sod2d")
    refused(pasph("run", str(snap), "--out", str(tmp_path / "x"), ranks=ranks), "1D snapshot", "sod2d is 2D")


@pytest.mark.parametrize("ranks", RANKS)
def test_a_missing_rank_file_is_named(runs, tmp_path, ranks):
    if not MPIEXEC:
        pytest.skip("needs a 2-rank run")
    run = copy_run(runs, "sod2d", tmp_path)
    os.remove(run / "snapshot_0001.rank0001.h5")
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(tmp_path / "x"), ranks=ranks),
            "snapshot_0001.rank0001.h5", "missing")


@pytest.mark.parametrize("ranks", RANKS)
@pytest.mark.parametrize("how", ["zero mass", "nan energy", "duplicate ids"])
def test_bad_fields_are_refused_before_the_first_step(runs, tmp_path, ranks, how):
    run = copy_run(runs, "sod1d", tmp_path)
    snap = run / "snapshot_0001.h5"
    dataset, words = {"zero mass": ("Masses", "Masses must be finite and > 0"),
                      "nan energy": ("InternalEnergies", "InternalEnergies must be finite and > 0"),
                      "duplicate ids": ("ParticleIDs", "duplicate ids")}[how]
    with h5py.File(snap, "r+") as fh:
        values = fh[f"PartType0/{dataset}"][()]
        if how == "zero mass":
            values[3] = 0.0
        elif how == "nan energy":
            values[3] = np.nan
        else:
            values[3] = values[4]
        fh[f"PartType0/{dataset}"][...] = values
    refused(pasph("run", str(snap), "--out", str(tmp_path / "x"), ranks=ranks), words)


@pytest.mark.parametrize("ranks", RANKS[-1:])       # the restart directory's rule is rank-blind: the largest
def test_a_restart_does_not_clobber_its_run(runs, tmp_path, ranks):
    run = copy_run(runs, "sod1d", tmp_path)
    later = (run / "snapshot_0002.h5").read_bytes()
    summary = (run / "summary.json").read_text()
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(run), ranks=ranks), "--force", "overwrites")
    assert (run / "snapshot_0002.h5").read_bytes() == later and (run / "summary.json").read_text() == summary
    done = pasph("run", str(run / "snapshot_0001.h5"), "--quiet", ranks=ranks)
    assert done.returncode == 0, done.stderr
    assert (run / "restart_from_0001" / "snapshot_0002.h5").exists()
    first = (run / "restart_from_0001" / "summary.json").read_text()
    again = pasph("run", str(run / "snapshot_0001.h5"), "--quiet", "--set", "time.t_end=0.015", ranks=ranks)
    assert again.returncode == 0, again.stderr
    assert (run / "restart_from_0001" / "summary.json").read_text() == first     # a second restart: its own
    assert json.loads((run / "restart_from_0001_2" / "summary.json").read_text())["final_time"] == pytest.approx(0.015)
    assert (run / "snapshot_0002.h5").read_bytes() == later
    forced = pasph("run", str(run / "snapshot_0001.h5"), "--out", str(run), "--force", "--quiet", ranks=ranks)
    assert forced.returncode == 0, forced.stderr


@pytest.mark.parametrize("ranks", RANKS)
def test_positions_outside_the_box_are_refused(runs, tmp_path, ranks):
    """A snapshot whose particles lie outside the scene's periodic box (an older, centred box) would restart
    shifted: refused, naming the axis and the box."""
    run = copy_run(runs, "sod1d", tmp_path)
    snap = run / "snapshot_0001.h5"
    with h5py.File(snap, "r+") as fh:
        pos = fh["PartType0/Coordinates"][()]
        pos[:, 0] -= 1.0
        fh["PartType0/Coordinates"][...] = pos
    refused(pasph("run", str(snap), "--out", str(tmp_path / "x"), ranks=ranks), "axis 0", "outside", "box [0, 2]")


def test_duplicate_ids_across_rank_files_are_refused(runs, tmp_path):
    """On the rank count that wrote it each rank reads only its own rows: ids are still checked across ranks."""
    if not MPIEXEC:
        pytest.skip("needs a 2-rank run")
    run = copy_run(runs, "sod2d", tmp_path)
    with h5py.File(run / "snapshot_0001.rank0001.h5", "r") as fh:
        other = int(fh["PartType0/ParticleIDs"][0])
    with h5py.File(run / "snapshot_0001.rank0000.h5", "r+") as fh:
        fh["PartType0/ParticleIDs"][0] = other
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(tmp_path / "x"), ranks=2), "duplicate ids")


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
@pytest.mark.parametrize("ranks", RANKS)
def test_a_rank_file_of_a_later_snapshot_is_named_not_run(runs, tmp_path, ranks):
    """One rank file of a per-rank snapshot swapped for the same rank's file of a later snapshot (it used to
    run, with exit 0 and a momentum drift of 0.13): the restart, the plot and the export name it."""
    run = copy_run(runs, "sod2d", tmp_path)
    shutil.copy(run / "snapshot_0002.rank0001.h5", run / "snapshot_0001.rank0001.h5")
    words = ("snapshot_0001.rank0001.h5", "is not part of it", "time differs")
    refused(pasph("run", str(run / "snapshot_0001.h5"), "--out", str(tmp_path / "re"), ranks=ranks), *words)
    assert not (tmp_path / "re").exists()
    if ranks == 1:
        refused(pasph("export", "xdmf", str(run)), *words)


def add_particle_type(fh, name, n):
    group = fh.create_group(name)
    group["Coordinates"] = np.zeros((n, 3))
    group["Coordinates"][:, 0] = 0.5
    group["Velocities"] = np.zeros((n, 3))
    group["Masses"] = np.ones(n)
    group["ParticleIDs"] = np.arange(10 ** 6, 10 ** 6 + n)
    header = fh["Header"].attrs
    counts = np.zeros(max(len(header["NumPart_ThisFile"]), int(name[8:]) + 1), dtype=np.int64)
    counts[: len(header["NumPart_ThisFile"])] = header["NumPart_ThisFile"]
    counts[int(name[8:])] = n
    header["NumPart_ThisFile"] = counts


@pytest.mark.parametrize("change, words", [
    ("star particles", ("PartType4 holds 5 particles", "does not carry", "lose")),
    ("a gas dataset", ("PartType0/MetalMassFractions", "not a field pasph reads")),
    ("a group", ("group FOF", "not one pasph writes")),
    ("z beyond 2D", ("PartType0/Coordinates", "non-zero components beyond the dimension 2")),
])
def test_a_restart_reads_everything_or_refuses(runs, tmp_path, change, words):
    """Issue 26, item 2, for snapshots: another particle type, a dataset no run reads, a foreign group,
    or z components in a 2D snapshot are named in one line, not dropped (the untouched snapshot restarts:
    the other tests here)."""
    run = copy_run(runs, "sod1d" if change != "z beyond 2D" else "sod2d", tmp_path)
    snap = run / "snapshot_0001.h5"
    with h5py.File(snap, "r+") as fh:
        if change == "star particles":
            add_particle_type(fh, "PartType4", 5)
        elif change == "a gas dataset":
            fh["PartType0/MetalMassFractions"] = np.zeros(len(fh["PartType0/ParticleIDs"]))
        elif change == "a group":
            fh.create_group("FOF").attrs["NumGroups"] = 3
        else:
            target = fh["PartType0/Coordinates"]
            if target.is_virtual:                      # the 2-rank run: edit the rank files' data
                for source in sorted(run.glob("snapshot_0001.rank*.h5")):
                    with h5py.File(source, "r+") as part:
                        part["PartType0/Coordinates"][:, 2] = 0.25
            else:
                target[:, 2] = 0.25
    refused(pasph("run", str(snap), "--out", str(tmp_path / "x")), *words)
