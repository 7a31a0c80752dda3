"""Reading a snapshot file (`read_snapshot`), whole or a rank's rows, with every problem named."""

from __future__ import annotations

import json
import os
from typing import Any

import h5py
import numpy as np

from pasph.core.units import UnitSystem
from pasph.io.datasets import FIELDS, REQUIRED_FIELDS, Snapshot, SnapshotError
from pasph.io.hygiene import not_a_regular_file

def _decode(value: Any) -> str:
    if isinstance(value, np.ndarray):
        value = value.reshape(-1)[0] if value.size else b""
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8", errors="replace")
    return str(value)


class _Context:
    """Remembers what is being read, for error messages."""

    def __init__(self) -> None:
        self.item = "the file"


def _attr(obj: h5py.HLObject, name: str, path: str, ctx: _Context) -> Any:
    ctx.item = f"attribute {obj.name}/{name}" if obj.name != "/" else f"attribute /{name}"
    if name not in obj.attrs:
        where = obj.name if obj.name != "/" else "the root group"
        raise SnapshotError(f"{path}: missing attribute {name!r} in {where}")
    return obj.attrs[name]


def _group(f: h5py.File, name: str, path: str, ctx: _Context) -> h5py.Group:
    ctx.item = f"group /{name}"
    obj = f.get(name)
    if obj is None:
        raise SnapshotError(f"{path}: missing group /{name}")
    if not isinstance(obj, h5py.Group):
        raise SnapshotError(f"{path}: /{name} is not a group")
    return obj


def _first(value: Any) -> Any:
    arr = np.asarray(value).reshape(-1)
    if arr.size == 0:
        raise ValueError("empty attribute")
    return arr[0]


def check_virtual_sources(dataset, path: str, name: str) -> None:
    """A virtual dataset reads its missing source files as zeros: name the first missing one instead."""
    here = os.path.dirname(os.path.abspath(path))
    for source in dataset.virtual_sources():
        file = source.file_name
        full = file if os.path.isabs(file) else os.path.join(here, file)
        if file != "." and not os.path.exists(full):
            raise SnapshotError(f"{path}: {name} is a virtual dataset over {file}, which is missing "
                                f"(a per-rank file of a multi-rank run)")
        if file != "." and not_a_regular_file(full) is not None:
            raise SnapshotError(f"{path}: {name}: its source {file} {not_a_regular_file(full)}")
        if file != "." and os.path.exists(full):
            try:
                with h5py.File(full, "r") as fh:
                    if source.dset_name not in fh:
                        raise SnapshotError(f"{path}: {name}: {file} has no {source.dset_name}")
            except OSError:
                raise SnapshotError(f"{path}: {name}: {file} is not a readable HDF5 file") from None


RANK_FILE_IDENTITY = ("time", "step", "next_output", "initial_totals", "config")


def stored_metadata(fh: h5py.File, path: str) -> dict:
    """The run's metadata a pasph file stores (/pasph/metadata_json), parsed."""
    raw = fh["pasph/metadata_json"][()]
    try:
        return json.loads(raw.decode("utf-8") if isinstance(raw, bytes) else str(raw))
    except ValueError as exc:
        raise SnapshotError(f"{path}: /pasph/metadata_json is not valid JSON: {exc}") from None


