"""Initial conditions from a SWIFT/GADGET-style HDF5 file (as `swiftsimio.Writer` writes them).

Read: `Header` attributes `BoxSize` (scalar or per dimension) and `Dimension` (default 3); `PartType0`
datasets `Coordinates` (N x 3, or N x D), `Velocities`, `Masses`, `InternalEnergy` or `InternalEnergies`,
optionally `SmoothingLength(s)` (the first guess of h) and `ParticleIDs` (default 0..N-1), soft links
followed; `Units` (the cgs value of the file's code units) when present.  No `Time` is needed.  Every
problem raises ConfigError naming the file and the dataset: a missing field, a wrong shape, a
non-finite or non-positive value, duplicate ids, a particle outside [0, BoxSize).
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


def _header(fh, path):
    header = fh.get("Header")
    if header is None or "BoxSize" not in header.attrs:
        raise ConfigError("initial.file", f"{path}: Header/BoxSize is missing")
    dim = np.ravel(header.attrs.get("Dimension", 3))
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
        for key, names, width in (("vel", ("Velocities",), coordinates.shape[1]), ("mass", ("Masses",), None),
                                  ("u", ("InternalEnergy", "InternalEnergies"), None)):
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
    pos, vel = pos[:, :dim].copy(), fields["vel"][:, :dim].copy()      # a 1D/2D file's extra columns: unused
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
