"""`make bench-trade`: speed/accuracy fronts of six scenes, and a check of the settings `pasph advise` picks.

Design (per scene, `DESIGNS`; docs/performance.md explains it):
- a full grid of resolution (3 levels) x method (SPH, ASPH) x kernel (all four: cubic spline, Gaussian,
  Wendland C2 and C4, at the scene's eta), each method at its baseline (`methods`: the scene's switch,
  except that the pancake and the HDM universe run SPH as the project's standard SPH, always-on Monaghan
  viscosity, as `make run` and the tests do);
- one-at-a-time variations from each method's baseline (the scene's kernel) at one resolution
  (`oat_level`): every other viscosity switch, and the neighbour list rebuilt every step
  (`neighbours.rebuild_every=1`) instead of reused within the default skin 0.2;
- block time steps (`time.stepping=block`) as one more one-at-a-time variation of each method's baseline;
  every point keeps its `time_stepping`.
The kinematic plane wave computes SPH and ASPH in one run (one cost, two errors) and has no viscosity or
list reuse to vary.

Each point is one run (one rank, one Numba thread) in a temporary directory, after an untimed warm-up of
the same code path (method, kernel, switch: the Numba compilation), one run at a time; its cost is
summary.json's `wall_s` (CPU time and the load average are kept beside it: the machine is shared) and its
error the scene's judge (`JUDGES`, each reusing pasph.analysis).  Fronts are the Pareto non-dominated
points (min error, min wall time).

Writes bench/trade.json (every point), bench/trade.md (the tables), docs/figures/trade_SCENE.png and the
fronts `pasph advise` reads, pasph/analysis/data/fronts.json.  Then, per scene, it asks advise for one
target error and reruns the advised setting: predicted against measured wall time.  PASPH_TRADE_QUICK=1 is
a few-minute smoke run (small resolutions, the scene's kernel, one variation of each kind) that writes only
bench/trade_quick.json, bench/trade_quick.md, bench/trade_quick_fronts.json and bench/trade_quick_*.png.
Last, per scene, advise is asked for the front's smallest error / 2 and / 1.5, beyond every measured point,
and the setting it extrapolates to is rerun: promised against measured, with advise's ranges
(bench/advise_beyond.{json,md}; `--advise-beyond [SCENE ...]` runs only that, against the shipped fronts;
`--advise-report` judges the stored runs by today's advise).
Arguments: scene names to run only those (their points replace theirs in bench/trade.json; the fronts
file keeps the other scenes' entries), or --report to rebuild the tables, figures, comparisons and fronts
from bench/trade.json without running anything.
"""
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from functools import lru_cache

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):    # one core: the fronts' cost model
    os.environ.setdefault(_name, "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import pasph  # noqa: E402
from pasph.analysis import kelvin_helmholtz as kh  # noqa: E402
from pasph.analysis.fronts import FRONTS_PATH, advise_target, compare_fronts, pareto_front  # noqa: E402
from pasph.analysis.hdm import shock_misclassification  # noqa: E402
from pasph.analysis.pancake import postshock_misfit  # noqa: E402
from pasph.core.config import ConfigError  # noqa: E402
from pasph.core.simulation import SimulationError  # noqa: E402
from pasph.scenes import SCENES  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
QUICK = os.environ.get("PASPH_TRADE_QUICK", "") not in ("", "0")
KERNELS = ("cubic_spline", "gaussian", "wendland_c2", "wendland_c4")
SWITCHES = ("monaghan", "balsara", "morris_monaghan", "cullen_dehnen", "caustic")
REBUILD = "neighbours.rebuild_every=1"
BLOCK = "time.stepping=block"


@dataclass
class Design:
    """One scene's measurements: the resolution key and levels, the kernels (the scene's first), where the
    one-at-a-time variations sit, each method's baseline `--set` options, and what every run (and warm-up)
    adds."""
    resolution: str
    levels: tuple
    quick_levels: tuple
    kernels: tuple
    oat_level: int
    quick_oat_level: int
    methods: dict
    error_label: str
    error_norm: str
    fixed: tuple = ("output.snapshots=2",)
    warmup: tuple = ()
    multiple: int = 1
    kinematic: bool = False


SPH_STANDARD = ("smoothing.method=sph", "viscosity.switch=monaghan")
BOTH = {"sph": ("smoothing.method=sph",), "asph": ("smoothing.method=asph",)}

DESIGNS = {
    "plane_wave2d": Design(
        "initial.n_per_wavelength", (30, 60, 120), (30, 60), ("gaussian", "cubic_spline", "wendland_c2", "wendland_c4"),
        60, 30,
        BOTH, "L1(rho)", "particle-averaged L1 norm of the smoothed density against the exact Zel'dovich "
        "density, in units of the mean density, at a/a_c = 0.975 (summary.json kinematic[-1].errors)",
        fixed=(), warmup=("initial.steps=5",), kinematic=True),
    "sod2d": Design(
        "initial.n_dense", (32, 64, 128), (32, 48), KERNELS, 64, 32, BOTH, "L1(rho)",
        "particle-averaged L1 norm of rho against the exact Riemann solution at t = 0.2 (summary.json "
        "errors.rho)", warmup=("time.t_end=0.01",)),
    "noh2d": Design(
        "initial.n_side", (32, 48, 64), (32, 40), KERNELS, 48, 32, BOTH, "L1(rho)/rho",
        "mean |rho - rho_exact| / mean rho_exact over the region the open box still models (r < r_valid: "
        "Noh2D.comparison_mask), at t = 0.4", fixed=("time.t_end=0.4", "output.snapshots=2"),
        warmup=("time.t_end=0.02",)),
    "kelvin_helmholtz2d": Design(
        "initial.n_side", (24, 32, 48), (16, 20), ("wendland_c4", "cubic_spline", "gaussian", "wendland_c2"), 32, 16,
        BOTH,
        "M misfit [dex]", "mean |log10| ratio of the mode amplitude M(t) (McNally et al. 2012, eqs. "
        "10-13; analysis/kelvin_helmholtz.py) to the pyro 256^2 reference at t = 0.5, 0.6, ..., 1.0 (the growth "
        "phase), dex", fixed=("time.t_end=1.0", "output.snapshots=11"), warmup=("time.t_end=0.02",)),
    "pancake2d_tilted": Design(
        "initial.n_side", (24, 32, 48), (16, 24), KERNELS, 32, 16,
        {"sph": SPH_STANDARD, "asph": ("smoothing.method=asph",)}, "postshock misfit [dex]",
        "mean of the T and rho misfits, mean |log10| ratio to the 1D reference (1024 cells) over the resolved "
        "postshock gas, 1e-3 < |d| < 0.8 x_shock (analysis/pancake.py postshock_misfit), at a/a_c = 1.5",
        warmup=("cosmology.a_end=0.04",)),
    "hdm2d_small": Design(
        "initial.n_side", (64, 96, 128), (64, 96), KERNELS, 64, 64,
        {"sph": SPH_STANDARD + ("viscosity.caustic_persist=false",), "asph": ("smoothing.method=asph",)},
        "misclassified gas", "fraction of the gas whose shock flag (T > 10 T_ad at some time) disagrees with "
        "Zel'dovich shell crossing at its Lagrangian site at z = 0 (analysis/hdm.py shock_misclassification)",
        warmup=("cosmology.a_end=0.045",), multiple=4),
}


# ---- judges: (error of each method the run measured, extra numbers), reusing pasph.analysis; each gets the
# finished Simulation, its summary and its run directory ---------------------------------------------------

def method_of(sim):
    """The method a dynamic run used (its error is that method's)."""
    return sim.config.smoothing.method


def judge_plane_wave(sim, summary, out):
    """Both methods from the one kinematic run: L1(rho) at the last output."""
    last = summary["kinematic"][-1]["errors"]
    return {m: last[m]["rho"] for m in ("sph", "asph")}, {"L1_F_p": {m: last[m]["F_p"] for m in last}}


def judge_sod(sim, summary, out):
    """The run's own L1(rho) against the exact Riemann solution."""
    e = summary["errors"]
    return {method_of(sim): e["rho"]}, {"L1_v": e["v"], "L1_P": e["P"]}


def judge_noh(sim, summary, out):
    """Relative L1(rho) inside the region the finite box still models (as tests/extremes judges it)."""
    scene, cfg, gas = sim.scene, sim.config, sim.gas
    inside = scene.comparison_mask(cfg, gas["pos"])
    exact = scene.reference(cfg, sim.time, gas["pos"][inside])["rho"]
    error = float(np.mean(np.abs(gas["rho"][inside] - exact)) / np.mean(exact))
    return {method_of(sim): error}, dict(summary["diagnostics"])


KH_TIMES = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)       # the growth phase, every snapshot of output.snapshots=11


