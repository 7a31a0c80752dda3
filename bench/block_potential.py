"""What block (hierarchical) timesteps could save at most, measured on global-step runs (`make bench-blocks`).

Each scene runs with the global step.  Before every step this script takes each gas particle's own limit
dt_i (the driver's Courant, acceleration and energy-rate limits, per particle instead of their minimum)
and the top step (the cosmology's d ln a limit and the dark matter's mesh limit, which hold for every
particle), and puts the particle on the power-of-two bin k_i = ceil(log2(top / dt_i)), optionally with
Saitoh & Makino's limiter (no particle more than two bins above any neighbour).  A block scheme updates
particle i 1 / (top 2^-k_i) times per unit time where the global scheme updates it 1 / dt times, so

    gas update ratio = sum over steps of N / sum over steps of sum_i dt / (top 2^-k_i)

is the most a block scheme saves on the per-particle work (density, forces, H upkeep), before its own
overheads.  The substep cadence is the smallest bin's, which is the global step, so the per-step fixed
costs (driver, ghost refreshes, staleness checks, the drift of every particle) do not shrink; gravity
(PM) on the top step would shrink by steps / top steps.  The bound on the whole run is then

    wall_global / (t_hydro / ratio + t_gravity * top_steps / steps + t_rest)

with the three times measured in the same run.  Writes bench/block_potential.json and .md.
"""
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import pasph  # noqa: E402

CASES = (("pancake2d_tilted", []), ("hdm2d", []), ("hdm2d_small", []))
LIMITER_BINS = 2


def particle_limits(d):
    """Each local gas particle's own timestep limit and the top step (every particle's bound)."""
    p, tc, cosmo = d.p, d.cfg.time, d.cosmology
    n = p.n_local
    h_eff = cosmo.physical_length(d.smoothing.smallest_h(p, n), d.t)
    with np.errstate(divide="ignore", invalid="ignore"):
        courant = tc.courant * h_eff / p.vsig[:n]
        accel = np.sqrt((p.acc[:n] ** 2).sum(axis=1))
        accel = np.where(accel > 0, tc.accel_factor * np.sqrt(h_eff / accel), np.inf)
        cooling = np.where(p.dudt[:n] < 0, tc.energy_factor * p.u[:n] / -p.dudt[:n], np.inf)
    top = cosmo.dt_limit(d.t)
    for module in d.modules:
        top = min(top, module.dt_limit(d))
    return np.minimum(np.minimum(np.minimum(courant, accel), cooling), top), top


def limited_bins(k, offsets, neighbours, n):
    """Saitoh-Makino: k_i >= max over neighbours of k_j - LIMITER_BINS (local pairs; ghosts left out)."""
    owners = np.repeat(np.arange(n), np.diff(offsets[: n + 1]))
    local = neighbours < n
    a, b = owners[local], neighbours[local]
    neighbour_max = k.copy()
    np.maximum.at(neighbour_max, a, k[b])
    np.maximum.at(neighbour_max, b, k[a])
    return np.maximum(k, neighbour_max - LIMITER_BINS)


def measure(scene, sets):
    sim = pasph.Simulation.from_scene(scene, sets=sets + ["output.snapshots=2", "output.progress=false"])
    d = sim._driver
    tally = {"global": 0.0, "block": 0.0, "block_limited": 0.0, "top_steps": 0.0, "gravity_s": 0.0,
             "hydro_s": 0.0, "k_max": 0}
    advance, compute_forces = d.advance, d.compute_forces
    gravity = [m for m in d.modules if m.name == "gravity"]

    def timed_forces():
        t0 = time.perf_counter()
        g0 = tally["gravity_s"]
        compute_forces()
        tally["hydro_s"] += time.perf_counter() - t0 - (tally["gravity_s"] - g0)

    for module in gravity:
        accelerations = module.accelerations

        def timed_gravity(s, accelerations=accelerations):
            t0 = time.perf_counter()
            accelerations(s)
            tally["gravity_s"] += time.perf_counter() - t0
        module.accelerations = timed_gravity

    def counted_advance(dt):
        n = d.p.n_local
        dt_i, top = particle_limits(d)
        k = np.ceil(np.log2(top / dt_i)).clip(0)
        tally["k_max"] = max(tally["k_max"], int(k.max()))
        tally["global"] += n
        tally["block"] += float((dt / (top * 2.0 ** -k)).sum())
        k_lim = k if d.nlist.offsets is None else limited_bins(k, d.nlist.offsets, d.nlist.neighbours, n)
        tally["block_limited"] += float((dt / (top * 2.0 ** -k_lim)).sum())
        tally["top_steps"] += dt / top
        advance(dt)

    d.advance, d.compute_forces = counted_advance, timed_forces
    with tempfile.TemporaryDirectory() as out:
        summary = sim.run(out=out)
    wall, steps = summary["wall_s"], summary["n_steps"]
    ratio = tally["global"] / tally["block"]
    ratio_limited = tally["global"] / tally["block_limited"]
    top_steps = max(tally["top_steps"], 1.0)
    rest = wall - tally["hydro_s"] - tally["gravity_s"]

    def bound(r):
        return wall / (tally["hydro_s"] / r + tally["gravity_s"] * top_steps / steps + rest)

    return {"scene": scene, "settings": sets, "n_gas": summary["n_particles"], "steps": steps,
            "top_steps": round(top_steps, 1), "k_max": tally["k_max"], "wall_s": wall,
            "hydro_s": tally["hydro_s"], "gravity_s": tally["gravity_s"], "rest_s": rest,
            "gas_update_ratio": ratio, "gas_update_ratio_limited": ratio_limited,
            "wall_bound": bound(ratio), "wall_bound_limited": bound(ratio_limited)}


def main():
    rows = [measure(scene, sets) for scene, sets in CASES]
    with open(os.path.join(HERE, "block_potential.json"), "w") as fh:
        json.dump(rows, fh, indent=2)
    lines = ["| scene | gas | global steps | top steps | bins | hydro / gravity / rest s | gas update ratio "
             "(limited) | wall-time bound (limited) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['n_gas']} | {r['steps']} | {r['top_steps']:.0f} | {r['k_max'] + 1} | "
                     f"{r['hydro_s']:.1f} / {r['gravity_s']:.1f} / {r['rest_s']:.1f} | "
                     f"{r['gas_update_ratio']:.2f} ({r['gas_update_ratio_limited']:.2f}) | "
                     f"{r['wall_bound']:.2f} ({r['wall_bound_limited']:.2f}) |")
    table = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, "block_potential.md"), "w") as fh:
        fh.write(table)
    print(table)
    if not all(math.isfinite(r["wall_bound"]) for r in rows):
        sys.exit(1)


if __name__ == "__main__":
    main()
