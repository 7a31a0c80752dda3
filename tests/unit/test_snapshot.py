"""Tests for pasph.io.snapshot: swiftsimio compatibility, bit-exact round trips,
atomic writes and clear errors for bad files.

No swiftsimio warnings are filtered: with the metadata we write (Cells with
MinPositions/MaxPositions, full unit attributes) swiftsimio 12 emits none.
"""

from __future__ import annotations

import math
import os

import h5py
import numpy as np
import pytest

from pasph.core.units import CM_PER_MPC, G_PER_MSUN, UnitSystem
from pasph.io import snapshot_writer
from pasph.io.snapshot import (
    FIELDS,
    SnapshotError,
    read_snapshot,
    register_field,
    write_snapshot,
)

swiftsimio = pytest.importorskip("swiftsimio")
unyt = pytest.importorskip("unyt")

GAS_FIELDS = (
    "Coordinates",
    "Velocities",
    "Masses",
    "InternalEnergies",
    "Densities",
    "Pressures",
    "SmoothingLengths",
    "ParticleIDs",
    "Accelerations",
    "InternalEnergyRates",
    "SoundSpeeds",
)

METADATA = {
    "scene": {
        "name": "sod",
        "gamma": 5.0 / 3.0,
        "cfl": 0.3,
        "left": {"rho": 1.0, "P": 1.0},
        "right": {"rho": 0.125, "P": 0.1},
        "n_per_side": [64, 8],
    },
    "step": 123,
    "dt": 0.1 + 0.2,  # 0.30000000000000004
    "tiny": 5e-324,  # smallest subnormal
    "third": 1.0 / 3.0,
    "neg_zero": -0.0,
    "huge": 1.7976931348623157e308,
    "big_int": 2**63 + 12345,
    "flags": [True, False, None],
    "label": "caf\u00e9 \u03b3",
    "pasph_version": "0.1.0",
}


def make_gas(dimension: int, n: int, rng: np.random.Generator, dtype=np.float64) -> dict:
    d = dimension
    gas = {
        "Coordinates": rng.random((n, d)).astype(dtype),
        "Velocities": rng.standard_normal((n, d)).astype(dtype),
        "Masses": rng.random(n).astype(dtype) + 0.5,
        "InternalEnergies": rng.random(n).astype(dtype) + 1.0,
        "Densities": rng.random(n).astype(dtype) + 0.1,
        "Pressures": rng.random(n).astype(dtype),
        "SmoothingLengths": rng.random(n).astype(dtype) * 0.1,
        "ParticleIDs": rng.permutation(n).astype(np.int64) + 1,
        "Accelerations": rng.standard_normal((n, d)).astype(dtype),
        "InternalEnergyRates": rng.standard_normal(n).astype(dtype),
        "SoundSpeeds": rng.random(n).astype(dtype),
    }
    return gas


def write(path, dimension, gas, units=None, metadata=None, **kw):
    kw.setdefault("box_size", [1.0, 2.0, 3.0][:dimension])
    kw.setdefault("time", 0.25)
    species = kw.pop("species", {"PartType0": gas})
    write_snapshot(
        path,
        dimension=dimension,
        species=species,
        units=units if units is not None else UnitSystem(),
        metadata=METADATA if metadata is None else metadata,
        **kw,
    )


def leftovers(directory) -> list[str]:
    return sorted(name for name in os.listdir(directory) if ".tmp-" in name)


# ----------------------------------------------------------------- units
def test_unit_systems():
    assert UnitSystem.from_name("dimensionless") == UnitSystem()
    assert UnitSystem.from_name("cgs") == UnitSystem()
    astro = UnitSystem.from_name("astro")
    assert astro.length_cgs == CM_PER_MPC
    assert astro.mass_cgs == 1e10 * G_PER_MSUN
    assert astro.velocity_cgs == pytest.approx(1e5, rel=1e-14)  # 1 km/s
    assert astro.density_cgs(2) == pytest.approx(astro.mass_cgs / astro.length_cgs**2)
    assert astro.pressure_cgs(3) == pytest.approx(
        astro.mass_cgs / astro.length_cgs / astro.time_cgs**2
    )
    with pytest.raises(ValueError, match="nonsense.*dimensionless"):
        UnitSystem.from_name("nonsense")
    with pytest.raises(ValueError):
        UnitSystem(length_cgs=0.0)


