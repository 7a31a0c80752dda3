"""Every parameter of every built-in scene and physics module at the extremes of its type (issue 26): its
bounds, just outside them, +-1e308, 2^63, NaN and the smallest subnormal for a number; both values and a
string for a flag; every choice, an empty and a huge string for a string. Each case is a `pasph run` of the
scene made small (few particles, a short span, a step budget), with the value under test taking the place of
any small setting it names. It must end with exit 0 or 2 (one `pasph: error:` line), without a traceback,
within CASE_SECONDS; or with exit 3 at the budget's own guard (`time.max_steps: reached`), where the step
count the pre-flight estimated from the first step fell short of what the run took (a cosmological run to
a = 100, whose step shrinks once its gas is shock-heated). The cases come from the schemas, so a new
parameter is covered by construction.

`tests/unit/test_every_param.py` runs a sample of them (a different one each day, PASPH_PARAM_SEED to
repeat one); PASPH_EVERY_PARAM=all (`make bench-extremes`) runs them all."""
import math
import os
import random
import time

from cli_runs import day_seed
from pasph.cli import main
from pasph.core.config import ConfigError, build_schema
from pasph.scenes import SCENES

CASE_SECONDS = 20.0
BUDGET = ["time.max_steps=2000", "output.snapshots=2", "parallel.threads=1"]
# Each scene made small: a run of a second or so (its own checks still hold: a lattice, a blast inside the box).
SMALL = {
    "sod1d": ["initial.n_dense=64", "time.t_end=0.02"],
    "sod2d": ["initial.n_dense=16", "initial.rows_dense=4", "time.t_end=0.01"],
    "sedov2d": ["initial.n_side=12", "time.t_end=0.002"],
    "noh2d": ["initial.n_side=12", "time.t_end=0.02"],
    "noh3d": ["initial.n_side=8", "time.t_end=0.02"],
    "gresho2d": ["initial.n_side=12", "time.t_end=0.02"],
    "plane_wave1d": ["initial.n_per_wavelength=16", "initial.steps=4", "time.t_end=0.3"],
    "plane_wave2d": ["initial.n_per_wavelength=8", "initial.n_cross=4", "initial.steps=4", "time.t_end=0.3"],
    "plane_wave3d": ["initial.n_per_wavelength=8", "initial.n_cross=4", "initial.steps=4", "time.t_end=0.3"],
    "rotational_flow2d": ["initial.n_side=9", "initial.steps=4", "time.t_end=0.05"],
    "vacuum1d": ["initial.n_gas=64", "time.t_end=0.01"],
    "vacuum2d": ["initial.n_gas=16", "initial.rows=4", "time.t_end=0.005"],
    "pancake1d": ["initial.n_side=16", "gravity.mesh=64", "cosmology.a_end=0.04"],
    "pancake2d_tilted": ["initial.n_side=12", "gravity.mesh=16", "cosmology.a_end=0.037"],
    "pancake3d": ["initial.n_side=8", "gravity.mesh=16", "cosmology.a_end=0.037"],
    "kelvin_helmholtz2d": ["initial.n_side=16", "time.t_end=0.01"],
    "hdm2d": ["initial.n_side=16", "gravity.mesh=16", "cosmology.a_end=0.042"],
    "hdm2d_small": ["initial.n_side=16", "gravity.mesh=16", "cosmology.a_end=0.042"],
    "rayleigh_taylor2d": ["initial.n_x=8", "time.t_end=0.02"],
    "cooling_box": ["initial.n_side=6", "time.t_end=0.5"],
    "cosmo3d": ["initial.n_side=8", "gravity.mesh=16", "cosmology.a_end=0.022"],
    "hdm3d": ["initial.n_side=8", "gravity.mesh=16", "cosmology.a_end=0.042"],
}
# from_file needs an IC file (tests/unit/test_fuzz.py fuzzes those); a stored scene is a snapshot's.
NOT_HERE = {"from_file"}
SUBNORMAL = 5e-324


