"""How a run's ranks write one snapshot, behind one interface that talks only to `Comm`:
- `SerialSnapshot`: one rank, one file;
- `PerRankSnapshot`: every rank writes its own file (NAME.rankRRRR.h5, its metadata naming the master) and
  rank 0 then writes NAME.h5, whose datasets are virtual datasets over the rank files;
- `CollectiveSnapshot`: one file, each rank writing its rows through MPI-IO (h5py built with MPI).
Readers see one snapshot either way.  Every file is written atomically, the master last, so a snapshot that
looks complete is complete (`write_snapshot`)."""
import os

import numpy as np

from .snapshot_writer import write_snapshot


class SerialSnapshot:
    def __init__(self, comm):
        self.comm = comm

    def write(self, path, species, counts, common):
        """Write `species` ({type: {dataset: this rank's rows}}) to `path`; `counts` ({type: rows per rank})
        and `common` (write_snapshot's other arguments) are the same on every rank."""
        write_snapshot(path, species=species, **common)


class CollectiveSnapshot(SerialSnapshot):
    def write(self, path, species, counts, common):
        rank = self.comm.rank
        layout = {name: (sum(c), sum(c[:rank])) for name, c in counts.items()}
        write_snapshot(path, species=species, **common, collective=(self.comm.mpi_communicator(), layout))


class PerRankSnapshot(SerialSnapshot):
    def write(self, path, species, counts, common):
        rank_path = rank_file(path, self.comm.rank)
        rank_meta = dict(common["metadata"], part_of=os.path.basename(path))
        write_snapshot(rank_path, species=species, **dict(common, metadata=rank_meta))
        self.comm.barrier()
        if self.comm.is_root:
            shapes, sources = {}, {}
            for name, fields in species.items():
                total = sum(counts[name])
                shapes[name] = {ds: np.zeros((total,) + a.shape[1:], dtype=a.dtype) for ds, a in fields.items()}
                sources[name] = [(os.path.basename(rank_file(path, r)), c) for r, c in enumerate(counts[name])]
            write_snapshot(path, species=shapes, virtual_sources=sources, **common)


def rank_file(path, rank):
    """NAME.rankRRRR.h5 of the snapshot NAME.h5."""
    return f"{path[:-3]}.rank{rank:04d}.h5"


def snapshot_layout(comm, collective):
    """The layout a run of `comm`'s ranks writes its snapshots in."""
    if comm.size == 1:
        return SerialSnapshot(comm)
    return CollectiveSnapshot(comm) if collective else PerRankSnapshot(comm)
