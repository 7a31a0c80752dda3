"""`make bench`: particle updates per second on the 2D Sod tube (one rank; one thread, then two).

Each case is a full run (density + h iteration, forces, integration,
neighbour-list upkeep) timed by the driver itself, after a warm-up run that
compiles the kernels.  Results go to bench/results.json and a Markdown table
in bench/results.md; nothing here asserts a timing.
"""
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from pasph.cli import load_scene
from pasph.core.simulation import Simulation
from pasph.parallel.comm import Comm

HERE = os.path.dirname(os.path.abspath(__file__))

# ~20 neighbours (eta = 1.2348), >= 30000 particles, and twice that; then the neighbour-list skin
# (the default is 0.2) at the smaller size.
SOD_34K = ["initial.n_dense=256", "initial.rows_dense=120", "kernel.eta=1.2348", "time.t_end=0.04"]
CASES = [
    ("sod2d", SOD_34K),
    ("sod2d", ["initial.n_dense=512", "initial.rows_dense=120", "kernel.eta=1.2348", "time.t_end=0.02"]),
] + [("sod2d", SOD_34K + [f"neighbours.skin={skin}"]) for skin in (0.0, 0.1, 0.3)] + [
    ("sod2d", SOD_34K + ["parallel.threads=2"]),     # both cores on one rank
]


def run_case(scene_name, sets):
    scene, cfg = load_scene(scene_name, sets + ["output.snapshots=2", "output.progress=false"])
    sim = Simulation.from_scene(scene, cfg, Comm())
    with tempfile.TemporaryDirectory() as out:
        summary = sim.run(out)
    p, nl = sim.p, sim.nlist
    if nl.offsets is None:            # the last snapshot let the list go (a restart would build it too)
        nl.build(p, sim.geometry, sim.boundaries, sim.comm)
    owners = np.repeat(np.arange(p.n_local), np.diff(nl.offsets))
    r = np.linalg.norm(p.pos[owners] - p.pos[nl.neighbours], axis=1)   # the y wrap is far from most pairs
    r = np.minimum(r, np.linalg.norm((p.pos[owners] - p.pos[nl.neighbours] + 0.5 * sim.geometry.box)
                                     % sim.geometry.box - 0.5 * sim.geometry.box, axis=1))
    inside = r < sim.kappa * p.h[owners]
    return {
        "scene": scene_name,
        "settings": sets,
        "n_particles": summary["n_particles"],
        "n_steps": summary["n_steps"],
        "wall_s": summary["wall_s"],
        "particle_updates_per_s": summary["particle_updates_per_s"],
        "mean_neighbours": float(inside.sum() / max(p.n_local, 1)),
        "mean_list_length": float(len(nl.neighbours) / max(p.n_local, 1)),
        "neighbour_list_rebuilds": summary["neighbour_list_rebuilds"],
        "error": scene_error(summary),
    }


def scene_error(summary):
    """The scene's own error measure: v_phi L1 (Gresho), the mode amplitude (Kelvin-Helmholtz), else
    L1(rho)."""
    diagnostics = summary.get("diagnostics") or {}
    for key in ("vphi_l1", "mode_amplitude"):
        if key in diagnostics:
            return diagnostics[key]
    return (summary.get("errors") or {}).get("rho", float("nan"))


def strong_scaling(ranks=(1, 2), n_side=128, repeats=5):
    """2D Sedov on 1 and 2 ranks (mpiexec on the real command line): wall time per step, efficiency.

    The rank counts are run interleaved, `repeats` times each, and the fastest run of each counts:
    on a shared machine the minimum is the run least disturbed by other load."""
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
    best = {}
    for _ in range(repeats):
        for n in ranks:
            with tempfile.TemporaryDirectory() as out:
                cmd = [mpiexec, "-n", str(n), sys.executable, "-m", "pasph", "run", "sedov2d", "--out", out,
                       "--quiet", "--force", "--set", f"initial.n_side={n_side}", "--set", "time.t_end=0.02",
                       "--set", "output.snapshots=2"]
                subprocess.run(cmd, check=True, capture_output=True, timeout=1200)
                with open(os.path.join(out, "summary.json")) as fh:
                    s = json.load(fh)
            row = {"ranks": n, "n_particles": s["n_particles"], "n_steps": s["n_steps"], "wall_s": s["wall_s"],
                   "wall_per_step_s": s["wall_s"] / s["n_steps"], "imbalance_max": s["imbalance"]["max"],
                   "repeats": repeats}
            if n not in best or row["wall_per_step_s"] < best[n]["wall_per_step_s"]:
                best[n] = row
    rows = [best[n] for n in ranks]
    for r in rows:
        r["speedup"] = rows[0]["wall_per_step_s"] / r["wall_per_step_s"]
        r["efficiency"] = r["speedup"] / r["ranks"]
    return rows


