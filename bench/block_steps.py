"""Block timesteps against the global step, measured (`make bench-blocks`, after `block_potential.py`).

Each case runs with `time.stepping = global` and `= block` in turn, twice (interleaved, warm: the first
pair compiles), one core; the table gives the best wall time of each, the gas particle updates (global:
particles x steps; block: the active particles summed over substeps), what judges the run (L1 of rho
against the scene's exact solution; the pancake's shock positions and heated preshock gas; the HDM
universe's shocked fraction) and the wall-time ratio global / block.  Then the tilted pancake at its
defaults (to a/a_c = 1.5 with its 26 snapshots) on 1 and 2 ranks on the real command line (`mpiexec`),
block and global in interleaved pairs (RANK_SIZES: the default 64^2 gas particles, and 128^2, where a
substep's fixed cost weighs less): the median over the pairs of global / block wall time (summary.json
`wall_s`, the run loop: steps and snapshots) with its range, so that a busy moment of the machine (this one
is shared) falls on both runs of a pair.  Writes bench/block_steps.json and .md, and
bench/block_ranks.json and .md.  Arguments: scene names, to run only their cases ("ranks": only the
pancake on 1 and 2 ranks).
"""
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import pasph.__main__  # noqa: E402,F401  (first: the in-process cases on one BLAS thread, as `pasph` runs)
from pasph.cli import load_scene  # noqa: E402
from pasph.core.simulation import Simulation  # noqa: E402
from pasph.parallel.comm import Comm  # noqa: E402

CASES = (
    ("sedov2d", ["initial.n_side=64"]),
    ("sedov2d", ["initial.n_side=128"]),
    ("sedov2d", ["initial.n_side=64", "smoothing.method=asph"]),
    ("noh2d", ["initial.n_side=64"]),
    ("sod2d", ["initial.n_dense=128"]),
    ("pancake2d_tilted", []),        # the acceptance's two scenes: to a/a_c = 1.5, and the HDM universe
    ("hdm2d", []),
)
REPEATS = 2
RANK_SIZES = ((None, 7), (128, 3))     # (initial.n_side, None: the scene's default; interleaved pairs)
MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def run(scene_name, sets, stepping):
    scene, cfg = load_scene(scene_name, sets + ["output.snapshots=2", "output.progress=false",
                                                 f"time.stepping={stepping}"])
    sim = Simulation.from_scene(scene, cfg, Comm())
    with tempfile.TemporaryDirectory() as out:
        s = sim.run(out)
    updates = (s["time_stepping"]["particle_updates"] if stepping == "block" else s["n_particles"] * s["n_steps"])
    shock = s["diagnostics"].get("shock", {})
    return {"wall_s": s["wall_s"], "steps": s["n_steps"], "updates": updates, "errors": s["errors"],
            "energy": s["conservation"]["energy"], "momentum": s["conservation"]["momentum"],
            "time_stepping": s["time_stepping"], "n_particles": s["n_particles"],
            "x_shock": [shock[side]["x_shock"] for side in ("left", "right")] if "left" in shock else None,
            "preshock_heated": shock.get("preshock_heated"),
            "shocked_fraction": s.get("shock_heating", {}).get("shocked_fraction")}


def judged(r):
    """What a case is judged by: L1(rho) against the exact solution, or the shocks (pancake: the shock
    positions and the preshock gas heated; HDM: the shocked fraction)."""
    if r["errors"] is not None:
        return f"L1(rho) {r['errors']['rho']:.4g}"
    if r["x_shock"] is not None:
        return f"x_shock {r['x_shock'][0]:.4f}, {r['x_shock'][1]:.4f}; preshock heated {r['preshock_heated']}"
    return f"shocked {r['shocked_fraction']:.4f}"


def pancake_run(ranks, stepping, n_side=None):
    """summary.json of the tilted pancake (its defaults, or `n_side` gas particles a side) on `ranks` ranks
    (`mpiexec ... pasph run`)."""
    size = [] if n_side is None else ["--set", f"initial.n_side={n_side}"]
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([MPIEXEC, "-n", str(ranks), sys.executable, "-m", "pasph", "run", "pancake2d_tilted",
                        "--out", out, "--quiet", "--set", f"time.stepping={stepping}", *size], check=True,
                       capture_output=True, env=ENV, timeout=1800)
        with open(os.path.join(out, "summary.json")) as fh:
            return json.load(fh)


def pancake_ranks(ranks=(1, 2), sizes=RANK_SIZES):
    """Block against global steps on the tilted pancake at each size on each rank count, in interleaved pairs
    (after one pair not counted, which compiles): per pair the wall ratio global / block; the median,
    the range, each scheme's median wall time, and the shocks and updates of the last pair."""
    rows = []
    for n_side, pairs in sizes:
        for n in ranks:
            rows.append(pancake_pairs(n, n_side, pairs))
    return rows


