"""How far slabs go (issue 25, item 7): hdm3d's own snapshots (early, middle, z = 0; `make bench-hdm3d`
writes them) decomposed offline into P = 2 .. 256 slabs as the run decomposes them, and the efficiency that
decomposition predicts with this machine's measured costs.  `make bench-slabs` -> bench/slab_limit.{md,json}.

Per snapshot and P, for the gas (the ASPH run's, with its H):
  - slab edges at the x-quantiles of equal work (SlabDecomposition.rebalance; work per particle = 1, the
    neighbour counts of ASPH at fixed eta being near constant);
  - ghosts: the pair rule of parallel/decomposition.py, each particle's search radius (1 + skin) kappa x
    its largest H axis, periodic images included; the ghost fraction is sum(ghosts) / N;
  - imbalance: the largest slab's gas and its dark matter (the dark matter follows the gas's edges) over the
    mean;
  - predicted step time T_P = max_r(c_gas n_r + c_dm d_r + c_ghost g_r) + (bytes of the largest rank's ghost
    refreshes) x s_byte + collectives per step x s_coll x log2 P, against T_1 = c_gas N + c_dm D: efficiency
    T_1 / (P T_P), speed-up T_1 / T_P.  c_gas, c_dm: seconds per particle and step of 1-rank runs of hdm3d here
    (two gas fractions separate them); c_ghost: what a 2-rank run of the same start costs beyond the rest,
    per ghost of its largest rank (the ghosts' binning, list building and packing); s_byte, s_coll: bench/exchange_cost.py on 2 ranks; bytes per ghost and step:
    2 refreshes of its row (the force pass's two, simulation.py) of the ASPH ghost fields; collectives per
    step: COLLECTIVES, the ~11 synchronisation points of a step (docs/benchmarks.md).  Assumptions, not
    measurements: log2 P for a collective's cost (a tree), the same per-particle cost on every rank, no
    overlap of compute and exchange.
The rank count where slabs stop paying is the smallest P whose efficiency falls below 50%.
"""
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from pasph.core.config import build_schema, resolve  # noqa: E402
from pasph.core.particles import GHOST_FIELDS, Particles  # noqa: E402
from pasph.core.start import run_gas_fields  # noqa: E402
from pasph.kernels.sph_kernel import KAPPA, kernel_id  # noqa: E402
from pasph.io.snapshot import read_snapshot  # noqa: E402
from pasph.scenes import get_scene  # noqa: E402

RUN = os.environ.get("RUN", os.path.join(ROOT, "out", "hdm3d", "asph"))
SLABS = (2, 4, 8, 16, 32, 64, 128, 256)
COLLECTIVES = 11            # synchronisation points per step (benchmarks.md, "Per-step parallel upkeep")


def reach(snap, cfg):
    """Each gas particle's search radius: (1 + skin) kappa x its largest H axis."""
    H = snap.gas["HTensor"]
    largest = np.linalg.eigvalsh(0.5 * (H + np.swapaxes(H, 1, 2)))[:, -1]
    return (1.0 + cfg.neighbours.skin) * float(KAPPA[kernel_id(cfg.kernel.name)]) * largest


def ghosts_per_slab(x, radius, edges, length):
    """Ghost count of each slab under the pair rule (decomposition.py), periodic in x."""
    counts = []
    for r in range(len(edges) - 1):
        lo, hi = edges[r], edges[r + 1]
        mine = (x >= lo) & (x < hi)
        inward = (max(0.0, float(np.max(radius[mine] - (x[mine] - lo)))) if mine.any() else 0.0,
                  max(0.0, float(np.max(radius[mine] - (hi - x[mine])))) if mine.any() else 0.0)
        need = np.zeros(len(x), dtype=bool)
        for shift in (0.0, -length, length):
            xs = x + shift
            below, above = lo - xs, xs - hi
            need |= ((below > 0) & (below < np.maximum(radius, inward[0]))) | \
                    ((above > 0) & (above < np.maximum(radius, inward[1])))
        counts.append(int((need & ~mine).sum()))
    return np.array(counts)