def judge_kelvin_helmholtz(sim, summary, out):
    """Mean |log10| of the mode amplitude's ratio to the grid reference over the growth phase: a single
    time would reward a noisy M(t) that happens to cross the reference there."""
    series = dict((round(t, 6), m) for t, m in kh.mode_amplitude_series(out))
    misfit = [abs(math.log10(series[t] / kh.reference_amplitude(t))) for t in KH_TIMES]
    return ({method_of(sim): float(np.mean(misfit))},
            {"mode_amplitude": [series[t] for t in KH_TIMES], "times": list(KH_TIMES),
             "ratio_t_end": summary["diagnostics"]["mode_amplitude_ratio"]})


@lru_cache(maxsize=None)
def pancake_reference(a_end, u_i):
    """The 1D reference at a_end (computed once per run of this script: ~20 s)."""
    from pasph.analysis.pancake_reference import run_pancake_reference
    return run_pancake_reference(a_end, n_cells=1024, n_sheets=4096, u_i=u_i)


def judge_pancake(sim, summary, out):
    """The postshock misfit against the 1D reference (T and rho averaged), as tests/regression judges it."""
    scene, cfg, gas = sim.scene, sim.config, sim.gas
    ref = pancake_reference(summary["final_scale_factor"], cfg.initial.T_i * scene.u_per_kelvin(cfg))
    t_misfit, rho_misfit = postshock_misfit(scene.distance(cfg, gas["pos"]), scene.temperature(cfg, gas["u"]),
                                            gas["rho"] / cfg.initial.omega_b, ref, scene.u_per_kelvin(cfg))
    shock = summary["diagnostics"]["shock"]
    return ({method_of(sim): 0.5 * (t_misfit + rho_misfit)},
            {"T_misfit": t_misfit, "rho_misfit": rho_misfit, "x_shock_ref": float(ref["x_shock"]),
             "x_shock": [shock["left"]["x_shock"], shock["right"]["x_shock"]],
             "preshock_heated": shock["preshock_heated"], "width_max": shock["width_max"]})


