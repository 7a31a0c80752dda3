"""The paper's 2D tilted, shifted pancake (Shapiro et al. sec. 5): the wave vector at 45 degrees.

k = (2 pi / L)(1, 1): the box side is L = sqrt(2) lambda, so the wavelength along k_hat is the
comoving lambda of `pancake1d`.  Gas and dark matter on the same 64 x 64 lattice, a 128 x 128 PM
mesh; the plane sits `plane_offset` wavelengths from the box centre along k_hat (default chosen off
the lattice's projected rows, which fall on multiples of lambda / n_side).
"""
import math

import numpy as np

from ..core.config import Param, merge, per_side
from .pancake1d import PANCAKE_DEFAULTS, Pancake1D


class Pancake2DTilted(Pancake1D):
    name = "pancake2d_tilted"
    summary = "2D pancake tilted at 45 degrees and shifted off the box centre (paper sec. 5), gas + dark matter"
    dimension = 2
    # eta = 1 (~13 neighbours in the ellipse): with the Zel'dovich Jacobian as the initial H shape it
    # resolves the cusp at a = 0.9 a_c to 1.8% (2.5% at eta 1.2348), and sharpens the shocks
    # (docs/validation.md)
    defaults = merge(PANCAKE_DEFAULTS, {"gravity": {"mesh": 128}})
    initial = dict(Pancake1D.initial, n_side=per_side(Pancake1D.initial["n_side"], 2))
    initial["plane_offset"] = Param(float, 0.1037, "pancake plane from the box centre along k_hat, in wavelengths",
                                    bounds=(-1e6, 1e6))

    def direction(self, cfg):
        return np.array([1.0, 1.0]) / math.sqrt(2.0)

    def box_side(self, cfg):
        return math.sqrt(2.0)
