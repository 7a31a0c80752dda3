"""A yt frontend for pasph snapshots, found by `yt.load` through the `yt.frontends` entry point.

pasph snapshots have SWIFT's layout with `Header/Code = "pasph"`: yt's SWIFT reader reads them (fields,
units from `Units`), but picks files by `Code = "SWIFT"`, and its Gadget reader would claim them.  This
module registers `PasphDataset`, the SWIFT reader for `Code = "pasph"`, and makes the Gadget reader
decline pasph files, so that `yt.load("snapshot_0004.h5")` opens them.  The positions are comoving (yt
is told the run is not cosmological: `Cosmology/Cosmological run` is 0).
"""
import h5py
from yt.frontends.gadget.data_structures import GadgetHDF5Dataset
from yt.frontends.swift.data_structures import SwiftDataset
from yt.frontends.swift.fields import SwiftFieldInfo

from .snapshot import FIELDS

UNIT_NAMES = (("M", "code_mass"), ("L", "code_length"), ("t", "code_time"), ("T", "code_temperature"))


def yt_units(spec, dimension):
    """A registered field's code units as yt writes them (from its unit exponents in D dimensions)."""
    exponents = spec.exponents(dimension)
    parts = [f"{name}**{exponents[key]:g}" for key, name in UNIT_NAMES if exponents[key]]
    return "*".join(parts) or "dimensionless"


class PasphFieldInfo(SwiftFieldInfo):
    """SWIFT's fields, plus every field pasph registers (io/snapshot.py FIELDS) with its own units, densities
    and pressures per D-volume."""

    def __init__(self, ds, field_list, slice_info=None):
        known = {entry[0] for entry in self.known_particle_fields} | {"InternalEnergies", "Densities",
                                                                      "SmoothingLengths"}
        self.known_particle_fields = self.known_particle_fields + tuple(
            (name, (yt_units(spec, ds.dimensionality), [], None)) for name, spec in FIELDS.items()
            if name not in known)
        super().__init__(ds, field_list, slice_info)


def is_pasph_snapshot(filename):
    try:
        with h5py.File(filename, mode="r") as handle:
            code = handle["Header"].attrs["Code"]
        return (code.decode("utf-8") if isinstance(code, bytes) else str(code)) == "pasph"
    except (OSError, KeyError, TypeError, ValueError):
        return False


class PasphDataset(SwiftDataset):
    """yt's SWIFT reader, for pasph snapshots."""

    _field_info_class = PasphFieldInfo

    @classmethod
    def _is_valid(cls, filename, *args, **kwargs):
        return is_pasph_snapshot(filename)

    def _get_info_attributes(self, dataset):
        """The attributes of a group, one-element arrays as scalars (SWIFT's and pasph's layout stores
        scalars as arrays of one, which yt's reader converts with int() and float())."""
        return {key: (value.reshape(()) if getattr(value, "size", 0) == 1 else value)
                for key, value in super()._get_info_attributes(dataset).items()}


_gadget_is_valid = GadgetHDF5Dataset._is_valid.__func__


def _gadget_declines_pasph(cls, filename, *args, **kwargs):
    return not is_pasph_snapshot(filename) and _gadget_is_valid(cls, filename, *args, **kwargs)


GadgetHDF5Dataset._is_valid = classmethod(_gadget_declines_pasph)
