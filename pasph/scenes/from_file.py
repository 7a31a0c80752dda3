"""Your own initial conditions: the gas and dark matter of a SWIFT/GADGET-style HDF5 file
(`io/initial_conditions.py`), static or cosmological.

`pasph run ics.hdf5 --set time.t_end=...` or a scene file with `[scene] name = "from_file"` and
`initial.file`; the dimension and the box [0, BoxSize) come from the file's Header, the physics (gamma,
viscosity, smoothing, end time, boundaries) from the scene file and --set.  The file's `Units` become
the run's code units (else `units.system`; a cosmological file, GADGET's kpc, 1e10 Msun and km/s).

What the file holds sets the physics: dark matter (PartType1) brings PM gravity and the `dark_matter`
module; a cosmology in the header (GADGET's Omega0, OmegaLambda, HubbleParam and Time, or SWIFT's
Cosmology group) makes the run comoving, from the file's scale factor to cosmology.a_end (default 1),
with the file's Omega_m, Omega_Lambda and H0 as the [cosmology] defaults: the command line wins over the
header, and the result must agree with the particles (their mean density is Omega_m rho_crit, the gas's
share of it Omega_b / Omega_m, within `DENSITY_TOLERANCE`), or the run is refused in one line.
`initial.cleanup_h_factors` and `initial.cleanup_velocity_factors` undo GADGET's conventions (lengths and
masses per h, velocities / sqrt(a)); `auto` undoes them for a GADGET-style header and not for a SWIFT one.
A restart needs only the snapshot (its particle types, units and parameters).
"""
import math

import numpy as np

from ..core.boundaries import KINDS
from ..core.config import ConfigError, Param
from ..core.units import CM_PER_KM, CM_PER_MPC, UnitSystem
from ..io.initial_conditions import GADGET_UNITS, Conventions, read_initial_conditions, read_layout
from .base import CollisionlessState, InitialState, Scene

DENSITY_TOLERANCE = 0.01     # relative: the particles' mean density and gas fraction against the cosmology


class AutoSwitch(Param):
    """true, false or "auto" (the file's style decides)."""

    def validate(self, name, value):
        if isinstance(value, bool) or value == "auto":
            return value
        raise ConfigError(name, f"must be true, false or \"auto\", not {value!r}")


def boundary_kinds(text, dimension):
    """'periodic' (every dimension) or one kind per dimension separated by commas."""
    kinds = tuple(k.strip() for k in text.split(","))
    if len(kinds) == 1:
        kinds = kinds * dimension
    if len(kinds) != dimension or any(k not in KINDS for k in kinds):
        raise ConfigError("initial.boundaries", f"needs one of {', '.join(KINDS)}, or {dimension} of them "
                          f"separated by commas (got {text!r})")
    return kinds


def hubble_constant(h, units):
    """H0 = 100 h km/s/Mpc in the code units `units`."""
    return 100.0 * h * CM_PER_KM / CM_PER_MPC * units.time_cgs


