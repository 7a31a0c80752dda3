"""Block timesteps against the global step, measured (`make bench-blocks`, after `block_potential.py`).

Each case runs with `time.stepping = global` and `= block` in turn, twice (interleaved, warm: the first
pair compiles), one core; the table gives the best wall time of each, the gas particle updates (global:
particles x steps; block: the active particles summed over substeps), what judges the run (L1 of rho
against the scene's exact solution; the pancake's shock positions and heated preshock gas; the HDM
universe's shocked fraction) and the wall-time ratio global / block.  Writes bench/block_steps.json and .md.
Arguments: scene names, to run only their cases.
"""
import json
import os
import platform
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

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


def main():
    chosen = sys.argv[1:]                  # scene names: only those cases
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
