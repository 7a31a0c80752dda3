"""A yt frontend for pasph snapshots, found by `yt.load` through the `yt.frontends` entry point.

pasph snapshots have SWIFT's layout with `Header/Code = "pasph"`: yt's SWIFT reader reads them (fields,
units from `Units`), but picks files by `Code = "SWIFT"`, and its Gadget reader would claim them.  This
module registers `PasphDataset`, the SWIFT reader for `Code = "pasph"`, and makes the Gadget reader
decline pasph files, so that `yt.load("snapshot_0004.h5")` opens them.  A comoving run's snapshot declares
itself cosmological (`Policy/cosmological integration` = 1): yt's code_length is then comoving, and each
field's unit carries code_length to its scale-factor exponent only, the rest of its length dimension in
`pasph_length`, the same length physical, so that yt's physical values are right for every field
(comoving positions and densities; peculiar velocities and u, which pasph stores physical).
"""
import h5py
from unyt import dimensions
from yt.frontends.gadget.data_structures import GadgetHDF5Dataset
from yt.frontends.swift.data_structures import SwiftDataset
from yt.frontends.swift.fields import SwiftFieldInfo

from .snapshot import FIELDS

UNIT_NAMES = (("M", "code_mass"), ("L", "code_length"), ("t", "code_time"), ("T", "code_temperature"))


def yt_units(spec, dimension, comoving=False):
    """A registered field's code units as yt writes them (from its unit exponents in D dimensions); in a
    cosmological dataset (`comoving`) only the field's scale-factor exponent of its length is comoving."""
    exponents = spec.exponents(dimension)
    parts = []
    for key, name in UNIT_NAMES:
        exponent = exponents[key]
        if key == "L" and comoving:
            a_exponent = spec.a_exponent(dimension)
            parts += [f"code_length**{a_exponent:g}"] if a_exponent else []
            parts += [f"pasph_length**{exponent - a_exponent:g}"] if exponent != a_exponent else []
        elif exponent:
            parts.append(f"{name}**{exponent:g}")
    return "*".join(parts) or "dimensionless"


class PasphFieldInfo(SwiftFieldInfo):
    """SWIFT's fields (their yt aliases kept: ("gas", "density"), ...), plus every field pasph registers
    (io/snapshot.py FIELDS), each in pasph's own units for the run's dimension: in 1D and 2D densities and
    pressures are per D-volume (("PartType0", "Densities") in M L^-D), where SWIFT's reader would label
    them per 3-volume; yt's own ("gas", "density") is per 3-volume by definition, so it is not aliased to
    them there."""

    def __init__(self, ds, field_list, slice_info=None):
        dimension = ds.dimensionality
        comoving = ds.cosmological_simulation == 1
        swift = []
        for name, (units, aliases, display) in self.known_particle_fields:
            if name in FIELDS:
                units = yt_units(FIELDS[name], dimension, comoving)
                if units != yt_units(FIELDS[name], 3, comoving):
                    aliases = []      # yt's ("gas", "density"), ("gas", "pressure") are per 3-volume by definition
            swift.append((name, (units, aliases, display)))
        swift = tuple(swift)
        names = {entry[0] for entry in swift}
        self.known_particle_fields = swift + tuple((name, (yt_units(spec, dimension, comoving), [], None))
                                                   for name, spec in FIELDS.items() if name not in names)
        super().__init__(ds, field_list, slice_info)
        # SWIFT's reader appends its own InternalEnergies, Densities and SmoothingLengths (per 3-volume, with
        # their aliases) after these; yt reads the list only later, when it sets the fields up.  One entry per
        # field, in pasph's units, with SWIFT's aliases where the units agree with theirs (3D) and none else.
        merged = {}
        for name, (units, aliases, display) in self.known_particle_fields:
            if name not in merged:
                merged[name] = (units, list(aliases), display)
            elif name in FIELDS and yt_units(FIELDS[name], dimension, comoving) == yt_units(FIELDS[name], 3, comoving):
                merged[name][1].extend(a for a in aliases if a not in merged[name][1])
        self.known_particle_fields = tuple((name, entry) for name, entry in merged.items())


def is_pasph_snapshot(filename):
    try:
        with h5py.File(filename, mode="r") as handle:
            code = handle["Header"].attrs["Code"]
        return (code.decode("utf-8") if isinstance(code, bytes) else str(code)) == "pasph"
    except (OSError, KeyError, TypeError, ValueError, RuntimeError):
        return False


class PasphDataset(SwiftDataset):
    """yt's SWIFT reader, for pasph snapshots."""

    _field_info_class = PasphFieldInfo

    @classmethod
    def _is_valid(cls, filename, *args, **kwargs):
        return is_pasph_snapshot(filename)

    def _parse_parameter_file(self):
        """SWIFT's reader gives a periodicity per run dimension; yt's particle index wants one per axis of
        the 3-long box the file declares (a 1D or 2D run's unused axes are one box length thick)."""
        super()._parse_parameter_file()
        self._periodicity = tuple(self._periodicity) + (self._periodicity[0],) * (3 - len(self._periodicity))

    def _set_code_unit_attributes(self):
        """SWIFT's code units, and `pasph_length`: the code length as a physical length (yt_units)."""
        super()._set_code_unit_attributes()
        length = self.quan(float(self._get_info_attributes("Units")["Unit length in cgs (U_L)"]), "cm")
        if "pasph_length" not in self.unit_registry:      # the registry's base values are SI
            self.unit_registry.add("pasph_length", float(length.to("m").v), dimensions.length)

    def _get_info_attributes(self, dataset):
        """The attributes of a group, one-element arrays as scalars (SWIFT's and pasph's layout stores
        scalars as arrays of one, which yt's reader converts with int() and float())."""
        return {key: (value.reshape(()) if getattr(value, "size", 0) == 1 else value)
                for key, value in super()._get_info_attributes(dataset).items()}


_gadget_is_valid = GadgetHDF5Dataset._is_valid.__func__


def _gadget_declines_pasph(cls, filename, *args, **kwargs):
    return not is_pasph_snapshot(filename) and _gadget_is_valid(cls, filename, *args, **kwargs)


GadgetHDF5Dataset._is_valid = classmethod(_gadget_declines_pasph)