PANCAKE_METHODS = {"asph": ["smoothing.method=asph", "viscosity.switch=caustic"],
                   "sph": ["smoothing.method=sph", "viscosity.switch=monaghan"]}


def mpi_run(ranks, scene, sets, timeout=1200):
    """summary.json of `mpiexec -n ranks pasph run scene --set ...` (on the real command line)."""
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
    with tempfile.TemporaryDirectory() as out:
        cmd = [mpiexec, "-n", str(ranks), sys.executable, "-m", "pasph", "run", scene, "--out", out, "--quiet",
               "--force", "--set", "output.snapshots=2"]
        for x in sets:
            cmd += ["--set", x]
        subprocess.run(cmd, check=True, capture_output=True, timeout=timeout)
        with open(os.path.join(out, "summary.json")) as fh:
            return json.load(fh)


def weak_scaling(repeats=3):
    """sedov2d at ~16 384 particles per rank: 128^2 on one rank, 181^2 on two (32 761, 0.02% fewer per
    rank), to the same time; efficiency = wall per step on 1 rank / on 2 (the finer run takes more steps).
    Interleaved, best of `repeats` each."""
    best = {}
    for _ in range(repeats):
        for ranks, side in ((1, 128), (2, 181)):
            s = mpi_run(ranks, "sedov2d", [f"initial.n_side={side}", "time.t_end=0.01"])
            row = {"ranks": ranks, "n_particles": s["n_particles"], "particles_per_rank": s["n_particles"] / ranks,
                   "n_steps": s["n_steps"], "wall_s": s["wall_s"], "wall_per_step_s": s["wall_s"] / s["n_steps"]}
            if ranks not in best or row["wall_per_step_s"] < best[ranks]["wall_per_step_s"]:
                best[ranks] = row
    rows = [best[r] for r in sorted(best)]
    for r in rows:
        r["efficiency"] = rows[0]["wall_per_step_s"] / r["wall_per_step_s"]
    return rows


def cost_exponent():
    """2D Sod lattice at 8 640, 34 560 and 138 240 particles (16x), the same neighbours, to times that
    give each the same ~19 steps: the slope of log(wall per step) against log N."""
    rows = []
    for n_dense, rows_dense in ((128, 60), (256, 120), (512, 240)):
        r = run_case("sod2d", [f"initial.n_dense={n_dense}", f"initial.rows_dense={rows_dense}", "kernel.eta=1.2348",
                               f"time.t_end={0.01 * 256 / n_dense}"])
        r["wall_per_step_s"] = r["wall_s"] / r["n_steps"]
        rows.append(r)
    slope = float(np.polyfit(np.log([r["n_particles"] for r in rows]),
                             np.log([r["wall_per_step_s"] for r in rows]), 1)[0])
    return {"rows": rows, "exponent": slope}


def fft_timing(cases=((2, 512), (3, 128)), ranks=(1, 2)):
    """bench/fft_timing.py under mpiexec: the slab FFT (forward + backward, transposes included) against
    pyFFTW's serial transform of the same mesh, timed in the same run."""
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
    rows = []
    for dim, n in cases:
        for r in ranks:
            done = subprocess.run([mpiexec, "-n", str(r), sys.executable, os.path.join(HERE, "fft_timing.py"),
                                   str(dim), str(n)], check=True, capture_output=True, text=True, timeout=600)
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    return rows


def pancake_trade(ranks=(1, 2)):
    """The tilted pancake to a / a_c = 1.5 with ASPH (caustic switch) and SPH (always-on viscosity) on
    1 and 2 ranks: cost (wall, steps) against accuracy (shock position and width, particles at
    intermediate temperature per row, preshock gas heated)."""
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
    rows = []
    for method, sets in PANCAKE_METHODS.items():
        for n in ranks:
            with tempfile.TemporaryDirectory() as out:
                cmd = [mpiexec, "-n", str(n), sys.executable, "-m", "pasph", "run", "pancake2d_tilted", "--out", out,
                       "--quiet", "--force", "--set", "output.snapshots=2"]
                for x in sets:
                    cmd += ["--set", x]
                subprocess.run(cmd, check=True, capture_output=True, timeout=1200)
                with open(os.path.join(out, "summary.json")) as fh:
                    s = json.load(fh)
            shock = s["diagnostics"]["shock"]
            rows.append({"method": method, "ranks": n, "n_steps": s["n_steps"], "wall_s": s["wall_s"],
                         "x_shock": [shock["left"]["x_shock"], shock["right"]["x_shock"]],
                         "width_max": shock["width_max"], "intermediate_per_row": shock["intermediate_per_row"],
                         "preshock_heated": shock["preshock_heated"]})
    for r in rows:
        base = next(b for b in rows if b["method"] == r["method"] and b["ranks"] == 1)
        r["efficiency"] = base["wall_s"] / r["wall_s"] / r["ranks"]
    return rows


