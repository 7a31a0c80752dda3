"""yt.load opens a pasph snapshot (the pasph frontend, registered through the yt.frontends entry point) and
gives the physical values with units: a 3D comoving run's density, velocity, positions, smoothing lengths
and temperature, and its dark matter's positions, velocities and masses, against our own arrays converted
by hand with the snapshot's units and scale factor (positions and lengths x a, densities / a^3, peculiar
velocities and energies as stored)."""
import warnings

import numpy as np
import pytest

from pasph.cli import main
from pasph.io.snapshot import read_snapshot

yt = pytest.importorskip("yt")


def test_yt_loads_a_3d_snapshot_with_units(tmp_path):
    assert main(["run", "pancake3d", "--out", str(tmp_path), "--quiet", "--set", "initial.n_side=8",
                 "--set", "gravity.mesh=32", "--set", "cosmology.a_end=0.04", "--set", "output.snapshots=2"]) == 0
    path = str(tmp_path / "snapshot_0001.h5")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yt.set_log_level(40)
        ds = yt.load(path)
        assert type(ds).__name__ == "PasphDataset" and ds.dimensionality == 3
        ad = ds.all_data()
        order = np.argsort(ad["PartType0", "ParticleIDs"].v)
        ours = read_snapshot(path)
        mine = np.argsort(ours.gas["ParticleIDs"])
        units = ours.units
        a = ours.scale_factor
        assert ds.cosmological_simulation == 1 and abs(ds.current_redshift - (1.0 / a - 1.0)) < 1e-9
        rho = ad["gas", "density"].to("g/cm**3").v[order]
        assert np.allclose(rho, ours.gas["Densities"][mine] * units.mass_cgs / (a * units.length_cgs) ** 3,
                           rtol=1e-10)
        vel = ad["PartType0", "Velocities"].to("cm/s").v[order]
        assert np.allclose(vel, ours.gas["Velocities"][mine] * units.length_cgs / units.time_cgs, rtol=1e-10)
        pos = ad["PartType0", "Coordinates"].to("cm").v[order]
        assert np.allclose(pos, a * ours.gas["Coordinates"][mine] * units.length_cgs, rtol=1e-10)
        assert np.allclose(ad["PartType0", "Coordinates"].to("cmcm").v[order],
                           ours.gas["Coordinates"][mine] * units.length_cgs, rtol=1e-10)
        h = ad["PartType0", "SmoothingLengths"].to("cm").v[order]
        assert np.allclose(h, a * ours.gas["SmoothingLengths"][mine] * units.length_cgs, rtol=1e-10)
        temperature = ad["PartType0", "Temperatures"].to("K").v[order]
        assert np.allclose(temperature, ours.gas["Temperatures"][mine], rtol=1e-10)
        dark, dm = ours.species["PartType1"], np.argsort(ad["PartType1", "ParticleIDs"].v)
        dark_order = np.argsort(dark["ParticleIDs"])
        assert np.allclose(ad["PartType1", "Coordinates"].to("cm").v[dm],
                           a * dark["Coordinates"][dark_order] * units.length_cgs, rtol=1e-10)
        assert np.allclose(ad["PartType1", "Velocities"].to("cm/s").v[dm],
                           dark["Velocities"][dark_order] * units.length_cgs / units.time_cgs, rtol=1e-10)
        dm_mass = ad["PartType1", "Mass"].to("g").v
        assert np.allclose(np.sort(dm_mass), np.sort(dark["Masses"] * units.mass_cgs))


def test_yt_labels_a_2d_density_per_area(tmp_path):
    """In 2D a density is mass per area: ("PartType0", "Densities") carries M L^-2 and the snapshot's values;
    yt's own ("gas", "density"), per 3-volume by definition, is not offered."""
    assert main(["run", "sedov2d", "--out", str(tmp_path), "--quiet", "--set", "initial.n_side=16",
                 "--set", "time.t_end=0.002", "--set", "output.snapshots=2"]) == 0
    path = str(tmp_path / "snapshot_0001.h5")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yt.set_log_level(40)
        ds = yt.load(path)
        assert ds.dimensionality == 2
        per_volume = [f for f in ds.derived_field_list if f[0] in ("gas", "PartType0") and f[1] == "density"]
        assert not per_volume, per_volume                  # yt's density is per 3-volume: not offered in 2D
        ad = ds.all_data()
        rho = ad["PartType0", "Densities"]
        assert rho.units.dimensions == yt.units.dimensions.mass / yt.units.dimensions.length ** 2
        order = np.argsort(ad["PartType0", "ParticleIDs"].v)
        ours = read_snapshot(path)
        mine = np.argsort(ours.gas["ParticleIDs"])
        units = ours.units
        expected = ours.gas["Densities"][mine] * units.mass_cgs / units.length_cgs ** 2
        assert np.allclose(rho.to("g/cm**2").v[order], expected, rtol=1e-10)
