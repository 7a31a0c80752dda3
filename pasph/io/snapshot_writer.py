"""Writing a snapshot file (`write_snapshot`): one file by one process, a rank's part, a master of
virtual datasets over rank files, or one file written collectively through MPI-IO; atomically."""

from __future__ import annotations

import json
import math
import os
import platform
import socket
import time as _time
from typing import Any, Mapping

import h5py
import numpy as np

from pasph.core.units import UnitSystem
from pasph.io.datasets import (_PARAM_VALUE_MAX, FIELDS, FORMAT_VERSION, NUM_PART_TYPES, REQUIRED_FIELDS,
                               FieldSpec)

# The top-level groups a snapshot holds besides its PartTypeN (a restart refuses any other: it would lose it).
WRITTEN_GROUPS = ("Header", "Units", "InternalCodeUnits", "Code", "Cosmology", "HydroScheme", "Parameters",
                  "Policy", "SubgridScheme", "pasph", "Cells")

def _pasph_version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("pasph")
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    import pasph

    return str(getattr(pasph, "__version__", "unknown"))


def _bytes_attr(text: str) -> np.bytes_:
    """Fixed-length byte string, as SWIFT writes (swiftsimio .decode()s some of them)."""
    return np.bytes_(str(text).encode("utf-8"))


def _part_type_index(name: str) -> int:
    if isinstance(name, str) and name.startswith("PartType") and name[8:].isdigit():
        index = int(name[8:])
        if 0 <= index < NUM_PART_TYPES and name == f"PartType{index}":
            return index
    raise ValueError(
        f"species name {name!r} is not PartType0 ... PartType{NUM_PART_TYPES - 1}"
    )