# ----------------------------------------------------------------- swiftsimio
@pytest.mark.parametrize("unit_name", ["dimensionless", "astro"])
@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_swiftsimio_loads_snapshot(tmp_path, dimension, unit_name):
    d = dimension
    rng = np.random.default_rng(10 * d + len(unit_name))
    n = 37
    gas = make_gas(d, n, rng)
    units = UnitSystem.from_name(unit_name)
    path = tmp_path / f"snapshot_{d}d_{unit_name}.hdf5"
    box = [1.0, 2.0, 3.0][:d]
    write(path, d, gas, units=units, box_size=box, time=0.75,
          hydro_scheme={"Adiabatic index": 5.0 / 3.0})

    data = swiftsimio.load(path)
    md = data.metadata
    assert int(md.dimension) == d
    assert md.n_gas == n
    assert float(md.time.value) == 0.75
    assert md.time.to("s").value == pytest.approx(0.75 * units.time_cgs, rel=2e-5)
    np.testing.assert_array_equal(md.boxsize.value[:d], box)
    assert md.gas_gamma == pytest.approx(5.0 / 3.0)
    assert md.run_name == "pasph"

    g = data.gas
    # raw values (in the file's code units) are exactly what was written
    expect = {
        "coordinates": gas["Coordinates"],
        "velocities": gas["Velocities"],
        "accelerations": gas["Accelerations"],
        "masses": gas["Masses"],
        "densities": gas["Densities"],
        "internal_energies": gas["InternalEnergies"],
        "pressures": gas["Pressures"],
        "smoothing_lengths": gas["SmoothingLengths"],
        "particle_ids": gas["ParticleIDs"],
        "sound_speeds": gas["SoundSpeeds"],
        "internal_energy_rates": gas["InternalEnergyRates"],
    }
    for name, ref in expect.items():
        arr = np.asarray(getattr(g, name).value)
        if ref.ndim == 2:  # vectors come back padded to 3 components
            assert arr.shape == (n, 3), name
            assert np.all(arr[:, d:] == 0), name
            arr = arr[:, :d]
        np.testing.assert_array_equal(arr, ref, err_msg=name)
    assert np.issubdtype(g.particle_ids.dtype, np.integer)

    # units: dimensions and cgs values
    dims = unyt.dimensions
    L, M, T = dims.length, dims.mass, dims.time
    expected_dims = {
        "coordinates": (L, "cm", units.length_cgs),
        "smoothing_lengths": (L, "cm", units.length_cgs),
        "velocities": (L / T, "cm/s", units.velocity_cgs),
        "accelerations": (L / T**2, "cm/s**2", units.acceleration_cgs),
        "masses": (M, "g", units.mass_cgs),
        "densities": (M / L**d, f"g/cm**{d}", units.density_cgs(d)),
        "internal_energies": (L**2 / T**2, "erg/g", units.energy_per_mass_cgs),
        "pressures": (M * L ** (2 - d) / T**2, f"g*cm**{2 - d}/s**2", units.pressure_cgs(d)),
        "sound_speeds": (L / T, "cm/s", units.velocity_cgs),
    }
    # swiftsimio rounds each base unit to 5 significant figures (e.g. the astro
    # time unit becomes 977.79 Gyr) so unit conversions agree to ~1e-5 only.
    rtol = 1e-12 if unit_name == "dimensionless" else 3e-5
    for name, (dimension_expr, cgs_unit, factor) in expected_dims.items():
        field = getattr(g, name)
        assert field.units.dimensions == dimension_expr, name
        cgs = np.asarray(field.to(cgs_unit).value)
        ref = expect[name]
        if cgs.ndim == 2:
            cgs = cgs[:, :d]
        np.testing.assert_allclose(cgs, ref * factor, rtol=rtol, err_msg=name)
    assert g.particle_ids.units == unyt.dimensionless
    # lengths are exact apart from unyt's parsec value (1.7e-10 relative)
    np.testing.assert_allclose(
        g.coordinates.to("cm").value[:, :d], gas["Coordinates"] * units.length_cgs, rtol=1e-9
    )

    # the cosmology is off and metadata is available through Parameters
    assert md.cosmology is None
    assert md.parameters["scene:name"] == b"sod"
    assert float(md.parameters["scene:gamma"]) == 5.0 / 3.0