def decompose(snap, cfg, slabs):
    x = np.mod(snap.gas["Coordinates"][:, 0], snap.box_size[0])
    xd = np.mod(snap.species["PartType1"]["Coordinates"][:, 0], snap.box_size[0])
    radius = reach(snap, cfg)
    order = np.sort(x)
    cuts = [0.5 * (order[len(x) * k // slabs - 1] + order[len(x) * k // slabs]) for k in range(1, slabs)]
    edges = np.array([0.0] + cuts + [float(snap.box_size[0])])
    gas = np.histogram(x, edges)[0]
    dark = np.histogram(xd, edges)[0]
    ghosts = ghosts_per_slab(x, radius, edges, float(snap.box_size[0]))
    return gas, dark, ghosts


def row_bytes(scene, cfg):
    """Bytes of one ghost's row: the ghost fields this run carries."""
    p = Particles(3, 1, fields=run_gas_fields(scene, cfg))
    return 8 * sum(int(np.prod(p.arrays[name].shape[1:])) for name in p.carried(GHOST_FIELDS))


def cost_run(stride, ranks):
    """(seconds per step, the run's directory) of hdm3d at 32^3 dark matter, a = 0.04 to 0.06."""
    out = os.path.join(ROOT, "out", "slab_costs", f"{stride}_{ranks}")
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or "mpiexec"
    subprocess.run(([mpiexec, "-n", str(ranks)] if ranks > 1 else []) +
                   [sys.executable, "-m", "pasph", "run", "hdm3d", "--out", out, "--quiet", "--force",
                    "--set", "initial.n_side=32", "--set", f"initial.gas_stride={stride}",
                    "--set", "cosmology.a_end=0.06", "--set", "output.snapshots=2"], check=True)
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)
    return s["wall_s"] / s["n_steps"], out


def step_costs(net):
    """(c_gas, c_dm, c_ghost): seconds per particle and step of 1-rank runs (32^3 dark matter with 32^3 and
    16^3 gas), and per ghost and step the part of a 2-rank run of the first that the rest does not explain."""
    (t1, _), (t2, _) = cost_run(1, 1), cost_run(2, 1)
    n1, n2 = 32 ** 3, 16 ** 3
    c_gas = (t1 - t2) / (n1 - n2)
    c_dm = max((t2 - c_gas * n2) / 32 ** 3, 0.0)
    two, two_out = cost_run(1, 2)
    snap = read_snapshot(os.path.join(two_out, "snapshot_0000.h5"))
    scene = get_scene("hdm3d", snap.metadata["config"], snapshot=snap)
    cfg = resolve(build_schema(scene), snap.metadata["config"])
    gas, dark, ghosts = decompose(snap, cfg, 2)
    explained = float(np.max(c_gas * gas + c_dm * dark)) + float(np.max(ghosts)) * 2 * row_bytes(scene, cfg) * \
        net["seconds_per_byte"] + COLLECTIVES * net["seconds_per_collective"]
    return c_gas, c_dm, max((two - explained) / float(np.max(ghosts)), 0.0)


def exchange_costs():
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or "mpiexec"
    done = subprocess.run([mpiexec, "-n", "2", sys.executable, os.path.join(HERE, "exchange_cost.py")],
                          check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    net = exchange_costs()
    c_gas, c_dm, c_ghost = step_costs(net)
    paths = sorted(p for p in os.listdir(RUN) if p.startswith("snapshot_") and p.endswith(".h5") and "rank" not in p)
    chosen = [paths[0], paths[len(paths) // 2], paths[-1]]
    rows, lines = [], []
    lines.append(f"Costs measured here: c_gas = {c_gas * 1e6:.2f} us and c_dm = {c_dm * 1e6:.2f} us per particle "
                 f"and step (1 rank), c_ghost = {c_ghost * 1e6:.2f} us per ghost and step (the 2-rank run's remainder), "
                 f"{net['seconds_per_byte'] * 1e9:.3f} ns per byte exchanged and "
                 f"{net['seconds_per_collective'] * 1e6:.1f} us per collective (2 ranks).\n")
    lines.append("| snapshot | a | slabs P | ghost fraction | gas imbalance | dark-matter imbalance | "
                 "predicted speed-up | predicted efficiency | efficiency, ghosts costing their exchange only |")
    lines.append("|---|---|---|---|---|---|---|---|---|")
    limit, optimistic = {}, {}
    for name in chosen:
        snap = read_snapshot(os.path.join(RUN, name))
        scene = get_scene("hdm3d", snap.metadata["config"], snapshot=snap)
        cfg = resolve(build_schema(scene), snap.metadata["config"])
        width = row_bytes(scene, cfg)
        n, d = len(snap.gas["ParticleIDs"]), len(snap.species["PartType1"]["ParticleIDs"])
        t1 = c_gas * n + c_dm * d
        for slabs in SLABS:
            gas, dark, ghosts = decompose(snap, cfg, slabs)
            compute = float(np.max(c_gas * gas + c_dm * dark + c_ghost * ghosts))
            exchange = float(np.max(ghosts)) * 2 * width * net["seconds_per_byte"]
            latency = COLLECTIVES * net["seconds_per_collective"] * math.log2(slabs)
            tp = compute + exchange + latency
            tp_exchange = float(np.max(c_gas * gas + c_dm * dark)) + exchange + latency
            row = {"snapshot": name, "a": snap.scale_factor, "slabs": slabs,
                   "ghost_fraction": float(ghosts.sum()) / n, "gas_imbalance": float(gas.max() / gas.mean()),
                   "dark_imbalance": float(dark.max() / dark.mean()), "speedup": t1 / tp,
                   "efficiency": t1 / (slabs * tp), "efficiency_exchange_only": t1 / (slabs * tp_exchange)}
            rows.append(row)
            if row["efficiency"] < 0.5 and name not in limit:
                limit[name] = slabs
            if row["efficiency_exchange_only"] < 0.5 and name not in optimistic:
                optimistic[name] = slabs
            lines.append(f"| {name} | {row['a']:.3f} | {slabs} | {row['ghost_fraction']:.3f} | "
                         f"{row['gas_imbalance']:.2f} | {row['dark_imbalance']:.2f} | {row['speedup']:.1f} | "
                         f"{row['efficiency']:.2f} | {row['efficiency_exchange_only']:.2f} |")
    lines.append("")
    for name in chosen:
        lines.append(f"{name}: efficiency below 50% from P = {limit.get(name, 'beyond 256')} (ghosts costing "
                     f"their exchange only: from P = {optimistic.get(name, 'beyond 256')})")
    text = "\n".join(lines)
    print(text)
    with open(os.path.join(HERE, "slab_limit.json"), "w") as fh:
        json.dump({"c_gas": c_gas, "c_dm": c_dm, "c_ghost": c_ghost, **net, "ghost_row_bytes": width, "rows": rows, "limit": limit,
                   "limit_exchange_only": optimistic},
                  fh, indent=1)
    with open(os.path.join(HERE, "slab_limit.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
