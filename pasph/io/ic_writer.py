"""Initial conditions written as an IC file in SWIFT's convention (`pasph ics SCENE --out ics.hdf5`): what
`io/initial_conditions.py` reads back and what SWIFT and swiftsimio read.

Header: BoxSize (3 values), Dimension, the counts, MassTable (zeros: every type has Masses), Flag_Entropy_ICs
= 0, NumFilesPerSnapshot = 1, Scale-factor and Redshift; Units: the scene's code units in cgs; a Cosmology
group (Omega_m, Omega_lambda, Omega_b, h, H0 [internal units], Omega_r = 0, w_0 = -1, w_a = 0) for a
comoving scene.  PartType0 (gas):
Coordinates, Velocities (peculiar), Masses, InternalEnergies, SmoothingLengths (SWIFT's h = 1.2348 x the
spacing), ParticleIDs; PartType1 (dark matter, when the scene has it): Coordinates, Velocities, Masses,
ParticleIDs.  No h-factors, no sqrt(a) in the velocities.  Each dataset carries SWIFT's unit attributes
(the snapshot writer's), so swiftsimio gives physical values.
"""
import h5py
import numpy as np

from .initial_conditions import SWIFT_ETA
from .snapshot_writer import _prepare_array, _write_dataset

NUM_PART_TYPES = 7


def write_initial_conditions(path, state, dimension, box, units, cosmology=None):
    """Write `state` (a scene's InitialState, all of it) to `path`.  `cosmology`: None, or a dict of a,
    Omega_m, Omega_lambda, Omega_b, h and H0 (in the code units)."""
    a = 1.0 if cosmology is None else float(cosmology["a"])
    species = {"PartType0": {"Coordinates": state.pos, "Velocities": state.vel, "Masses": state.mass,
                             "InternalEnergies": state.u, "SmoothingLengths": SWIFT_ETA * state.spacing,
                             "ParticleIDs": state.ids}}
    if state.dark_matter is not None:
        dark = state.dark_matter
        species["PartType1"] = {"Coordinates": dark.pos, "Velocities": dark.vel, "Masses": dark.mass,
                                "ParticleIDs": dark.ids}
    counts = np.zeros(NUM_PART_TYPES, dtype=np.int64)
    for name, fields in species.items():
        counts[int(name[-1])] = len(fields["ParticleIDs"])
    box3 = np.zeros(3)
    box3[:dimension] = box
    box3[dimension:] = 1.0
    with h5py.File(path, "w") as fh:
        header = fh.create_group("Header").attrs
        header["BoxSize"] = box3
        header["Dimension"] = np.array([dimension], dtype=np.int32)
        header["NumPart_ThisFile"] = counts
        header["NumPart_Total"] = (counts & 0xFFFFFFFF).astype(np.uint32)
        header["NumPart_Total_HighWord"] = (counts >> 32).astype(np.uint32)
        header["MassTable"] = np.zeros(NUM_PART_TYPES)
        header["Flag_Entropy_ICs"] = np.array([0], dtype=np.int32)
        header["NumFilesPerSnapshot"] = np.array([1], dtype=np.int32)
        header["Scale-factor"] = np.array([a])
        header["Redshift"] = np.array([1.0 / a - 1.0])
        group = fh.create_group("Units").attrs
        for key, value in units.as_swift_units().items():
            group[key] = np.array([value])
        if cosmology is not None:
            group = fh.create_group("Cosmology").attrs
            for key, value in (("Omega_m", cosmology["Omega_m"]), ("Omega_lambda", cosmology["Omega_lambda"]),
                               ("Omega_b", cosmology["Omega_b"]), ("h", cosmology["h"]), ("Omega_r", 0.0),
                               ("w_0", -1.0), ("w_a", 0.0), ("H0 [internal units]", cosmology["H0"]),
                               ("Cosmological run", 1)):
                group[key] = np.array([value])
        for name, fields in species.items():
            out = fh.create_group(name)
            for dataset, values in fields.items():
                spec, data = _prepare_array(name, dataset, values, dimension)
                _write_dataset(out, spec, data, units, dimension, a)
    return path


