"""The HDM universe (paper sec. 6) on RANKS ranks: ASPH and standard SPH, each with the paper's viscosity
(peculiar velocities, the scene default) and with the Hubble flow in the viscosity; then the figures of the
default pair.  SCENE=hdm2d (`make bench-hdm`, ~4 min): wall time, peak memory per rank, the shocked
fractions and the collapse alignment to bench/hdm.{md,json}, Figs. 5 and 4 to docs/figures/hdm2d*.png.
SCENE=hdm3d (`make bench-hdm3d`, ~30 min at SIZE=64, its default: 64^3 dark matter and 32^3 gas): the same
table to bench/hdm3d.{md,json} and the projected maps, phase diagram and shocked gas of each method to
docs/figures/hdm3d_{asph,sph}.png.
"""
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RANKS = int(os.environ.get("RANKS", "2"))
SCENE = os.environ.get("SCENE", "hdm2d")
OUT = os.environ.get("OUT", os.path.join(ROOT, "out", SCENE))
SIZE = ([f"initial.n_side={int(os.environ.get('SIZE', '64'))}"] if SCENE == "hdm3d" else [])
TABLE = "hdm" if SCENE == "hdm2d" else SCENE
SPH = ["smoothing.method=sph", "viscosity.switch=monaghan", "viscosity.caustic_persist=false"]
RUNS = {
    "asph": [],
    "sph": SPH,
    "asph_hubble": ["cosmology.viscous_hubble_flow=true"],
    "sph_hubble": SPH + ["cosmology.viscous_hubble_flow=true"],
}


def run(name, sets):
    mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or "mpiexec"
    cmd = [mpiexec, "-n", str(RANKS), sys.executable, "-m", "pasph", "run", SCENE, "--out",
           os.path.join(OUT, name), "--quiet", "--force"]
    for s in SIZE + sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True)
    with open(os.path.join(OUT, name, "summary.json")) as fh:
        return json.load(fh)


def main():
    rows = {}
    for name, sets in RUNS.items():
        s = run(name, sets)
        align = s["diagnostics"].get("alignment") or {}
        rows[name] = {"settings": SIZE + sets, "wall_s": s["wall_s"], "n_steps": s["n_steps"],
                      "gas": s["shock_heating"]["gas"],
                      "peak_memory_mb_per_rank": s["peak_memory_mb_per_rank"],
                      "shocked_fraction": s["shock_heating"]["shocked_fraction"],
                      "median_shock_scale_factor": s["shock_heating"]["median_shock_scale_factor"],
                      "median_angle_deg": align.get("median_angle_deg"),
                      "zoom_median_angle_deg": align.get("zoom_median_angle_deg"),
                      "viscous_loss": s["conservation"]["viscous_loss"]}
    lines = [f"| run ({RANKS} ranks) | viscosity sees | steps | wall [s] | peak memory per rank [MiB] | "
             "shocked fraction | median a of shocking | median angle, collapsed gas [deg] (zoom) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        angle = "–" if r["median_angle_deg"] is None else \
            f"{r['median_angle_deg']:.1f} ({r['zoom_median_angle_deg']:.1f})"
        memory = ", ".join(f"{m:.0f}" for m in r["peak_memory_mb_per_rank"])
        lines.append(f"| {name.split('_')[0].upper()} | {'physical v' if 'hubble' in name else 'peculiar v'} | "
                     f"{r['n_steps']} | {r['wall_s']:.1f} | {memory} | {r['shocked_fraction']:.3f} | "
                     f"{r['median_shock_scale_factor']:.3f} | {angle} |")
    for pair in (("asph", "sph"), ("asph_hubble", "sph_hubble")):
        a, b = (rows[k]["shocked_fraction"] for k in pair)
        lines.append(f"\nASPH / SPH shocked fraction ({'physical' if 'hubble' in pair[0] else 'peculiar'} v): "
                     f"{a / b:.3f}")
    text = "\n".join(lines)
    print(text)
    with open(os.path.join(HERE, f"{TABLE}.json"), "w") as fh:
        json.dump(rows, fh, indent=2)
    with open(os.path.join(HERE, f"{TABLE}.md"), "w") as fh:
        fh.write(text + "\n")
    if SCENE == "hdm2d":
        figure = os.path.join(ROOT, "docs", "figures", "hdm2d.png")
        subprocess.run([sys.executable, "-m", "pasph", "plot", os.path.join(OUT, "asph"), "--compare",
                        os.path.join(OUT, "sph"), "--output", figure], check=True)
        return
    for name in ("asph", "sph"):
        figure = os.path.join(ROOT, "docs", "figures", f"{SCENE}_{name}.png")
        subprocess.run([sys.executable, "-m", "pasph", "plot", os.path.join(OUT, name), "--output", figure],
                       check=True)


if __name__ == "__main__":
    main()
