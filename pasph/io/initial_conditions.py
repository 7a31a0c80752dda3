"""Initial conditions from a SWIFT/GADGET-style HDF5 file (as `swiftsimio.Writer` writes them).

Read: `Header` attributes `BoxSize` (scalar or per dimension) and `Dimension` (required when the
coordinates are N x 3; N x 1 and N x 2 say it); `PartType0` datasets `Coordinates` (N x 3, or N x D),
`Velocities`, `Masses` (or, when it is absent, the `MassTable` entry of a GADGET file; swiftsimio
writes the first mass there beside the dataset), `InternalEnergy` or
`InternalEnergies`, optionally `SmoothingLength(s)` (the first guess of h) and `ParticleIDs` (default
0..N-1), soft links followed; `Units` (the cgs value of the file's code units) when present.  No `Time`
is needed.  Every problem raises ConfigError naming the file and the dataset: a missing field, a wrong
shape, a non-finite or non-positive value, duplicate ids, a particle outside [0, BoxSize).

Nothing in the file is ignored (`audit`): the header's counts must match the rows, a 1D or 2D file's
extra columns must be zero padding, and whatever this reader does not use is refused with one line
naming it: another particle type, another PartType0 dataset, a header attribute it does not know, a
cosmological header (a scale factor other than 1, Omega0, ...) or `Cosmology` group, entropies in place
of energies, a multi-file set.  The groups SWIFT and GADGET write as provenance (`PROVENANCE_GROUPS`)
are accepted and not used.
"""
import os
from dataclasses import dataclass

import h5py
import numpy as np

from ..core.config import ConfigError
from ..core.units import UnitSystem
from .hygiene import not_a_regular_file

SWIFT_ETA = 1.2348          # SWIFT's h = eta (m / rho)^(1/D): the IC's h over it is the spacing
MAX_DATASET_BYTES = 4 * 2 ** 30    # one dataset as float64, read whole on every rank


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


def is_initial_conditions(path):
    """An HDF5 file with PartType0 and no pasph metadata (a pasph snapshot has /pasph)."""
    if not_a_regular_file(path) is not None:
        return False                 # the snapshot reader names what it is instead
    try:
        with h5py.File(path, "r") as fh:
            return "PartType0" in fh and "pasph" not in fh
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
def read_header(path):
    """(dimension, box per dimension) of an IC file."""
    with _open(path) as fh:
        return _header(fh, path)


@_unreadable_as_bad_input
def read_units(path):
    """The file's code units (its Units group), or None."""
    with _open(path) as fh:
        units = _units(fh)
    return units


def _open(path):
    if not os.path.isfile(path):
        raise ConfigError("initial.file", f"{path}: no such file")
    try:
        return h5py.File(path, "r")
    except OSError:
        raise ConfigError("initial.file", f"{path}: not a readable HDF5 file") from None


# What the reader uses, and what it accepts without using (a producing code's description of itself)
GAS_DATASETS = {"Coordinates", "Velocities", "Masses", "InternalEnergy", "InternalEnergies", "SmoothingLength",
                "SmoothingLengths", "ParticleIDs"}
HEADER_USED = {"BoxSize", "Dimension", "MassTable", "NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord",
               "NumFilesPerSnapshot", "Flag_Entropy_ICs", "Scale-factor", "Time", "Redshift"}
COSMOLOGY_HEADER = ("Omega0", "OmegaLambda", "OmegaBaryon", "HubbleParam", "Omega_m", "Omega_lambda", "h")
PROVENANCE_GROUPS = {"Code", "Parameters", "RuntimePars", "UnusedParameters", "Policy", "HydroScheme",
                     "GravityScheme", "SubgridScheme", "Cells", "ICs_parameters"}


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


