"""The exchange costs of this machine for bench/slab_limit.py, on 2 ranks (`mpiexec -n 2`): seconds per byte
of a buffer Alltoallv (the ghost refresh's call) and seconds per small collective (an allgather of a
pair, the ghost reach's call), each the median of repeats; rank 0 prints them as JSON."""
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pasph.parallel.comm import Comm  # noqa: E402


def main():
    comm = Comm.world()
    per_byte = []
    for size in (1 << 18, 1 << 20, 1 << 22):                    # doubles per rank pair
        send = np.ones(2 * size)
        times = []
        for _ in range(7):
            comm.barrier()
            t0 = time.perf_counter()
            comm.alltoallv_buffer(send, [size, size], [size, size])
            times.append(time.perf_counter() - t0)
        per_byte.append(float(np.median(times)) / (8.0 * size))   # bytes received from the other rank
    latency = []
    for _ in range(200):
        t0 = time.perf_counter()
        comm.allgather((1.0, 2.0))
        latency.append(time.perf_counter() - t0)
    if comm.is_root:
        print(json.dumps({"seconds_per_byte": min(per_byte), "seconds_per_collective": float(np.median(latency)),
                          "ranks": comm.size}))


if __name__ == "__main__":
    main()
