"""`make bench-peers`: pasph against PySPH 1.0b2 (PyPI, in .venv-pysph) on PySPH's own Noh 2D and Sod 1D
examples, run as installed (bench/pysph_driver.py), against pasph's `noh2d` and `sod1d` at the same
particles, kernel and support.

Throughput is particles x steps / wall time of the step loop, one thread, every particle active every
step: PySPH's `Solver.solve`, pasph's summary.json `wall_s`.  Each case first runs a few steps to compile
(PySPH's generated code, pasph's Numba cache); then PySPH, pasph SPH and pasph ASPH run in turn, three
times, and the fastest run of each counts (the machine is shared: the least disturbed run).
Both codes' final states go through one judge: the exact Noh or Riemann solution of pasph/analysis at each
particle's distance from its own run's implosion centre or interface, the same norms over the same window.
PASPH_PEERS_QUICK=1 runs one repeat of a tenth of the steps (a smoke test).  Writes bench/peers.{json,md}.
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from pasph.analysis.noh import NohSolution  # noqa: E402
from pasph.analysis.riemann import riemann_profile  # noqa: E402
from pasph.io.snapshot import read_snapshot  # noqa: E402

PYSPH_PYTHON = os.path.join(ROOT, ".venv-pysph", "bin", "python")
QUICK = os.environ.get("PASPH_PEERS_QUICK") == "1"
REPEATS = 1 if QUICK else 3
ENV = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")

NOH = NohSolution(5.0 / 3.0, 2)
NOH_CENTRE_R = 0.05   # central density: mean rho(r < 0.05), behind the shock (R = t / 3 = 0.067 at t = 0.2)
NOH_L1_R = 0.5        # L1(rho) over r < 0.5, where neither open box is yet short of inflowing gas
SOD_STATES = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
SOD_WINDOW = 0.05     # L1(rho) over |x - interface| < 0.05: every wave at t = 3e-3, nothing of the tubes' ends

TSPH = ["--scheme", "tsph", "--no-openmp", "--pfreq", "1000000"]
NOH_PASPH = ["initial.n_side=100", "viscosity.switch=balsara"]


def judge_noh(pos, rho, t):
    """Central density and L1(rho) against the exact implosion; pos from the implosion centre."""
    r = np.hypot(pos[:, 0], pos[:, 1])
    exact = NOH.profile(r, t)[0]
    centre, near = r < NOH_CENTRE_R, r < NOH_L1_R
    return {"centre_rho": float(rho[centre].mean()), "exact_centre_rho": float(exact[centre].mean()),
            "l1_rho": float(np.abs(rho[near] - exact[near]).mean())}


def judge_sod(pos, rho, t):
    """L1(rho) against the exact Riemann solution; pos from the (dense | light) interface."""
    x = pos[:, 0]
    near = np.abs(x) < SOD_WINDOW
    exact = riemann_profile(x[near], t, 0.0, *SOD_STATES, 1.4)[0]
    return {"l1_rho": float(np.abs(rho[near] - exact).mean())}


def noh_case(label, pysph_args, pasph_sets):
    """PySPH's noh example (100^2 in [-1, 1]^2, dt 1e-3) and pasph's noh2d (100^2 in [0, 2)^2)."""
    return {"case": label, "t": 0.02 if QUICK else 0.2, "warm_t": 0.005, "judge": judge_noh,
            "pysph": ("pysph.examples.gas_dynamics.noh:NohImplosion", TSPH + pysph_args, (0.0, 0.0)),
            "pasph": ("noh2d", NOH_PASPH + pasph_sets, (1.0, 1.0))}


# PySPH's tsph: the Gaussian (radius 3 h) at hfact 1.2, support 3.6 dx, or the cubic spline, 2.4 dx;
# pasph's support is 2 eta dx.  tsph's mu_ij takes the Gaussian's own h (support / 3), pasph's default half the
# support (1.5 h): the Gaussian runs twice, with pasph's default and with viscosity.length = kernel.  PySPH's Sod tube holds 6400 + 800 particles in [-0.5, 0.5]; pasph's periodic
# [0, 2) holds two interfaces, so the same spacings take n_dense = 12800 (6400 + 800 per interface).
CASES = [
    noh_case("Noh 2D 100^2, Gaussian, support 3.6 dx", [], ["kernel.name=gaussian", "kernel.eta=1.8"]),
    noh_case("Noh 2D 100^2, Gaussian, support 3.6 dx, viscosity.length = kernel (tsph's h_ij = h)", [],
             ["kernel.name=gaussian", "kernel.eta=1.8", "viscosity.length=kernel"]),
    noh_case("Noh 2D 100^2, cubic spline, support 2.4 dx", ["--kernel", "CubicSpline"], ["kernel.eta=1.2"]),
    {"case": "Sod 1D 6400 + 800, Gaussian, support 3.6 dx", "t": 3e-4 if QUICK else 3e-3, "warm_t": 5e-5,
     "judge": judge_sod,
     "pysph": ("pysph.examples.gas_dynamics.sod_shocktube:SodShockTube",
               TSPH + ["--nl", "6400", "--timestep", "1e-5"], (0.0,)),   # the example's dt 1e-4 diverges here
     "pasph": ("sod1d", ["initial.n_dense=12800", "kernel.name=gaussian", "kernel.eta=1.8",
                         "viscosity.switch=balsara"], (1.0,))},
]


def call(cmd):
    """Run a command; on failure raise with the end of its stderr."""
    done = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=3600)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-3000:]}")


def measured(case, n, steps, wall, pos, rho, t):
    """One run's row: throughput and the judge's errors."""
    return {"n_particles": int(n), "n_steps": int(steps), "wall_s": float(wall), "t": float(t),
            "updates_per_s": n * steps / wall, "errors": case["judge"](pos, rho, t)}


def run_pysph(case, t, out):
    """PySPH's example to time t through bench/pysph_driver.py."""
    target, args, origin = case["pysph"]
    result = os.path.join(out, "result.npz")
    call([PYSPH_PYTHON, os.path.join(HERE, "pysph_driver.py"), target, result,
          *args, "--tf", str(t), "-d", out, "-q"])
    r = np.load(result)
    pos = np.stack([r["x"], r["y"]][:len(origin)], axis=1) - np.asarray(origin)
    return measured(case, r["n_particles"], r["n_steps"], r["wall_s"], pos, r["rho"], r["t"])