def judge_hdm(sim, summary, out):
    """The gas shock-heated off the Zel'dovich caustics, or missed on them."""
    gas = sim.gas
    error = shock_misclassification(sim.scene, sim.config, summary["final_scale_factor"], gas["ids"], gas["shocked"])
    return {method_of(sim): error}, {"shocked_fraction": summary["shock_heating"]["shocked_fraction"]}


JUDGES = {"plane_wave2d": judge_plane_wave, "sod2d": judge_sod, "noh2d": judge_noh,
          "kelvin_helmholtz2d": judge_kelvin_helmholtz, "pancake2d_tilted": judge_pancake, "hdm2d_small": judge_hdm}


# ---- the design as runs --------------------------------------------------------------------------------------

def settings(design, method, level, kernel, switch=None, rebuild=False, block=False):
    """The `--set` options of one point: the method's baseline, the resolution, the kernel, and a switch,
    the rebuilt list or block steps where a variation changes them."""
    sets = [f"{design.resolution}={level}", *design.methods[method], f"kernel.name={kernel}", *design.fixed]
    if switch is not None:
        sets = [s for s in sets if not s.startswith("viscosity.switch=")] + [f"viscosity.switch={switch}"]
    return sets + ([REBUILD] if rebuild else []) + ([BLOCK] if block else [])



def plan(scene):
    """[(variation, method, level, kernel, switch or None, rebuild, block)] of one scene: the grid, then the
    one-at-a-time variations of each method's baseline (quick mode: one of each kind)."""
    d = DESIGNS[scene]
    levels = d.quick_levels if QUICK else d.levels
    grid_kernels = d.kernels[:1] if QUICK else d.kernels
    oat_level = d.quick_oat_level if QUICK else d.oat_level
    methods = ("asph",) if d.kinematic else tuple(d.methods)      # a kinematic run measures both at once
    runs = [("grid", m, n, k, None, False, False) for m in methods for k in grid_kernels for n in levels]
    if d.kinematic:
        return runs
    for m in methods:
        switches = [s for s in SWITCHES if s != baseline_switch(scene, m)]
        runs += [("switch", m, oat_level, d.kernels[0], s, False, False) for s in switches[:1 if QUICK else None]]
        runs.append(("neighbours", m, oat_level, d.kernels[0], None, True, False))
        runs.append(("stepping", m, oat_level, d.kernels[0], None, False, True))
    return runs


def baseline_switch(scene, method):
    """The viscosity switch of a method's baseline: its own `--set`, else the scene's default."""
    from pasph.core.config import build_schema
    from pasph.scenes import get_scene

    for s in DESIGNS[scene].methods[method]:
        if s.startswith("viscosity.switch="):
            return s.split("=", 1)[1]
    return build_schema(get_scene(scene))["viscosity"]["switch"].default


# ---- measuring -----------------------------------------------------------------------------------------------

def run_once(scene, sets, judge=None):
    """One run in a temporary directory, judged there by `judge` if given: (summary, CPU seconds of the
    run, the judge's (errors, extra) or None)."""
    sim = pasph.Simulation.from_scene(scene, sets=list(sets) + ["output.progress=false"])
    with tempfile.TemporaryDirectory() as out:
        cpu = time.process_time()
        summary = sim.run(out=out)
        cpu = time.process_time() - cpu
        return summary, cpu, judge(sim, summary, out) if judge else None


