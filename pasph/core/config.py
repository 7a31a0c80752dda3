"""Scene configuration: a typed schema, TOML files and `--set section.key=value` overrides.

Every value is validated against the schema before anything is written, and
every failure is a ConfigError whose message starts with the offending field
(`hydro.gamma: must be > 1 (got 0.9)`), so the CLI can print one line and exit 2.
"""
import copy
import json
import math
import tomllib
from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any, Callable

from ..physics.viscosity import SWITCHES


class ConfigError(Exception):
    """Bad input; `field` names the scene-file entry at fault."""

    def __init__(self, field_name, message):
        super().__init__(f"{field_name}: {message}" if field_name else message)
        self.field = field_name


@dataclass
class Param:
    """One schema entry: its type, default, allowed choices, and for a number its bounds.

    `bounds` is (low, high) or (low, high, low_open, high_open): every built-in numeric Param has finite
    ones (tests/unit/test_every_param.py), so no value it accepts makes a derived quantity overflow;
    `check` adds a rule the interval cannot say (described by `requirement`)."""
    kind: type
    default: Any
    doc: str = ""
    choices: tuple = ()
    check: Callable[[Any], bool] | None = None
    requirement: str = ""
    length: int | None = None      # for list parameters
    bounds: tuple | None = None

    def __post_init__(self):
        if self.bounds is None:
            return
        bounds = tuple(self.bounds) if isinstance(self.bounds, (tuple, list)) else ()
        numbers = bounds[:2]
        if (len(bounds) not in (2, 4) or not all(isinstance(b, (int, float)) and not isinstance(b, bool)
                                                 and math.isfinite(b) for b in numbers) or numbers[0] > numbers[1]):
            raise ValueError(f"Param bounds must be (low, high) or (low, high, low_open, high_open), finite numbers "
                             f"with low <= high (got {self.bounds!r})")
        self.bounds = (bounds + (False, False))[:4]

    @property
    def rule(self):
        """What a value must be, in words: the interval, and the check's requirement."""
        if self.bounds is None:
            return self.requirement
        low, high, low_open, high_open = self.bounds
        interval = f"in {'(' if low_open else '['}{_shown(low)}, {_shown(high)}{')' if high_open else ']'}"
        return f"{interval}; {self.requirement}" if self.requirement else interval

    def coerce(self, name, value):
        if self.kind is list:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(name, f"must be a list, not {type(value).__name__} {value!r}")
            if self.length is not None and len(value) != self.length:
                raise ConfigError(name, f"must have {self.length} entries, not {len(value)}")
            return [_coerce_scalar(f"{name}[{k}]", type(self.default[0]) if self.default else str, v)
                    for k, v in enumerate(value)]
        return _coerce_scalar(name, self.kind, value)

    def within(self, value):
        """Whether a number (or every number of a list) lies inside the bounds."""
        if self.bounds is None:
            return True
        low, high, low_open, high_open = self.bounds
        return all((low < v if low_open else low <= v) and (v < high if high_open else v <= high)
                   for v in (value if isinstance(value, list) else [value]))

    def validate(self, name, value):
        value = self.coerce(name, value)
        if self.choices:
            items = value if isinstance(value, list) else [value]
            for item in items:
                if item not in self.choices:
                    raise ConfigError(name, f"must be one of {list(self.choices)}, not {item!r}")
        if not self.within(value) or (self.check is not None and not self.check(value)):
            raise ConfigError(name, f"must be {self.rule} (got {value!r})")
        return value


def _shown(bound):
    return str(bound) if isinstance(bound, int) else f"{bound:g}"