def audit(fh, path):
    """Refuse, in one line, whatever in the file this reader would not use (the module docstring)."""
    header = fh["Header"]
    refuse = lambda what: ConfigError("initial.file", f"{path}: {what}")       # noqa: E731
    for name in sorted(fh.keys()):
        if name in ("Header", "PartType0", "Units") or name in PROVENANCE_GROUPS:
            continue
        if name.startswith("PartType"):
            rows = len(fh[name]["Coordinates"]) if isinstance(fh[name], h5py.Group) and "Coordinates" in fh[name] else 0
            raise refuse(f"{name} holds {rows} particles; from_file reads gas (PartType0) only, so they would be "
                         "lost: remove the group")
        if name == "Cosmology":
            raise refuse("has a Cosmology group; from_file runs without cosmology (static), so it would be lost")
        raise refuse(f"group {name} is not read by pasph (remove it)")
    for name in sorted(header.attrs.keys()):
        if name in COSMOLOGY_HEADER:
            raise refuse(f"Header/{name} describes a cosmology; from_file runs without one (static), so it "
                         "would be lost")
        if name not in HEADER_USED:
            raise refuse(f"Header/{name} is not read by pasph (remove it)")
    for name, static in (("Scale-factor", 1.0), ("Time", 0.0), ("Redshift", 0.0)):
        if name in header.attrs:
            value = float(np.ravel(header.attrs[name])[0])
            if value != static:
                raise refuse(f"Header/{name} = {value:g}: a later or cosmological start; from_file starts at "
                             "t = 0 with a = 1, so it would be lost")
    if int(np.ravel(header.attrs.get("Flag_Entropy_ICs", [0]))[0]) != 0:
        raise refuse("Header/Flag_Entropy_ICs = 1: the file holds entropies, and from_file reads specific "
                     "internal energies")
    if int(np.ravel(header.attrs.get("NumFilesPerSnapshot", [1]))[0]) != 1:
        raise refuse("Header/NumFilesPerSnapshot is not 1: from_file reads a single-file set")
    for name in ("NumPart_ThisFile", "NumPart_Total"):
        if name in header.attrs and any(_count(header, name, k) for k in range(1, len(np.ravel(header.attrs[name])))):
            raise refuse(f"Header/{name} counts particles of types other than gas, which from_file would lose")
    gas = fh.get("PartType0")
    if isinstance(gas, h5py.Group):
        for name in sorted(gas.keys()):
            if name not in GAS_DATASETS:
                raise refuse(f"PartType0/{name} is not read by from_file (it computes or does not use it): "
                             "remove it")
        rows = gas["Coordinates"].shape[0] if "Coordinates" in gas and gas["Coordinates"].ndim else None
        for name in ("NumPart_ThisFile", "NumPart_Total"):
            count = _count(header, name, 0)
            if rows is not None and count is not None and count != rows:
                raise refuse(f"Header/{name}[0] = {count}, but PartType0/Coordinates has {rows} rows")


def _header(fh, path):
    header = fh.get("Header")
    if header is None or "BoxSize" not in header.attrs:
        raise ConfigError("initial.file", f"{path}: Header/BoxSize is missing")
    audit(fh, path)
    gas = fh.get("PartType0")
    width = gas["Coordinates"].shape[1] if (isinstance(gas, h5py.Group) and "Coordinates" in gas
                                            and gas["Coordinates"].ndim == 2) else 3
    if "Dimension" not in header.attrs and width == 3:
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


def _dataset(gas, path, names, required=True, integer=False):
    for name in names:
        if name in gas:
            try:
                obj = gas[name]           # h5py follows soft links
            except KeyError:
                raise ConfigError("initial.file", f"{path}: PartType0/{name} links to a missing dataset") from None
            if not isinstance(obj, h5py.Dataset):
                raise ConfigError("initial.file", f"{path}: PartType0/{name} is not a dataset")
            kinds = (np.integer,) if integer else (np.integer, np.floating)
            if obj.dtype == np.bool_ or not any(np.issubdtype(obj.dtype, k) for k in kinds):
                raise ConfigError("initial.file", f"{path}: PartType0/{name} must hold "
                                  f"{'integers' if integer else 'real numbers'} (its dtype is {obj.dtype})")
            if obj.size * 8 > MAX_DATASET_BYTES:
                raise ConfigError("initial.file", f"{path}: PartType0/{name} has {obj.size:.3g} values, more than "
                                  f"this reader takes ({MAX_DATASET_BYTES / 2 ** 30:.0f} GiB)")
            return name, obj
    if required:
        raise ConfigError("initial.file", f"{path}: PartType0/{' or '.join(names)} is missing")
    return None, None


def _rows(gas, path, names, n_all, start, stop, integer=False):
    """(name, rows [start, stop)) of an optional per-particle dataset, its length checked, or (None, None)."""
    name, values = _dataset(gas, path, names, required=False, integer=integer)
    if values is None:
        return None, None
    if values.shape != (n_all,):
        raise ConfigError("initial.file", f"{path}: PartType0/{name} must be {n_all} values (its shape is "
                          f"{values.shape})")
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


@_unreadable_as_bad_input
def read_initial_conditions(path, part=0, parts=1):
    """The gas of an IC file, checked (see the module docstring): all of it, or share `part` of `parts`
    (rows split in near-equal shares; only those rows are read, and the duplicate-id check then covers
    the share: the driver checks across shares)."""
    return _read(path, part, parts)


