"""One declaration per particle field (issue 24): its name in the particle store, components per dimension,
dtype, snapshot dataset with units and a-scale exponent, whether ghosts copy it, how a restart reads it,
the check a restart makes of it, whether a run carries it only when it reads it, and what owns it.

The particle store (`core/particles.py`), the ghost refreshes, the snapshot datasets a run writes and a
restart reads, the restart checks (`core/preflight.py`) and the table of docs/snapshot-format.md
(`docs_table`, tested) are derived from here.  The core, the schemes and the viscosity declare theirs
below; a physics module declares its own with `declare` where it is defined (`physics/shock_heating.py`).
"""
from dataclasses import dataclass, field

import numpy as np

from ..io.datasets import register_field

SHAPES = {"scalar": lambda D: (), "vector": lambda D: (D,), "tensor": lambda D: (D, D)}
KINDS = {np.float64: "float", np.int64: "int", np.int8: "int8"}


@dataclass(frozen=True)
class Field:
    """A particle field.  `dataset` "" is never written; `units` are `register_field`'s exponents;
    `restart` "optional": a snapshot may lack it (zeros, or what the run derives); `check` "finite" or
    "positive": a restart refuses other values; `optional`: carried only by runs that read it; `fixed`: set at
    the start and never changed, so that a ghost copies it when it is made (at a list build) and no pass
    refreshes it."""
    name: str
    dataset: str = ""
    shape: str = "scalar"
    dtype: type = np.float64
    units: dict = field(default_factory=dict)
    description: str = ""
    ghost: bool = False
    restart: str = "required"
    check: str = ""
    optional: bool = False
    owner: str = "core"
    physical: bool = False
    fixed: bool = False

    def trailing_shape(self, dim):
        return SHAPES[self.shape](dim)


# name -> Field, in declaration order
FIELDS = {}
# name -> (trailing shape as a function of D, dtype): what the particle store allocates
STORE_FIELDS = {}
# the names of the fields a run carries only when it reads them
OPTIONAL_FIELDS = set()


def declare(*fields):
    """Register particle fields; a field with a dataset is registered for snapshots too."""
    for f in fields:
        if f.shape not in SHAPES or f.dtype not in KINDS:
            raise ValueError(f"field {f.name!r}: shape {f.shape!r} or dtype {f.dtype!r} is not one a store holds")
        if f.name in FIELDS and FIELDS[f.name] != f:
            raise ValueError(f"field {f.name!r} is declared already, as {FIELDS[f.name]}")
        FIELDS[f.name] = f
        STORE_FIELDS[f.name] = (SHAPES[f.shape], f.dtype)
        if f.optional:
            OPTIONAL_FIELDS.add(f.name)
        if f.dataset:
            register_field(f.dataset, kind=KINDS[f.dtype], shape=f.shape, description=f.description,
                           physical=f.physical, **f.units)


def dataset(name):
    """The snapshot dataset of field `name`."""
    return FIELDS[name].dataset


def field_of(dataset_name):
    """The field whose snapshot dataset is `dataset_name`."""
    return next(name for name, f in FIELDS.items() if f.dataset == dataset_name)


def owned_by(owner):
    """The names of the fields `owner` declared."""
    return tuple(name for name, f in FIELDS.items() if f.owner == owner)


def optional_fields():
    """The fields carried only by runs that read them (kept by `declare`: the ghost refresh asks every pass)."""
    return OPTIONAL_FIELDS


def ghost_fields(shape):
    """The fields a ghost copies from its source, of one shape (vectors are mapped by the ghost's sign, tensors
    as S T S; positions, which the ghost's offset also moves, are not among them)."""
    return tuple(name for name, f in FIELDS.items() if f.ghost and f.shape == shape and name != "pos")


def fixed_fields():
    """The ghost fields no pass changes (`Field.fixed`): ghosts take them when they are made."""
    return {name for name, f in FIELDS.items() if f.fixed}


def snapshot_datasets(carried):
    """Dataset <- field of every field with a dataset that the store `carried` holds."""
    return {f.dataset: name for name, f in FIELDS.items() if f.dataset and name in carried}


