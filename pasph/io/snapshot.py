"""HDF5 snapshots in the SWIFT/GADGET layout, readable by swiftsimio unchanged.

A pasph snapshot is one HDF5 file laid out like a single-file SWIFT snapshot,
so ``swiftsimio.load(path)`` works on it directly (with units, in 1D, 2D and
3D), plus a ``/pasph`` group holding everything needed to restart losslessly.
The full format is described in ``docs/snapshot-format.md``; the main points:

* ``Header`` carries the GADGET/SWIFT attributes (``BoxSize``, ``Time``,
  ``Dimension``, ``NumPart_*``, ``Scale-factor``, ``Redshift``, ...), each as an
  array (swiftsimio indexes scalars with ``[0]``).  ``CanHaveTypes`` is set to 1
  for every particle group written: swiftsimio uses it (not ``NumPart``) to
  decide which groups exist, so species with zero particles are still exposed.
* ``Units`` and ``InternalCodeUnits`` hold exactly the five SWIFT base-unit
  attributes.  swiftsimio maps *every* attribute of ``Units`` to a unyt unit,
  so nothing else may be put there.
* Every dataset carries the SWIFT unit attributes (``U_M/U_L/U_t/U_I/U_T
  exponent`` are read by swiftsimio and are mandatory; ``a-scale exponent``,
  ``Description``, ``Lossy compression filter``, ``Is Compressed``, ``Value
  stored as physical`` and ``Property can be converted to comoving`` are read
  when present; the conversion factors and expression are written for humans
  and other tools).
* Per-particle vectors (``Coordinates``, ``Velocities``, ``Accelerations``)
  are given as (N, D) and written as (N, 3) with zeros in the unused
  components, as SWIFT does; :func:`read_snapshot` trims them back to (N, D).
  ``BoxSize`` is always a 3-vector; unused components are padded with the
  largest used box length (what SWIFT does when a 1D run gives one box length).
  Tensors (the smoothing tensor H) are (N, D, D) and written as they are.
* ``Cells`` holds a single top-level cell spanning the box, so that
  ``swiftsimio.mask`` works (it selects whole cells, hence all particles).

Densities in 1D and 2D
    SWIFT labels density as mass/length^3 whatever the hydro dimension.
    swiftsimio does not care: it builds each field's unit purely from the
    exponents stored on the dataset.  pasph writes the dimensionally correct
    exponents instead: density is mass length^-D and pressure (energy per
    D-volume) is mass length^(2-D) time^-2, with a-scale exponents -D and -D-2.
    swiftsimio therefore loads a 1D density in e.g. ``g/cm`` and converts it
    correctly between unit systems; in 3D the result is identical to SWIFT.
    A field with a dimension-dependent exponent is registered with
    ``length_per_dim`` / ``a_scale_per_dim`` (exponent = base + per_dim * D).

Scale-factor exponents say how pasph stores each field, so that swiftsimio's
``to_physical()`` gives the physical value: comoving positions and lengths a,
physical peculiar velocities a^0, physical internal energy and sound speed a^0
(pasph evolves u physical, where SWIFT stores a comoving u with a^-2), comoving
density and pressure (per D-volume) a^-D, comoving gradients of the velocity a^-1.
A field registered ``physical`` (a value of another epoch, e.g. the density at
the start) is marked stored-as-physical and not convertible.  A comoving run writes
``Cosmology/Cosmological run`` = 1 with SWIFT's cosmological parameters (swiftsimio's
astropy cosmology, yt's comoving code_length); other runs write 0.

Metadata (scene configuration, step counter, time step, version, ...) is stored
as a JSON string in the ``/pasph/metadata_json`` dataset.  Python's ``json``
writes floats with ``repr``, which round-trips every float64 bit for bit
(including -0.0, NaN and infinities).  It is also mirrored, flattened to
``section:key`` = string, into the SWIFT-style ``Parameters`` group.

Writes are atomic: the file is written to ``.<name>.tmp-<pid>`` in the target
directory, closed, fsync'ed and ``os.replace``'d onto the final name; on any
error the temporary file is removed and the error re-raised.
"""

from __future__ import annotations

from pasph.io.datasets import (FIELDS, FORMAT_VERSION, NUM_PART_TYPES, REQUIRED_FIELDS, FieldSpec, Snapshot,
                               SnapshotError, register_field)
from pasph.io.snapshot_reader import check_virtual_sources, read_snapshot
from pasph.io.snapshot_writer import write_snapshot

__all__ = [
    "FORMAT_VERSION",
    "NUM_PART_TYPES",
    "REQUIRED_FIELDS",
    "FIELDS",
    "FieldSpec",
    "Snapshot",
    "SnapshotError",
    "check_virtual_sources",
    "register_field",
    "write_snapshot",
    "read_snapshot",
]
