"""`pasph export xdmf DIR`: an XDMF descriptor that meshio's XDMF reader (the format ParaView's Xdmf3 reader
opens) reads as a time series whose point data are the snapshots' fields, on a 2-rank run whose snapshots
are virtual datasets over rank files; every DataItem names an existing dataset of the stated shape."""
import os
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from cli_runs import MPIEXEC, pasph, pasph_ok, refused

from pasph.io.snapshot import read_snapshot

meshio = pytest.importorskip("meshio")


def test_xdmf_time_series_of_a_two_rank_run(tmp_path):
    out = tmp_path / "run"
    pasph_ok("run", "hdm2d_small", "--out", out, "--quiet", ranks=2 if MPIEXEC else 0,
             sets=["cosmology.a_end=0.1", "output.snapshots=3"], timeout=240)
    done = pasph_ok("export", "xdmf", out, timeout=120)
    assert done.stdout.split() == [str(out / "run.xdmf"), str(out / "run_dark_matter.xdmf")]
    for name in ("run.xdmf", "run_dark_matter.xdmf"):
        root = ET.parse(out / name).getroot()
        grids = root.findall("./Domain/Grid/Grid")
        assert len(grids) == 3
        for item in root.iter("DataItem"):
            file, path = item.text.split(":")
            with h5py.File(out / file, "r") as fh:
                assert fh[path].shape == tuple(int(d) for d in item.get("Dimensions").split())
    with meshio.xdmf.TimeSeriesReader(str(out / "run.xdmf")) as reader:
        points, cells = reader.read_points_cells()
        first = read_snapshot(out / "snapshot_0000.h5").gas
        assert np.array_equal(points[:, :2], first["Coordinates"]) and cells[0].type == "vertex"
        assert reader.num_steps == 3
        for k in range(3):
            t, point_data, _ = reader.read_data(k)
            snap = read_snapshot(out / f"snapshot_{k:04d}.h5")
            assert t == pytest.approx(snap.time)
            assert np.array_equal(point_data["Densities"], snap.gas["Densities"])
            assert np.array_equal(point_data["Velocities"][:, :2], snap.gas["Velocities"])
            assert np.array_equal(point_data["ShockedFlags"], snap.gas["ShockedFlags"])


def test_export_names_a_missing_rank_file_and_a_damaged_snapshot(tmp_path):
    """A 2-rank snapshot whose rank file is gone, or a scribbled file: one line, exit 2, no descriptor."""
    if MPIEXEC is None:
        pytest.skip("no mpiexec")
    run = tmp_path / "run"
    done = pasph("run", "sod2d", "--out", str(run), "--quiet", "--set", "initial.n_dense=32", "--set",
                 "time.t_end=0.01", "--set", "output.snapshots=2", ranks=2)
    assert done.returncode == 0, done.stderr
    os.remove(run / "snapshot_0001.rank0001.h5")
    refused(pasph("export", "xdmf", str(run)), "snapshot_0001.rank0001.h5", "missing")
    assert not (run / "run.xdmf").exists()
    (run / "snapshot_0001.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(200))
    refused(pasph("export", "xdmf", str(run)), "snapshot_0001.h5")