@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_swiftsimio_tensor_and_flags(tmp_path, dimension):
    d = dimension
    rng = np.random.default_rng(d)
    n = 9
    gas = make_gas(d, n, rng)
    gas["HTensor"] = rng.random((n, d, d))
    gas["CausticFlag"] = (rng.random(n) > 0.5).astype(np.int8)
    gas["ViscosityAlpha"] = rng.random(n)
    gas["Temperatures"] = rng.random(n) * 1e4
    path = tmp_path / "t.hdf5"
    write(path, d, gas, units=UnitSystem.from_name("astro"))
    g = swiftsimio.load(path).gas
    np.testing.assert_array_equal(g.htensor.value, gas["HTensor"])
    assert g.htensor.units.dimensions == unyt.dimensions.length
    np.testing.assert_array_equal(g.caustic_flag.value, gas["CausticFlag"])
    assert g.caustic_flag.dtype == np.int8
    assert g.caustic_flag.units == unyt.dimensionless
    np.testing.assert_array_equal(g.viscosity_alpha.value, gas["ViscosityAlpha"])
    assert g.temperatures.units == unyt.K

    s = read_snapshot(path)
    assert s.gas["HTensor"].shape == (n, d, d)
    assert s.gas["CausticFlag"].dtype == np.int8


def test_swiftsimio_mask_works(tmp_path):
    rng = np.random.default_rng(5)
    gas = make_gas(2, 50, rng)
    path = tmp_path / "m.hdf5"
    write(path, 2, gas, box_size=1.0)
    mask = swiftsimio.mask(path)
    box = mask.metadata.boxsize
    mask.constrain_spatial([[0.0 * box[0], 0.5 * box[0]], None, None])
    data = swiftsimio.load(path, mask=mask)
    # a single top-level cell: everything is selected
    assert data.gas.masses.shape == (50,)


def test_empty_species_and_dark_matter(tmp_path):
    rng = np.random.default_rng(7)
    gas = make_gas(3, 0, rng)
    dm = {k: v for k, v in make_gas(3, 6, rng).items()
          if k in ("Coordinates", "Velocities", "Masses", "ParticleIDs")}
    path = tmp_path / "empty.hdf5"
    write(path, 3, gas, species={"PartType0": gas, "PartType1": dm})

    data = swiftsimio.load(path)
    assert data.metadata.n_gas == 0
    assert data.metadata.n_dark_matter == 6
    assert data.gas.coordinates.shape == (0, 3)
    assert data.gas.masses.shape == (0,)
    np.testing.assert_array_equal(data.dark_matter.masses.value, dm["Masses"])

    s = read_snapshot(path)
    assert s.species["PartType0"]["Coordinates"].shape == (0, 3)
    assert s.species["PartType0"]["Masses"].shape == (0,)
    np.testing.assert_array_equal(s.species["PartType1"]["Coordinates"], dm["Coordinates"])