def _coerce_scalar(name, kind, value):
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(name, f"must be a number, not {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(name, f"must be finite (got {value!r})")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(name, f"must be an integer, not {type(value).__name__} {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(name, f"must be true or false, not {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(name, f"must be a string, not {type(value).__name__} {value!r}")
        return value
    raise TypeError(kind)


def P(kind, default, doc="", **kw):
    return Param(kind, default, doc, **kw)


SCALE = (1e-20, 1e20)       # a dimensional quantity in code units: far from under- and overflow either way


def pos_float(default, doc="", low=SCALE[0], high=SCALE[1]):
    """A positive number, bounded away from 0 and infinity (by default a code-unit scale)."""
    return Param(float, default, doc, bounds=(low, high))


def nonneg_float(default, doc="", high=SCALE[1]):
    return Param(float, default, doc, bounds=(0.0, high))


def pos_int(default, doc="", high=10 ** 9):
    return Param(int, default, doc, bounds=(1, high))


PER_SIDE = {1: 10 ** 8, 2: 32768, 3: 1024}     # particles per side: ~1e8-1e9 in all, per dimension


def per_side(param, dimension):
    """A particles-per-side count made for another dimension, bounded for `dimension` (PER_SIDE), so that no
    count derived from it overflows before the memory check."""
    return replace(param, bounds=(1, PER_SIDE[dimension]))


def number(default, doc="", low=-SCALE[1], high=SCALE[1], **kw):
    """A float of either sign (a velocity, an offset): bounded both ways."""
    return Param(float, default, doc, bounds=(low, high), **kw)


KERNELS = ("gaussian", "cubic_spline", "wendland_c2", "wendland_c4")
VISCOSITY_SWITCHES = tuple(SWITCHES)          # physics/viscosity.py registers them
SMOOTHING_METHODS = ("sph", "asph")

BASE_SCHEMA = {
    "scene": {
        "name": P(str, "", "built-in scene this file configures"),
    },
    "hydro": {
        "gamma": Param(float, 5.0 / 3.0, "adiabatic index of the ideal gas",
                       bounds=(1.0, 10.0, True, False)),
        "energy_equation": P(str, "compatible", "du/dt form: compatible (P_i/rho_i^2 only) or symmetric "
                             "((P_i/rho_i^2 + P_j/rho_j^2)/2)", choices=("compatible", "symmetric")),
    },
    "kernel": {
        "name": P(str, "cubic_spline", "smoothing kernel", choices=KERNELS),
        "eta": pos_float(1.2348, "resolution: the kernel support is 2 eta (m/rho)^(1/D) for every kernel",
                         low=0.5, high=4.0),
    },
    "smoothing": {
        "method": P(str, "sph", "smoothing scheme", choices=SMOOTHING_METHODS),
        "h_tolerance": Param(float, 1e-6, "relative tolerance of the h-density iteration",
                             bounds=(1e-14, 0.1, False, True)),
        "max_iterations": pos_int(60, "cap on Newton/bisection iterations for h", high=10_000),
        "h_min": nonneg_float(0.0, "lower bound on h (0: none)"),
        "h_max": Param(float, 0.0, "upper bound on h, or on every axis of H (0: none, a periodic box caps it)",
                       bounds=(0.0, SCALE[1]), check=lambda v: v == 0 or v >= SCALE[0],
                       requirement=f"0 (none) or >= {SCALE[0]:g}"),
        "h_evolution": P(str, "evolve_correct", "ASPH: evolve H with the flow only, evolve and correct toward "
                         "the ideal H, or set the ideal H every step", choices=("evolve", "evolve_correct", "ideal")),
        "ideal_weight": Param(float, 0.05, "ASPH evolve_correct: fraction of the way to the ideal H per step",
                              bounds=(0.0, 1.0, True, False)),
        "ideal_every": pos_int(4, "ASPH evolve_correct: correct H toward the ideal H every this many steps, by "
                               "1 - (1 - ideal_weight)^ideal_every (the same relaxation per step; the shape "
                               "estimate, most of ASPH's H upkeep, is computed only on those steps; "
                               "h_evolution = ideal corrects every step)", high=1_000_000),
        "ideal_shape": P(str, "inverse_newton", "ASPH ideal H, its shape estimator: normalised_moment (the "
                         "original step, H psi^-1/2 with psi = sum w^2 eta_hat eta_hat in the particle's frame "
                         "eta = G r), normalised_newton (that psi made isotropic by a Newton step on its own "
                         "response), inverse_newton (the same with psi = sum w eta_hat eta_hat / |eta|^D) or "
                         "real_moment (psi = sum w r_hat r_hat / |r|^D in real space, Owen et al. 1998, H ~ "
                         "psi^-c with c calibrated on stretched lattices)",
                         choices=("normalised_moment", "normalised_newton", "inverse_newton", "real_moment")),
        "vortical_shape": P(str, "round", "ASPH ideal H in shear: the ideal shape blended by the vorticity "
                            "fraction f = |w| / (|w| + c |div v|), c = 1 where the flow expands and 5 where it "
                            "converges (about 1 in shear and rotation, small in collapse), toward a circle "
                            "(round: a sheared arrangement is statistically isotropic, its neighbours replaced), "
                            "toward this estimator's shape, or not at all (same)",
                            choices=("same", "round", "normalised_newton", "inverse_newton", "real_moment")),
        "ideal_average": P(str, "neighbours", "ASPH ideal H: each particle's own shape estimate (none), or its "
                           "mean over the neighbours inside its kernel, the Newton kinds' response averaged first "
                           "(neighbours; normalised_moment, which has no estimate to average, ignores it)",
                           choices=("none", "neighbours")),
        "min_axis_ratio": Param(float, 0.1, "ASPH limiter: smallest axis >= this times the largest",
                                bounds=(1e-3, 1.0)),
        "velocity_gradient": P(str, "sph", "ASPH: velocity gradient evolving H, the SPH estimate or "
                               "linearly corrected", choices=("sph", "corrected")),
        "pair_average": P(str, "kernel", "pair symmetrisation: mean of the two kernels, or the kernel of "
                          "the mean h / G", choices=("kernel", "tensor")),
    },
    "viscosity": {
        "switch": P(str, "monaghan", "artificial-viscosity switch", choices=VISCOSITY_SWITCHES),
        "alpha": Param(float, 1.0, "linear viscosity coefficient", bounds=(0.0, 10.0),
                       check=lambda v: v == 0 or v >= 1e-3,
                       requirement="0 (off) or >= 1e-3 (beta / alpha must stay finite)"),
        "beta": nonneg_float(2.0, "quadratic viscosity coefficient", high=20.0),
        "eps2": pos_float(0.01, "softening of mu_ij, in units of h^2", low=1e-8, high=1.0),
        "length": P(str, "support", "the length h_ij in mu_ij: half the pair's mean support (the same for every "
                    "kernel at equal support), or the kernel's own h (support / 3 for the Gaussian, as Monaghan "
                    "and PySPH write it; the same for the cubic spline; the support for Wendland)",
                    choices=("support", "kernel")),
        "conductivity": nonneg_float(0.0, "artificial conductivity alpha_u (Price 2008); 0 is off", high=10.0),
        "alpha_min": nonneg_float(0.1, "floor of the time-dependent alpha (morris_monaghan, "
                                  "morris_monaghan_balsara, cullen_dehnen)", high=10.0),
        "decay": pos_float(0.1, "decay constant of the time-dependent alpha: tau = h / (decay c) "
                           "(Cullen-Dehnen: h / (2 decay v_sig))", low=1e-4, high=100.0),
        "caustic_steps": pos_float(100.0, "caustic switch: flag a particle whose H axis would collapse "
                                   "within this many timesteps", low=1e-3, high=1e9),
        "caustic_persist": P(bool, False, "caustic switch: a flagged particle stays heated while div v < 0 "
                             "(it is still being compressed), not only while its H is about to invert"),
        "caustic_energy": P(str, "lost", "caustic switch, a pair with no heated member: its viscous heat is "
                            "lost (the paper's switch; summary.json conservation.viscous_loss), given to the "
                            "member whose H is closer to inversion (closer), or it feels no viscosity (inviscid); "
                            "closer and inviscid conserve energy", choices=("lost", "closer", "inviscid")),
    },
    "time": {
        "t_end": pos_float(1.0, "end time (code units)"),
        "courant": Param(float, 0.3, "Courant factor on h / v_signal",
                         bounds=(1e-4, 1.0)),
        "accel_factor": pos_float(0.3, "timestep limit sqrt(h / |a|) factor", low=1e-4, high=100.0),
        "energy_factor": pos_float(0.3, "timestep limit u / |du/dt| factor (cooling gas)", low=1e-4, high=100.0),
        "dt_min": pos_float(1e-12, "smallest timestep allowed, relative to t_end; below it the run stops",
                            low=1e-16, high=0.1),
        "max_steps": pos_int(10_000_000, "stop after this many steps; a run whose first step, held to the end, "
                             "would take more is refused before it starts", high=10 ** 10),
        "stepping": P(str, "global", "global: every particle takes the smallest step; block: each particle "
                      "on a power-of-two bin of the top step by its own limits, only the particles whose step "
                      "ends computed; long-range forces (PM, external gravity) on the top step",
                      choices=("global", "block")),
        "max_bins": Param(int, 12, "block steps: the top step is cut into 2^max_bins ticks and spans at most "
                          "2^(max_bins - 2) of the shortest step at its start (two bins kept for limits that "
                          "shrink)", bounds=(1, 30)),
        "bin_limiter": Param(int, 2, "block steps: a particle's step is at most 2^bin_limiter times its "
                             "neighbours' (Saitoh & Makino 2009; a woken particle ends its step early)",
                             bounds=(1, 10)),
    },
    "neighbours": {
        "skin": nonneg_float(0.2, "Verlet skin: lists are built out to (1 + skin) x support", high=4.0),
        "rebuild_every": Param(int, 0, "also rebuild every N steps (0: only when the skin is used up)",
                               bounds=(0, 10 ** 9)),
    },
    "parallel": {
        "threads": Param(int, 1, "threads per rank for the pair loops (density, forces): 2 on a 2-core "
                         "workstation run on one rank; keep 1 with one rank per core", bounds=(1, 4096)),
        "balance_threshold": Param(float, 1.1, "MPI slabs move to the work quantiles when max/mean work "
                                   "exceeds this (hysteresis; a huge value keeps the slabs still)",
                                   bounds=(1.0, SCALE[1])),
    },
    "units": {
        "system": P(str, "dimensionless", "code units: dimensionless (cgs ones), cgs, astro (Mpc, 1e10 Msun, km/s)",
                    choices=("dimensionless", "cgs", "astro")),
    },
    "output": {
        "snapshots": Param(int, 5, "snapshots evenly spaced in time, the start and the end included",
                           bounds=(2, 100_000)),
        "progress": P(bool, True, "progress bar on rank 0"),
        "checkpoint_every": Param(int, 0, "write DIR/checkpoint_SSSSSSSS.h5 (a restart file) every this many steps, "
                                  "replacing the previous one once complete (0: only when SIGINT or SIGTERM stops "
                                  "the run; block steps: at the next synchronised substep, with long-range forces "
                                  "the top step's end)", bounds=(0, 10 ** 10)),
        "check_ids": P(bool, False, "debug: check every step that no particle was lost or duplicated"),
        "parallel_hdf5": P(str, "auto", "snapshots on N ranks: collective MPI-IO (h5py built with MPI), "
                           "per-rank files joined by a virtual dataset, or auto (collective when available)",
                           choices=("auto", "collective", "per_rank")),
    },
}


# Sections a scene gets only when it declares that physics (Scene.physics): a scene without
# gravity has no [gravity] section, and setting one is an error.  Physics modules add theirs
# (physics/modules.py: physics/gravity.py owns [gravity]).
PHYSICS_SCHEMA = {
    "cosmology": {
        "H0": pos_float(1.0, "Hubble constant in code units"),
        "Omega_m": Param(float, 1.0, "matter density today in units of the critical density (1 with Omega_Lambda "
                         "= 0: Einstein-de Sitter, the paper's tests)", bounds=(1e-3, 1.0)),
        "Omega_Lambda": Param(float, 0.0, "cosmological constant today in units of the critical density; the "
                              "universe is flat: Omega_m + Omega_Lambda = 1 (radiation neglected)",
                              bounds=(0.0, 0.999), check=lambda v: v == 0 or v >= 1e-4,
                              requirement="0 (Einstein-de Sitter) or >= 1e-4"),
        "a_start": pos_float(1.0 / 28.0, "scale factor at the start", low=1e-6, high=100.0),
        "a_end": pos_float(6.0 / 28.0, "scale factor at the end (snapshots are evenly spaced in a)", low=1e-6,
                           high=100.0),
        "max_dlna": pos_float(0.01, "timestep limit on the expansion: d ln a per step", low=1e-6, high=1.0),
        "viscous_hubble_flow": P(bool, True, "the viscosity (and the signal speed) see the physical velocity "
                                 "difference, Hubble flow included; false: the peculiar one alone, as comoving "
                                 "SPH codes of the paper's era did (heats every converging region)"),
    },
}


class Config:
    """Validated configuration: `cfg.hydro.gamma`, `cfg.values` (nested dict)."""

    def __init__(self, schema, values):
        self.schema = schema
        self.values = values

    def __getattr__(self, section):
        values = self.__dict__.get("values", {})
        if section not in values:
            raise AttributeError(section)
        return SimpleNamespace(**values[section])

    def get(self, dotted):
        section, key = dotted.split(".", 1)
        return self.values[section][key]

    def to_dict(self):
        return copy.deepcopy(self.values)


@dataclass(frozen=True)
class Constraint:
    """A rule between parameters, declared beside them and checked with the schema before anything is
    written: `field` is the entry the message names; it applies when the run has every section named in
    `sections`."""
    field: str
    holds: Callable[[Any], bool]
    message: Callable[[Any], str]
    sections: tuple = ()


CONSTRAINTS = [
    Constraint("viscosity.beta", lambda c: c.viscosity.alpha > 0 or c.viscosity.beta == 0,
               lambda c: "must be 0 when viscosity.alpha is 0 (beta scales with alpha)"),
    Constraint("smoothing.h_min", lambda c: c.smoothing.h_max == 0 or c.smoothing.h_min <= c.smoothing.h_max,
               lambda c: f"{c.smoothing.h_min:g} is above smoothing.h_max = {c.smoothing.h_max:g}"),
    Constraint("cosmology.a_end", lambda c: c.cosmology.a_end > c.cosmology.a_start,
               lambda c: f"must be > cosmology.a_start = {c.cosmology.a_start}", sections=("cosmology",)),
    Constraint("cosmology.Omega_Lambda", lambda c: abs(c.cosmology.Omega_m + c.cosmology.Omega_Lambda - 1) <= 1e-9,
               lambda c: f"{c.cosmology.Omega_Lambda:g} with cosmology.Omega_m = {c.cosmology.Omega_m:g} is not "
               "flat: Omega_m + Omega_Lambda must be 1", sections=("cosmology",)),
]


def check_cross_fields(cfg):
    """The declared constraints between parameters (the scene's `validate` adds its own)."""
    for rule in CONSTRAINTS:
        if all(section in cfg.values for section in rule.sections) and not rule.holds(cfg):
            raise ConfigError(rule.field, rule.message(cfg))


def build_schema(scene):
    """The base schema with the scene's defaults applied and its `initial` section added."""
    schema = copy.deepcopy(BASE_SCHEMA)
    for physics in scene.physics:
        if physics in PHYSICS_SCHEMA:
            schema[physics] = copy.deepcopy(PHYSICS_SCHEMA[physics])
    if "cosmology" in scene.physics:
        del schema["time"]["t_end"]        # a comoving run spans cosmology.a_start .. a_end
    for section, entries in scene.defaults.items():
        for key, value in entries.items():
            if isinstance(value, Param):
                schema.setdefault(section, {})[key] = value
            else:
                schema[section][key].default = value
    schema["initial"] = copy.deepcopy(scene.initial)
    schema["scene"]["name"].default = scene.name
    return schema


def parse_toml(text, source):
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("", f"{source}: malformed TOML: {exc}") from None


def parse_set(assignment):
    """`section.key=value` -> (section, key, value); the value is read as TOML, else as a string."""
    if "=" not in assignment:
        raise ConfigError(assignment, "--set needs section.key=value")
    dotted, raw = assignment.split("=", 1)
    dotted = dotted.strip()
    if dotted.count(".") != 1 or not all(dotted.split(".")):
        raise ConfigError(dotted, "--set needs section.key=value (one dot)")
    section, key = dotted.split(".")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, key, value


def resolve(schema, overrides):
    """Validate nested `overrides` against `schema` and return a Config of all values."""
    values = {s: {k: p.default for k, p in entries.items()} for s, entries in schema.items()}
    for section, entries in overrides.items():
        if section not in schema:
            raise ConfigError(section, f"unknown section; valid sections are {sorted(schema)}")
        if not isinstance(entries, dict):
            raise ConfigError(section, "must be a table of key = value entries")
        for key, value in entries.items():
            name = f"{section}.{key}"
            if key not in schema[section]:
                raise ConfigError(name, f"unknown key; valid keys in [{section}] are {sorted(schema[section])}")
            values[section][key] = schema[section][key].validate(name, value)
    return Config(schema, values)


# Parameters added after snapshots existed, with the value that continues such a snapshot's run as it was
# written (a restart from a file whose stored configuration lacks one takes this, not the new default).
WRITTEN_BEFORE = {"smoothing": {"ideal_every": 1, "vortical_shape": "same"}}


def as_written(values):
    """A snapshot's stored parameter values, with WRITTEN_BEFORE filling what its version lacked."""
    out = copy.deepcopy(values)
    for section, entries in WRITTEN_BEFORE.items():
        if isinstance(out.get(section), dict):
            for key, value in entries.items():
                out[section].setdefault(key, value)
    return out


def merge(base, extra):
    """Nested dict merge: values in `extra` win."""
    out = copy.deepcopy(base)
    for section, entries in extra.items():
        if isinstance(entries, dict) and isinstance(out.get(section), dict):
            out[section].update(entries)
        else:
            out[section] = entries
    return out


def toml_value(value):
    """A parameter value as TOML writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def toml_template(scene):
    """A scene file for `scene` with every parameter at its default, each with its meaning as a comment."""
    schema = build_schema(scene)
    values = resolve(schema, {}).values
    lines = [f"# pasph scene file: {scene.name} ({scene.summary})", "# pasph run THIS_FILE.toml; delete what you"
             " do not change", "", "[scene]", f'name = "{scene.name}"']
    for section, entries in schema.items():
        if section == "scene":
            continue
        lines += ["", f"[{section}]"]
        for key, p in entries.items():
            doc = p.doc + (f" (one of {', '.join(p.choices)})" if p.choices else "")
            lines += [f"# {doc}", f"{key} = {toml_value(values[section][key])}"]
    return "\n".join(lines) + "\n"


def schema_table(schema, sections=None):
    """Markdown table of a schema (what `pasph scenes NAME` prints and docs/scene-format.md shows)."""
    rows = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for section, entries in schema.items():
        if sections is not None and section not in sections:
            continue
        for key, p in entries.items():
            default = f'"{p.default}"' if p.kind is str else repr(p.default)
            doc = p.doc
            if p.choices:
                doc += f" (one of {', '.join(p.choices)})"
            if p.rule:
                doc += f"; must be {p.rule}"
            rows.append(f"| `{section}.{key}` | {p.kind.__name__} | {default} | {doc} |")
    return "\n".join(rows)