def optional_on_restart():
    return frozenset(f.dataset for f in FIELDS.values() if f.dataset and f.restart == "optional")


def restart_checks():
    """Dataset -> "finite" or "positive", checked before a restart's first step."""
    return {f.dataset: f.check for f in FIELDS.values() if f.dataset and f.check}


def docs_table():
    """The table of docs/snapshot-format.md, "The fields a run writes" (tests/unit/test_docs.py keeps it equal)."""
    shapes = {"scalar": "N", "vector": "N × D", "tensor": "N × D × D"}
    rows = ["| dataset | field | shape | dtype | owner | carried | restart | meaning |",
            "|---|---|---|---|---|---|---|---|"]
    for name, f in FIELDS.items():
        if not f.dataset:
            continue
        restart = f.restart + (f", checked {f.check}" if f.check else "")
        rows.append(f"| `{f.dataset}` | `{name}` | {shapes[f.shape]} | {KINDS[f.dtype]} | {f.owner} | "
                    f"{'when read' if f.optional else 'always'} | {restart} | {f.description} |")
    return "\n".join(rows) + "\n"


LENGTH = {"length": 1, "a_scale": 1}
RATE = {"time": -1, "a_scale": -1}            # a comoving velocity gradient
SPECIFIC_ENERGY = {"length": 2, "time": -2}
SPECIFIC_POWER = {"length": 2, "time": -3}
DENSITY = {"mass": 1, "length_per_dim": -1, "a_scale_per_dim": -1}

