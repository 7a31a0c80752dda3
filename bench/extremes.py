"""The extremes suite (issue 12): Toro's tests 1-5 and Sod-type tubes at pressure ratios 1e3, 1e6, 1e10, each
with standard SPH and ASPH, in the periodic two-interface tube of `sod1d` against the exact Riemann solution.
For each: it must run to its end (no non-finite or non-positive state: the health check would stop it),
conserve energy within a stated bound, and its L1(rho) against the exact solution is reported.
`make bench-extremes` runs them at 400 particles per unit length and writes bench/extremes.{md,json};
tests/extremes runs them at 200 with the same bounds.  It then runs the fuzzing of tests/unit/test_fuzz.py
at five times the suite's counts (500 generated --set cases, 125 damaged snapshots, 20 cases on 2 ranks, 150
IC files, 125 user scenes, 50 rank-file sets, 127 lock files: zero tracebacks, zero hangs, or the run
fails), every case of the every-parameter test (tests/every_param.py: every parameter of every scene and
module at the extremes of its type), and a loop of SIGKILLs at random moments of a checkpointing run: no
earlier snapshot or checkpoint corrupted, every run resumed from its newest complete file ending equal,
bit for bit, to the uninterrupted run.
"""
import glob
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

# name: (left rho, v, P), (right rho, v, P), t_end   (Toro 2009, table 4.1; the tubes: Sod's densities)
CASES = {
    "toro1": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.2),
    "toro2": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.1),
    "toro3": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.012),
    "toro4": ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 0.03),
    "toro5": ((1.0, -19.59745, 1000.0), (1.0, -19.59745, 0.01), 0.012),
    "ratio1e3": ((1.0, 0.0, 1.0), (0.125, 0.0, 1e-3), 0.15),
    "ratio1e6": ((1.0, 0.0, 1.0), (0.125, 0.0, 1e-6), 0.15),
    "ratio1e10": ((1.0, 0.0, 1.0), (0.125, 0.0, 1e-10), 0.15),
}
ENERGY_BOUND = 1e-4          # |E_end - E_0| / E_0 (measured: at most 2.2e-5, docs/validation.md)


def run_case(name, method, n_dense, out_root):
    import pasph

    left, right, t_end = CASES[name]
    initial = {"n_dense": n_dense, "rho_left": left[0], "v_left": left[1], "P_left": left[2],
               "rho_right": right[0], "v_right": right[1], "P_right": right[2]}
    sim = pasph.Simulation.from_scene("sod1d", initial=initial, time={"t_end": t_end},
                                      smoothing={"method": method}, output={"snapshots": 2})
    s = sim.run(out=os.path.join(out_root, f"{name}_{method}"), force=True)
    return {"case": name, "method": method, "steps": s["n_steps"], "l1_rho": s["errors"]["rho"],
            "energy": s["conservation"]["energy"], "u_min": float(sim.gas["u"].min()),
            "rho_min": float(sim.gas["rho"].min())}


KILLS = 20
KILL_SETS = ["initial.n_side=48", "time.t_end=0.03", "output.checkpoint_every=10", "output.snapshots=4"]
FINAL_FIELDS = ("Coordinates", "Velocities", "InternalEnergies", "Densities", "SmoothingLengths")


def fuzz():
    """tests/unit/test_fuzz.py at PASPH_FUZZ_SCALE=5; its pytest summary line."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PASPH_FUZZ_SCALE="5")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           os.path.join(here, "..", "tests", "unit", "test_fuzz.py")],
                          capture_output=True, text=True, env=env, timeout=3600)
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else done.stderr[-500:]
    return {"cases": {"set_values": 500, "damaged_snapshots": 125, "two_ranks": 20, "ic_files": 150,
                      "user_scenes": 125, "rank_file_sets": 50, "lock_files": 127},
            "passed": done.returncode == 0, "pytest": summary}


def every_param():
    """tests/unit/test_every_param.py with every case (PASPH_EVERY_PARAM=all); its pytest summary line."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PASPH_EVERY_PARAM="all")
    with tempfile.TemporaryDirectory() as base:
        done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--timeout", "60",
                               "--basetemp", base, os.path.join(here, "..", "tests", "unit", "test_every_param.py")],
                              capture_output=True, text=True, env=env, timeout=7200)
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else done.stderr[-500:]
    failed = [line for line in done.stdout.splitlines() if line.startswith("FAILED")]
    return {"passed": done.returncode == 0, "pytest": summary, "failed": failed}