def check_rank_files(f: h5py.File, path: str, metadata: dict) -> None:
    """A master's rank files must be parts of the same snapshot of the same run: their metadata's time,
    step, next output, initial totals and configuration equal the master's (a rank file swapped for one of
    a later snapshot, or of another run, is named instead of read)."""
    here = os.path.dirname(os.path.abspath(path))
    seen = set()
    for sname in f:
        group = f[sname]
        if not (sname.startswith("PartType") and isinstance(group, h5py.Group) and "Coordinates" in group
                and group["Coordinates"].is_virtual):
            continue
        for source in group["Coordinates"].virtual_sources():
            file = source.file_name
            full = file if os.path.isabs(file) else os.path.join(here, file)
            if file == "." or file in seen or not os.path.isfile(full):
                continue                  # missing files are check_virtual_sources' to name
            seen.add(file)
            try:
                with h5py.File(full, "r") as fh:
                    theirs = stored_metadata(fh, full)
            except (OSError, KeyError, SnapshotError):
                raise SnapshotError(f"{path}: its rank file {file} has no readable pasph metadata") from None
            for key in RANK_FILE_IDENTITY:
                if theirs.get(key) != metadata.get(key):
                    raise SnapshotError(f"{path}: its rank file {file} is not part of it ({key} differs: a rank "
                                        "file of another snapshot or run)")


def read_snapshot(path: str | os.PathLike, rows=None) -> Snapshot:
    """Read a snapshot written by :func:`write_snapshot` (or a single-file SWIFT snapshot).

    `rows(metadata, species, n)` -> (start, stop), when given, picks the rows of each particle type to read
    (a restart on N ranks reads each rank's own rows only); every dataset's full length is still checked.

    Raises SnapshotError, naming the file and the missing or bad item, for a
    missing, non-HDF5, truncated or incomplete file.
    """
    p = os.fspath(path)
    problem = not_a_regular_file(p)
    if problem is not None:
        raise SnapshotError(f"{p}: {problem}")
    try:
        handle = h5py.File(p, "r")
    except Exception as exc:  # h5py raises OSError (or others) for unreadable files
        try:
            is_hdf5 = h5py.is_hdf5(p)
        except Exception:
            is_hdf5 = False
        if not is_hdf5:
            raise SnapshotError(f"{p}: not an HDF5 file") from None
        raise SnapshotError(
            f"{p}: cannot open HDF5 file (truncated or corrupt?): {exc}"
        ) from None
    ctx = _Context()
    try:
        with handle:
            return _read_open(handle, p, ctx, rows)
    except SnapshotError:
        raise
    except Exception as exc:
        raise SnapshotError(
            f"{p}: corrupt or unreadable snapshot while reading {ctx.item}: "
            f"{type(exc).__name__}: {exc}"
        ) from None


