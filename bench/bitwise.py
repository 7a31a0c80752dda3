"""Bit-for-bit fingerprints of short runs over every code path a refactor must keep (issue 24).

Runs each configuration of CONFIGS (SPH and ASPH, global and block steps, every viscosity switch, the
pair-average and gradient options, conductivity, the symmetric energy equation, the kinematic tests, the
pancake and hdm2d_small on 2 ranks, a restart) and writes, per configuration, the SHA-256 of every dataset
of every snapshot (attributes hold wall times and are left out).  Compare two commits with

    python bench/bitwise.py --json before.json        # at the old commit
    python bench/bitwise.py --json after.json --compare before.json

which lists every dataset that differs and exits 1 if any does.  docs/method.md names the configurations.
"""
import argparse
import glob
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

import h5py

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")

SOD = ["initial.n_dense=32", "time.t_end=0.03", "output.snapshots=2"]
SEDOV = ["initial.n_side=24", "time.t_end=0.01", "output.snapshots=3"]
NOH = ["initial.n_side=24", "time.t_end=0.05", "output.snapshots=2"]
GRESHO = ["initial.n_side=24", "time.t_end=0.05", "output.snapshots=2"]
ASPH = ["smoothing.method=asph"]

# name: (ranks, scene, settings)
CONFIGS = {
    "sod1d-sph": (0, "sod1d", ["time.t_end=0.05", "output.snapshots=2"]),
    "sod1d-asph-symmetric-conductivity": (0, "sod1d", ["time.t_end=0.05", "output.snapshots=2",
                                                       "hydro.energy_equation=symmetric",
                                                       "viscosity.conductivity=1"] + ASPH),
    "sod2d-sph": (0, "sod2d", SOD),
    "sod2d-asph": (0, "sod2d", SOD + ASPH),
    "sod2d-sph-tensor-average": (0, "sod2d", SOD + ["smoothing.pair_average=tensor"]),
    "sod2d-asph-tensor-average": (0, "sod2d", SOD + ASPH + ["smoothing.pair_average=tensor"]),
    "sedov2d-sph-block": (0, "sedov2d", SEDOV + ["time.stepping=block"]),
    "sedov2d-asph-block": (0, "sedov2d", SEDOV + ASPH + ["time.stepping=block"]),
    "sedov2d-asph-threads": (0, "sedov2d", SEDOV + ASPH + ["parallel.threads=2"]),
    "gresho2d-sph-cullen-dehnen-corrected": (0, "gresho2d", GRESHO + ["viscosity.switch=cullen_dehnen",
                                                                       "smoothing.velocity_gradient=corrected"]),
    "gresho2d-asph-corrected-ideal": (0, "gresho2d", GRESHO + ASPH + ["smoothing.velocity_gradient=corrected",
                                                                      "smoothing.h_evolution=ideal"]),
    "gresho2d-asph-real-moment": (0, "gresho2d", GRESHO + ASPH + ["smoothing.vortical_shape=real_moment"]),
    "kelvin_helmholtz2d-sph": (0, "kelvin_helmholtz2d", ["initial.n_side=16", "time.t_end=0.05",
                                                         "output.snapshots=2"]),
    "noh3d-asph": (0, "noh3d", ["initial.n_side=10", "time.t_end=0.02", "output.snapshots=2"] + ASPH),
    "plane_wave2d": (0, "plane_wave2d", []),
    "rotational_flow2d": (0, "rotational_flow2d", []),
    "pancake2d_tilted-2ranks": (2, "pancake2d_tilted", ["initial.n_side=16", "gravity.mesh=32",
                                                        "cosmology.a_end=0.06", "output.snapshots=3"]),
    "pancake2d_tilted-2ranks-block": (2, "pancake2d_tilted", ["initial.n_side=16", "gravity.mesh=32",
                                                              "cosmology.a_end=0.06", "output.snapshots=3",
                                                              "time.stepping=block"]),
    "hdm2d_small-2ranks": (2, "hdm2d_small", ["cosmology.a_end=0.08", "output.snapshots=2"]),
    "hdm2d_small-2ranks-sph": (2, "hdm2d_small", ["cosmology.a_end=0.08", "output.snapshots=2",
                                                  "smoothing.method=sph", "viscosity.switch=monaghan",
                                                  "viscosity.caustic_persist=false"]),
    "rayleigh_taylor2d": (0, "rayleigh_taylor2d", ["time.t_end=0.05", "output.snapshots=2"]),
    "cooling_box": (0, "cooling_box", ["output.snapshots=3"]),
    "cooling_box-block": (0, "cooling_box", ["output.snapshots=3", "time.stepping=block"]),
    "gresho2d-asph-block": (0, "gresho2d", GRESHO + ASPH + ["time.stepping=block"]),
    "hdm2d_small-2ranks-block": (2, "hdm2d_small", ["cosmology.a_end=0.08", "output.snapshots=2",
                                                    "time.stepping=block"]),
}
for switch in ("monaghan", "balsara", "morris_monaghan", "cullen_dehnen", "caustic"):
    for method in ("sph", "asph"):
        CONFIGS[f"noh2d-{method}-{switch}"] = (0, "noh2d", NOH + [f"smoothing.method={method}",
                                                                  f"viscosity.switch={switch}"])
