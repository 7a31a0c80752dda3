"""Why ASPH's H stretches in the Gresho vortex (issue 23): over time, H's axis ratio, the ideal-H
estimate's ratio and the particle arrangement's own ratio (the second moment of the vectors to the six
nearest neighbours, which does not depend on H), over r < 0.4; and the v_phi L1 error at each output.

    python bench/gresho_anisotropy.py [--n 32 48 64] [--set smoothing.x=y ...] [--json out.json]
"""
import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import pasph  # noqa: E402
from pasph.analysis.gresho import vphi_l1_error  # noqa: E402

CENTRE = np.array([0.5, 0.5])


def axis_ratio(tensors):
    """sqrt(lambda_max / lambda_min) of symmetric 2x2 tensors (H: the axes' ratio directly)."""
    w = np.linalg.eigvalsh(0.5 * (tensors + np.swapaxes(tensors, 1, 2)))
    return w[:, -1] / w[:, 0]


def arrangement_ratio(pos, box=1.0, k=6):
    """The axis ratio of each particle's neighbourhood from its k nearest neighbours alone: the square root
    of the eigenvalue ratio of sum r r^T / |r|^2 (periodic box)."""
    tree = cKDTree(pos, boxsize=box)
    _, idx = tree.query(pos, k + 1)
    r = pos[idx[:, 1:]] - pos[:, None, :]
    r -= box * np.round(r / box)
    rhat = r / np.linalg.norm(r, axis=2)[..., None]
    moment = np.einsum("nka,nkb->nab", rhat, rhat) / k
    w = np.linalg.eigvalsh(moment)
    return np.sqrt(w[:, -1] / np.maximum(w[:, 0], 1e-12))


def measure(n_side, method, sets, out):
    extra = [f"smoothing.method={method}", f"initial.n_side={n_side}", "output.snapshots=5"]
    extra += [s for s in sets if method == "asph" or not s.startswith("smoothing.")]   # SPH: no H settings
    start = time.perf_counter()
    sim = pasph.Simulation.from_scene("gresho2d", extra)
    summary = sim.run(out=out)
    wall = time.perf_counter() - start
    rows = []
    for k in range(5):
        snap = pasph.load(os.path.join(out, f"snapshot_{k:04d}.h5"))
        g = snap.gas
        pos, vel = g["Coordinates"][:, :2], g["Velocities"][:, :2]
        r = np.hypot(*(pos - CENTRE).T)
        inner = r < 0.4
        row = {"t": snap.time, "vphi_l1": vphi_l1_error(pos, vel, CENTRE),
               "arrangement_ratio": np.percentile(arrangement_ratio(pos)[inner], [50, 90]).tolist()}
        if "HTensor" in g:
            row["H_ratio"] = np.percentile(axis_ratio(g["HTensor"][:, :2, :2])[inner], [50, 90]).tolist()
        rows.append(row)
    return {"n_side": n_side, "method": method, "sets": list(sets), "steps": summary["n_steps"], "wall_s": wall,
            "vphi_l1": rows[-1]["vphi_l1"], "history": rows}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="+", default=[32, 48, 64])
    ap.add_argument("--methods", nargs="+", default=["sph", "asph"])
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.n:
            for method in args.methods:
                res = measure(n, method, args.set, os.path.join(tmp, f"{method}{n}"))
                results.append(res)
                last = res["history"][-1]
                print(f"{method:4s} n={n:3d} steps={res['steps']:5d} wall={res['wall_s']:6.1f}s "
                      f"vphi_l1={res['vphi_l1']:.4f} arrangement(50/90%)={last['arrangement_ratio'][0]:.2f}/"
                      f"{last['arrangement_ratio'][1]:.2f}"
                      + (f" H(50/90%)={last['H_ratio'][0]:.2f}/{last['H_ratio'][1]:.2f}" if "H_ratio" in last
                         else ""), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