def pancake_pairs(n, n_side, pairs):
    """One row of `pancake_ranks`: `pairs` interleaved pairs on `n` ranks, after a warm pair."""
    pancake_run(n, "block", n_side), pancake_run(n, "global", n_side)
    ratios, walls = [], {"global": [], "block": []}
    for _ in range(pairs):
        got = {stepping: pancake_run(n, stepping, n_side) for stepping in ("block", "global")}
        for stepping, s in got.items():
            walls[stepping].append(s["wall_s"])
        ratios.append(got["global"]["wall_s"] / got["block"]["wall_s"])
    shocks = {k: [got[k]["diagnostics"]["shock"][side]["x_shock"] for side in ("left", "right")] for k in got}
    side = round(got["global"]["n_particles"] ** 0.5)
    row = {"ranks": n, "n_side": side, "pairs": pairs, "ratio_median": statistics.median(ratios), "ratios": ratios,
           "wall_global_s": statistics.median(walls["global"]), "wall_block_s": statistics.median(walls["block"]),
           "steps": got["global"]["n_steps"], "substeps": got["block"]["time_stepping"]["substeps"],
           "top_steps": got["block"]["time_stepping"]["top_steps"],
           "update_ratio": got["global"]["n_particles"] * got["global"]["n_steps"]
           / got["block"]["time_stepping"]["particle_updates"],
           "x_shock": shocks, "preshock_heated": {k: got[k]["diagnostics"]["shock"]["preshock_heated"] for k in got}}
    print(f"pancake2d_tilted {side}^2 on {n} rank(s): global / block {row['ratio_median']:.3f} "
          f"({min(ratios):.3f}-{max(ratios):.3f})", flush=True)
    return row


def ranks_table(rows):
    lines = ["| pancake2d_tilted (to its default end) | global steps | top steps / substeps | update ratio "
             "| median wall global / block s | global / block: median (range) over pairs | x_shock global / block |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        xs = r["x_shock"]
        lines.append(f"| {r['n_side']}^2 gas, {r['ranks']} rank(s), {r['pairs']} pairs | {r['steps']} | "
                     f"{r['top_steps']} / {r['substeps']} | {r['update_ratio']:.2f} | "
                     f"{r['wall_global_s']:.2f} / {r['wall_block_s']:.2f} | "
                     f"**{r['ratio_median']:.2f}** ({min(r['ratios']):.2f}-{max(r['ratios']):.2f}) | "
                     f"{xs['global'][0]:.4f}, {xs['global'][1]:.4f} / {xs['block'][0]:.4f}, {xs['block'][1]:.4f} |")
    return lines


def main():
    chosen = sys.argv[1:]                  # scene names: only those cases ("ranks": the pancake on 1 and 2 ranks)
    rows = []
    for scene, sets in [c for c in CASES if not chosen or c[0] in chosen]:
        best = {}
        for _ in range(REPEATS):
            for stepping in ("global", "block"):
                r = run(scene, sets, stepping)
                if stepping not in best or r["wall_s"] < best[stepping]["wall_s"]:
                    best[stepping] = r
        rows.append({"scene": scene, "settings": sets, **best,
                     "wall_ratio": best["global"]["wall_s"] / best["block"]["wall_s"],
                     "update_ratio": best["global"]["updates"] / best["block"]["updates"]})
        print(scene, sets, f"wall {rows[-1]['wall_ratio']:.2f}x updates {rows[-1]['update_ratio']:.2f}x", flush=True)
    meta = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(), "repeats": REPEATS}
    if not chosen or "ranks" in chosen:
        ranks = pancake_ranks()
        with open(os.path.join(HERE, "block_ranks.json"), "w") as fh:
            json.dump({"meta": meta, "rows": ranks}, fh, indent=1)
        with open(os.path.join(HERE, "block_ranks.md"), "w") as fh:
            fh.write("\n".join(ranks_table(ranks)) + "\n")
    if not rows:
        return
    with open(os.path.join(HERE, "block_steps.json"), "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=1)
    lines = [f"{meta['cpu']}, {meta['cores']} cores, one thread, best of {REPEATS} interleaved\n",
             "| scene | N | global steps | substeps | deepest bin | woken | update ratio | wall global / block s "
             "| wall ratio | judged global / block | energy change global / block |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        g, b = r["global"], r["block"]
        lines.append(f"| {r['scene']} {' '.join(r['settings'])} | {g['n_particles']} | {g['steps']} | {b['steps']} | "
                     f"{b['time_stepping']['deepest_bin']} | {b['time_stepping']['woken']} | {r['update_ratio']:.2f} | "
                     f"{g['wall_s']:.2f} / {b['wall_s']:.2f} | {r['wall_ratio']:.2f} | {judged(g)} / {judged(b)} | "
                     f"{g['energy']:.1e} / {b['energy']:.1e} |")
    with open(os.path.join(HERE, "block_steps.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
