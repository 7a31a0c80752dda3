"""Rows of a neighbour list in ranges for threads: the pair kernels release the GIL, so ranges of rows
run at once from a thread pool (one compiled kernel for one thread and for many, no second
compilation under Numba's parallel target)."""
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_POOLS = {}


def row_chunks(offsets, n_rows, parts, rows=None):
    """`parts` contiguous row ranges [(lo, hi), ...] holding about equal shares of the list entries
    (fewer when there are fewer rows); with `rows` (block steps: the active slots), ranges of positions in it."""
    if rows is not None:
        offsets = np.concatenate(([0], np.cumsum(np.diff(offsets)[rows])))
        n_rows = len(rows)
    parts = max(1, min(int(parts), n_rows))
    if parts == 1:
        return [(0, n_rows)]
    targets = offsets[n_rows] * np.arange(1, parts) / parts
    cuts = np.searchsorted(offsets[:n_rows + 1], targets)
    edges = np.unique(np.concatenate(([0], np.clip(cuts, 0, n_rows), [n_rows])))
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def every_row(rows, n_rows):
    """`rows` as a pass's kernels take it: None (every row, the faster loop) when the active slots of a
    block substep are all [0, n_rows), as at a one-bin top step's end; else as it is."""
    return None if rows is not None and len(rows) == n_rows else rows


def run_chunks(work, n_chunks):
    """work(0), ..., work(n_chunks - 1), at once on a pool of that many threads (in this thread for one);
    the first exception raised is raised here."""
    if n_chunks == 1:
        work(0)
        return
    pool = _POOLS.get(n_chunks)
    if pool is None:
        pool = _POOLS[n_chunks] = ThreadPoolExecutor(max_workers=n_chunks, thread_name_prefix="pasph-rows")
    for future in [pool.submit(work, c) for c in range(n_chunks)]:
        future.result()