def median_pair(scene_name, sets, repeats, ratio):
    """`repeats` pairs of runs, SPH then ASPH back to back: the pair whose `ratio` is the median, and every
    pair's ratio."""
    pairs = [{m: run_case(scene_name, sets + [f"smoothing.method={m}"]) for m in ("sph", "asph")}
             for _ in range(repeats)]
    ratios = [ratio(pair) for pair in pairs]
    return pairs[int(np.argsort(ratios)[len(ratios) // 2])], ratios


def asph_cost(repeats=3):
    """ASPH against SPH at the same particles and neighbours: wall time per particle update on the
    34k-particle 2D Sod lattice, and step counts on sedov2d 64^2 (the scene default).  Each repeat runs
    SPH then ASPH back to back; the figure is the median of the repeats' ratios (ratios, not absolute
    figures, are what compare across machines, and a pair shares the machine's speed of the moment)."""
    rows = []
    for scene_name, sets in (("sod2d", SOD_34K), ("sedov2d", [])):
        middle, ratios = median_pair(scene_name, sets, repeats, lambda pair: pair["sph"]["particle_updates_per_s"]
                                     / pair["asph"]["particle_updates_per_s"])
        rows.append({"scene": scene_name, "settings": sets,
                     "sph": middle["sph"], "asph": middle["asph"],
                     "cost_per_update_ratio": float(np.median(ratios)), "cost_per_update_ratios": ratios,
                     "step_ratio": middle["asph"]["n_steps"] / middle["sph"]["n_steps"]})
    return rows


RUN_COST_SCENES = ("sod2d", "sedov2d", "noh2d", "gresho2d", "kelvin_helmholtz2d")


def asph_run_cost(repeats=2):
    """ASPH's wall time per run against SPH's at each scene's defaults (issue 23: at most 2x), with the
    error each run reaches; each repeat runs SPH then ASPH back to back, the ratio is the median of the
    repeats'."""
    rows = []
    for scene_name in RUN_COST_SCENES:
        middle, ratios = median_pair(scene_name, [], repeats,
                                     lambda pair: pair["asph"]["wall_s"] / pair["sph"]["wall_s"])
        rows.append({"scene": scene_name, "sph": middle["sph"], "asph": middle["asph"],
                     "wall_ratio": float(np.median(ratios)), "wall_ratios": ratios,
                     "step_ratio": middle["asph"]["n_steps"] / middle["sph"]["n_steps"]})
    return rows


def run_cost_table(rows):
    lines = ["| scene (defaults) | SPH steps | ASPH steps | SPH wall [s] | ASPH wall [s] | wall per run, ASPH / SPH "
             "(median; each pair) | SPH error | ASPH error |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        each = ", ".join(f"{x:.2f}" for x in r["wall_ratios"])
        lines.append(f"| {r['scene']} | {r['sph']['n_steps']} | {r['asph']['n_steps']} | {r['sph']['wall_s']:.1f} | "
                     f"{r['asph']['wall_s']:.1f} | {r['wall_ratio']:.2f} ({each}) | {r['sph']['error']:.4g} | "
                     f"{r['asph']['error']:.4g} |")
    return lines


def asph_table(asph):
    lines = ["| ASPH against SPH | SPH steps | ASPH steps | step ratio | SPH updates/s | ASPH updates/s | "
             "cost per update, ASPH / SPH (median; each pair) |", "|---|---|---|---|---|---|---|"]
    for r in asph:
        each = ", ".join(f"{x:.2f}" for x in r["cost_per_update_ratios"])
        lines.append(f"| {r['scene']} ({r['sph']['n_particles']} particles) | {r['sph']['n_steps']} | "
                     f"{r['asph']['n_steps']} | {r['step_ratio']:.2f} | {r['sph']['particle_updates_per_s']:.3g} | "
                     f"{r['asph']['particle_updates_per_s']:.3g} | {r['cost_per_update_ratio']:.2f} ({each}) |")
    return lines


def asph_only():
    """`make bench-asph`: the ASPH / SPH table alone (bench/asph_cost.json, bench/asph_cost.md)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    for method in ("sph", "asph"):          # warm-up: compile / load the cache of both methods' kernels
        run_case("sod2d", ["initial.n_dense=64", "time.t_end=0.01", f"smoothing.method={method}"])
        run_case("sedov2d", ["initial.n_side=16", "time.t_end=0.001", f"smoothing.method={method}"])
    asph = asph_cost()
    per_run = asph_run_cost()
    with open(os.path.join(HERE, "asph_cost.json"), "w") as fh:
        json.dump({"date": time.strftime("%Y-%m-%d %H:%M:%S"), "asph_cost": asph, "asph_run_cost": per_run}, fh,
                  indent=2)
    table = "\n".join(asph_table(asph) + [""] + run_cost_table(per_run))
    with open(os.path.join(HERE, "asph_cost.md"), "w") as fh:
        fh.write(table + "\n")
    print(table)


def main():
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    run_case("sod2d", ["initial.n_dense=64", "time.t_end=0.01"])     # warm-up: compile / load the cache
    results = [run_case(name, sets) for name, sets in CASES]
    scaling = strong_scaling()
    weak = weak_scaling()
    exponent = cost_exponent()
    fft = fft_timing()
    pancake = pancake_trade()
    asph = asph_cost()
    meta = {"python": sys.version.split()[0], "machine": platform.machine(),
            "processor": platform.processor(), "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "ranks": 1, "threads": 1}
    with open(os.path.join(HERE, "results.json"), "w") as fh:
        json.dump({"meta": meta, "results": results, "strong_scaling": scaling, "weak_scaling": weak,
                   "cost_exponent": exponent, "fft": fft, "pancake": pancake, "asph_cost": asph}, fh, indent=2)
    lines = ["| scene | settings | particles | neighbours (in support / in list) | steps | list rebuilds | wall [s] | updates/s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        extra = " ".join(x for x in r["settings"] if not x.startswith(("kernel.", "time.", "initial.rows")))
        lines.append(f"| {r['scene']} | {extra} | {r['n_particles']} | {r['mean_neighbours']:.1f} / {r['mean_list_length']:.1f} | "
                     f"{r['n_steps']} | "
                     f"{r['neighbour_list_rebuilds']} | {r['wall_s']:.2f} | {r['particle_updates_per_s']:.3g} |")
    lines += ["", "| strong scaling: sedov2d | particles | steps | wall per step [s] | speedup | efficiency | max imbalance |",
              "|---|---|---|---|---|---|---|"]
    for r in scaling:
        lines.append(f"| {r['ranks']} rank(s) | {r['n_particles']} | {r['n_steps']} | {r['wall_per_step_s']:.4f} | "
                     f"{r['speedup']:.2f} | {r['efficiency']:.2f} | {r['imbalance_max']:.3f} |")
    lines += ["", "| weak scaling: sedov2d | particles | per rank | steps | wall per step [s] | efficiency |",
              "|---|---|---|---|---|---|"]
    for r in weak:
        lines.append(f"| {r['ranks']} rank(s) | {r['n_particles']} | {r['particles_per_rank']:.0f} | {r['n_steps']} | "
                     f"{r['wall_per_step_s']:.4f} | {r['efficiency']:.2f} |")
    lines += ["", f"Cost exponent in N (sod2d, {exponent['rows'][0]['n_particles']} to "
              f"{exponent['rows'][-1]['n_particles']} particles): wall per step ~ N^{exponent['exponent']:.3f}",
              "", "| cost exponent: sod2d | particles | steps | wall per step [s] |", "|---|---|---|---|"]
    for r in exponent["rows"]:
        lines.append(f"| | {r['n_particles']} | {r['n_steps']} | {r['wall_per_step_s']:.4f} |")
    lines += ["", "| slab FFT (forward + backward) | mesh | ranks | slab FFT [s] | serial pyFFTW, same run [s] | "
              "serial / slab |", "|---|---|---|---|---|---|"]
    for r in fft:
        lines.append(f"| {r['dim']}D | {r['n']}^{r['dim']} | {r['ranks']} | {r['slab_fft_s']:.4f} | "
                     f"{r['serial_pyfftw_s']:.4f} | {r['serial_over_slab']:.2f} |")
    lines += ["", "| pancake2d_tilted to a/a_c = 1.5 | ranks | steps | wall [s] | efficiency | shock x (left, right) | "
              "transition width | intermediate per row | preshock heated |", "|---|---|---|---|---|---|---|---|---|"]
    for r in pancake:
        lines.append(f"| {r['method']} | {r['ranks']} | {r['n_steps']} | {r['wall_s']:.1f} | {r['efficiency']:.2f} | "
                     f"{r['x_shock'][0]:.4f}, {r['x_shock'][1]:.4f} | {r['width_max']:.4f} | "
                     f"{r['intermediate_per_row']:.0f} | {r['preshock_heated']} |")
    lines += [""] + asph_table(asph)
    table = "\n".join(lines)
    with open(os.path.join(HERE, "results.md"), "w") as fh:
        fh.write(table + "\n")
    print(table)


if __name__ == "__main__":
    asph_only() if sys.argv[1:] == ["--asph"] else main()