def measure(scene, sets):
    """One judged run: (errors per method, extra numbers, summary, CPU seconds)."""
    summary, cpu, (errors, extra) = run_once(scene, sets, JUDGES[scene])
    return errors, extra, summary, cpu


WARMED = set()


def warm_up(scene, method, kernel, switch, block=False):
    """An untimed short run of this code path (Numba compiles each kernel's signature once per process)."""
    key = (scene, method, kernel, switch, block)
    if key in WARMED:
        return
    d = DESIGNS[scene]
    levels = d.quick_levels if QUICK else d.levels
    run_once(scene, settings(d, method, levels[0], kernel, switch, block=block) + list(d.warmup))
    WARMED.add(key)


def run_points(scene, variation, method, level, kernel, switch, rebuild, block):
    """The point(s) of one planned run (two for the kinematic scene: one per method, one shared cost)."""
    d = DESIGNS[scene]
    sets = settings(d, method, level, kernel, switch, rebuild, block)
    upkeep = "rebuilt at each output" if d.kinematic else "rebuilt every step" if rebuild else "skin 0.2"
    base = {"scene": scene, "variation": variation, "kernel": kernel, "resolution": level, "neighbours": upkeep,
            "time_stepping": "block" if block else "global"}
    try:
        warm_up(scene, method, kernel, switch, block)
        errors, extra, summary, cpu = measure(scene, sets)
    except (ConfigError, SimulationError) as exc:
        return [dict(base, method=method, sets=sets, switch=switch, failed=str(exc), wall_s=None, error=None)]
    points = []
    for m, error in errors.items():
        own = settings(d, m, level, kernel, switch, rebuild, block)
        finite = error is not None and math.isfinite(error)
        points.append(dict(base, method=m, sets=own, **({} if finite else {"failed": "no finite error"}),
                           switch=None if d.kinematic else summary["viscosity_switch"],
                           wall_s=summary["wall_s"], cpu_s=cpu, load=os.getloadavg()[0],
                           n_particles=summary["n_particles"], n_steps=summary["n_steps"],
                           rebuilds=summary.get("neighbour_list_rebuilds"), error=error if finite else None,
                           extra=extra))
    return points


# ---- fronts --------------------------------------------------------------------------------------------------

def family_key(point):
    """The settings of a point less its resolution: the points of one family differ only there."""
    prefix = DESIGNS[point["scene"]].resolution + "="
    return tuple(s for s in point["sets"] if not s.startswith(prefix))


def families(points):
    """{family key: {"resolution", "wall_s", "error"}} over the measured points, by resolution."""
    out = {}
    for p in sorted((p for p in points if p.get("error") is not None), key=lambda p: p["resolution"]):
        f = out.setdefault(family_key(p), {"resolution": [], "wall_s": [], "error": []})
        f["resolution"].append(p["resolution"])
        f["wall_s"].append(p["wall_s"])
        f["error"].append(p["error"])
    return out


def rounded(x):
    """Four significant digits: what a single timing on a shared machine, or an error norm, can claim."""
    return x if isinstance(x, int) else float(f"{x:.4g}")


def fronts_entry(scene, points):
    """The scene's entry of the fronts file: the error norm, the resolution key, and the non-dominated
    points with their families (what `pasph advise` needs, nothing more)."""
    d = DESIGNS[scene]
    fam = {k: {name: [rounded(x) for x in values] for name, values in f.items()} for k, f in families(points).items()}
    keep = ("sets", "method", "kernel", "switch", "neighbours", "time_stepping", "resolution")
    front = [dict({k: p[k] for k in keep}, wall_s=rounded(p["wall_s"]), cpu_s=rounded(p["cpu_s"]),
                  error=rounded(p["error"]), family=fam[family_key(p)]) for p in pareto_front(points)]
    return {"error_label": d.error_label, "error_norm": d.error_norm, "resolution": d.resolution,
            "resolution_multiple": d.multiple, "front": front}


def dominated_share(a, b, cost):
    """The fraction of front `b`'s points that some point of front `a` dominates."""
    def beats(p, q):
        return p[cost] <= q[cost] and p["error"] <= q["error"] and (p[cost], p["error"]) != (q[cost], q["error"])
    return sum(any(beats(p, q) for p in a) for q in b) / len(b) if b else None


