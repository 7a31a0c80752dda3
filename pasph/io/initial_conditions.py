"""Initial conditions from a SWIFT/GADGET-style HDF5 file (as `swiftsimio.Writer`, N-GenIC, MUSIC or
monofonIC write them).

Read: `Header` attributes `BoxSize` (scalar or per dimension) and `Dimension` (required when the
coordinates are N x 3, unless the header states a cosmology: GADGET files are 3D; N x 1 and N x 2 say it);
`PartType0` (gas) datasets `Coordinates` (N x 3, or N x D), `Velocities`, `Masses` (or, when it is absent,
the type's `MassTable` entry), `InternalEnergy` or `InternalEnergies`, optionally `SmoothingLength(s)` (the
first guess of h) and `ParticleIDs` (default 0..N-1); `PartType1` (dark matter) datasets `Coordinates`,
`Velocities`, `Masses` (or MassTable[1]) and optionally `ParticleIDs` (default after the gas's); soft links
followed; `Units` (the cgs value of the file's code units) when present.

A cosmological file states its cosmology either as GADGET does (Header `Time` = the scale factor,
`Redshift`, `Omega0`, `OmegaLambda`, `HubbleParam`, optionally `OmegaBaryon`) or as SWIFT does (a
`Cosmology` group: `Omega_m`, `Omega_lambda`, `Omega_b`, `h`, with Header `Scale-factor` or `Time`);
`file_cosmology` reads it.  The two styles differ in convention: GADGET files carry h-factors (lengths
in kpc/h, masses in 1e10 Msun/h) and velocities w = v_peculiar / sqrt(a); SWIFT files carry neither.
`Conventions` undoes them when asked (scenes/from_file.py chooses).  A cosmological file without a
`Units` group is in GADGET's units: kpc, 1e10 Msun and km/s (`GADGET_UNITS`).

Every problem raises ConfigError naming the file and the dataset: a missing field, a wrong shape, a
non-finite or non-positive value, duplicate ids, a particle outside [0, BoxSize), a cosmology that is
incomplete, not flat, or disagrees with itself.  Nothing in the file is ignored (`audit`): the header's
counts must match the rows, a 1D or 2D file's extra columns must be zero padding, and whatever this
reader does not use is refused with one line naming it: another particle type, another dataset, a header
attribute it does not know, a later start without a cosmology, entropies in place of energies, a
multi-file set.  The groups SWIFT and GADGET write as provenance (`PROVENANCE_GROUPS`) are accepted and
not used.
"""
import math
import os
from dataclasses import dataclass

import h5py
import numpy as np

from ..core.config import ConfigError
from ..core.units import CM_PER_KM, CM_PER_MPC, CM_PER_PC, G_PER_MSUN, UnitSystem
from .hygiene import not_a_regular_file

SWIFT_ETA = 1.2348          # SWIFT's h = eta (m / rho)^(1/D): the IC's h over it is the spacing
MAX_DATASET_BYTES = 4 * 2 ** 30    # one dataset as float64, read whole on every rank
# GADGET-2's default code units (its Makefile's UnitLength_in_cm etc., h-factors aside)
GADGET_UNITS = UnitSystem(length_cgs=1e3 * CM_PER_PC, mass_cgs=1e10 * G_PER_MSUN, time_cgs=1e3 * CM_PER_PC / CM_PER_KM)
SPECIES = {"PartType0": "gas", "PartType1": "dark matter"}


@dataclass
class Species:
    """One particle type of the file, its share of rows read and its conventions undone."""
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    ids: np.ndarray


@dataclass
class InitialConditionFile:
    dimension: int
    box: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    u: np.ndarray
    ids: np.ndarray
    spacing: np.ndarray
    units: UnitSystem | None
    dark_matter: Species | None = None


@dataclass(frozen=True)
class FileCosmology:
    """The cosmology a file states: scale factor at the start, density parameters today, h, and its style
    (`gadget`: Header attributes; `swift`: a Cosmology group)."""
    a: float
    omega_m: float
    omega_lambda: float
    omega_b: float | None
    h: float
    style: str


@dataclass(frozen=True)
class FileLayout:
    """What a run needs to know before it reads the particles: the dimension, the box (as the file gives it,
    h-factors included), the rows of each type, their total masses, the cosmology and the units."""
    dimension: int
    box: np.ndarray
    rows: dict                      # {"PartType0": N, "PartType1": N} of the types present
    total_mass: dict                # the same keys: sum of the masses as the file gives them
    cosmology: FileCosmology | None
    units: UnitSystem | None