def _read_open(f: h5py.File, p: str, ctx: _Context, rows=None) -> Snapshot:
    header = _group(f, "Header", p, ctx)
    dimension = int(_first(_attr(header, "Dimension", p, ctx)))
    if dimension not in (1, 2, 3):
        raise SnapshotError(f"{p}: Header/Dimension is {dimension}, expected 1, 2 or 3")
    box_raw = np.asarray(_attr(header, "BoxSize", p, ctx), dtype=np.float64).reshape(-1)
    if box_raw.size == 1:
        box = np.repeat(box_raw, dimension)
    elif box_raw.size >= dimension:
        box = box_raw[:dimension].copy()
    else:
        raise SnapshotError(f"{p}: Header/BoxSize has {box_raw.size} values for a {dimension}D run")
    time = float(_first(_attr(header, "Time", p, ctx)))
    scale_factor = float(_first(header.attrs["Scale-factor"])) if "Scale-factor" in header.attrs else 1.0
    num_part = np.asarray(_attr(header, "NumPart_ThisFile", p, ctx), dtype=np.int64).reshape(-1)
    run_name = _decode(header.attrs["RunName"]) if "RunName" in header.attrs else ""

    ugroup = _group(f, "Units", p, ctx)
    unit_values = {}
    for key, attr_name in (
        ("mass_cgs", "Unit mass in cgs (U_M)"),
        ("length_cgs", "Unit length in cgs (U_L)"),
        ("time_cgs", "Unit time in cgs (U_t)"),
        ("temperature_cgs", "Unit temperature in cgs (U_T)"),
        ("current_cgs", "Unit current in cgs (U_I)"),
    ):
        if attr_name in ugroup.attrs or key in ("mass_cgs", "length_cgs", "time_cgs"):
            unit_values[key] = float(_first(_attr(ugroup, attr_name, p, ctx)))
    try:
        units = UnitSystem(**unit_values)
    except ValueError as exc:
        raise SnapshotError(f"{p}: bad Units group: {exc}") from None

    metadata: dict = {}
    format_version = 0
    extra: dict = {}
    pg = f.get("pasph")
    if isinstance(pg, h5py.Group):
        if "format_version" in pg.attrs:
            format_version = int(_first(pg.attrs["format_version"]))
        if "pasph_version" in pg.attrs:
            extra["pasph_version"] = _decode(pg.attrs["pasph_version"])
        ctx.item = "dataset /pasph/metadata_json"
        if "metadata_json" not in pg:
            raise SnapshotError(f"{p}: missing dataset /pasph/metadata_json")
        metadata = stored_metadata(f, p)
        if "box_size" in pg:
            ctx.item = "dataset /pasph/box_size"
            stored = np.asarray(pg["box_size"][()], dtype=np.float64).reshape(-1)
            if stored.size == dimension:
                box = stored

    if metadata:
        check_rank_files(f, p, metadata)
    extra["groups"] = sorted(f.keys())
    species: dict[str, dict[str, np.ndarray]] = {}
    for index in range(max(len(num_part), 1)):
        sname = f"PartType{index}"
        if sname not in f:
            if index == 0:
                raise SnapshotError(f"{p}: missing group /PartType0 (gas particles)")
            continue
        group = _group(f, sname, p, ctx)
        n = int(num_part[index]) if index < len(num_part) else None
        start, stop = rows(metadata, sname, n) if rows is not None and n is not None else (0, None)
        fields: dict[str, np.ndarray] = {}
        for name in group:
            link = group.get(name, getlink=True)
            if isinstance(link, h5py.SoftLink):
                continue  # aliases (e.g. SmoothingLength -> SmoothingLengths)
            obj = group[name]
            if not isinstance(obj, h5py.Dataset):
                continue
            ctx.item = f"dataset /{sname}/{name}"
            if obj.is_virtual:
                check_virtual_sources(obj, p, f"/{sname}/{name}")
            if obj.ndim == 0:
                raise SnapshotError(f"{p}: /{sname}/{name} is not a per-particle array")
            if n is not None and obj.shape[0] != n:
                raise SnapshotError(
                    f"{p}: /{sname}/{name} has {obj.shape[0]} rows but "
                    f"Header/NumPart_ThisFile[{index}] is {n}"
                )
            data = obj[start:stop]
            kind = _decode(obj.attrs["pasph field kind"]) if "pasph field kind" in obj.attrs else None
            if kind is None:
                spec = FIELDS.get(name)
                kind = spec.shape if spec is not None else "scalar"
            if kind == "vector" and data.ndim == 2:
                if data.shape[1] < dimension:
                    raise SnapshotError(
                        f"{p}: /{sname}/{name} has {data.shape[1]} components, "
                        f"fewer than the dimension {dimension}"
                    )
                if np.any(data[:, dimension:] != 0):
                    raise SnapshotError(f"{p}: /{sname}/{name} has non-zero components beyond the dimension "
                                        f"{dimension}, which a {dimension}D run would lose")
                data = np.ascontiguousarray(data[:, :dimension])
            fields[name] = data
        required = REQUIRED_FIELDS.get(sname, REQUIRED_FIELDS["default"])
        missing = [r for r in required if r not in fields]
        if missing:
            raise SnapshotError(f"{p}: /{sname} lacks required field(s): {', '.join(missing)}")
        species[sname] = fields

    return Snapshot(
        dimension=dimension,
        box_size=box,
        time=time,
        scale_factor=scale_factor,
        units=units,
        metadata=metadata,
        species=species,
        run_name=run_name,
        path=p,
        format_version=format_version,
        extra=extra,
    )
