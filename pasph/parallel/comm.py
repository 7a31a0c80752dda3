"""The one communicator object physics code talks to.

`Comm.world()` returns an MPI-backed communicator when the process was started
by an MPI launcher (mpiexec / mpirun / srun), and a serial no-op otherwise, so
a plain `pasph run` never initialises MPI.  Physics code calls only the
reductions below; it never imports mpi4py (only pasph/parallel/ does).
"""
import math
import os

import numpy as np

_LAUNCHER_VARS = ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "SLURM_STEP_NUM_TASKS")


def launched_by_mpi():
    """True when an MPI launcher started this process (or PASPH_MPI=1 forces it)."""
    forced = os.environ.get("PASPH_MPI")
    if forced is not None:
        return forced not in ("0", "", "no", "false")
    return any(v in os.environ for v in _LAUNCHER_VARS)


class Comm:
    """Reductions and collectives; every method is a no-op on one rank."""

    def __init__(self, mpi_comm=None):
        self._mpi = mpi_comm
        self.rank = 0 if mpi_comm is None else mpi_comm.Get_rank()
        self.size = 1 if mpi_comm is None else mpi_comm.Get_size()

    @classmethod
    def world(cls):
        if not launched_by_mpi():
            return cls(None)
        from mpi4py import MPI

        return cls(MPI.COMM_WORLD)

    @property
    def is_root(self):
        return self.rank == 0

    @property
    def parallel(self):
        return self._mpi is not None

    def _reduce(self, value, op_name):
        """Allreduce of a scalar or an array, through buffers (a pickled scalar costs ~3x the time of a
        one-element buffer here, and a step makes about ten of them); a scalar comes back as a Python
        int or float.  A float's min or max is NaN on every rank when it is NaN on any (MPI's MIN and MAX
        answer each rank differently then: a NaN step limit left one rank in the health check's collective
        and the other in the next step's), through a flag reduced in the same call."""
        if self._mpi is None:
            return value
        from mpi4py import MPI

        op = getattr(MPI, op_name)
        if np.ndim(value) == 0:
            integral = isinstance(value, (int, np.integer, np.bool_))      # bools count as integers
            if integral:
                arr = np.array([value], dtype=np.int64)
            elif op_name in ("MIN", "MAX"):
                sign = 1.0 if op_name == "MAX" else -1.0             # the flag wins the reduction when set
                arr = np.array([-sign * math.inf if value != value else value, sign * float(value != value)])
            else:
                arr = np.array([value], dtype=np.float64)
            out = np.empty_like(arr)
            self._mpi.Allreduce(arr, out, op=op)
            if integral:
                return int(out[0])
            return math.nan if len(out) > 1 and out[1] != 0.0 else float(out[0])
        arr = np.ascontiguousarray(value)
        out = np.empty_like(arr)
        self._mpi.Allreduce(arr, out, op=op)
        return out

    def sum(self, value):
        return self._reduce(value, "SUM")

    def min(self, value):
        return self._reduce(value, "MIN")

    def max(self, value):
        return self._reduce(value, "MAX")

    def all(self, flag):
        """Collective verdict: True only if every rank says True."""
        return bool(self.min(1 if flag else 0))

    def bcast(self, obj, root=0):
        return obj if self._mpi is None else self._mpi.bcast(obj, root=root)

    def gather(self, obj, root=0):
        """Everyone's obj as a list on `root`, None elsewhere."""
        return [obj] if self._mpi is None else self._mpi.gather(obj, root=root)

    def allgather(self, obj):
        return [obj] if self._mpi is None else self._mpi.allgather(obj)

    def allgather_row(self, values):
        """Every rank's row of floats by one buffer Allgather: a (ranks, k) array, rank by rank (what a step's
        end reduces in one collective: its health check, its statistics and the next substep's plan)."""
        row = np.ascontiguousarray(values, dtype=np.float64).ravel()
        if self._mpi is None:
            return row[None, :].copy()
        out = np.empty((self.size, len(row)))
        self._mpi.Allgather(row, out)
        return out

    def alltoallv(self, blocks, recv_sizes):
        """blocks[r] (1D float64) goes to rank r; recv_sizes[r] values come from rank r.

        Buffer-based (no pickling): for the per-step ghost refresh, whose sizes are known."""
        if self._mpi is None:
            return [np.ascontiguousarray(b, dtype=np.float64) for b in blocks]
        from mpi4py import MPI

        send = np.concatenate([np.ascontiguousarray(b, dtype=np.float64).ravel() for b in blocks])
        send_counts = np.array([b.size for b in blocks], dtype=np.int64)
        recv_counts = np.asarray(recv_sizes, dtype=np.int64)
        recv = np.empty(int(recv_counts.sum()), dtype=np.float64)
        send_displ = np.concatenate([[0], np.cumsum(send_counts)[:-1]])
        recv_displ = np.concatenate([[0], np.cumsum(recv_counts)[:-1]])
        self._mpi.Alltoallv([send, (send_counts, send_displ), MPI.DOUBLE],
                            [recv, (recv_counts, recv_displ), MPI.DOUBLE])
        return np.split(recv, np.cumsum(recv_counts)[:-1])

    def alltoallv_buffer(self, send, send_counts, recv_counts):
        """One contiguous float64 buffer whose first send_counts[0] values go to rank 0, the next to rank 1,
        ...; returns the contiguous buffer of what arrived, rank by rank (recv_counts values from each).
        No list of blocks is split or joined: the ghost refresh packs and unpacks in place."""
        if self._mpi is None:
            return send
        from mpi4py import MPI

        send_counts = np.asarray(send_counts, dtype=np.int64)
        recv_counts = np.asarray(recv_counts, dtype=np.int64)
        recv = np.empty(int(recv_counts.sum()), dtype=np.float64)
        send_displ = np.concatenate(([0], np.cumsum(send_counts)[:-1]))
        recv_displ = np.concatenate(([0], np.cumsum(recv_counts)[:-1]))
        self._mpi.Alltoallv([np.ascontiguousarray(send, dtype=np.float64).ravel(), (send_counts, send_displ),
                             MPI.DOUBLE], [recv, (recv_counts, recv_displ), MPI.DOUBLE])
        return recv

    def exchange_counts(self, counts):
        """counts[r] goes to rank r; returns what every rank sent here (a buffer Alltoall of int64)."""
        send = np.asarray(counts, dtype=np.int64)
        if self._mpi is None:
            return send.copy()
        recv = np.empty_like(send)
        self._mpi.Alltoall(send, recv)
        return recv

    def ranks_on_node(self):
        """How many ranks share this rank's node (its memory)."""
        if self._mpi is None:
            return 1
        from mpi4py import MPI

        node = self._mpi.Split_type(MPI.COMM_TYPE_SHARED)
        count = node.Get_size()
        node.Free()
        return count

    def mpi_communicator(self):
        """The underlying mpi4py communicator (for h5py's MPI-IO driver only), or None."""
        return self._mpi

    def abort(self, code):
        """End every rank now with exit status `code` (MPI_Abort); nothing on one rank."""
        if self.parallel:
            self._mpi.Abort(code)

    def barrier(self):
        if self._mpi is not None:
            self._mpi.Barrier()
