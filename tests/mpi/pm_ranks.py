"""Run under mpiexec by tests/mpi/test_pm_ranks.py: PM gravity gives the serial answer on any rank count.

For dim 1, 2, 3 and meshes of 2 (fewer planes than 3 ranks; its forces vanish, as every mode is
0 or Nyquist), 3 (in 2D, 2 spectral columns for 3 ranks), 32 and 33 planes, every rank builds
the same random particles (two species) in a non-cubic box, a serial solver (Comm(None)) gives
the reference, and the distributed solver is fed (a) x slabs whose edges are not mesh planes,
(b) every particle on rank 0, (c) every particle on the last rank, with the default CIC solver
and with TSC + interlacing (a 3-plane stencil on two meshes: wider windows, one more plane
crossing each slab edge).  The potential of a random mesh density is checked the same way.
Prints one line per case and PASS or FAIL on rank 0; the verdict is collective (every rank
exits with it).
"""
import itertools
import sys

import numpy as np

from pasph.parallel.comm import Comm
from pasph.physics.gravity import PMGravity

TOL = 1e-12
OPTIONS = {"cic": {}, "tsc+il": dict(assignment="tsc", interlace=True, softening_cells=3.5)}


def species(dim, lo, size, seed):
    rng = np.random.default_rng(seed)
    return [(lo + rng.random((n, dim)) * size, rng.uniform(0.2, 1.0, n)) for n in (300, 120)]


def splits(comm, x, lo, length):
    """Rank of each particle: x slabs with off-plane edges, all on rank 0, all on the last rank."""
    edges = lo + length * (np.arange(comm.size + 1) / comm.size + 0.013 * np.r_[0, np.ones(comm.size - 1), 0])
    yield "slabs", np.clip(np.searchsorted(edges, x, side="right") - 1, 0, comm.size - 1)
    yield "rank 0", np.zeros(len(x), dtype=int)
    yield "last rank", np.full(len(x), comm.size - 1)


def main():
    comm = Comm.world()
    ok = True
    for dim in (1, 2, 3):
        lo, size = np.array([-0.3, 0.1, 0.2])[:dim], np.array([1.0, 1.3, 0.8])[:dim]
        parts = species(dim, lo, size, seed=dim)
        for (label, options), n in itertools.product(OPTIONS.items(), (2, 3, 32, 33)):
            serial = PMGravity(Comm(None), dim, n, lo, size, G=1.3, **options)
            solver = PMGravity(comm, dim, n, lo, size, G=1.3, **options)
            reference = serial.accelerations(parts)
            scale = max(np.abs(a).max() for a in reference)
            for name, rank_of in splits(comm, np.concatenate([p[:, 0] for p, _ in parts]), lo[0], size[0]):
                owner = [r == comm.rank for r in np.split(rank_of, np.cumsum([len(p) for p, _ in parts])[:-1])]
                mine = [(p[o], m[o]) for (p, m), o in zip(parts, owner)]
                got = solver.accelerations(mine)
                err = comm.max(max((np.abs(a - r[o]).max(initial=0.0) for a, r, o in zip(got, reference, owner))))
                ok &= err <= TOL * scale
                if comm.is_root:
                    rel = err / scale if scale else err
                    print(f"dim {dim} n {n:2d} {label:6s} {name:9s}: max |a - a_serial| / max |a| = {rel:.1e}")
            rho = 1.0 + np.random.default_rng(n).random((n,) * dim)
            i0, i1 = solver.local_planes
            phi_serial = serial.potential_from_density(rho)
            err = comm.max(np.abs(solver.potential_from_density(rho[i0:i1]) - phi_serial[i0:i1]).max(initial=0.0))
            ok &= err <= TOL * np.abs(phi_serial).max()
            planes = comm.gather(i1 - i0)
            if comm.is_root:
                rel = err / np.abs(phi_serial).max()
                print(f"dim {dim} n {n:2d} {label:6s} potential: error {rel:.1e}, planes per rank {planes}")
    ok = comm.all(ok)
    if comm.is_root:
        print(f"ranks {comm.size}: {'PASS' if ok else 'FAIL'}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