declare(
    # the core: particles and the hydrodynamics
    Field("pos", "Coordinates", "vector", units=LENGTH, ghost=True, check="finite",
          description="Co-moving positions of the particles (zero in unused dimensions)"),
    Field("vel", "Velocities", "vector", units={"length": 1, "time": -1}, ghost=True, check="finite",
          description="Peculiar velocities a dx/dt of the particles (physical; zero in unused dimensions)"),
    Field("acc", "Accelerations", "vector", units={"length": 1, "time": -2, "a_scale": -1}, check="finite",
          description="Accelerations of the particles (zero in unused dimensions); comoving runs store "
                      "d(a v)/dt, a^-1 of which is the physical force per unit mass"),
    Field("mass", "Masses", units={"mass": 1}, ghost=True, check="positive", fixed=True,
          description="Masses of the particles"),
    Field("u", "InternalEnergies", units=SPECIFIC_ENERGY, ghost=True, check="positive",
          description="Thermal energies per unit mass of the particles (physical)"),
    Field("dudt", "InternalEnergyRates", units=SPECIFIC_POWER,
          description="Time derivatives of the thermal energies per unit mass (du/dt, physical)"),
    Field("rho", "Densities", units=DENSITY, ghost=True, check="positive",
          description="Co-moving mass densities of the particles (mass per D-volume)"),
    Field("pressure", "Pressures", units=dict(DENSITY, length=2, time=-2), ghost=True, check="positive",
          description="Co-moving pressures of the particles (energy per D-volume: (gamma - 1) rho u)"),
    Field("cs", "SoundSpeeds", units={"length": 1, "time": -1}, ghost=True,
          description="Sound speeds of the particles (physical)"),
    Field("h", "SmoothingLengths", units=LENGTH, ghost=True, check="positive",
          description="Co-moving kernel smoothing lengths h of the particles (support = kappa h)"),
    Field("divv", "VelocityDivergences", units=RATE, description="SPH estimate of div v (comoving gradient)"),
    Field("curlv", "VelocityCurls", units=RATE, description="SPH estimate of |curl v| (comoving gradient)"),
    Field("vsig", "SignalVelocities", units={"length": 1, "time": -1},
          description="Largest pairwise signal speed (Courant limit)"),
    Field("ids", "ParticleIDs", dtype=np.int64, ghost=True, fixed=True, description="Unique IDs of the particles"),
    # the step's state that travels with a particle that migrates mid-step: the kick's half-step velocity
    # and energy
    Field("vel_half", shape="vector"),
    Field("u_half"),
    # the viscosity and its switches (physics/viscosity.py)
    Field("alpha", "ViscosityAlpha", ghost=True, owner="viscosity",
          description="Artificial viscosity coefficients alpha of the particles"),
    Field("balsara", "BalsaraFactors", ghost=True, owner="viscosity",
          description="Balsara (1995) shear limiter of the viscosity (1 when off)"),
    Field("heat", "ViscousHeating", ghost=True, owner="viscosity",
          description="1 where viscous heating enters the energy equation, else 0"),
    Field("divv_old", "PreviousVelocityDivergences", units=RATE, owner="viscosity",
          description="div v of the step before (Cullen-Dehnen; comoving gradient)"),
    # the caustic switch: 1/tau of the fastest-collapsing H axis (0 when none collapses), its flag, and the
    # viscous heating rate per unit mass its gate drops (pairs with no heated member)
    Field("inversion", "CausticInversionRates", units=RATE, ghost=True, restart="optional", owner="viscosity",
          description="1/tau of the fastest-collapsing H axis, 0 where none collapses (the caustic prediction)"),
    Field("caustic", "CausticFlag", dtype=np.int8, owner="viscosity",
          description="1 where the particle is flagged as being in a caustic, else 0"),
    Field("dudt_lost", "ViscousHeatLossRates", units=SPECIFIC_POWER, restart="optional", owner="viscosity",
          description="Viscous heating per unit mass and time that the caustic switch's gate drops"),
    # ASPH (physics/smoothing.py): the smoothing tensor H, G = H^-1, det G, H's extreme axes, the neighbours'
    # second moment, the metric and velocity gradient at the step's start; SPH writes H from h
    Field("H", "HTensor", "tensor", units=LENGTH, ghost=True, check="finite", optional=True, owner="asph",
          description="Co-moving ASPH smoothing tensors H (N x D x D) of the particles"),
    Field("G", "InverseHTensor", "tensor", units={"length": -1, "a_scale": -1}, ghost=True, optional=True,
          owner="asph", description="G = H^-1 (restart state)"),
    Field("det_g", "InverseHDeterminants", units={"length_per_dim": -1}, ghost=True, optional=True, owner="asph",
          description="det G (restart state)"),
    Field("h_lo", "SmallestHAxes", units=LENGTH, ghost=True, restart="optional", optional=True, owner="asph",
          description="Smallest axis of H (ASPH; restart state)"),
    Field("h_hi", "LargestHAxes", units=LENGTH, ghost=True, restart="optional", optional=True, owner="asph",
          description="Largest axis of H (ASPH; restart state)"),
    Field("moment", shape="tensor", optional=True, owner="asph"),
    Field("M0", shape="tensor", optional=True, owner="asph"),
    Field("L0", shape="tensor", optional=True, owner="asph"),
    # the velocity gradient (ASPH and the switches that read it) and its linear-correction matrix
    Field("vgrad", "VelocityGradients", "tensor", units=RATE, restart="optional", optional=True,
          owner="gradient", description="SPH velocity gradient dv_a/dx_b (comoving x)"),
    Field("vcorr", "VelocityGradientCorrections", "tensor", restart="optional", optional=True, owner="gradient",
          description="C of the linearly corrected velocity gradient L C^-1 "
                      "(smoothing.velocity_gradient = corrected; restart state)"),
    # block steps (core/integrator.py): the particle's step [tick_begin, tick_end) on the top step's ticks,
    # ASPH's steps since the last ideal-H correction, the modules' (gravity's) share of acc on the top step
    Field("tick_begin", dtype=np.int64, optional=True, owner="block"),
    Field("tick_end", dtype=np.int64, optional=True, owner="block"),
    Field("uncorrected", "UncorrectedSteps", dtype=np.int64, restart="optional", optional=True, owner="block",
          description="ASPH on block steps: the particle's own steps since its last ideal-H correction"),
    Field("acc_long", shape="vector", optional=True, owner="block"),
)
