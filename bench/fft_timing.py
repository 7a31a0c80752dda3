"""The distributed slab FFT against a serial pyFFTW transform of the same mesh, in one run.

Run under `mpiexec -n R` (bench/run_bench.py does, R = 1 and 2): every rank times forward + backward
of its slab of an n^D mesh (the all-to-all transposes included), best of `REPEATS`; rank 0 then times
pyFFTW's serial r2c + c2r of the whole mesh with the same planner and one thread, and prints one JSON
line: the mesh, both times and their ratio.
"""
import json
import sys
import time

import numpy as np
import pyfftw

from pasph.parallel.comm import Comm
from pasph.parallel.slab_fft import SlabFFT

REPEATS = 10


def best_of(work):
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        work()
        times.append(time.perf_counter() - t)
    return min(times)


def main(dim, n):
    comm = Comm.world()
    fft = SlabFFT(comm, dim, n)
    i0, i1 = fft.local_planes
    rng = np.random.default_rng(1)
    mesh = rng.normal(size=(n,) * dim)
    local = mesh[i0:i1].copy()
    comm.barrier()
    slab = comm.max(best_of(lambda: fft.backward(fft.forward(local))))
    serial = None
    if comm.is_root:
        a = pyfftw.empty_aligned((n,) * dim, dtype="float64")
        forward = pyfftw.builders.rfftn(a, threads=1, planner_effort="FFTW_ESTIMATE")
        backward = pyfftw.builders.irfftn(forward.output_array.copy(), s=(n,) * dim, threads=1,
                                          planner_effort="FFTW_ESTIMATE")
        a[...] = mesh

        def both():
            backward(forward(a))

        serial = best_of(both)
        print(json.dumps({"dim": dim, "n": n, "ranks": comm.size, "slab_fft_s": slab, "serial_pyfftw_s": serial,
                          "serial_over_slab": serial / slab}))


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