def run_pasph(case, t, method, out):
    """pasph's scene to time t with `method` (sph, asph), its own process like PySPH's."""
    scene, sets, origin = case["pasph"]
    cmd = [sys.executable, "-m", "pasph", "run", scene, "--out", out, "--quiet", "--force"]
    for entry in sets + [f"time.t_end={t}", f"smoothing.method={method}", "output.snapshots=2"]:
        cmd += ["--set", entry]
    call(cmd)
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)
    gas = read_snapshot(os.path.join(out, "snapshot_0001.h5")).gas
    return measured(case, s["n_particles"], s["n_steps"], s["wall_s"], gas["Coordinates"] - np.asarray(origin),
                    gas["Densities"], s["final_time"])


def run_all(case, t, tmp):
    """PySPH, pasph SPH and pasph ASPH on one case, one after the other, each in a fresh folder."""
    return {"pysph": run_pysph(case, t, tempfile.mkdtemp(dir=tmp)),
            "sph": run_pasph(case, t, "sph", tempfile.mkdtemp(dir=tmp)),
            "asph": run_pasph(case, t, "asph", tempfile.mkdtemp(dir=tmp))}


def best_of(repeats, tmp):
    """Every case's runs interleaved `repeats` times; the fastest run of each code per case."""
    best = {}
    for _ in range(repeats):
        for case in CASES:
            for code, row in run_all(case, case["t"], tmp).items():
                key = (case["case"], code)
                if key not in best or row["updates_per_s"] > best[key]["updates_per_s"]:
                    best[key] = row
    return [dict({code: best[(c["case"], code)] for code in ("pysph", "sph", "asph")}, case=c["case"])
            for c in CASES]


def cpu_model():
    """lscpu's model name (platform's processor where lscpu is missing)."""
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    except OSError:
        return platform.processor()
    return next((line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("Model name")),
                platform.processor())


def errors_text(e):
    """A judge's errors as a table cell."""
    if "centre_rho" in e:
        return f"{e['centre_rho']:.2f}; L1 {e['l1_rho']:.3f}"
    return f"L1 {e['l1_rho']:.4f}"


def table(rows):
    """The Markdown table of bench/peers.md."""
    lines = ["| case | particles PySPH / pasph | steps PySPH / SPH / ASPH | PySPH updates/s | pasph SPH updates/s | "
             "SPH / PySPH | pasph ASPH updates/s | ASPH / PySPH | PySPH error | SPH error | ASPH error |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        p, s, a = r["pysph"], r["sph"], r["asph"]
        lines.append(f"| {r['case']} | {p['n_particles']} / {s['n_particles']} | "
                     f"{p['n_steps']} / {s['n_steps']} / {a['n_steps']} | {p['updates_per_s']:.3g} | "
                     f"{s['updates_per_s']:.3g} | {r['sph_ratio']:.2f} | {a['updates_per_s']:.3g} | "
                     f"{r['asph_ratio']:.2f} | {errors_text(p['errors'])} | {errors_text(s['errors'])} | "
                     f"{errors_text(a['errors'])} |")
    noh = next(r["sph"]["errors"]["exact_centre_rho"] for r in rows if "centre_rho" in r["sph"]["errors"])
    lines += ["", f"Noh errors: mean rho(r < {NOH_CENTRE_R}) (exact {noh:.3g}); L1(rho) over r < {NOH_L1_R}. "
              f"Sod: L1(rho) over |x - interface| < {SOD_WINDOW}. Ratios: pasph updates/s over PySPH's."]
    return "\n".join(lines)


def main():
    if not os.path.exists(PYSPH_PYTHON):
        sys.exit(f"no PySPH environment at {PYSPH_PYTHON}: `make bench-peers` installs it")
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            run_all(case, case["warm_t"], tmp)     # compile PySPH's generated code and pasph's kernels
        rows = best_of(REPEATS, tmp)
    for r in rows:
        r["sph_ratio"] = r["sph"]["updates_per_s"] / r["pysph"]["updates_per_s"]
        r["asph_ratio"] = r["asph"]["updates_per_s"] / r["pysph"]["updates_per_s"]
    meta = {"cpu": cpu_model(), "cores": os.cpu_count(), "python": sys.version.split()[0],
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "repeats": REPEATS, "quick": QUICK, "threads": 1}
    text = table(rows)
    with open(os.path.join(HERE, "peers.json"), "w") as fh:
        json.dump({"meta": meta, "cases": rows}, fh, indent=2)
    with open(os.path.join(HERE, "peers.md"), "w") as fh:
        fh.write(f"{meta['cpu']}, {meta['cores']} cores, one thread, best of {REPEATS} ({meta['date']})\n\n"
                 + text + "\n")
    print(text)


if __name__ == "__main__":
    main()