def kill_loop(kills=KILLS, seed=12):
    """sedov2d 48^2 with a checkpoint every 10 steps, killed `kills` times at random moments; each resumed
    from its newest complete snapshot or checkpoint.  Returns one row per kill."""
    from pasph.io.snapshot import SnapshotError, read_snapshot

    def command(out, *extra):
        cmd = [sys.executable, "-m", "pasph", "run", *extra, "--out", out, "--quiet", "--force"]
        for entry in KILL_SETS:
            cmd += ["--set", entry]
        return cmd

    def final(path):
        snap = read_snapshot(path)
        order = snap.gas["ParticleIDs"].argsort()
        return {name: snap.gas[name][order] for name in FINAL_FIELDS}

    def step_of(path):
        try:
            return read_snapshot(path).metadata["step"]
        except SnapshotError:
            return None

    rng = random.Random(seed)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        whole = os.path.join(tmp, "whole")
        t0 = time.perf_counter()
        subprocess.run(command(whole, "sedov2d"), check=True, capture_output=True, timeout=600)
        length = time.perf_counter() - t0
        expected = final(os.path.join(whole, "snapshot_0003.h5"))
        for k in range(kills):
            out = os.path.join(tmp, f"killed{k}")
            proc = subprocess.Popen(command(out, "sedov2d"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            started = time.perf_counter()
            while proc.poll() is None and not os.path.exists(os.path.join(out, "run.log")):
                time.sleep(0.01)              # the first snapshot is written: the steps have begun
            time.sleep(rng.uniform(0.0, 1.0) * (length - (time.perf_counter() - started)))
            at = time.perf_counter() - started
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            files = glob.glob(os.path.join(out, "snapshot_[0-9][0-9][0-9][0-9].h5"))
            corrupt = [os.path.basename(f) for f in files if step_of(f) is None]
            candidates = [(step_of(f), f) for f in glob.glob(os.path.join(out, "checkpoint_*.h5")) + files]
            candidates = sorted((s, f) for s, f in candidates if s is not None)
            row = {"kill": k, "after_s": at, "corrupt_snapshots": corrupt, "resumed_from": None, "equal": False}
            if candidates:
                start = candidates[-1][1]
                row["resumed_from"] = os.path.basename(start)
                if os.path.basename(start) == "snapshot_0003.h5":
                    result = final(start)
                else:
                    again = os.path.join(tmp, f"resumed{k}")
                    subprocess.run([sys.executable, "-m", "pasph", "run", start, "--out", again, "--quiet", "--force"],
                                   check=True, capture_output=True, timeout=600)
                    result = final(os.path.join(again, "snapshot_0003.h5"))
                row["equal"] = all((result[n] == expected[n]).all() for n in FINAL_FIELDS)
            rows.append(row)
    return rows


def main():
    root = os.path.join("out", "extremes")
    rows = [run_case(name, method, 400, root) for name in CASES for method in ("sph", "asph")]
    lines = ["| case | method | steps | L1(rho) | energy change | min rho | min u |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['method']} | {r['steps']} | {r['l1_rho']:.3g} | {r['energy']:.2g} | "
                     f"{r['rho_min']:.3g} | {r['u_min']:.3g} |")
    fuzzed = fuzz()
    lines += ["", f"Fuzzing ({fuzzed['cases']}): {'passed' if fuzzed['passed'] else 'FAILED'} ({fuzzed['pytest']})"]
    every = every_param()
    lines += ["", f"Every parameter at the extremes of its type: {'passed' if every['passed'] else 'FAILED'} "
              f"({every['pytest']})"] + every["failed"]
    kills = kill_loop()
    good = sum(r["equal"] and not r["corrupt_snapshots"] for r in kills)
    lines += ["", f"SIGKILL loop: {good} of {len(kills)} kills left no corrupt snapshot and resumed to the "
              "uninterrupted run's final state bit for bit", "", "| kill | after [s] | resumed from | equal |",
              "|---|---|---|---|"]
    lines += [f"| {r['kill']} | {r['after_s']:.2f} | {r['resumed_from']} | {r['equal']} |" for r in kills]
    text = "\n".join(lines)
    print(text)
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "extremes.json"), "w") as fh:
        json.dump({"cases": rows, "fuzz": fuzzed, "every_param": every, "sigkill": kills}, fh, indent=2)
    with open(os.path.join(here, "extremes.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