for energy in ("closer", "inviscid"):
    CONFIGS[f"noh2d-asph-caustic-{energy}"] = (0, "noh2d", NOH + ASPH + ["viscosity.switch=caustic",
                                                                         f"viscosity.caustic_energy={energy}"])


def pasph(ranks, *args):
    cmd = [sys.executable, "-m", "pasph", *args]
    if ranks:
        cmd = [MPIEXEC, "-n", str(ranks)] + cmd
    done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=900)
    if done.returncode != 0:
        sys.exit(f"bitwise: {' '.join(args)} failed: {done.stderr.strip()[-800:]}")


def fingerprints(out):
    """{snapshot/dataset: sha256} of every snapshot in `out` (rank files included)."""
    found = {}
    for path in sorted(glob.glob(os.path.join(out, "snapshot_*.h5"))):
        with h5py.File(path, "r") as fh:
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    found[f"{os.path.basename(path)}/{name}"] = hashlib.sha256(obj[()].tobytes()).hexdigest()
            fh.visititems(visit)
    return found


def run_all(names):
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            ranks, scene, sets = CONFIGS[name]
            out = os.path.join(tmp, name)
            args = ["run", scene, "--out", out, "--quiet", "--force"]
            for s in sets:
                args += ["--set", s]
            pasph(ranks, *args)
            results[name] = fingerprints(out)
            if name == "sedov2d-asph-block":                 # a restart from the middle snapshot, on 1 rank
                again = os.path.join(tmp, name + "-restart")
                pasph(0, "run", os.path.join(out, "snapshot_0001.h5"), "--out", again, "--quiet", "--force")
                results[name + "-restart"] = fingerprints(again)
            print(f"bitwise: {name}: {len(results[name])} datasets", flush=True)
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="write the fingerprints here")
    ap.add_argument("--compare", help="fingerprints of another commit: list what differs, exit 1 if any")
    ap.add_argument("--only", nargs="+", choices=sorted(CONFIGS), help="run these configurations only")
    args = ap.parse_args()
    results = run_all(args.only or list(CONFIGS))
    with open(args.json, "w") as fh:
        json.dump(results, fh, indent=1, sort_keys=True)
    if args.compare:
        with open(args.compare) as fh:
            before = json.load(fh)
        differ = [f"{name}: {key}" for name in results for key in sorted(set(results[name]) | set(before.get(name, {})))
                  if results[name].get(key) != before.get(name, {}).get(key)]
        print("\n".join(differ) or f"bitwise: all {sum(map(len, results.values()))} datasets equal")
        sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