def extremes(param):
    """(label, value) pairs at the extremes of the parameter's type."""
    if param.kind is bool:
        return [("true", True), ("false", False), ("a string", "yes")]
    if param.kind is str:
        return ([(f"choice {c}", c) for c in param.choices]
                + [("empty", ""), ("huge", "x" * 100_000), ("a number", 1)])
    if param.kind not in (int, float):
        return []
    low, high, low_open, high_open = param.bounds
    out = [("1e308", 1e308), ("-1e308", -1e308), ("2^63", 2 ** 63), ("nan", math.nan), ("subnormal", SUBNORMAL)]
    if param.kind is int:
        out += [("low", low + low_open), ("high", high - high_open), ("below", low - 1 + low_open),
                ("above", high + 1 - high_open), ("a float", 0.5)]
    else:
        out += [("low", math.nextafter(low, math.inf) if low_open else low),
                ("high", math.nextafter(high, -math.inf) if high_open else high),
                ("below", low if low_open else math.nextafter(low, -math.inf)),
                ("above", high if high_open else math.nextafter(high, math.inf))]
    return out


def toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return repr(value)


def cases():
    """Every (scene, dotted key, label, value) the schemas give, in a fixed order: each scene's own
    `initial` parameters on it, and the sections of the core and the modules on one scene per code path
    (dimension, smoothing method and physics), where the other scenes of that path repeat them."""
    out, paths = [], set()
    for name in sorted(SCENES):
        if name in NOT_HERE:
            continue
        scene = SCENES[name]()
        schema = build_schema(scene)
        path = (scene.dimension, schema["smoothing"]["method"].default, tuple(sorted(scene.physics)))
        host, _ = path not in paths, paths.add(path)
        for section, entries in schema.items():
            if section == "scene" or (section != "initial" and not host):
                continue
            for key, param in entries.items():
                for label, value in extremes(param):
                    out.append((name, f"{section}.{key}", label, value))
    return out


def chosen(count):
    """All the cases (PASPH_EVERY_PARAM=all), else `count` drawn by the day's seed (or PASPH_PARAM_SEED)."""
    every = cases()
    if os.environ.get("PASPH_EVERY_PARAM") == "all":
        return every
    return random.Random(day_seed()).sample(every, min(count, len(every)))


def case_id(case):
    name, key, label, _ = case
    return f"{name}:{key}={label}"


def run_case(case, out, capsys):
    """Run one case in process: (exit code, stderr, seconds)."""
    name, key, _, value = case
    sets = [s for s in BUDGET + SMALL.get(name, []) if s.split("=")[0] != key]
    args = ["run", name, "--out", str(out), "--quiet"]
    for s in sets + [f"{key}={toml(value)}"]:
        args += ["--set", s]
    start = time.perf_counter()
    code = main(args)
    seconds = time.perf_counter() - start
    return code, capsys.readouterr().err, seconds


def refused_by_schema(case):
    """Whether the parameter's own declaration (type, choices, bounds, check) refuses the value."""
    name, key, _, value = case
    section, field = key.split(".")
    try:
        build_schema(SCENES[name]())[section][field].validate(key, value)
    except ConfigError:
        return True
    return False


def check(case, code, err, seconds):
    """exit 0 or 2 (then one error line), or 3 at the step budget's guard; a value its declaration refuses
    is refused in a line naming its key; no traceback; within CASE_SECONDS."""
    assert "Traceback" not in err, (case_id(case), err[-3000:])
    if refused_by_schema(case):
        assert code == 2 and f"pasph: error: {case[1]}:" in err, (case_id(case), code, err[-3000:])
    budget_spent = code == 3 and "pasph: error: time.max_steps: reached" in err
    assert code in (0, 2) or budget_spent, (case_id(case), code, err[-3000:])
    if code:
        errors = [line for line in err.strip().splitlines() if line.startswith("pasph: error:")]
        assert len(errors) == 1, (case_id(case), err[-3000:])
    assert seconds < CASE_SECONDS, (case_id(case), seconds)
