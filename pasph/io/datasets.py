"""The snapshot datasets' registry (units, shape and kind of every dataset a snapshot may hold:
`register_field`, `FIELDS`), the format's constants, and the `Snapshot` a reader returns.  The format is
described in `pasph/io/snapshot.py` and docs/snapshot-format.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pasph.core.units import UnitSystem

#: Version of the pasph layout (stored as ``/pasph`` attribute ``format_version``).
FORMAT_VERSION = 1
#: Length of the per-type header arrays (SWIFT's swift_type_count).
NUM_PART_TYPES = 7

#: Fields every particle group must have (gas additionally needs smoothing
#: lengths and internal energies); these are the fields swiftsimio's own
#: writer requires for initial conditions.
REQUIRED_FIELDS: dict[str, tuple[str, ...]] = {
    "default": ("Coordinates", "Velocities", "Masses", "ParticleIDs"),
    "PartType0": (
        "Coordinates",
        "Velocities",
        "Masses",
        "ParticleIDs",
        "SmoothingLengths",
        "InternalEnergies",
    ),
}

_SHAPES = ("scalar", "vector", "tensor")
_KINDS = ("float", "int", "int8")
_PARAM_VALUE_MAX = 4096  # longer values are not mirrored into Parameters


class SnapshotError(Exception):
    """A snapshot that cannot be read: message names the file and the missing/bad item."""


# --------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class FieldSpec:
    """What pasph knows about one particle field.

    Unit exponents are in code mass, length, time, temperature and current.
    For fields whose dimensions depend on the number of spatial dimensions D
    the effective exponents are ``length + length_per_dim * D`` and
    ``a_scale + a_scale_per_dim * D``.

    ``shape`` is ``"scalar"`` (N,), ``"vector"`` (N, D; written as N, 3) or
    ``"tensor"`` (N, D, D).  ``kind`` is the dtype kind: ``"float"`` (any float
    dtype, stored unchanged), ``"int"`` (any integer, widened to int64 or
    uint64 keeping the signedness) or ``"int8"`` (integers/bools stored as int8).
    """

    name: str
    mass: float = 0.0
    length: float = 0.0
    time: float = 0.0
    temperature: float = 0.0
    current: float = 0.0
    a_scale: float = 0.0
    length_per_dim: float = 0.0
    a_scale_per_dim: float = 0.0
    description: str = ""
    kind: str = "float"
    shape: str = "scalar"
    physical: bool = False       # stored physical, not convertible (a value of another epoch)

    def length_exponent(self, dimension: int) -> float:
        """Exponent of code length in a ``dimension``-D run."""
        return float(self.length + self.length_per_dim * dimension)

    def a_exponent(self, dimension: int) -> float:
        """Exponent of the scale factor in a ``dimension``-D run."""
        return float(self.a_scale + self.a_scale_per_dim * dimension)

    def exponents(self, dimension: int) -> dict[str, float]:
        """Base-unit exponents keyed by SWIFT letter (M, L, t, T, I)."""
        return {
            "M": float(self.mass),
            "L": self.length_exponent(dimension),
            "t": float(self.time),
            "T": float(self.temperature),
            "I": float(self.current),
        }

    def conversion_to_cgs(self, units: UnitSystem, dimension: int) -> float:
        """cgs value of one code unit of this field (no cosmological factor)."""
        e = self.exponents(dimension)
        return units.conversion_to_cgs(
            mass=e["M"], length=e["L"], time=e["t"], temperature=e["T"], current=e["I"]
        )


#: Registry: field (dataset) name -> FieldSpec.
FIELDS: dict[str, FieldSpec] = {}


def register_field(
    name: str,
    *,
    mass: float = 0,
    length: float = 0,
    time: float = 0,
    temperature: float = 0,
    a_scale: float = 0,
    description: str = "",
    current: float = 0,
    length_per_dim: float = 0,
    a_scale_per_dim: float = 0,
    kind: str = "float",
    shape: str = "scalar",
    replace: bool = False,
    physical: bool = False,
) -> None:
    """Register a particle field so that it can be written to snapshots.

    Re-registering a name with an identical specification is a no-op; a
    different specification raises ValueError unless ``replace=True``.
    """
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        raise ValueError(f"invalid field name {name!r}")
    if shape not in _SHAPES:
        raise ValueError(f"field {name!r}: shape must be one of {_SHAPES}, got {shape!r}")
    if kind not in _KINDS:
        raise ValueError(f"field {name!r}: kind must be one of {_KINDS}, got {kind!r}")
    numbers = dict(
        mass=mass,
        length=length,
        time=time,
        temperature=temperature,
        current=current,
        a_scale=a_scale,
        length_per_dim=length_per_dim,
        a_scale_per_dim=a_scale_per_dim,
    )
    for key, value in numbers.items():
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"field {name!r}: {key} must be a finite number, got {value!r}")
    spec = FieldSpec(
        name=name,
        description=str(description),
        kind=kind,
        shape=shape,
        physical=bool(physical),
        **{k: float(v) for k, v in numbers.items()},
    )
    old = FIELDS.get(name)
    if old is not None and old != spec and not replace:
        raise ValueError(
            f"field {name!r} is already registered as {old}; pass replace=True to change it"
        )
    FIELDS[name] = spec


# The particle fields' datasets are declared with the fields (pasph/core/fields.py, imported at the end of
# this module); temperatures are derived from u by the scene as a snapshot is written.
register_field("Temperatures", temperature=1, description="Temperatures of the particles")


# --------------------------------------------------------------------------- snapshot
@dataclass
class Snapshot:
    """A snapshot as read by :func:`read_snapshot`.

    Vector fields in ``species`` are (N, D), tensors (N, D, D), scalars (N,).
    """

    dimension: int
    box_size: np.ndarray
    time: float
    scale_factor: float
    units: UnitSystem
    metadata: dict
    species: dict[str, dict[str, np.ndarray]]
    run_name: str = ""
    path: str = ""
    format_version: int = FORMAT_VERSION
    extra: dict = field(default_factory=dict)

    @property
    def gas(self) -> dict[str, np.ndarray]:
        """The ``PartType0`` fields."""
        return self.species["PartType0"]


from pasph.core import fields as _particle_fields  # noqa: E402,F401  (declares the particle fields' datasets)