def method_comparison(points, cost="wall_s"):
    """ASPH against SPH on their own fronts, cost `cost`: compare_fronts' ratios (SPH / ASPH: above 1,
    ASPH is better) and the share of each front the other dominates."""
    sph = pareto_front([p for p in points if p["method"] == "sph"], cost=cost)
    asph = pareto_front([p for p in points if p["method"] == "asph"], cost=cost)
    out = compare_fronts(asph, sph, cost=cost)
    out.update({"sph_front": len(sph), "asph_front": len(asph),
                "sph_dominated_by_asph": dominated_share(asph, sph, cost),
                "asph_dominated_by_sph": dominated_share(sph, asph, cost),
                "sph_cost_range": [sph[0][cost], sph[-1][cost]] if sph else None,
                "asph_cost_range": [asph[0][cost], asph[-1][cost]] if asph else None,
                "sph_best_error": sph[-1]["error"] if sph else None,
                "asph_best_error": asph[-1]["error"] if asph else None})
    return out


def advise_check(scene, entry):
    """Ask advise for the error of the front's middle point, rerun what it picks: predicted against measured
    wall time (the cost should reproduce within 20%; nothing asserts it)."""
    front = entry["front"]
    target = front[len(front) // 2]["error"]
    advice = advise_target(entry, target)
    p = advice.point
    row = {"scene": scene, "target": target, "sets": advice.sets, "predicted_wall_s": advice.wall_s,
           "predicted_error": advice.error}
    try:
        errors, _, summary, cpu = measure(scene, advice.sets)
    except (ConfigError, SimulationError) as exc:
        return dict(row, failed=str(exc))
    wall = summary["wall_s"]
    return dict(row, measured_wall_s=wall, measured_error=errors[p["method"]], ratio=wall / advice.wall_s,
                within_20_percent=abs(wall / advice.wall_s - 1.0) <= 0.2, predicted_cpu_s=p["cpu_s"],
                measured_cpu_s=cpu, cpu_ratio=cpu / p["cpu_s"])


BEYOND = (2.0, 1.5)     # targets: the front's smallest error over these
ERROR_SLACK = 1e-9      # an error measured at the top of its range (rate 0: the finest level's) is inside it


def placed(x, bounds, slack=0.0):
    """Where a measurement falls against a stated range: "yes" inside, "below" or "ABOVE"."""
    low, high = bounds
    return "yes" if low * (1 - slack) <= x <= high * (1 + slack) else "below" if x < low else "ABOVE"


def judged(row, advice):
    """`row` with advice's promise (value and range, error and wall time) and where its measurements fall."""
    row = dict(row, promised_error=advice.error, error_range=advice.error_range, promised_wall_s=advice.wall_s,
               wall_range=advice.wall_range)
    if "measured_error" in row:
        row.update(error_within=placed(row["measured_error"], advice.error_range, ERROR_SLACK) == "yes",
                   wall_within=placed(row["measured_wall_s"], advice.wall_range) == "yes")
    return row


def advise_beyond(scene, entry, factor):
    """advise asked for the front's smallest error / factor, beyond every measured point, then the setting it
    extrapolates to rerun (after an untimed run of the same code path at the family's coarsest level):
    promised error and wall time, with advise's stated ranges, against measured."""
    target = min(p["error"] for p in entry["front"]) / factor
    advice = advise_target(entry, target, SCENES[scene].dimension + 1)
    row = {"scene": scene, "factor": factor, "target": target}
    if advice is None or advice.extrapolated is None:
        return dict(row, failed="advise does not extrapolate to it" if advice is None else "met by a measured point")
    s = advice.extrapolated
    row = judged(dict(row, sets=advice.sets, n=advice.n, n_ref=s.n_ref), advice)
    coarse = [x if not x.startswith(entry["resolution"] + "=") else f"{entry['resolution']}={s.levels[0]}"
              for x in advice.sets]
    try:
        run_once(scene, coarse)
        errors, _, summary, cpu = measure(scene, advice.sets)
    except (ConfigError, SimulationError) as exc:
        return dict(row, failed=str(exc))
    error = errors[advice.point["method"]]
    return judged(dict(row, measured_error=error, measured_wall_s=summary["wall_s"], cpu_s=cpu,
                       load=os.getloadavg()[0], target_met=bool(error <= target)), advice)


def advise_beyond_report(rows):
    """bench/advise_beyond.md: promised against measured, each with advise's range."""
    lines = ["| scene | target | advised | promised error (range) | measured error | in range | target met | "
             "promised wall [s] (range) | measured wall [s] | in range | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        target = f"{r['target']:.3g} (best / {r['factor']:g})"
        if r.get("failed") and "measured_error" not in r:
            lines.append(f"| {r['scene']} | {target} | {r.get('failed')} | | | | | | | | |")
            continue
        e, w = r["error_range"], r["wall_range"]
        lines.append(f"| {r['scene']} | {target} | n = {r['n']} ({r['n'] / r['n_ref']:.2g}x the finest) | "
                     f"{r['promised_error']:.3g} ({e[0]:.3g}-{e[1]:.3g}) | {r['measured_error']:.3g} | "
                     f"{placed(r['measured_error'], e, ERROR_SLACK)} | "
                     f"{'yes' if r['measured_error'] <= r['target'] else 'no'} | "
                     f"{r['promised_wall_s']:.3g} ({w[0]:.3g}-{w[1]:.3g}) | {r['measured_wall_s']:.3g} | "
                     f"{placed(r['measured_wall_s'], w)} | {r['load']:.1f} |")
    return "\n".join(lines) + "\n"


def rejudge_beyond(rows):
    """The stored rows' promises recomputed by today's advise (its ranges), against their measurements."""
    fronts = read_json(FRONTS_PATH, {"scenes": {}})
    out = []
    for r in rows:
        entry = fronts["scenes"].get(r["scene"])
        advice = advise_target(entry, r["target"], SCENES[r["scene"]].dimension + 1) if entry else None
        if "measured_error" not in r or advice is None or advice.sets != r["sets"]:
            out.append(r if "measured_error" not in r else dict(r, stale="today's advise picks another setting"))
            continue
        out.append(judged(r, advice))
    return out


def run_advise_beyond(scenes):
    """The beyond-range check of `scenes` against the shipped fronts: their rows of bench/advise_beyond.{json,md}
    replaced, the other scenes' kept."""
    fronts = read_json(FRONTS_PATH, {"scenes": {}})
    unknown = [s for s in scenes if s not in fronts["scenes"]]
    if unknown:
        sys.exit(f"no fronts for {unknown}: the fronts cover {list(fronts['scenes'])}")
    stored = read_json(os.path.join(HERE, "advise_beyond.json"), {"checks": []})
    rows = [r for r in stored["checks"] if r["scene"] not in scenes]
    for factor in BEYOND:
        for scene in scenes:
            if scene in fronts["scenes"]:
                rows.append(advise_beyond(scene, fronts["scenes"][scene], factor))
                print(rows[-1], flush=True)
    with open(os.path.join(HERE, "advise_beyond.json"), "w") as fh:
        json.dump({"meta": meta(), "fronts": fronts.get("measured"), "checks": rows}, fh, indent=1)
    text = advise_beyond_report(rows)
    with open(os.path.join(HERE, "advise_beyond.md"), "w") as fh:
        fh.write(text)
    print(text)


# ---- output --------------------------------------------------------------------------------------------------

COLOURS = {"sph": "tab:blue", "asph": "tab:red"}
MARKERS = {"grid": "o", "switch": "^", "neighbours": "x", "stepping": "s"}


def plot_scene(scene, points, path):
    """Error against wall time, log-log: every point (colour: method, marker: what varied), each method's
    front (thin) and the overall front (dashed)."""
    ok = [p for p in points if p.get("error") is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for p in ok:
        colour, marker = COLOURS[p["method"]], MARKERS[p["variation"]]
        style = {"c": colour} if marker == "x" else {"facecolors": colour if p["variation"] == "grid" else "none",
                                                     "edgecolors": colour}
        ax.scatter(p["wall_s"], p["error"], marker=marker, s=30, linewidths=1, **style)
    for m, colour in COLOURS.items():
        f = pareto_front([p for p in ok if p["method"] == m])
        ax.plot([p["wall_s"] for p in f], [p["error"] for p in f], color=colour, lw=1, label=f"{m.upper()} front")
    f = pareto_front(ok)
    ax.plot([p["wall_s"] for p in f], [p["error"] for p in f], "k--", lw=1.2, label="overall front")
    for p in f:
        ax.annotate(str(p["resolution"]), (p["wall_s"], p["error"]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    for variation, marker in MARKERS.items():
        ax.scatter([], [], marker=marker, color="grey", label={"grid": "grid (resolution x kernel)",
                   "switch": "other switch", "neighbours": "list rebuilt every step",
                   "stepping": "block time steps"}[variation])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time [s] (one rank)")
    ax.set_ylabel(DESIGNS[scene].error_label)
    ax.set_title(f"{scene}: error against cost (front points labelled with {DESIGNS[scene].resolution.split('.')[1]})",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fmt(x, spec=".3g"):
    """A table cell: x formatted, or '-' for a missing value."""
    return "-" if x is None else format(x, spec)


def ratio_text(r):
    """A compare_fronts ratio as text: mean (min-max) over its range, or the bound the fronts' ends give."""
    if r is None:
        return "-"
    if "lower_bound" in r:
        return f"> {r['lower_bound']:.2f} (no common error: SPH's best is worse than ASPH's worst)"
    if "upper_bound" in r:
        return f"< {r['upper_bound']:.2f} (no common error: ASPH's best is worse than SPH's worst)"
    return f"{r['geometric_mean']:.2f} ({r['min']:.2f}-{r['max']:.2f}) over {r['range'][0]:.3g}-{r['range'][1]:.3g}"


def comparison_table(comparisons, cost):
    """ASPH against SPH, one row per scene, on fronts of cost `cost`."""
    lines = [f"| scene | front points SPH / ASPH | error SPH / ASPH at equal {cost} (range, over {cost}) | "
             f"{cost} SPH / ASPH at equal error (range, over error) | SPH front dominated by ASPH | ASPH front "
             "dominated by SPH | best error SPH / ASPH |", "|---|---|---|---|---|---|---|"]
    for scene, c in comparisons.items():
        lines.append(f"| {scene} | {c['sph_front']} / {c['asph_front']} | {ratio_text(c['error_ratio_at_equal_cost'])} | "
                     f"{ratio_text(c['cost_ratio_at_equal_error'])} | {fmt(c['sph_dominated_by_asph'], '.0%')} | "
                     f"{fmt(c['asph_dominated_by_sph'], '.0%')} | {fmt(c['sph_best_error'])} / "
                     f"{fmt(c['asph_best_error'])} |")
    return lines


def markdown(points, comparisons, cpu_comparisons, checks):
    """bench/trade.md: per scene its front, then ASPH against SPH (wall and CPU time), the advise check and
    every point."""
    lines = []
    for scene in [s for s in DESIGNS if any(p["scene"] == s for p in points)]:
        mine = [p for p in points if p["scene"] == scene]
        d = DESIGNS[scene]
        lines += [f"### {scene}: {d.error_label}", "", f"Error norm: {d.error_norm}.", "",
                  f"| method | kernel | switch | neighbours | stepping | {d.resolution} | particles | steps | wall [s] | "
                  "CPU [s] | error | varied |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for p in pareto_front(mine):
            lines.append(f"| {p['method']} | {p['kernel']} | {p['switch'] or '-'} | {p['neighbours']} | "
                         f"{p['time_stepping']} | {p['resolution']} | {p['n_particles']} | {p['n_steps']} | "
                         f"{p['wall_s']:.2f} | {p['cpu_s']:.2f} | {p['error']:.3g} | {p['variation']} |")
        lines.append("")
    lines += ["### ASPH against SPH, along each method's own front (wall time)", ""]
    lines += comparison_table(comparisons, "wall_s")
    lines += ["", "### The same on CPU time (less sensitive to the shared machine's load)", ""]
    lines += comparison_table(cpu_comparisons, "cpu_s")
    lines += ["", "### `pasph advise` against a rerun", "",
              "| scene | target | advised setting | predicted wall [s] | measured wall [s] | measured / predicted | "
              "within 20% | CPU measured / predicted | predicted / measured error |",
              "|---|---|---|---|---|---|---|---|---|"]
    for c in checks:
        lines.append(f"| {c['scene']} | {c['target']:.3g} | {' '.join(c['sets'])} | {c['predicted_wall_s']:.2f} | "
                     f"{fmt(c.get('measured_wall_s'), '.2f')} | {fmt(c.get('ratio'), '.2f')} | "
                     f"{c.get('within_20_percent', c.get('failed'))} | {fmt(c.get('cpu_ratio'), '.2f')} | "
                     f"{c['predicted_error']:.3g} / {fmt(c.get('measured_error'))} |")
    lines += ["", "### Every point", "", "| scene | method | varied | kernel | switch | neighbours | stepping | resolution | "
              "wall [s] | CPU [s] | load | error |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in points:
        lines.append(f"| {p['scene']} | {p['method']} | {p['variation']} | {p['kernel']} | {p['switch'] or '-'} | "
                     f"{p['neighbours']} | {p.get('time_stepping', 'global')} | {p['resolution']} | "
                     f"{fmt(p['wall_s'], '.2f')} | {fmt(p.get('cpu_s'), '.2f')} | "
                     f"{fmt(p.get('load'), '.1f')} | {fmt(p['error']) if not p.get('failed') else 'failed: ' + p['failed']} |")
    return "\n".join(lines) + "\n"


def outputs():
    """Where this mode writes: (trade.json, trade.md, fronts file, figure path pattern)."""
    if QUICK:
        return (os.path.join(HERE, "trade_quick.json"), os.path.join(HERE, "trade_quick.md"),
                os.path.join(HERE, "trade_quick_fronts.json"), os.path.join(HERE, "trade_quick_{}.png"))
    return (os.path.join(HERE, "trade.json"), os.path.join(HERE, "trade.md"), FRONTS_PATH,
            os.path.join(ROOT, "docs", "figures", "trade_{}.png"))


def read_json(path, empty):
    """A previous output to merge into (a run of some scenes keeps the others'), or `empty`."""
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, json.JSONDecodeError):
        return empty


def meta():
    """When, where and on which code the points were measured."""
    try:
        commit = subprocess.run(["git", "-C", ROOT, "describe", "--always", "--dirty"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()}, {os.cpu_count()} cores (shared)",
            "python": sys.version.split()[0], "commit": commit, "quick": QUICK,
            "cost": "summary.json wall_s: one rank, one Numba thread, after a warm-up of the same code path"}


def measure_scene(scene):
    """Every planned point of one scene, each printed as it is measured."""
    points = []
    for run in plan(scene):
        for p in run_points(scene, *run):
            points.append(p)
            print(f"{scene} {p['method']} {run[0]} {p['kernel']} {p['switch']} {p['neighbours']} "
                  f"{p['resolution']}: wall {fmt(p['wall_s'], '.2f')} s, error {fmt(p['error'])}"
                  f"{' FAILED ' + p['failed'] if p.get('failed') else ''}", flush=True)
    return points


def fronts_text(fronts):
    """The fronts file as JSON with one front point per line: compact, and a re-measurement diffs point by
    point."""
    scenes = []
    for name, entry in fronts["scenes"].items():
        head = json.dumps({k: v for k, v in entry.items() if k != "front"})[:-1]
        points = ",\n".join("   " + json.dumps(p) for p in entry["front"])
        scenes.append(f'  {json.dumps(name)}: {head}, "front": [\n{points}]}}')
    return (f'{{"measured": {json.dumps(fronts["measured"])},\n "scenes": {{\n' + ",\n".join(scenes) + "}}\n")


def main():
    args = sys.argv[1:]
    if args[:1] == ["--advise-beyond"]:
        run_advise_beyond(args[1:] or list(DESIGNS))
        return
    if args == ["--advise-report"]:           # the stored beyond-range runs judged by today's advise
        stored = read_json(os.path.join(HERE, "advise_beyond.json"), {"checks": []})
        rows = rejudge_beyond(stored["checks"])
        with open(os.path.join(HERE, "advise_beyond.json"), "w") as fh:
            json.dump(dict(stored, checks=rows), fh, indent=1)
        text = advise_beyond_report(rows)
        with open(os.path.join(HERE, "advise_beyond.md"), "w") as fh:
            fh.write(text)
        print(text)
        return
    report_only = args == ["--report"]
    scenes = [] if report_only else args or list(DESIGNS)
    unknown = [s for s in scenes if s not in DESIGNS]
    if unknown:
        sys.exit(f"unknown scene(s) {unknown}; the design covers {list(DESIGNS)} (or --report)")
    json_path, md_path, fronts_path, figure = outputs()
    started = meta()            # the code that measures: the commit at the start
    data = read_json(json_path, {"points": [], "advise_check": []})
    points = [p for p in data["points"] if p["scene"] not in scenes]
    checks = [c for c in data.get("advise_check", []) if c["scene"] not in scenes]
    for scene in scenes:
        mine = measure_scene(scene)
        points += mine
        checks.append(advise_check(scene, fronts_entry(scene, mine)))     # minutes after its prediction
        print(checks[-1], flush=True)
        with open(json_path, "w") as fh:      # kept as it goes: the report can be rebuilt (--report) from any point on
            json.dump(dict(data, meta=started, points=points, advise_check=checks), fh, indent=1)
    present = [s for s in DESIGNS if any(p["scene"] == s for p in points)]
    fronts = read_json(fronts_path, {"scenes": {}})      # a scene measured before keeps its entry
    fronts["measured"] = data.get("meta", started) if report_only else started
    for scene in present:
        mine = [p for p in points if p["scene"] == scene]
        fronts["scenes"][scene] = fronts_entry(scene, mine)
        plot_scene(scene, mine, figure.format(scene))
    fronts["scenes"] = {s: fronts["scenes"][s] for s in DESIGNS if s in fronts["scenes"]}
    judged = {s: [p for p in points if p["scene"] == s and p.get("error") is not None] for s in present}
    comparisons = {s: method_comparison(judged[s]) for s in present}
    cpu_comparisons = {s: method_comparison(judged[s], "cpu_s") for s in present}
    with open(json_path, "w") as fh:
        json.dump({"meta": fronts["measured"], "design": {s: vars(DESIGNS[s]) for s in DESIGNS}, "points": points,
                   "comparison": comparisons, "comparison_cpu": cpu_comparisons, "advise_check": checks}, fh,
                  indent=1)
    with open(fronts_path, "w") as fh:
        fh.write(fronts_text(fronts))
    text = markdown(points, comparisons, cpu_comparisons, checks)
    with open(md_path, "w") as fh:
        fh.write(text)
    print(text)
    if scenes and not QUICK:
        run_advise_beyond(scenes)          # with the fronts just written


if __name__ == "__main__":
    main()