def _check_json(value: Any, where: str) -> Any:
    """Return a plain-JSON copy of ``value`` (numpy scalars become Python scalars)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)  # float32 -> float64 is exact
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(
                    f"metadata{where}: key {key!r} is not a string (JSON keys must be strings)"
                )
            out[key] = _check_json(item, f"{where}[{key!r}]")
        return out
    if isinstance(value, (list, tuple)):
        return [_check_json(item, f"{where}[{i}]") for i, item in enumerate(value)]
    raise ValueError(
        f"metadata{where}: value of type {type(value).__name__} is not JSON-serialisable"
    )


def _flatten_parameters(value: Any, prefix: str, out: dict[str, str]) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten_parameters(item, f"{prefix}:{key}" if prefix else (key or "_"), out)
        return
    text = value if isinstance(value, str) else json.dumps(value)
    if len(text) > _PARAM_VALUE_MAX:
        text = "<too long to mirror; see /pasph/metadata_json>"
    out[prefix or "_"] = text


def _unit_expression(spec: FieldSpec, units: UnitSystem, dimension: int) -> str:
    def power(symbol: str, exponent: float) -> str:
        if exponent == 0:
            return ""
        if exponent == 1:
            return symbol
        text = f"{exponent:g}"
        return f"{symbol}^{text}"

    exps = spec.exponents(dimension)
    a_exp = spec.a_exponent(dimension)
    code = [power("a", a_exp)] + [power(f"U_{k}", exps[k]) for k in ("M", "L", "t", "I", "T")]
    cgs = [power(u, exps[k]) for k, u in (("M", "g"), ("L", "cm"), ("t", "s"), ("I", "A"), ("T", "K"))]
    code_text = " ".join(c for c in code if c)
    cgs_text = " ".join(c for c in cgs if c) or "-"
    return f"{code_text} [ {cgs_text} ]".strip()


def _prepare_array(
    species_name: str, name: str, value: Any, dimension: int
) -> tuple[FieldSpec, np.ndarray]:
    """Validate one field and return (spec, array as it will be written)."""
    where = f"species[{species_name!r}][{name!r}]"
    spec = FIELDS.get(name)
    if spec is None:
        raise ValueError(
            f"{where}: unknown field {name!r}; register it first with "
            f"pasph.io.snapshot.register_field (known: {', '.join(sorted(FIELDS))})"
        )
    arr = np.asarray(value)
    d = dimension
    expected = {"scalar": "(N,)", "vector": f"(N, {d})", "tensor": f"(N, {d}, {d})"}[spec.shape]
    ok = (
        (spec.shape == "scalar" and arr.ndim == 1)
        or (spec.shape == "vector" and arr.ndim == 2 and arr.shape[1] == d)
        or (spec.shape == "tensor" and arr.ndim == 3 and arr.shape[1:] == (d, d))
    )
    if not ok:
        raise ValueError(f"{where}: expected shape {expected}, got {arr.shape}")

    if spec.kind == "float":
        if arr.dtype.kind in "biu":
            arr = arr.astype(np.float64)
        elif arr.dtype.kind != "f":
            raise ValueError(f"{where}: expected a float array, got dtype {arr.dtype}")
    elif spec.kind == "int":
        if arr.dtype.kind == "u":
            arr = arr.astype(np.uint64, copy=False)
        elif arr.dtype.kind in "ib":
            arr = arr.astype(np.int64, copy=False)
        else:
            raise ValueError(f"{where}: expected an integer array, got dtype {arr.dtype}")
    else:  # int8
        if arr.dtype.kind not in "biu":
            raise ValueError(f"{where}: expected an integer/bool array, got dtype {arr.dtype}")
        if arr.size and (arr.min() < -128 or arr.max() > 127):
            raise ValueError(f"{where}: values do not fit in int8")
        arr = arr.astype(np.int8, copy=False)

    if spec.shape == "vector" and d < 3:
        padded = np.zeros((arr.shape[0], 3), dtype=arr.dtype)
        padded[:, :d] = arr
        arr = padded
    return spec, arr


def _write_dataset(
    group: h5py.Group,
    spec: FieldSpec,
    data: np.ndarray,
    units: UnitSystem,
    dimension: int,
    scale_factor: float,
    sources: list | None = None,
    piece: tuple | None = None,
) -> None:
    if piece is not None:
        total, offset = piece
        dset = group.create_dataset(spec.name, shape=(total,) + data.shape[1:], dtype=data.dtype)
        if len(data):
            dset[offset:offset + len(data)] = data
    elif sources:
        layout = h5py.VirtualLayout(shape=data.shape, dtype=data.dtype)
        start = 0
        for file_name, count in sources:
            layout[start:start + count] = h5py.VirtualSource(
                file_name, f"{group.name}/{spec.name}", shape=(count,) + data.shape[1:])
            start += count
        dset = group.create_virtual_dataset(spec.name, layout, fillvalue=0)
    else:
        dset = group.create_dataset(spec.name, data=data)
    exps = spec.exponents(dimension)
    a_exp = spec.a_exponent(dimension)
    factor = spec.conversion_to_cgs(units, dimension)
    _set_attributes(dset, {
        "U_M exponent": np.array([exps["M"]]),
        "U_L exponent": np.array([exps["L"]]),
        "U_t exponent": np.array([exps["t"]]),
        "U_I exponent": np.array([exps["I"]]),
        "U_T exponent": np.array([exps["T"]]),
        "a-scale exponent": np.array([a_exp]),
        "h-scale exponent": np.array([0.0]),
        "Conversion factor to CGS (not including cosmological corrections)": np.array([factor]),
        "Conversion factor to physical CGS (including cosmological corrections)": np.array(
            [factor * scale_factor ** a_exp]),
        "Expression for physical CGS units": _bytes_attr(_unit_expression(spec, units, dimension)),
        "Description": _bytes_attr(spec.description or spec.name),
        "Lossy compression filter": _bytes_attr("None"),
        "Is Compressed": np.array([0], dtype=np.int32),
        "Value stored as physical": np.array([int(spec.physical)], dtype=np.int32),
        "Property can be converted to comoving": np.array([int(not spec.physical)], dtype=np.int32),
        "pasph field kind": _bytes_attr(spec.shape),
    })


_ATTRIBUTE_TYPES = {}     # (dtype, shape) -> (HDF5 type, dataspace) of the attributes `_set_attributes` writes


class _Attributes:
    """The new attributes of one object, set as `obj.attrs[name] = value` sets them (`_set_attributes`; a
    name already there is replaced, as h5py does)."""

    def __init__(self, obj):
        self.obj = obj

    def __setitem__(self, name, value):
        if name in self.obj.attrs:
            self.obj.attrs[name] = value
        else:
            _set_attributes(self.obj, {name: value})


def _set_attributes(obj, values):
    """New attributes of `obj` (NumPy arrays and byte strings) through h5py's low-level API, with the
    types and dataspaces `obj.attrs[name] = value` gives, made once per dtype and shape: the same file in
    half the time (a snapshot writes ~16 per dataset, 1000 on a 2-rank pancake: a third of its writing)."""
    for name, value in values.items():
        arr = np.asarray(value)
        if arr.dtype.kind not in "biufS":          # anything else as h5py writes it (str: variable-length UTF-8)
            obj.attrs[name] = value
            continue
        key = (arr.dtype.str, arr.shape)
        if key not in _ATTRIBUTE_TYPES:
            space = h5py.h5s.create(h5py.h5s.SCALAR) if arr.shape == () else h5py.h5s.create_simple(arr.shape)
            _ATTRIBUTE_TYPES[key] = (h5py.h5t.py_create(arr.dtype, logical=True), space)
        tid, space = _ATTRIBUTE_TYPES[key]
        h5py.h5a.create(obj.id, name.encode(), tid, space).write(np.ascontiguousarray(arr))


def _cosmology_attributes(cosmology):
    """The Cosmology attributes swiftsimio's astropy conversion reads, for a comoving run (else none)."""
    if cosmology is None:
        return {}
    return {"Omega_m": cosmology["Omega_m"], "Omega_lambda": cosmology["Omega_lambda"],
            "Omega_b": cosmology["Omega_b"], "Omega_cdm": cosmology["Omega_m"] - cosmology["Omega_b"],
            "Omega_r": 0.0, "Omega_k": 0.0, "w_0": -1.0, "w_a": 0.0, "h": cosmology["h"],
            "H0 [internal units]": cosmology["H0"]}