class FromFile(Scene):
    name = "from_file"
    summary = ("your own initial conditions: the gas and dark matter of a SWIFT/GADGET-style HDF5 file "
               "(initial.file), static or cosmological")
    initial = {
        "file": Param(str, "", "HDF5 initial conditions (PartType0 Coordinates, Velocities, Masses, "
                      "InternalEnergy; optional SmoothingLengths, ParticleIDs; PartType1 dark matter; Header "
                      "BoxSize, Dimension, and a cosmology: GADGET's Time, Omega0, OmegaLambda, HubbleParam or "
                      "SWIFT's Cosmology group)"),
        "boundaries": Param(str, "periodic", "boundary kind for every dimension (periodic, reflecting, open), "
                            "or one per dimension separated by commas"),
        "cleanup_h_factors": AutoSwitch(bool, "auto", "divide lengths, masses and smoothing lengths by h "
                                        "(GADGET's kpc/h and 1e10 Msun/h); auto: for a GADGET-style cosmological "
                                        "header, not for a SWIFT Cosmology group or a static file"),
        "cleanup_velocity_factors": AutoSwitch(bool, "auto", "multiply velocities by sqrt(a) (GADGET stores "
                                               "v_peculiar / sqrt(a)); auto: as cleanup_h_factors"),
    }

    def __init__(self, dimension=1, box=None, physics=("hydro",), layout=None, units=None):
        self.dimension = dimension
        self.box_size = np.ones(dimension) if box is None else np.asarray(box, dtype=float)
        self.physics = tuple(physics)
        self.layout = layout          # a fresh run's FileLayout (None on a restart)
        self.units = units            # a restart's snapshot units
        self.defaults = self.file_defaults() if layout is not None else {}
        if "cosmology" in self.physics and dimension > 1:
            self.figure = "cosmology"       # projected maps and the phase diagram (analysis/plots.py)

    @classmethod
    def for_values(cls, values, snapshot=None):
        """The scene for a configuration: from the snapshot of a restart (its dimension, box, particle types
        and units), else from the IC file."""
        if snapshot is not None:
            physics = ["hydro"]
            if "gravity" in values:
                physics.append("gravity")
            if "cosmology" in values:
                physics.append("cosmology")
            if "PartType1" in snapshot.species:
                physics.append("dark_matter")
            return cls(snapshot.dimension, snapshot.box_size, physics, units=snapshot.units)
        path = (values.get("initial") or {}).get("file") if isinstance(values.get("initial"), dict) else None
        if not isinstance(path, str) or not path:
            raise ConfigError("initial.file", "from_file needs initial.file, the HDF5 initial conditions")
        layout = read_layout(path)
        if "PartType0" not in layout.rows:
            raise ConfigError("initial.file", f"{path}: holds dark matter only (PartType1, no PartType0 gas); "
                              "from_file runs gas, with or without dark matter")
        physics = ["hydro"]
        if "PartType1" in layout.rows or layout.cosmology is not None:
            physics.append("gravity")
        if layout.cosmology is not None:
            physics.append("cosmology")
        if "PartType1" in layout.rows:
            physics.append("dark_matter")
        return cls(layout.dimension, layout.box, physics, layout=layout)

    def file_defaults(self):
        """The [cosmology] defaults the file's header states."""
        c = self.layout.cosmology
        if c is None:
            return {}
        return {"cosmology": {"a_start": c.a, "a_end": 1.0, "Omega_m": c.omega_m, "Omega_Lambda": c.omega_lambda,
                              "H0": hubble_constant(c.h, self.unit_system(None))}}

    def conventions(self, cfg):
        """The GADGET conventions to undo (`Conventions`): the switches, `auto` following the header."""
        c = self.layout.cosmology if self.layout is not None else None
        gadget = c is not None and c.style == "gadget"
        clean_h, clean_v = (gadget if s == "auto" else s for s in (cfg.initial.cleanup_h_factors,
                                                                    cfg.initial.cleanup_velocity_factors))
        if (clean_h or clean_v) and c is None:
            raise ConfigError("initial.cleanup_h_factors" if clean_h else "initial.cleanup_velocity_factors",
                              f"{cfg.initial.file} states no cosmology (no h, no scale factor) to undo")
        return Conventions(h_factor=c.h if clean_h else 1.0, velocity_factor=math.sqrt(c.a) if clean_v else 1.0)

    def particle_count(self, cfg):
        return None              # the file's arrays already exist: reading them is the check

    def box(self, cfg):
        hf = self.conventions(cfg).h_factor if self.layout is not None else 1.0
        return np.zeros(self.dimension), self.box_size / hf

    def boundaries(self, cfg):
        return boundary_kinds(cfg.initial.boundaries, self.dimension)

    def validate(self, cfg):
        kinds = self.boundaries(cfg)
        if "gravity" in self.physics and any(k != "periodic" for k in kinds):
            raise ConfigError("initial.boundaries", f"the file's dark matter or cosmology needs PM gravity, "
                              f"which is periodic (got {cfg.initial.boundaries!r})")
        if self.layout is not None:
            self.conventions(cfg)
        if self.layout is not None and self.layout.cosmology is not None:
            self.check_cosmology(cfg)

    def check_cosmology(self, cfg):
        """The run's cosmology (the header's, or the command line's) against the file: the start, the
        particles' mean density and their gas fraction."""
        c, layout, path = cfg.cosmology, self.layout, cfg.initial.file
        if abs(c.a_start / layout.cosmology.a - 1.0) > 1e-6:
            raise ConfigError("cosmology.a_start", f"{c.a_start:g}, but {path} holds its particles at "
                              f"a = {layout.cosmology.a:.7g}: a_start is the file's")
        conv = self.conventions(cfg)
        units = self.unit_system(cfg)
        volume = float(np.prod(layout.box / conv.h_factor))
        mass = sum(layout.total_mass.values()) / conv.h_factor
        wanted = c.Omega_m * 3.0 * c.H0 ** 2 / (8.0 * math.pi * units.gravitational_constant)
        if abs(mass / volume / wanted - 1.0) > DENSITY_TOLERANCE:
            raise ConfigError("cosmology.Omega_m", f"{path}: the particles' mean density is "
                              f"{mass / volume / wanted:.4g} x Omega_m rho_crit (Omega_m = {c.Omega_m:g}, H0 = "
                              f"{c.H0:.6g} in code units): the header, the units or initial.cleanup_h_factors "
                              "do not describe these particles")
        omega_b = layout.cosmology.omega_b
        if omega_b is not None:
            gas = layout.total_mass["PartType0"] / conv.h_factor / mass
            if abs(gas - omega_b / c.Omega_m) > DENSITY_TOLERANCE * max(omega_b / c.Omega_m, 1e-3):
                raise ConfigError("initial.file", f"{path}: the gas is {gas:.4g} of the mass, but the header's "
                                  f"Omega_b / Omega_m = {omega_b / c.Omega_m:.4g}")

    def unit_system(self, cfg):
        """A restart's snapshot units, else the file's Units, else (cosmological) GADGET's, else units.system."""
        if self.units is not None:
            return self.units
        if self.layout is not None and self.layout.units is not None:
            return self.layout.units
        if self.layout is not None and self.layout.cosmology is not None:
            return GADGET_UNITS
        return UnitSystem.from_name(cfg.units.system)

    def gravitational_constant(self, cfg):
        return self.unit_system(cfg).gravitational_constant

    def initial_conditions(self, cfg):
        return self.initial_part(cfg, 0, 1)

    def initial_part(self, cfg, part, parts):
        """Rows [start, stop) of each particle type's share `part` of `parts`: only those are read."""
        conv = self.conventions(cfg)
        ic = read_initial_conditions(cfg.initial.file, part, parts, conv)
        if ic.dimension != self.dimension or not np.array_equal(ic.box, self.box_size / conv.h_factor):
            raise ConfigError("initial.file", f"{cfg.initial.file}: changed since the run was set up")
        dark = ic.dark_matter
        cold = None if dark is None else CollisionlessState(pos=dark.pos, vel=dark.vel, mass=dark.mass, ids=dark.ids)
        return InitialState(pos=ic.pos, vel=ic.vel, mass=ic.mass, u=ic.u, ids=ic.ids, spacing=ic.spacing,
                            dark_matter=cold)

    def diagnostics(self, cfg, t, p, dark_matter=None):
        """A comoving run's scale factor and redshift at the end."""
        if "cosmology" not in self.physics:
            return {}
        from ..physics.cosmology import make_cosmology

        a = make_cosmology(cfg, self).a(t)
        return {"scale_factor": a, "redshift": 1.0 / a - 1.0}
