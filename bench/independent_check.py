"""The dark matter against an independent PM code (issue 25, item 6; `make bench-independent`, ~5 min):
cosmo3d's initial conditions (32^3 gas and 32^3 dark matter on one lattice, gas_stride 1, written by `pasph
ics`) run to z = 0 by pasph (gas + dark matter, 64^3 PM mesh) and their dark matter by JaxPM (its own venv,
bench/jaxpm_run.py: the dark matter standing for all the matter, on a 64^3 mesh and on its native 32^3 one).
The dark matter's P(k) of each at z = 0 (analysis/power.py, 64^3 CIC mesh, window deconvolved, the same
judge for both), their ratio by shell, and linear theory's, to bench/independent_pm.{md,json}.  The
acceptance: within 5% for k below a quarter of the particles' Nyquist wavenumber (pi n / L / 4)."""
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from pasph.analysis.power import power_spectrum  # noqa: E402

OUT = os.path.join(ROOT, "out", "independent")
JAXPM = os.environ.get("JAXPM_PYTHON", os.path.join(ROOT, ".venv-jaxpm", "bin", "python"))
N = 32
SETS = [f"initial.n_side={N}", "initial.gas_stride=1"]
MESH = 64


def pasph(*args):
    cmd = [sys.executable, "-m", "pasph", *args]
    for s in SETS:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, cwd=ROOT)


def main():
    os.makedirs(OUT, exist_ok=True)
    ics = os.path.join(OUT, "ics.hdf5")
    pasph("ics", "cosmo3d", "--out", ics, "--force")
    pasph("run", "cosmo3d", "--out", os.path.join(OUT, "pasph"), "--quiet", "--force", "--set", "output.snapshots=2")
    with h5py.File(os.path.join(OUT, "pasph", "snapshot_0001.h5")) as fh:
        box = float(np.ravel(fh["Header"].attrs["BoxSize"])[0])
        ours = power_spectrum(np.mod(fh["PartType1/Coordinates"][:], box), fh["PartType1/Masses"][:],
                              np.full(3, box), MESH)
    theirs = {}
    for copies in (2, 1):
        npz = os.path.join(OUT, f"jaxpm_{copies}.npz")
        subprocess.run([JAXPM, os.path.join(HERE, "jaxpm_run.py"), ics, npz, str(copies)], check=True)
        final = np.load(npz)
        theirs[int(final["mesh"])] = power_spectrum(final["positions"], np.ones(len(final["positions"])),
                                                    np.full(3, box), MESH)
    from pasph.core.config import build_schema, resolve
    from pasph.scenes import get_scene

    scene = get_scene("cosmo3d")
    cfg = resolve(build_schema(scene), {"initial": {"n_side": N, "gas_stride": 1}})
    linear = scene.power(cfg)(ours["k"])
    quarter = math.pi * N / box / 4.0
    meshes = sorted(theirs, reverse=True)
    lines = ["| k [1/Mpc] | modes | pasph P(k) [Mpc^3] | " + " | ".join(f"pasph / JaxPM ({m}^3 mesh)" for m in meshes)
             + " | pasph / linear |", "|---" * (4 + len(meshes)) + "|"]
    rows = []
    for i, k in enumerate(ours["k"][:12]):
        ratios = [ours["power"][i] / theirs[m]["power"][i] for m in meshes]
        rows.append({"k": k, "modes": ours["modes"][i], "pasph": ours["power"][i],
                     **{f"jaxpm_{m}": theirs[m]["power"][i] for m in meshes}, "linear": linear[i]})
        mark = " (below k_N / 4)" if k < quarter else ""
        lines.append(f"| {k:.3f}{mark} | {ours['modes'][i]:.0f} | {ours['power'][i]:.4g} | "
                     + " | ".join(f"{r:.4f}" for r in ratios) + f" | {ours['power'][i] / linear[i]:.3f} |")
    worst = max(abs(ours["power"][i] / theirs[MESH]["power"][i] - 1.0) for i, k in enumerate(ours["k"]) if k < quarter)
    lines.append(f"\nLargest |pasph / JaxPM - 1| below a quarter of the particles' Nyquist wavenumber "
                 f"({quarter:.3f} / Mpc), same {MESH}^3 mesh: {worst:.4f}")
    text = "\n".join(lines)
    print(text)
    with open(os.path.join(HERE, "independent_pm.json"), "w") as fh:
        json.dump({"rows": rows, "k_quarter_nyquist": quarter, "worst_below_quarter": worst}, fh, indent=1,
                  default=float)
    with open(os.path.join(HERE, "independent_pm.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