def _read(path, part, parts):
    with _open(path) as fh:
        dim, box = _header(fh, path)
        gas = fh.get("PartType0")
        if gas is None:
            raise ConfigError("initial.file", f"{path}: no PartType0 group (gas particles)")
        _, coordinates = _dataset(gas, path, ("Coordinates",))
        if len(coordinates.shape) != 2 or coordinates.shape[1] not in (dim, 3) or coordinates.shape[0] == 0:
            raise ConfigError("initial.file", f"{path}: PartType0/Coordinates must be N x {dim} or N x 3 "
                              f"with N > 0 (got {coordinates.shape})")
        n_all = coordinates.shape[0]
        start, stop = n_all * part // parts, n_all * (part + 1) // parts
        pos = np.asarray(coordinates[start:stop], dtype=float)
        n = len(pos)
        fields = {}
        table = np.ravel(fh["Header"].attrs.get("MassTable", [0.0]))
        if "Masses" not in gas and len(table) and np.isfinite(table[0]) and table[0] > 0:
            fields["mass"] = np.full(n, float(table[0]))         # GADGET: one mass per type, no Masses block
        for key, names, width in (("vel", ("Velocities",), coordinates.shape[1]), ("mass", ("Masses",), None),
                                  ("u", ("InternalEnergy", "InternalEnergies"), None)):
            if key in fields:
                continue
            name, values = _dataset(gas, path, names)
            expected = (n_all, width) if width else (n_all,)
            if values.shape != expected:
                raise ConfigError("initial.file", f"{path}: PartType0/{name} has shape {values.shape}, "
                                  f"expected {expected}")
            fields[key] = np.asarray(values[start:stop], dtype=float)
        h_name, h = _rows(gas, path, ("SmoothingLengths", "SmoothingLength"), n_all, start, stop)
        id_name, ids = _rows(gas, path, ("ParticleIDs",), n_all, start, stop, integer=True)
        units = _units(fh)
    for name, values in (("Coordinates", pos), ("Velocities", fields["vel"])):
        if not np.all(np.isfinite(values)):
            raise ConfigError("initial.file", f"{path}: PartType0/{name} has non-finite values")
    for name, key in (("Masses", "mass"), ("InternalEnergy", "u")):
        if not np.all(np.isfinite(fields[key]) & (fields[key] > np.finfo(float).tiny)):
            raise ConfigError("initial.file", f"{path}: PartType0/{name} must be finite and > 0 (and normal)")
    for name, values in (("Coordinates", pos), ("Velocities", fields["vel"])):
        if np.any(values[:, dim:] != 0.0):
            raise ConfigError("initial.file", f"{path}: PartType0/{name} has non-zero components beyond "
                              f"Header/Dimension = {dim}, which a {dim}D run would lose")
    pos, vel = pos[:, :dim].copy(), fields["vel"][:, :dim].copy()      # a 1D/2D file's zero padding
    outside = np.any((pos < 0) | (pos >= box), axis=1)
    if outside.any():
        first = int(np.nonzero(outside)[0][0])
        raise ConfigError("initial.file", f"{path}: {int(outside.sum())} particles lie outside [0, BoxSize) "
                          f"(the first, index {start + first}, at {pos[first].tolist()})")
    if ids is None:
        ids = np.arange(start, stop, dtype=np.int64)
    else:
        if not np.issubdtype(np.asarray(ids).dtype, np.integer):
            raise ConfigError("initial.file", f"{path}: PartType0/{id_name} must be {n_all} integers")
        if np.asarray(ids).max(initial=0) > np.iinfo(np.int64).max or np.asarray(ids).min(initial=0) < 0:
            raise ConfigError("initial.file", f"{path}: PartType0/{id_name} must lie in 0 .. 2^63 - 1")
        ids = np.asarray(ids).astype(np.int64)
        if len(np.unique(ids)) != n:
            raise ConfigError("initial.file", f"{path}: PartType0/{id_name} has duplicate ids")
    if h is not None:
        if not np.all(np.isfinite(h) & (np.asarray(h) > 0)):
            raise ConfigError("initial.file", f"{path}: PartType0/{h_name} must be {n_all} finite values > 0")
        spacing = np.asarray(h, dtype=float) / SWIFT_ETA
    else:
        spacing = np.full(n, float(np.prod(box) / n_all) ** (1.0 / dim))
    return InitialConditionFile(dim, box, pos, vel, fields["mass"], fields["u"], ids, spacing, units)