@dataclass(frozen=True)
class Conventions:
    """What to undo while reading: lengths and masses divided by `h_factor` (h, or 1), velocities times
    `velocity_factor` (sqrt(a), or 1)."""
    h_factor: float = 1.0
    velocity_factor: float = 1.0


def is_initial_conditions(path):
    """An HDF5 file with PartType0 or PartType1 and no pasph metadata (a pasph snapshot has /pasph)."""
    if not_a_regular_file(path) is not None:
        return False                 # the snapshot reader names what it is instead
    try:
        with h5py.File(path, "r") as fh:
            return ("PartType0" in fh or "PartType1" in fh) and "pasph" not in fh
    except (OSError, ValueError, KeyError, RuntimeError):      # damaged: the snapshot reader says how
        return False


def _unreadable_as_bad_input(read):
    """`read(path, ...)` with h5py's errors on a damaged file (OSError, KeyError, RuntimeError) turned into
    one ConfigError naming the file."""
    def guarded(path, *args):
        problem = not_a_regular_file(path)
        if problem is not None:
            raise ConfigError("initial.file", f"{path}: {problem}")
        try:
            return read(path, *args)
        except (OSError, KeyError, RuntimeError) as exc:
            raise ConfigError("initial.file", f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    guarded.__doc__ = read.__doc__
    guarded.__name__ = read.__name__
    return guarded


@_unreadable_as_bad_input
def read_layout(path):
    """The file's FileLayout, the whole file audited."""
    with _open(path) as fh:
        dim, box = _header(fh, path)
        rows, masses = {}, {}
        for group in SPECIES:
            if group in fh:
                rows[group], masses[group] = _total_mass(fh, path, group)
        cosmology, units = file_cosmology(fh, path), _units(fh)
        group = fh.get("Cosmology")
        if group is not None and "H0 [internal units]" in group.attrs:
            stated = _scalar(group.attrs, "H0 [internal units]")
            wanted = 100.0 * cosmology.h * CM_PER_KM / CM_PER_MPC * (units or GADGET_UNITS).time_cgs
            if stated is None or abs(stated / wanted - 1.0) > AGREEMENT:
                raise ConfigError("initial.file", f"{path}: Cosmology/H0 [internal units] = {stated}, but h = "
                                  f"{cosmology.h:g} in the file's units gives {wanted:.7g}")
        return FileLayout(dim, box, rows, masses, cosmology, units)


def _open(path):
    if not os.path.isfile(path):
        raise ConfigError("initial.file", f"{path}: no such file")
    try:
        return h5py.File(path, "r")
    except OSError:
        raise ConfigError("initial.file", f"{path}: not a readable HDF5 file") from None


# What the reader uses, and what it accepts without using (a producing code's description of itself)
DATASETS = {"PartType0": {"Coordinates", "Velocities", "Masses", "InternalEnergy", "InternalEnergies",
                          "SmoothingLength", "SmoothingLengths", "ParticleIDs"},
            "PartType1": {"Coordinates", "Velocities", "Masses", "ParticleIDs"}}
HEADER_USED = {"BoxSize", "Dimension", "MassTable", "NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord",
               "NumFilesPerSnapshot", "Flag_Entropy_ICs", "Scale-factor", "Time", "Redshift"}
GADGET_COSMOLOGY = {"Omega0": "omega_m", "OmegaLambda": "omega_lambda", "OmegaBaryon": "omega_b", "HubbleParam": "h"}
SWIFT_COSMOLOGY = {"Omega_m": "omega_m", "Omega_lambda": "omega_lambda", "Omega_b": "omega_b", "h": "h"}
# Cosmology-group attributes of a model pasph does not run unless they take these values
SWIFT_COSMOLOGY_FIXED = {"Omega_r": 0.0, "Omega_k": 0.0, "Omega_nu_0": 0.0, "Omega_nu": 0.0, "w_0": -1.0,
                         "w_a": 0.0, "w": -1.0, "N_nu": 0.0, "N_eff": None}
SWIFT_COSMOLOGY_DERIVED = {"Omega_cdm", "Scale-factor", "Redshift", "Cosmological run", "H0 [internal units]",
                           "Hubble time [internal units]", "Critical density [internal units]",
                           "T_CMB_0 [K]", "T_CMB_0 [internal units]", "a_beg", "a_end", "time_beg [internal units]",
                           "time_end [internal units]"}
PROVENANCE_GROUPS = {"Code", "Parameters", "RuntimePars", "UnusedParameters", "Policy", "HydroScheme",
                     "GravityScheme", "SubgridScheme", "Cells", "ICs_parameters"}
FLATNESS = 1e-6             # |Omega_m + Omega_Lambda - 1| a file may have (single-precision attributes)
AGREEMENT = 1e-5            # relative: Time, Scale-factor and Redshift of one file


def _count(header, name, index):
    """Entry `index` of a per-type header count (NumPart_Total with its high word), or None."""
    if name not in header.attrs:
        return None
    values = np.ravel(header.attrs[name])
    value = int(values[index]) if len(values) > index else 0
    if name == "NumPart_Total" and "NumPart_Total_HighWord" in header.attrs:
        high = np.ravel(header.attrs["NumPart_Total_HighWord"])
        value += (int(high[index]) << 32) if len(high) > index else 0
    return value


def _scalar(attrs, name):
    """One real number from an attribute (a 1-element array or a scalar), or None when it is not one."""
    raw = np.ravel(np.asarray(attrs[name]))
    if raw.size != 1 or not (np.issubdtype(raw.dtype, np.integer) or np.issubdtype(raw.dtype, np.floating)):
        return None
    value = float(raw[0])
    return value if math.isfinite(value) else None


def audit(fh, path):
    """Refuse, in one line, whatever in the file this reader would not use (the module docstring)."""
    header = fh["Header"]
    refuse = lambda what: ConfigError("initial.file", f"{path}: {what}")       # noqa: E731
    for name in sorted(fh.keys()):
        if name in ("Header", "Units", "Cosmology") or name in SPECIES or name in PROVENANCE_GROUPS:
            continue
        if name.startswith("PartType"):
            rows = len(fh[name]["Coordinates"]) if isinstance(fh[name], h5py.Group) and "Coordinates" in fh[name] else 0
            raise refuse(f"{name} holds {rows} particles; from_file reads gas (PartType0) and dark matter "
                         "(PartType1) only, so they would be lost: remove the group")
        raise refuse(f"group {name} is not read by pasph (remove it)")
    cosmological = any(name in header.attrs for name in GADGET_COSMOLOGY) or "Cosmology" in fh
    for name in sorted(header.attrs.keys()):
        if name not in HEADER_USED and name not in GADGET_COSMOLOGY:
            raise refuse(f"Header/{name} is not read by pasph (remove it)")
    if not cosmological:
        for name, static in (("Scale-factor", 1.0), ("Time", 0.0), ("Redshift", 0.0)):
            value = _scalar(header.attrs, name) if name in header.attrs else static
            if value is None:
                raise refuse(f"Header/{name} must be one finite number")
            if value != static:
                raise refuse(f"Header/{name} = {value:g}: a later or cosmological start, "
                             "and the file states no cosmology (Omega0, OmegaLambda, HubbleParam or a "
                             "Cosmology group); from_file starts such a file at t = 0 with a = 1, so it would "
                             "be lost")
    for name, allowed, problem in (
            ("Flag_Entropy_ICs", 0, "= 1: the file holds entropies, and from_file reads specific internal energies"),
            ("NumFilesPerSnapshot", 1, "is not 1: from_file reads a single-file set")):
        if name not in header.attrs:
            continue
        value = _scalar(header.attrs, name)
        if value is None:
            raise refuse(f"Header/{name} must be one finite number (got {np.asarray(header.attrs[name])!r})")
        if value != allowed:
            raise refuse(f"Header/{name} {problem}")
    for name in ("NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord"):
        raw = np.ravel(np.asarray(header.attrs[name])) if name in header.attrs else np.zeros(0, dtype=np.int64)
        if not np.issubdtype(raw.dtype, np.integer) or np.any(raw < 0):
            raise refuse(f"Header/{name} must be counts: non-negative integers (got {raw.tolist()!r:.60})")
    for name in ("NumPart_ThisFile", "NumPart_Total"):
        if name in header.attrs and any(_count(header, name, k) for k in range(2, len(np.ravel(header.attrs[name])))):
            raise refuse(f"Header/{name} counts particles of types other than gas and dark matter, which "
                         "from_file would lose")
    for index, group in enumerate(SPECIES):
        species = fh.get(group)
        rows = None
        if isinstance(species, h5py.Group):
            for name in sorted(species.keys()):
                if name not in DATASETS[group]:
                    raise refuse(f"{group}/{name} is not read by from_file (it computes or does not use it): "
                                 "remove it")
            rows = species["Coordinates"].shape[0] if "Coordinates" in species and species["Coordinates"].ndim else None
        for name in ("NumPart_ThisFile", "NumPart_Total"):
            count = _count(header, name, index)
            if count is not None and count != (rows or 0):
                raise refuse(f"Header/{name}[{index}] = {count}, but {group}/Coordinates has {rows or 0} rows")


def file_cosmology(fh, path):
    """The FileCosmology the file states, or None (a static file); ConfigError when it is incomplete, not
    flat, stated twice or disagrees with itself."""
    header = fh["Header"]
    refuse = lambda what: ConfigError("initial.file", f"{path}: {what}")       # noqa: E731
    gadget = [name for name in GADGET_COSMOLOGY if name in header.attrs]
    group = fh.get("Cosmology")
    if not gadget and group is None:
        return None
    if gadget and group is not None:
        raise refuse(f"states its cosmology twice (Header/{gadget[0]} and a Cosmology group): keep one")
    if group is not None and not isinstance(group, h5py.Group):
        raise refuse("Cosmology is not a group")
    attrs, names, where = (header.attrs, GADGET_COSMOLOGY, "Header") if gadget else (group.attrs, SWIFT_COSMOLOGY, "Cosmology")
    values = {}
    for name, key in names.items():
        if name in attrs:
            value = _scalar(attrs, name)
            if value is None:
                raise refuse(f"{where}/{name} must be one finite number")
            values[key] = value
    missing = [name for name, key in names.items() if key not in values and key != "omega_b"]
    if missing:
        raise refuse(f"{where}/{missing[0]} is missing: the cosmology is incomplete (from_file needs "
                     f"{', '.join(n for n, k in names.items() if k != 'omega_b')})")
    if group is not None:
        for name in sorted(group.attrs.keys()):
            if name in SWIFT_COSMOLOGY or name in SWIFT_COSMOLOGY_DERIVED:
                continue
            if name not in SWIFT_COSMOLOGY_FIXED:
                raise refuse(f"Cosmology/{name} is not read by pasph (remove it)")
            fixed, value = SWIFT_COSMOLOGY_FIXED[name], _scalar(group.attrs, name)
            if fixed is not None and value != fixed:
                raise refuse(f"Cosmology/{name} = {value}: pasph's Lambda-CDM is flat, with a cosmological "
                             f"constant and no radiation ({name} = {fixed:g}), so it would be lost")
        cdm = _scalar(group.attrs, "Omega_cdm") if "Omega_cdm" in group.attrs else None
        if cdm is not None and abs(cdm + values.get("omega_b", 0.0) - values["omega_m"]) > FLATNESS:
            raise refuse(f"Cosmology/Omega_cdm + Omega_b = {cdm + values.get('omega_b', 0.0):g} is not "
                         f"Omega_m = {values['omega_m']:g}")
    if not (0 < values["omega_m"] <= 1 and 0 <= values["omega_lambda"] < 1 and 0 < values["h"] < 10):
        raise refuse(f"{where}: needs 0 < Omega_m <= 1, 0 <= Omega_Lambda < 1 and 0 < h < 10 (got Omega_m = "
                     f"{values['omega_m']:g}, Omega_Lambda = {values['omega_lambda']:g}, h = {values['h']:g})")
    if abs(values["omega_m"] + values["omega_lambda"] - 1.0) > FLATNESS:
        raise refuse(f"{where}: Omega_m + Omega_Lambda = {values['omega_m'] + values['omega_lambda']:.6g}; "
                     "pasph's Lambda-CDM is flat (Omega_m + Omega_Lambda = 1, radiation neglected)")
    omega_b = values.get("omega_b")
    if omega_b is not None and not 0 <= omega_b <= values["omega_m"]:
        raise refuse(f"{where}: Omega_b = {omega_b:g} must lie in [0, Omega_m]")
    return FileCosmology(a=_start(fh, path), omega_m=values["omega_m"], omega_lambda=1.0 - values["omega_m"],
                         omega_b=omega_b, h=values["h"], style="gadget" if gadget else "swift")


def _start(fh, path):
    """The scale factor at the start: Header Scale-factor, Time (GADGET's a) and Redshift, which agree."""
    header, group = fh["Header"].attrs, fh.get("Cosmology")
    stated = []
    for where, attrs in (("Header", header), ("Cosmology", group.attrs if group is not None else {})):
        for name in ("Scale-factor", "Time", "Redshift"):
            if name in attrs and not (where == "Cosmology" and name == "Time"):
                value = _scalar(attrs, name)
                a = None if value is None else (value if name != "Redshift" else 1.0 / (1.0 + value) if value > -1 else None)
                if a is None or not 0 < a <= 1:
                    raise ConfigError("initial.file", f"{path}: {where}/{name} = {value}: not a scale factor "
                                      "in (0, 1] (or a redshift >= 0)")
                stated.append((f"{where}/{name}", a))
    if not stated:
        raise ConfigError("initial.file", f"{path}: a cosmological file needs its start: Header/Time (GADGET: "
                          "the scale factor), Scale-factor or Redshift")
    first_name, first = stated[0]
    for name, a in stated[1:]:
        if abs(a / first - 1.0) > AGREEMENT:
            raise ConfigError("initial.file", f"{path}: {name} gives a = {a:.7g}, but {first_name} gives "
                              f"a = {first:.7g}")
    return first


def _header(fh, path):
    header = fh.get("Header")
    if header is None or "BoxSize" not in header.attrs:
        raise ConfigError("initial.file", f"{path}: Header/BoxSize is missing")
    audit(fh, path)
    present = [fh[g] for g in SPECIES if isinstance(fh.get(g), h5py.Group) and "Coordinates" in fh[g]]
    if not present:
        raise ConfigError("initial.file", f"{path}: no PartType0 (gas) or PartType1 (dark matter) Coordinates")
    width = present[0]["Coordinates"].shape[1] if present[0]["Coordinates"].ndim == 2 else 3
    gadget = any(name in header.attrs for name in GADGET_COSMOLOGY)
    if "Dimension" not in header.attrs and width == 3 and not gadget:
        raise ConfigError("initial.file", f"{path}: Header/Dimension is missing, and N x 3 coordinates do not say "
                          "it: add Dimension = 1, 2 or 3")
    dim = np.ravel(header.attrs.get("Dimension", width))
    if dim.size != 1 or not np.issubdtype(dim.dtype, np.integer) or int(dim[0]) not in (1, 2, 3):
        raise ConfigError("initial.file", f"{path}: Header/Dimension must be the integer 1, 2 or 3 "
                          f"(got {dim.tolist()})")
    dim = int(dim[0])
    raw = np.asarray(header.attrs["BoxSize"])
    if not (np.issubdtype(raw.dtype, np.integer) or np.issubdtype(raw.dtype, np.floating)) or raw.ndim > 1:
        raise ConfigError("initial.file", f"{path}: Header/BoxSize must be one real number or one per dimension")
    box = np.ravel(raw.astype(float))
    if box.size == 1:
        box = np.full(dim, box[0])
    elif box.size >= dim:
        box = box[:dim]
    else:
        raise ConfigError("initial.file", f"{path}: Header/BoxSize has {box.size} entries for {dim} dimensions")
    if not np.all(np.isfinite(box) & (box > 0) & (box < 1e100)):
        raise ConfigError("initial.file", f"{path}: Header/BoxSize must be > 0 and < 1e100 (got {box.tolist()})")
    return dim, box


def _dataset(group, path, names, required=True, integer=False):
    for name in names:
        if name in group:
            where = f"{group.name.lstrip('/')}/{name}"
            try:
                obj = group[name]           # h5py follows soft links
            except KeyError:
                raise ConfigError("initial.file", f"{path}: {where} links to a missing dataset") from None
            if not isinstance(obj, h5py.Dataset):
                raise ConfigError("initial.file", f"{path}: {where} is not a dataset")
            kinds = (np.integer,) if integer else (np.integer, np.floating)
            if obj.dtype == np.bool_ or not any(np.issubdtype(obj.dtype, k) for k in kinds):
                raise ConfigError("initial.file", f"{path}: {where} must hold "
                                  f"{'integers' if integer else 'real numbers'} (its dtype is {obj.dtype})")
            if obj.size * 8 > MAX_DATASET_BYTES:
                raise ConfigError("initial.file", f"{path}: {where} has {obj.size:.3g} values, more than "
                                  f"this reader takes ({MAX_DATASET_BYTES / 2 ** 30:.0f} GiB)")
            return name, obj
    if required:
        raise ConfigError("initial.file", f"{path}: {group.name.lstrip('/')}/{' or '.join(names)} is missing")
    return None, None


def _rows(group, path, names, n_all, start, stop, integer=False):
    """(name, rows [start, stop)) of an optional per-particle dataset, its length checked, or (None, None)."""
    name, values = _dataset(group, path, names, required=False, integer=integer)
    if values is None:
        return None, None
    if values.shape != (n_all,):
        raise ConfigError("initial.file", f"{path}: {group.name.lstrip('/')}/{name} must be {n_all} values (its "
                          f"shape is {values.shape})")
    return name, values[start:stop]


def _units(fh):
    units = fh.get("Units")
    if units is None:
        return None
    try:
        values = {key: float(np.ravel(units.attrs[f"Unit {key} in cgs (U_{tag})"])[0])
                  for key, tag in (("length", "L"), ("mass", "M"), ("time", "t"))}
    except KeyError:
        return None
    except (TypeError, ValueError, IndexError):
        values = {}
    if len(values) != 3 or not all(np.isfinite(v) and v > 0 for v in values.values()):
        raise ConfigError("initial.file", "its Units group must give finite cgs values > 0 for length, mass, time")
    return UnitSystem(length_cgs=values["length"], mass_cgs=values["mass"], time_cgs=values["time"])


def _table_mass(fh, group):
    """The type's MassTable entry when it is > 0 (GADGET: one mass per type, no Masses block), else None."""
    table = np.ravel(fh["Header"].attrs.get("MassTable", [0.0]))
    index = list(SPECIES).index(group)
    value = float(table[index]) if len(table) > index else 0.0
    return value if np.isfinite(value) and value > 0 else None


def _total_mass(fh, path, group):
    """(rows, sum of the masses) of a particle type, read in blocks."""
    species = fh[group]
    _, coordinates = _dataset(species, path, ("Coordinates",))
    n_all = coordinates.shape[0] if coordinates.ndim else 0
    if "Masses" not in species and _table_mass(fh, group) is not None:
        return n_all, n_all * _table_mass(fh, group)
    _, masses = _dataset(species, path, ("Masses",))
    if masses.shape != (n_all,):
        raise ConfigError("initial.file", f"{path}: {group}/Masses has shape {masses.shape}, expected ({n_all},)")
    block = 1 << 22
    return n_all, float(sum(np.sum(masses[k: k + block], dtype=float) for k in range(0, n_all, block)))


@_unreadable_as_bad_input
def read_initial_conditions(path, part=0, parts=1, conventions=Conventions()):
    """The particles of an IC file, checked (see the module docstring) and their `conventions` undone: all
    of them, or share `part` of `parts` of each type (rows split in near-equal shares; only those rows are
    read, and the duplicate-id check then covers the share: the driver checks across shares)."""
    return _read(path, part, parts, conventions)


def _species(fh, path, group, dim, box, part, parts, conventions, first_id):
    """(Species, the remaining datasets read, n_all, start) of one particle type's share."""
    species = fh[group]
    _, coordinates = _dataset(species, path, ("Coordinates",))
    if len(coordinates.shape) != 2 or coordinates.shape[1] not in (dim, 3) or coordinates.shape[0] == 0:
        raise ConfigError("initial.file", f"{path}: {group}/Coordinates must be N x {dim} or N x 3 "
                          f"with N > 0 (got {coordinates.shape})")
    n_all = coordinates.shape[0]
    start, stop = n_all * part // parts, n_all * (part + 1) // parts
    pos = np.asarray(coordinates[start:stop], dtype=float)
    n = len(pos)
    fields = {}
    if "Masses" not in species and _table_mass(fh, group) is not None:
        fields["mass"] = np.full(n, _table_mass(fh, group))
    wanted = [("vel", ("Velocities",), coordinates.shape[1]), ("mass", ("Masses",), None)]
    if group == "PartType0":
        wanted.append(("u", ("InternalEnergy", "InternalEnergies"), None))
    for key, names, width in wanted:
        if key in fields:
            continue
        name, values = _dataset(species, path, names)
        expected = (n_all, width) if width else (n_all,)
        if values.shape != expected:
            raise ConfigError("initial.file", f"{path}: {group}/{name} has shape {values.shape}, "
                              f"expected {expected}")
        fields[key] = np.asarray(values[start:stop], dtype=float)
    id_name, ids = _rows(species, path, ("ParticleIDs",), n_all, start, stop, integer=True)
    vel = fields.pop("vel")
    for name, values in (("Coordinates", pos), ("Velocities", vel)):
        if not np.all(np.isfinite(values)):
            raise ConfigError("initial.file", f"{path}: {group}/{name} has non-finite values")
    if not np.all(np.isfinite(fields["mass"]) & (fields["mass"] > np.finfo(float).tiny)):
        raise ConfigError("initial.file", f"{path}: {group}/Masses must be finite and > 0 (and normal)")
    for name, values in (("Coordinates", pos), ("Velocities", vel)):
        if np.any(values[:, dim:] != 0.0):
            raise ConfigError("initial.file", f"{path}: {group}/{name} has non-zero components beyond "
                              f"Header/Dimension = {dim}, which a {dim}D run would lose")
    pos, vel = pos[:, :dim].copy(), vel[:, :dim].copy()      # a 1D/2D file's zero padding
    outside = np.any((pos < 0) | (pos >= box), axis=1)
    if outside.any():
        first = int(np.nonzero(outside)[0][0])
        raise ConfigError("initial.file", f"{path}: {int(outside.sum())} {SPECIES[group]} particles lie outside "
                          f"[0, BoxSize) (the first, {group} index {start + first}, at {pos[first].tolist()})")
    if ids is None:
        ids = np.arange(first_id + start, first_id + stop, dtype=np.int64)
    else:
        if np.asarray(ids).max(initial=0) > np.iinfo(np.int64).max or np.asarray(ids).min(initial=0) < 0:
            raise ConfigError("initial.file", f"{path}: {group}/{id_name} must lie in 0 .. 2^63 - 1")
        ids = np.asarray(ids).astype(np.int64)
        if len(np.unique(ids)) != n:
            raise ConfigError("initial.file", f"{path}: {group}/{id_name} has duplicate ids")
    pos /= conventions.h_factor
    vel *= conventions.velocity_factor
    mass = fields.pop("mass") / conventions.h_factor
    return Species(pos, vel, mass, ids), fields, n_all, start


def _read(path, part, parts, conventions):
    with _open(path) as fh:
        dim, box = _header(fh, path)
        if not isinstance(fh.get("PartType0"), h5py.Group):
            raise ConfigError("initial.file", f"{path}: no PartType0 group (gas particles)")
        gas, fields, n_all, start = _species(fh, path, "PartType0", dim, box, part, parts, conventions, 0)
        h_name, h = _rows(fh["PartType0"], path, ("SmoothingLengths", "SmoothingLength"), n_all, start,
                          start + len(gas.ids))
        dark = None
        if isinstance(fh.get("PartType1"), h5py.Group):
            dark = _species(fh, path, "PartType1", dim, box, part, parts, conventions, n_all)[0]
        units = _units(fh)
    u = fields["u"]
    if not np.all(np.isfinite(u) & (u > np.finfo(float).tiny)):
        raise ConfigError("initial.file", f"{path}: PartType0/InternalEnergy must be finite and > 0 (and normal)")
    if h is not None:
        if not np.all(np.isfinite(h) & (np.asarray(h) > 0)):
            raise ConfigError("initial.file", f"{path}: PartType0/{h_name} must be {n_all} finite values > 0")
        spacing = np.asarray(h, dtype=float) / SWIFT_ETA / conventions.h_factor
    else:
        spacing = np.full(len(gas.ids), float(np.prod(box / conventions.h_factor) / n_all) ** (1.0 / dim))
    return InitialConditionFile(dim, box / conventions.h_factor, gas.pos, gas.vel, gas.mass, u, gas.ids, spacing,
                                units, dark_matter=dark)
