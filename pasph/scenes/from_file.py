"""Your own initial conditions: the gas of a SWIFT/GADGET-style HDF5 file (`io/initial_conditions.py`).

`pasph run ics.hdf5 --set time.t_end=...` or a scene file with `[scene] name = "from_file"` and
`initial.file`; the dimension and the box [0, BoxSize) come from the file's Header, the physics (gamma,
viscosity, smoothing, end time, boundaries) from the scene file and --set.  The file's `Units` become
the run's code units (else `units.system`).  A restart needs only the snapshot.
"""
import os

import numpy as np

from ..core.boundaries import KINDS
from ..core.config import ConfigError, Param
from ..core.units import UnitSystem
from ..io.initial_conditions import read_header, read_initial_conditions, read_units
from .base import InitialState, Scene


def boundary_kinds(text, dimension):
    """'periodic' (every dimension) or one kind per dimension separated by commas."""
    kinds = tuple(k.strip() for k in text.split(","))
    if len(kinds) == 1:
        kinds = kinds * dimension
    if len(kinds) != dimension or any(k not in KINDS for k in kinds):
        raise ConfigError("initial.boundaries", f"needs one of {', '.join(KINDS)}, or {dimension} of them "
                          f"separated by commas (got {text!r})")
    return kinds


class FromFile(Scene):
    name = "from_file"
    summary = "your own initial conditions: the gas of a SWIFT/GADGET-style HDF5 file (initial.file)"
    initial = {
        "file": Param(str, "", "HDF5 initial conditions (PartType0 Coordinates, Velocities, Masses, "
                      "InternalEnergy; optional SmoothingLengths, ParticleIDs; Header BoxSize, Dimension)"),
        "boundaries": Param(str, "periodic", "boundary kind for every dimension (periodic, reflecting, open), "
                            "or one per dimension separated by commas"),
    }

    def __init__(self, dimension=1, box=None):
        self.dimension = dimension
        self.box_size = np.ones(dimension) if box is None else np.asarray(box, dtype=float)

    @classmethod
    def for_values(cls, values, dimension=None, box=None):
        """The scene for a configuration: dimension and box from the snapshot of a restart, else the IC file."""
        if dimension is not None:
            return cls(dimension, box)
        path = (values.get("initial") or {}).get("file") if isinstance(values.get("initial"), dict) else None
        if not isinstance(path, str) or not path:
            raise ConfigError("initial.file", "from_file needs initial.file, the HDF5 initial conditions")
        return cls(*read_header(path))

    def particle_count(self, cfg):
        return None              # the file's arrays already exist: reading them is the check

    def box(self, cfg):
        return np.zeros(self.dimension), self.box_size.copy()

    def boundaries(self, cfg):
        return boundary_kinds(cfg.initial.boundaries, self.dimension)

    def validate(self, cfg):
        self.boundaries(cfg)

    def unit_system(self, cfg):
        """The file's Units (a restart takes the snapshot's instead), else units.system."""
        units = read_units(cfg.initial.file) if os.path.isfile(cfg.initial.file) else None
        return units or UnitSystem.from_name(cfg.units.system)

    def initial_conditions(self, cfg):
        return self.initial_part(cfg, 0, 1)

    def initial_part(self, cfg, part, parts):
        """Rows [start, stop) of the file's share `part` of `parts`: only those are read."""
        ic = read_initial_conditions(cfg.initial.file, part, parts)
        if ic.dimension != self.dimension or not np.array_equal(ic.box, self.box_size):
            raise ConfigError("initial.file", f"{cfg.initial.file}: changed since the run was set up")
        return InitialState(pos=ic.pos, vel=ic.vel, mass=ic.mass, u=ic.u, ids=ic.ids, spacing=ic.spacing)
