"""A user's own problem: a 2D over-pressured Gaussian blob in a uniform periodic box (docs/tutorial.md)."""
import numpy as np

from pasph import Scene
from pasph.scenes.base import InitialState, lattice
from pasph.core.config import pos_float, pos_int


class Blob2D(Scene):
    name = "blob2d"
    summary = "2D over-pressured Gaussian blob in a uniform periodic box"
    dimension = 2
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.1}}
    initial = {
        "n_side": pos_int(48, "particles per box side"),
        "contrast": pos_float(10.0, "pressure excess at the centre, in units of the ambient pressure"),
        "width": pos_float(0.05, "Gaussian width of the excess, box units"),
    }

    def box(self, cfg):
        return np.zeros(2), np.ones(2)

    def initial_conditions(self, cfg):
        i = cfg.initial
        pos = lattice((i.n_side, i.n_side), np.zeros(2), np.ones(2))
        r2 = ((pos - 0.5) ** 2).sum(axis=1)
        pressure = 1.0 + i.contrast * np.exp(-0.5 * r2 / i.width ** 2)
        n = len(pos)
        u = pressure / ((cfg.hydro.gamma - 1.0) * 1.0)          # density 1 everywhere
        return InitialState(pos=pos, vel=np.zeros_like(pos), mass=np.full(n, 1.0 / n), u=u,
                            ids=np.arange(n, dtype=np.int64), spacing=np.full(n, 1.0 / i.n_side))

    def diagnostics(self, cfg, t, p):
        """The radius of the densest ring: where the blast wave is."""
        n = p.n_local
        r = np.sqrt(((p.pos[:n] - 0.5) ** 2).sum(axis=1))
        return {"shell_radius": float(r[np.argmax(p.rho[:n])])}
