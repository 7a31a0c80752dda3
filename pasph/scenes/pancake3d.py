"""The pancake in 3D (for comparison with other codes): the wave along x in a cube of side lambda."""
import numpy as np

from ..core.config import PER_SIDE, merge, pos_int
from .pancake1d import PANCAKE_DEFAULTS, Pancake1D


class Pancake3D(Pancake1D):
    name = "pancake3d"
    summary = "3D cosmological pancake along x: gas + dark matter, PM gravity, EdS"
    dimension = 3
    # eta = 1 (~33 neighbours in the ellipsoid), as in 2D, and 40^3: density L1 at 0.9 a_c 1.7%
    # (32^3: 2.1%, and 2.3% at eta 0.9, 2.7% at 1.1; 4.2% at 1.2348 with an isotropic start)
    defaults = merge(PANCAKE_DEFAULTS, {"gravity": {"mesh": 128}})
    initial = dict(Pancake1D.initial)
    initial["n_side"] = pos_int(40, "gas (and dark-matter) particles per box side", high=PER_SIDE[3])

    def direction(self, cfg):
        return np.array([1.0, 0.0, 0.0])