def _write_collective(tmp_path, final_path, mpi_comm, layout, kwargs) -> None:
    """The MPI-IO branch of write_snapshot: one file, every rank writing its slice."""
    error = None
    try:
        with h5py.File(tmp_path, "w", driver="mpio", comm=mpi_comm) as f:
            _write_file(f, **kwargs)
    except BaseException as exc:  # keep the ranks in step: decide together below
        error = exc
    failed = mpi_comm.allreduce(1 if error is not None else 0)
    if mpi_comm.Get_rank() == 0:
        if failed:
            try:
                os.remove(tmp_path)
            except OSError:
                pass
        else:
            os.replace(tmp_path, final_path)
    mpi_comm.Barrier()
    if error is not None:
        raise error
    if failed:
        raise OSError(f"{final_path}: another rank failed to write its part of the snapshot")


def _fsync_path(path: str, directory: bool = False) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        if directory:
            return  # not supported everywhere (e.g. Windows); best effort
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def write_snapshot(
    path: str | os.PathLike,
    *,
    dimension: int,
    box_size,
    time: float,
    species: dict[str, dict[str, np.ndarray]],
    units: UnitSystem,
    metadata: dict,
    scale_factor: float = 1.0,
    run_name: str = "pasph",
    hydro_scheme: Mapping[str, Any] | None = None,
    virtual_sources: Mapping[str, list] | None = None,
    collective=None,
    cosmology: Mapping[str, float] | None = None,
) -> None:
    """Write a snapshot atomically.

    With `virtual_sources` ({species: [(file name relative to this file, particle count), ...]})
    the particle datasets are HDF5 virtual datasets over the same datasets of those files, in order
    (the per-rank files of a parallel run); `species` then only gives shapes and dtypes.

    With `collective` = (mpi communicator, {species: (global count, this rank's offset)}) every rank
    calls this with its own particles and all write one file through MPI-IO (h5py built with MPI);
    the communicator is only handed to h5py.  The temporary name is rank 0's, and rank 0 renames.

    Parameters
    ----------
    path
        Final file name.  The data go to ``.<name>.tmp-<pid>`` in the same
        directory first and are renamed onto ``path`` once complete.
    dimension
        Number of spatial dimensions, 1, 2 or 3.
    box_size
        Box side lengths in code units: a scalar (all sides equal) or D values.
    time
        Simulation time in code units.
    species
        ``{"PartType0": {"Coordinates": (N, D) array, ...}, ...}``.  Every field
        must be registered in :data:`FIELDS`; ``PartType0`` is required (it may
        have zero particles) and must contain :data:`REQUIRED_FIELDS`.
    units
        The code unit system.
    metadata
        JSON-serialisable dict (string keys), stored losslessly.
    scale_factor
        Cosmological scale factor a (1 for non-cosmological runs).
    run_name
        Written to ``Header/RunName``.
    hydro_scheme
        Optional extra attributes for the SWIFT ``HydroScheme`` group, e.g.
        ``{"Adiabatic index": 5/3}`` (swiftsimio reads that one as ``gas_gamma``).
    cosmology
        A comoving run's background: ``Omega_m``, ``Omega_lambda``, ``Omega_b``, ``h`` and ``H0`` (code
        units).  The file then declares a cosmological run as SWIFT does (``Cosmology``, ``Policy`` and
        ``Parameters`` ``Cosmology:*``), so that swiftsimio builds its astropy cosmology and yt takes
        lengths as comoving.

    Raises
    ------
    ValueError
        Invalid arguments (nothing is written).
    OSError, ...
        Errors from writing; no file is left under ``path`` or the temporary name.
    """
    final_path = os.fspath(path)

    # ---- validate everything before touching the disk
    if not isinstance(dimension, (int, np.integer)) or isinstance(dimension, bool) or int(
        dimension
    ) not in (1, 2, 3):
        raise ValueError(f"dimension must be 1, 2 or 3, got {dimension!r}")
    d = int(dimension)
    box = np.asarray(box_size, dtype=np.float64).reshape(-1)
    if box.size == 1:
        box = np.repeat(box, d)
    if box.size != d:
        raise ValueError(f"box_size must be a scalar or have {d} values, got {box_size!r}")
    if not np.all(np.isfinite(box)) or np.any(box <= 0):
        raise ValueError(f"box_size must be finite and > 0, got {box_size!r}")
    time = float(time)
    if not math.isfinite(time):
        raise ValueError(f"time must be finite, got {time!r}")
    scale_factor = float(scale_factor)
    if not (math.isfinite(scale_factor) and scale_factor > 0):
        raise ValueError(f"scale_factor must be finite and > 0, got {scale_factor!r}")
    if not isinstance(units, UnitSystem):
        raise ValueError(f"units must be a pasph.core.units.UnitSystem, got {type(units).__name__}")
    if not isinstance(metadata, Mapping):
        raise ValueError(f"metadata must be a dict, got {type(metadata).__name__}")
    clean_metadata = _check_json(metadata, "")
    metadata_json = json.dumps(clean_metadata, allow_nan=True, sort_keys=False)
    if not isinstance(species, Mapping) or "PartType0" not in species:
        raise ValueError("species must be a dict containing at least 'PartType0' (it may be empty)")

    prepared: dict[str, tuple[int, int, list[tuple[FieldSpec, np.ndarray]]]] = {}
    for sname, fields in species.items():
        index = _part_type_index(sname)
        if not isinstance(fields, Mapping):
            raise ValueError(f"species[{sname!r}] must be a dict of arrays")
        required = REQUIRED_FIELDS.get(sname, REQUIRED_FIELDS["default"])
        missing = [f for f in required if f not in fields]
        if missing:
            raise ValueError(f"species[{sname!r}] lacks required field(s): {', '.join(missing)}")
        items = [_prepare_array(sname, fname, value, d) for fname, value in fields.items()]
        counts = {spec.name: arr.shape[0] for spec, arr in items}
        n = counts["Coordinates"]
        bad = {k: v for k, v in counts.items() if v != n}
        if bad:
            raise ValueError(
                f"species[{sname!r}]: fields disagree on the particle number "
                f"(Coordinates has {n}, but {bad})"
            )
        prepared[sname] = (index, n, items)

    box3 = np.full(3, float(box.max()))
    box3[:d] = box

    # ---- write to a temporary file, then rename
    directory = os.path.dirname(os.path.abspath(final_path))
    mpi_comm, layout = collective if collective is not None else (None, {})
    pid = os.getpid() if mpi_comm is None else mpi_comm.bcast(os.getpid(), root=0)
    tmp_path = os.path.join(directory, f".{os.path.basename(final_path)}.tmp-{pid}")
    if mpi_comm is not None:
        prepared = {sname: (index, layout[sname][0], items) for sname, (index, _n, items) in prepared.items()}
        return _write_collective(tmp_path, final_path, mpi_comm, layout, dict(
            d=d, box=box, box3=box3, time=time, scale_factor=scale_factor, units=units,
            metadata=clean_metadata, metadata_json=metadata_json, run_name=run_name, prepared=prepared,
            hydro_scheme=hydro_scheme, virtual_sources={}, slices=layout, cosmology=cosmology))
    try:
        with h5py.File(tmp_path, "w") as f:
            _write_file(
                f,
                d=d,
                box=box,
                box3=box3,
                time=time,
                scale_factor=scale_factor,
                units=units,
                metadata=clean_metadata,
                metadata_json=metadata_json,
                run_name=run_name,
                prepared=prepared,
                hydro_scheme=hydro_scheme,
                virtual_sources=virtual_sources or {},
                slices={},
                cosmology=cosmology,
            )
        _fsync_path(tmp_path)
        os.replace(tmp_path, final_path)
    except BaseException:
        try:
            os.remove(tmp_path)
        except OSError:
            pass  # never mask the original error
        raise
    _fsync_path(directory, directory=True)


