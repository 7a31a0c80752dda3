"""Paper test 4.1 as a genuine 2D planar collapse: the plane wave along x on a square lattice.

The same wave as `plane_wave1d` with `initial.n_cross` rows across (periodic in y); SPH
uses h ~ rho^-1/D.  The limiter's minimum axis ratio is lowered to 0.02 so that H can
follow the 30:1 compression at A = 0.975.
"""
from ..core.config import PER_SIDE, per_side, pos_float, pos_int
from .plane_wave1d import PlaneWave1D


class PlaneWave2D(PlaneWave1D):
    name = "plane_wave2d"
    summary = "paper 4.1 in 2D: kinematic planar collapse on a lattice, ASPH vs SPH vs exact"
    dimension = 2
    defaults = dict(PlaneWave1D.defaults, smoothing={"min_axis_ratio": 0.02})
    initial = dict(PlaneWave1D.initial, n_per_wavelength=per_side(PlaneWave1D.initial["n_per_wavelength"], 2))
    initial["sph_h_exponent"] = pos_float(0.5, "SPH h ~ rho^-s (1/D)", low=0.01, high=10.0)
    initial["n_cross"] = pos_int(16, "lattice rows across the wave (periodic)", high=PER_SIDE[2])

    def cross(self, cfg):
        return cfg.initial.n_cross

    def box(self, cfg):
        lo, hi = super().box(cfg)
        hi[1:] = cfg.initial.n_cross / cfg.initial.n_per_wavelength
        return lo, hi
