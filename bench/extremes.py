"""The extremes suite (issue 12): Toro's tests 1-5 and Sod-type tubes at pressure ratios 1e3, 1e6, 1e10, each
with standard SPH and ASPH, in the periodic two-interface tube of `sod1d` against the exact Riemann solution.
For each: it must run to its end (no non-finite or non-positive state: the health check would stop it),
conserve energy within a stated bound, and its L1(rho) against the exact solution is reported.
`make bench-extremes` runs them at 400 particles per unit length and writes bench/extremes.{md,json};
tests/extremes runs them at 200 with the same bounds.
"""
import json
import os
import sys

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
    s = sim.run(out=os.path.join(out_root, f"{name}_{method}"))
    return {"case": name, "method": method, "steps": s["n_steps"], "l1_rho": s["errors"]["rho"],
            "energy": s["conservation"]["energy"], "u_min": float(sim.gas["u"].min()),
            "rho_min": float(sim.gas["rho"].min())}


def main():
    root = os.path.join("out", "extremes")
    rows = [run_case(name, method, 400, root) for name in CASES for method in ("sph", "asph")]
    lines = ["| case | method | steps | L1(rho) | energy change | min rho | min u |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['method']} | {r['steps']} | {r['l1_rho']:.3g} | {r['energy']:.2g} | "
                     f"{r['rho_min']:.3g} | {r['u_min']:.3g} |")
    text = "\n".join(lines)
    print(text)
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "extremes.json"), "w") as fh:
        json.dump(rows, fh, indent=2)
    with open(os.path.join(here, "extremes.md"), "w") as fh:
        fh.write(text + "\n")


if __name__ == "__main__":
    main()
