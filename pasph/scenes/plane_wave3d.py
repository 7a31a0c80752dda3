"""Paper test 4.1 as a genuine 3D planar collapse: the plane wave along x on a cubic lattice."""
from ..core.config import per_side, pos_float, pos_int
from .plane_wave2d import PlaneWave2D


class PlaneWave3D(PlaneWave2D):
    name = "plane_wave3d"
    summary = "paper 4.1 in 3D: kinematic planar collapse on a lattice, ASPH vs SPH vs exact"
    dimension = 3
    initial = dict(PlaneWave2D.initial, n_per_wavelength=per_side(PlaneWave2D.initial["n_per_wavelength"], 3))
    initial["sph_h_exponent"] = pos_float(1.0 / 3.0, "SPH h ~ rho^-s (1/D)", low=0.01, high=10.0)
    initial["n_cross"] = pos_int(12, "lattice rows across the wave in y and z (periodic)", high=128)
    initial["steps"] = pos_int(100, "H-evolution steps between outputs", high=10 ** 7)