def _write_file(
    f: h5py.File,
    *,
    d: int,
    box: np.ndarray,
    box3: np.ndarray,
    time: float,
    scale_factor: float,
    units: UnitSystem,
    metadata: dict,
    metadata_json: str,
    run_name: str,
    prepared: dict,
    hydro_scheme: Mapping[str, Any] | None,
    virtual_sources: Mapping[str, list],
    slices: Mapping[str, tuple],
    cosmology: Mapping[str, float] | None = None,
) -> None:
    version = _pasph_version()
    num_part = np.zeros(NUM_PART_TYPES, dtype=np.int64)
    can_have = np.zeros(NUM_PART_TYPES, dtype=np.int32)
    for index, n, _ in prepared.values():
        num_part[index] = n
        can_have[index] = 1
    redshift = 1.0 / scale_factor - 1.0

    # Header
    h = _Attributes(f.create_group("Header"))
    h["BoxSize"] = box3
    h["Dimension"] = np.array([d], dtype=np.int32)
    h["Time"] = np.array([time], dtype=np.float64)
    h["Scale-factor"] = np.array([scale_factor], dtype=np.float64)
    h["Redshift"] = np.array([redshift], dtype=np.float64)
    h["NumPart_ThisFile"] = num_part
    h["NumPart_Total"] = (num_part & 0xFFFFFFFF).astype(np.uint32)
    h["NumPart_Total_HighWord"] = (num_part >> 32).astype(np.uint32)
    h["NumFilesPerSnapshot"] = np.array([1], dtype=np.int32)
    h["ThisFile"] = np.array([0], dtype=np.int32)
    h["NumPartTypes"] = np.array([NUM_PART_TYPES], dtype=np.int32)
    h["CanHaveTypes"] = can_have
    h["MassTable"] = np.zeros(NUM_PART_TYPES, dtype=np.float64)
    h["InitialMassTable"] = np.zeros(NUM_PART_TYPES, dtype=np.float64)
    h["Flag_Entropy_ICs"] = np.zeros(NUM_PART_TYPES, dtype=np.uint32)
    h["Virtual"] = np.array([0], dtype=np.int32)
    h["OutputType"] = _bytes_attr("FullVolume")
    h["SelectOutput"] = _bytes_attr("Default")
    h["Code"] = _bytes_attr("pasph")
    h["RunName"] = _bytes_attr(run_name)
    h["System"] = _bytes_attr(socket.gethostname())
    h["Snapshot date"] = _bytes_attr(_time.strftime("%H:%M:%S %Y-%m-%d UTC", _time.gmtime()))

    # Code
    c = _Attributes(f.create_group("Code"))
    c["Code"] = _bytes_attr("pasph")
    c["pasph version"] = _bytes_attr(version)
    c["Git Branch"] = _bytes_attr("unknown")
    c["Git Revision"] = _bytes_attr("unknown")
    c["Git Date"] = _bytes_attr("unknown")
    c["HDF5 library version"] = _bytes_attr(h5py.version.hdf5_version)
    c["h5py version"] = _bytes_attr(h5py.version.version)
    c["numpy version"] = _bytes_attr(np.__version__)
    c["Python version"] = _bytes_attr(platform.python_version())

    # Cosmology
    cosmo = _Attributes(f.create_group("Cosmology"))
    cosmo["Cosmological run"] = np.array([int(cosmology is not None)], dtype=np.int32)
    cosmo["Scale-factor"] = np.array([scale_factor], dtype=np.float64)
    cosmo["Redshift"] = np.array([redshift], dtype=np.float64)
    for key, value in _cosmology_attributes(cosmology).items():
        cosmo[key] = np.array([value], dtype=np.float64)

    # Units (only the five base units: swiftsimio maps every attribute here)
    for group_name in ("Units", "InternalCodeUnits"):
        g = _Attributes(f.create_group(group_name))
        for key, value in units.as_swift_units().items():
            g[key] = np.array([value], dtype=np.float64)

    # HydroScheme
    hs = _Attributes(f.create_group("HydroScheme"))
    hs["Scheme"] = _bytes_attr("pasph SPH/ASPH")
    hs["Dimension"] = np.array([d], dtype=np.int32)
    for key, value in (hydro_scheme or {}).items():
        if isinstance(value, str):
            hs[str(key)] = _bytes_attr(value)
        else:
            hs[str(key)] = np.atleast_1d(np.asarray(value))

    # Parameters: SWIFT-style flattened mirror of the metadata (strings)
    params: dict[str, str] = {}
    _flatten_parameters(metadata, "", params)
    p = _Attributes(f.create_group("Parameters"))
    for key, value in params.items():
        p[key] = _bytes_attr(value)
    # what yt's SWIFT reader looks for (pasph.io.yt_frontend)
    p["InitialConditions:periodic"] = _bytes_attr(str(int(bool(metadata.get("periodic", 1)))))
    for key in ("Omega_m", "Omega_lambda", "Omega_b", "h"):
        if cosmology is not None:
            p[f"Cosmology:{key}"] = _bytes_attr(repr(float(cosmology[key])))
    policy = _Attributes(f.create_group("Policy"))
    policy["cosmological integration"] = np.array([int(cosmology is not None)], dtype=np.int32)
    policy["hydro"] = np.array([1], dtype=np.int32)
    f.create_group("SubgridScheme")

    # pasph: lossless restart information
    pg = f.create_group("pasph")
    _set_attributes(pg, {"format_version": np.array([FORMAT_VERSION], dtype=np.int32),
                         "pasph_version": _bytes_attr(version), "dimension": np.array([d], dtype=np.int32),
                         "metadata_encoding": _bytes_attr("JSON (UTF-8)")})
    # fixed-length UTF-8 bytes (variable-length strings cannot be written through MPI-IO)
    pg.create_dataset("metadata_json", data=np.bytes_(metadata_json.encode("utf-8")))
    pg.create_dataset("box_size", data=box)

    # Cells: one top-level cell spanning the box, so swiftsimio.mask() works
    cells = f.create_group("Cells")
    centre = 0.5 * box3
    cells.create_dataset("Centres", data=centre.reshape(1, 3))
    meta = _Attributes(cells.create_group("Meta-data"))
    meta["size"] = box3
    meta["dimension"] = np.array([1, 1, 1], dtype=np.int32)
    meta["nr_cells"] = np.array([1], dtype=np.int32)
    counts = cells.create_group("Counts")
    offsets = cells.create_group("OffsetsInFile")
    minpos = cells.create_group("MinPositions")
    maxpos = cells.create_group("MaxPositions")

    # Particle groups
    for sname, (index, n, items) in prepared.items():
        g = f.create_group(sname)
        _set_attributes(g, {"NumberOfParticles": np.array([n], dtype=np.int64)})
        sources = virtual_sources.get(sname)
        for spec, data in items:
            _write_dataset(g, spec, data, units, d, scale_factor, sources, slices.get(sname))
        coords = dict((spec.name, data) for spec, data in items)["Coordinates"]
        counts.create_dataset(sname, data=np.array([n], dtype=np.int64))
        offsets.create_dataset(sname, data=np.array([0], dtype=np.int64))
        if sources or sname in slices:
            lo, hi = np.zeros(3), box3.astype(np.float64)     # identical on every rank
        elif n:
            lo = coords.min(axis=0).astype(np.float64)
            hi = coords.max(axis=0).astype(np.float64)
        else:
            lo = hi = centre
        minpos.create_dataset(sname, data=lo.reshape(1, 3))
        maxpos.create_dataset(sname, data=hi.reshape(1, 3))
