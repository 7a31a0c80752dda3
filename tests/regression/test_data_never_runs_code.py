"""Data never runs code (issue 26, item 1): a snapshot whose metadata names a scene file, with a .py file
placed where that name resolves (absolute, and relative to the working directory), is restarted, plotted
and exported without the file ever being imported, on 1 and 2 ranks; the restart of a user scene needs
--scene, and --scene naming another scene is refused."""
import json
import os

import h5py
import numpy as np
import pytest

from cli_runs import MPIEXEC, pasph, refused

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE_FILE = os.path.join(ROOT, "docs", "tutorial", "blob2d.py")
SMALL = ("--set", "initial.n_side=12", "--set", "time.t_end=0.004", "--set", "output.snapshots=3")


def trap(path, marker):
    """A scene file that, if imported, leaves `marker` behind (and defines the snapshot's scene)."""
    src = open(SCENE_FILE).read()
    path.write_text(f"open({str(marker)!r}, 'w').write('imported')\n" + src)


def edit_metadata(snapshot, edit):
    """Rewrite the snapshot's metadata (/pasph/metadata_json) through `edit(meta)`."""
    with h5py.File(snapshot, "r+") as fh:
        meta = json.loads(fh["pasph/metadata_json"][()].decode("utf-8"))
        edit(meta)
        del fh["pasph/metadata_json"]
        fh["pasph"].create_dataset("metadata_json", data=np.bytes_(json.dumps(meta).encode("utf-8")))


def point_metadata_at(snapshot, scene_file):
    """The snapshot's metadata names `scene_file` as the file its scene came from."""
    edit_metadata(snapshot, lambda meta: meta.update(scene_file=scene_file))


@pytest.fixture(scope="module")
def user_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("user_run")
    out = base / "blob"
    done = pasph("run", SCENE_FILE, "--out", str(out), "--quiet", *SMALL, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return out


@pytest.mark.parametrize("ranks", [0, 2])
def test_a_snapshot_never_imports_the_file_it_names(user_run, tmp_path, ranks):
    if ranks and MPIEXEC is None:
        pytest.skip("no mpiexec")
    marker = tmp_path / "IMPORTED"
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    for name in os.listdir(user_run):
        if name.startswith("snapshot_") and name.endswith(".h5"):
            (shipped / name).write_bytes((user_run / name).read_bytes())
    trap(tmp_path / "blob2d.py", marker)                    # a relative name resolves here (cwd)
    trap(tmp_path / "absolute_trap.py", marker)
    for named in ("blob2d.py", str(tmp_path / "absolute_trap.py")):
        point_metadata_at(shipped / "snapshot_0001.h5", named)
        refused(pasph("run", str(shipped / "snapshot_0001.h5"), "--out", str(tmp_path / "r"), ranks=ranks,
                      cwd=tmp_path), "--scene", "blob2d", named)
        done = pasph("plot", str(shipped / "snapshot_0001.h5"), "--output", str(tmp_path / "p.png"), ranks=ranks,
                     cwd=tmp_path)
        assert done.returncode == 0 and (tmp_path / "p.png").stat().st_size > 0, done.stderr[-2000:]
    done = pasph("export", "xdmf", str(shipped), ranks=ranks, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert not marker.exists(), "a snapshot made pasph import a .py file"
    assert not (tmp_path / "r").exists()


def test_a_restart_imports_only_the_file_the_user_names(user_run, tmp_path):
    snapshot = str(user_run / "snapshot_0001.h5")
    more = tmp_path / "more"
    done = pasph("run", snapshot, "--scene", SCENE_FILE, "--out", str(more), "--quiet", "--set",
                 "time.t_end=0.006", timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((more / "summary.json").read_text())["final_time"] == pytest.approx(0.006)
    other = tmp_path / "other_scene.py"
    other.write_text(open(SCENE_FILE).read().replace('name = "blob2d"', 'name = "other_blob"'))
    refused(pasph("run", snapshot, "--scene", str(other), "--out", str(tmp_path / "x")), "other_blob", "blob2d")
    refused(pasph("run", "sod1d", "--scene", SCENE_FILE, "--out", str(tmp_path / "y")), "--scene", "not a snapshot")
    done = pasph("plot", str(user_run), "--scene", SCENE_FILE, "--output", str(tmp_path / "q.png"))
    assert done.returncode == 0 and (tmp_path / "q.png").stat().st_size > 0, done.stderr[-2000:]
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_a_stand_in_scene_takes_odd_metadata_and_never_writes_outside_the_run(user_run, tmp_path):
    """Plotting without scene code: a scene name that looks like a path names no path, parameters of any
    JSON type are carried, --compare and a --scene for another scene are refused in one line."""
    shipped = tmp_path / "run"
    shipped.mkdir()
    snapshot = shipped / "snapshot_0001.h5"
    snapshot.write_bytes((user_run / "snapshot_0001.h5").read_bytes())

    def odd(meta):
        meta["scene"] = "../../escaped"
        meta["config"]["initial"].update(nothing=None, nested={"a": [1, [2.5]]}, mixed=[1, 2.5, "x"])
    edit_metadata(snapshot, odd)
    done = pasph("plot", str(shipped), cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert [p.name for p in shipped.glob("*.png")] == ["_.._escaped.png"]      # inside the run, no separator
    assert not list(tmp_path.parent.parent.glob("escaped*"))
    refused(pasph("plot", str(shipped), "--compare", str(shipped), cwd=tmp_path), "--compare", "--scene")
    refused(pasph("plot", str(user_run), "--scene", str(tmp_path / "other.py"), cwd=tmp_path), "no such scene file")
    other = tmp_path / "other.py"
    other.write_text(open(SCENE_FILE).read().replace('name = "blob2d"', 'name = "other_blob"'))
    refused(pasph("plot", str(user_run), "--scene", str(other), "--output", str(tmp_path / "o.png")), "other_blob",
            "blob2d")
    edit_metadata(snapshot, lambda meta: meta.update(config=[1, 2]))
    refused(pasph("plot", str(shipped)), "parameter table")