# ----------------------------------------------------------------- round trip
def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _same_json(a, b) -> bool:
    """Structural equality with floats compared bit for bit (NaN == NaN, -0.0 != 0.0)."""
    if isinstance(a, float) or isinstance(b, float):
        return type(a) is type(b) and (
            (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
        )
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(_same_json(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same_json, a, b))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_read_snapshot_round_trip_bit_exact(tmp_path, dimension):
    d = dimension
    rng = np.random.default_rng(100 + d)
    gas = make_gas(d, 25, rng)
    gas["Masses"] = gas["Masses"].astype(np.float32)  # mixed precisions survive
    gas["ParticleIDs"] = gas["ParticleIDs"].astype(np.uint64)
    gas["HTensor"] = rng.random((25, d, d))
    metadata = dict(METADATA, nan=float("nan"), inf=float("-inf"))
    units = UnitSystem.from_name("astro")
    box = rng.random(d) + 0.5
    t = 0.1 + 0.7
    a = 1.0 / 3.0
    path = tmp_path / "snapshot_0003.hdf5"
    write(path, d, gas, units=units, metadata=metadata, box_size=box, time=t,
          scale_factor=a, run_name="roundtrip")

    s = read_snapshot(path)
    assert s.dimension == d
    assert _same_bits(s.box_size, box)
    assert s.time == t and s.scale_factor == a
    assert s.units == units
    assert s.run_name == "roundtrip"
    assert _same_json(metadata, s.metadata)
    assert set(s.gas) == set(gas)
    for name, ref in gas.items():
        assert _same_bits(s.gas[name], ref), name

    # writing what was read reproduces identical arrays and metadata
    path2 = tmp_path / "snapshot_0004.hdf5"
    write_snapshot(path2, dimension=s.dimension, box_size=s.box_size, time=s.time,
                   species=s.species, units=s.units, metadata=s.metadata,
                   scale_factor=s.scale_factor)
    s2 = read_snapshot(path2)
    assert _same_json(s.metadata, s2.metadata)
    for name in gas:
        assert _same_bits(s2.gas[name], s.gas[name]), name

    # swiftsimio applies the scale factor to physical conversions
    data = swiftsimio.load(path)
    assert float(data.metadata.scale_factor) == a
    assert float(data.metadata.redshift) == pytest.approx(2.0)


def test_metadata_validation(tmp_path):
    gas = make_gas(1, 3, np.random.default_rng(0))
    path = tmp_path / "x.hdf5"
    with pytest.raises(ValueError, match="not JSON-serialisable"):
        write(path, 1, gas, metadata={"bad": np.zeros(3)})
    with pytest.raises(ValueError, match="not a string"):
        write(path, 1, gas, metadata={"nested": {1: "int key"}})
    assert not path.exists() and leftovers(tmp_path) == []
    # numpy scalars are accepted and stored as plain JSON numbers
    write(path, 1, gas, metadata={"n": np.int64(4), "x": np.float32(0.1)})
    md = read_snapshot(path).metadata
    assert md == {"n": 4, "x": float(np.float32(0.1))}


def test_invalid_arguments(tmp_path):
    rng = np.random.default_rng(1)
    path = tmp_path / "bad.hdf5"
    gas = make_gas(2, 4, rng)
    with pytest.raises(ValueError, match="unknown field 'Bogus'"):
        write(path, 2, dict(gas, Bogus=np.zeros(4)))
    with pytest.raises(ValueError, match=r"expected shape \(N, 2\)"):
        write(path, 2, dict(gas, Coordinates=np.zeros((4, 3))))
    with pytest.raises(ValueError, match="particle number"):
        write(path, 2, dict(gas, Masses=np.ones(5)))
    with pytest.raises(ValueError, match="SmoothingLengths"):
        write(path, 2, {k: v for k, v in gas.items() if k != "SmoothingLengths"})
    with pytest.raises(ValueError, match="PartType0"):
        write(path, 2, gas, species={"PartType1": gas})
    with pytest.raises(ValueError, match="dimension"):
        write(path, 4, gas, box_size=[1, 1, 1, 1])
    with pytest.raises(ValueError, match="float array"):
        write(path, 2, dict(gas, Masses=np.array([object()] * 4)))
    assert not path.exists() and leftovers(tmp_path) == []


def test_register_field(tmp_path):
    name = "TestOnlyEntropies"
    try:
        register_field(name, mass=1, length=1, time=-2, length_per_dim=-1,
                       description="test field")
        register_field(name, mass=1, length=1, time=-2, length_per_dim=-1,
                       description="test field")  # identical: no-op
        with pytest.raises(ValueError, match="already registered"):
            register_field(name, mass=2)
        rng = np.random.default_rng(3)
        gas = make_gas(2, 5, rng)
        gas[name] = rng.random(5)
        path = tmp_path / "r.hdf5"
        write(path, 2, gas, units=UnitSystem.from_name("astro"))
        field = swiftsimio.load(path).gas.test_only_entropies
        dims = unyt.dimensions
        assert field.units.dimensions == dims.mass / dims.length / dims.time**2
        np.testing.assert_array_equal(field.value, gas[name])
    finally:
        FIELDS.pop(name, None)
    for builtin in ("HTensor", "CausticFlag", "ViscosityAlpha", "Temperatures", *GAS_FIELDS):
        assert builtin in FIELDS


# ----------------------------------------------------------------- atomic writes
def test_atomic_write_failure_mid_write(tmp_path, monkeypatch):
    rng = np.random.default_rng(11)
    gas = make_gas(3, 20, rng)
    final = tmp_path / "snapshot_0003.hdf5"
    expected_tmp = tmp_path / f".snapshot_0003.hdf5.tmp-{os.getpid()}"

    # an older snapshot under the final name must survive a failed rewrite
    write(final, 3, gas, metadata={"version": "old"})
    old_bytes = final.read_bytes()

    original = h5py.Group.create_dataset
    seen = {}

    def failing_create_dataset(self, name, *args, **kwargs):
        if name == "Densities":
            seen["tmp_existed"] = expected_tmp.exists()
            seen["file"] = self.file.filename
            # what h5py raises for data it cannot store
            return original(self, name, data=np.array([object()] * 20))
        return original(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing_create_dataset)
    with pytest.raises(TypeError, match="no native HDF5 equivalent"):
        write(final, 3, gas, metadata={"version": "new"})
    monkeypatch.undo()

    assert seen["tmp_existed"]
    assert seen["file"] == str(expected_tmp)
    assert leftovers(tmp_path) == []
    assert final.read_bytes() == old_bytes
    assert read_snapshot(final).metadata == {"version": "old"}


def test_atomic_write_no_file_on_failure(tmp_path, monkeypatch):
    rng = np.random.default_rng(12)
    gas = make_gas(1, 8, rng)
    final = tmp_path / "snapshot_0000.hdf5"

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(snapshot_writer, "_write_dataset", disk_full)
    with pytest.raises(OSError, match="No space left"):
        write(final, 1, gas)
    monkeypatch.undo()
    assert not final.exists()
    assert os.listdir(tmp_path) == []

    # the final rename itself failing (target is a directory) also cleans up
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep").write_text("x")
    with pytest.raises(OSError):
        write(tmp_path / "taken", 1, gas)
    assert leftovers(tmp_path) == []
    assert (tmp_path / "taken" / "keep").read_text() == "x"


def test_atomic_write_replaces_existing(tmp_path, monkeypatch):
    rng = np.random.default_rng(13)
    final = tmp_path / "s.hdf5"
    write(final, 2, make_gas(2, 4, rng), metadata={"step": 1})
    renames = []
    real_replace = os.replace

    def spy(src, dst):
        renames.append((os.path.basename(src), os.path.basename(dst)))
        assert read_snapshot(src).metadata == {"step": 2}  # complete before rename
        return real_replace(src, dst)

    monkeypatch.setattr(snapshot_writer.os, "replace", spy)
    write(final, 2, make_gas(2, 4, rng), metadata={"step": 2})
    assert renames == [(f".s.hdf5.tmp-{os.getpid()}", "s.hdf5")]
    assert read_snapshot(final).metadata == {"step": 2}
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------- corrupt files
@pytest.fixture
def good_snapshot(tmp_path):
    path = tmp_path / "good.hdf5"
    write(path, 2, make_gas(2, 200, np.random.default_rng(2)))
    return path


def _expect_error(path, *fragments):
    with pytest.raises(SnapshotError) as info:
        read_snapshot(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_missing_and_non_hdf5_files(tmp_path):
    _expect_error(tmp_path / "nope.hdf5", "no such file")
    text = tmp_path / "notes.hdf5"
    text.write_text("this is not HDF5\n" * 10)
    _expect_error(text, "not an HDF5 file")
    empty = tmp_path / "empty.hdf5"
    empty.write_bytes(b"")
    _expect_error(empty, "not an HDF5 file")
    _expect_error(tmp_path, "directory")


def test_truncated_file(good_snapshot, tmp_path):
    data = good_snapshot.read_bytes()
    for fraction in (0.5, 0.9):
        cut = tmp_path / f"cut_{fraction}.hdf5"
        cut.write_bytes(data[: int(len(data) * fraction)])
        _expect_error(cut)
    header_only = tmp_path / "cut_tiny.hdf5"
    header_only.write_bytes(data[:600])
    _expect_error(header_only)


def test_incomplete_files(good_snapshot, tmp_path):
    def variant(name, edit):
        path = tmp_path / name
        path.write_bytes(good_snapshot.read_bytes())
        with h5py.File(path, "r+") as f:
            edit(f)
        return path

    _expect_error(variant("noheader.hdf5", lambda f: f.__delitem__("Header")),
                  "missing group /Header")
    _expect_error(variant("nogas.hdf5", lambda f: f.__delitem__("PartType0")),
                  "PartType0")
    _expect_error(variant("nocoords.hdf5", lambda f: f.__delitem__("PartType0/Coordinates")),
                  "Coordinates")
    _expect_error(variant("nounits.hdf5", lambda f: f.__delitem__("Units")), "/Units")
    _expect_error(variant("nodim.hdf5", lambda f: f["Header"].attrs.__delitem__("Dimension")),
                  "Dimension")

    def bad_count(f):
        counts = f["Header"].attrs["NumPart_ThisFile"].copy()
        counts[0] += 1
        f["Header"].attrs["NumPart_ThisFile"] = counts

    _expect_error(variant("count.hdf5", bad_count), "NumPart_ThisFile")

    def bad_json(f):
        del f["pasph/metadata_json"]
        f["pasph"].create_dataset("metadata_json", data="{not json",
                                  dtype=h5py.string_dtype("utf-8"))

    _expect_error(variant("json.hdf5", bad_json), "metadata_json")

