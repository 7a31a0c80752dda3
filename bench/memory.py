"""`make bench-memory`: memory per particle of 3D SPH and ASPH runs, marginal and per rank.

A 3D periodic lattice of gas with a small random velocity field (written as an initial-condition file and
run through `from_file`) for a few steps, at two sizes, each run in its own process.  The peak resident
memory of each (the run's own `summary.json` `peak_memory_mb_per_rank`) gives the marginal cost per
particle, (M_large - M_small) / (N_large - N_small), which leaves out the interpreter, Numba and the
libraries; then 10^6 particles (100^3) on 1 and on 2 ranks give the memory per rank of a 2-rank run against the
1-rank run's (issue 12's figure).  Results go to bench/memory.json and bench/memory.md; nothing here
asserts a figure.
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BIN = os.path.dirname(sys.executable)
SIDES = tuple(int(s) for s in os.environ.get("MEMORY_SIDES", "24,48").split(","))
PER_RANK_SIDE = int(os.environ.get("MEMORY_PER_RANK_SIDE", "100"))


def write_lattice_ic(path, side, seed=1):
    """side^3 particles on a periodic unit-cube lattice, rho = 1, u = 1, random velocities of rms 0.01."""
    dx = 1.0 / side
    grid = (np.arange(side) + 0.5) * dx
    pos = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    n = len(pos)
    with h5py.File(path, "w") as f:
        header = f.create_group("Header")
        header.attrs["BoxSize"] = np.ones(3)
        header.attrs["Dimension"] = 3
        gas = f.create_group("PartType0")
        gas["Coordinates"] = pos
        gas["Velocities"] = 0.01 * np.random.default_rng(seed).standard_normal((n, 3))
        gas["Masses"] = np.full(n, dx ** 3)
        gas["InternalEnergy"] = np.ones(n)
        gas["ParticleIDs"] = np.arange(n, dtype=np.int64)
    return n


def run(ic, side, out, method, ranks=1):
    """A run of ~4 steps (t_end = dx / 4 at sound speed ~1); its summary."""
    cmd = [os.path.join(BIN, "pasph"), "run", ic, "--out", out, "--force", "--set", f"smoothing.method={method}",
           "--set", f"time.t_end={0.25 / side}", "--set", "output.snapshots=2", "--set", "output.progress=false"]
    if ranks > 1:
        cmd = [os.path.join(BIN, "mpiexec"), "-n", str(ranks)] + cmd
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}\n{proc.stderr}")
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)


def main():
    marginal, per_rank = [], []
    with tempfile.TemporaryDirectory() as tmp:
        sides = sorted(set(SIDES + (PER_RANK_SIDE,)))
        ics = {side: os.path.join(tmp, f"lattice{side}.hdf5") for side in sides}
        counts = {side: write_lattice_ic(path, side) for side, path in ics.items()}
        for method in ("sph", "asph"):
            peaks = {side: run(ics[side], side, os.path.join(tmp, f"{method}{side}"), method)
                     ["peak_memory_mb_per_rank"][0] for side in sides}
            small, large = SIDES[0], SIDES[-1]
            marginal.append({"method": method, "n_small": counts[small], "n_large": counts[large],
                             "peak_mb_small": peaks[small], "peak_mb_large": peaks[large],
                             "bytes_per_particle": (peaks[large] - peaks[small]) * 2 ** 20
                             / (counts[large] - counts[small])})
            two = run(ics[PER_RANK_SIDE], PER_RANK_SIDE, os.path.join(tmp, f"{method}{PER_RANK_SIDE}_2r"), method,
                      ranks=2)["peak_memory_mb_per_rank"]
            per_rank.append({"method": method, "n": counts[PER_RANK_SIDE], "peak_mb_1_rank": peaks[PER_RANK_SIDE],
                             "peak_mb_per_rank_2_ranks": two,
                             "two_rank_over_one": max(two) / peaks[PER_RANK_SIDE]})
    with open(os.path.join(HERE, "memory.json"), "w") as fh:
        json.dump({"marginal": marginal, "per_rank": per_rank}, fh, indent=2)
    lines = ["| scheme | N small | N large | peak MiB small | peak MiB large | marginal bytes / particle |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['method']} | {r['n_small']} | {r['n_large']} | {r['peak_mb_small']:.0f} | "
              f"{r['peak_mb_large']:.0f} | {r['bytes_per_particle']:.0f} |" for r in marginal]
    lines += ["", "| scheme | N | peak MiB, 1 rank | peak MiB per rank, 2 ranks | 2 ranks / 1 rank |",
              "|---|---|---|---|---|"]
    lines += [f"| {r['method']} | {r['n']} | {r['peak_mb_1_rank']:.0f} | "
              f"{', '.join(f'{m:.0f}' for m in r['peak_mb_per_rank_2_ranks'])} | {r['two_rank_over_one']:.3f} |"
              for r in per_rank]
    with open(os.path.join(HERE, "memory.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
