"""`pasph export xdmf DIR`: an XDMF 3 descriptor beside a run's snapshots, so that ParaView (the Xdmf3
reader) or VisIt opens the run as a time series of point clouds with their fields.

One file per particle type (DIR/run.xdmf the gas, DIR/run_dark_matter.xdmf the dark matter), each one temporal
collection; each snapshot is a grid of N points
(Polyvertex topology; the point indices live in DIR/xdmf_points.h5), geometry from `Coordinates` (N x 3,
comoving), and every scalar (N) and vector (N x 3) dataset of the snapshot as a point attribute.
Tensors (N x D x D: the smoothing tensor H) are left out: XDMF has no 2 x 2 tensor.  The datasets are referenced in
the snapshot files, not copied (virtual datasets of multi-rank runs resolve through HDF5).
"""
import os
from xml.sax.saxutils import escape

import h5py
import numpy as np

from ..core.config import ConfigError
from .snapshot import check_virtual_sources
from .snapshot_reader import check_rank_files, stored_metadata

SPECIES = {"PartType0": "gas", "PartType1": "dark_matter"}
NUMBER_TYPES = {"f": "Float", "i": "Int", "u": "UInt"}

QUOTE = {'"': "&quot;"}      # a dataset name goes into an attribute value: its quotes escaped too


def _data_item(file, path, shape, dtype):
    kind = NUMBER_TYPES.get(dtype.kind)
    dims = " ".join(str(d) for d in shape)
    return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="{dtype.itemsize}" Format="HDF">'
            f'{escape(file)}:{escape(path)}</DataItem>')


def write_xdmf(run_dir, snapshot_paths, output=None):
    """Write DIR/run.xdmf (or `output`), and run_dark_matter.xdmf beside it when there is dark matter, over
    `snapshot_paths`; returns their paths."""
    output = output or os.path.join(run_dir, "run.xdmf")
    points_file = os.path.join(os.path.dirname(os.path.abspath(output)), "xdmf_points.h5")
    counts = set()
    grids = {name: [] for name in SPECIES}
    for path in snapshot_paths:
        rel = os.path.relpath(os.path.abspath(path), os.path.dirname(os.path.abspath(output)))
        try:
            for group, grid in _snapshot_grids(path, rel, counts).items():
                grids[group].append(grid)
        except (OSError, KeyError, RuntimeError, ValueError) as exc:
            raise ConfigError("export", f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    with h5py.File(points_file, "w") as fh:
        for n in sorted(counts):
            fh[f"points_{n}"] = np.arange(n, dtype=np.int64)
    written = []
    for group, entries in grids.items():
        if not entries:
            continue
        path = output if group == "PartType0" else f"{os.path.splitext(output)[0]}_{SPECIES[group]}.xdmf"
        text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n<Domain>\n'
                f'<Grid Name="{SPECIES[group]}" GridType="Collection" CollectionType="Temporal">\n'
                + "\n".join(entries) + "\n</Grid>\n</Domain>\n</Xdmf>\n")
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
        written.append(path)
    return written


def _snapshot_grids(path, rel, counts):
    """{particle type: its XDMF grid} of one snapshot (`rel`: its path from the descriptor)."""
    out = {}
    with h5py.File(path, "r") as fh:
        time = float(np.ravel(fh["Header"].attrs["Time"])[0])
        if "pasph/metadata_json" in fh:       # a rank file of another snapshot would be drawn as this one's
            check_rank_files(fh, path, stored_metadata(fh, path))
        for group, label in SPECIES.items():
            if group not in fh or "Coordinates" not in fh[group]:
                continue
            g = fh[group]
            if g["Coordinates"].is_virtual:     # a missing rank file would read as zeros in ParaView
                check_virtual_sources(g["Coordinates"], path, f"/{group}/Coordinates")
            n = g["Coordinates"].shape[0]
            if n == 0:
                continue
            counts.add(n)
            items = [f'<Time Value="{time!r}"/>',
                     f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
                     + _data_item("xdmf_points.h5", f"/points_{n}", (n,), np.dtype(np.int64)) + "</Topology>",
                     '<Geometry GeometryType="XYZ">'
                     + _data_item(rel, f"/{group}/Coordinates", (n, 3), g["Coordinates"].dtype) + "</Geometry>"]
            for name in sorted(g):
                ds = g[name]
                if name == "Coordinates" or not isinstance(ds, h5py.Dataset) or ds.dtype.kind not in NUMBER_TYPES:
                    continue
                if ds.shape == (n,):
                    kind = "Scalar"
                elif ds.shape == (n, 3):
                    kind = "Vector"
                else:
                    continue
                items.append(f'<Attribute Name="{escape(name, QUOTE)}" AttributeType="{kind}" Center="Node">'
                             + _data_item(rel, f"/{group}/{name}", ds.shape, ds.dtype) + "</Attribute>")
            stem = os.path.splitext(os.path.basename(path))[0]
            out[group] = f'<Grid Name="{label}_{stem}" GridType="Uniform">' + "".join(items) + "</Grid>"
    return out
