"""Box boundaries per dimension: periodic wrap, reflecting walls (mirror ghosts), or open."""
from dataclasses import dataclass

import numpy as np

from .config import ConfigError

KINDS = ("periodic", "reflecting", "open")


class Boundaries:
    """Applies the box's boundary conditions to positions and builds wall ghosts."""

    def __init__(self, kinds, lo, hi):
        kinds = tuple(kinds)
        for d, kind in enumerate(kinds):
            if kind not in KINDS:
                raise ConfigError("domain.boundary", f"axis {d}: {kind!r} is not one of {list(KINDS)}")
        self.kinds = kinds
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        if np.any(self.hi <= self.lo):
            raise ConfigError("domain", f"box upper corner {self.hi} must exceed lower corner {self.lo}")
        self.box = self.hi - self.lo
        self.periodic = np.array([k == "periodic" for k in kinds])

    def apply(self, pos, vel, keep_x=False):
        """Wrap periodic axes into [lo, hi); reflect particles that crossed a wall.

        keep_x: leave a periodic x as it is.  On N ranks x is split into slabs whose periodic images are
        shifted ghosts: a particle wrapped across the box between two list builds would jump a box
        length in that geometry and force a rebuild, so its x is wrapped at the next build instead."""
        for d, kind in enumerate(self.kinds):
            x = pos[:, d]
            if kind == "periodic":
                if not (keep_x and d == 0):
                    self._wrap(x, d)
            elif kind == "reflecting":
                below = x < self.lo[d]
                x[below] = 2 * self.lo[d] - x[below]
                vel[below, d] = -vel[below, d]
                above = x > self.hi[d]
                x[above] = 2 * self.hi[d] - x[above]
                vel[above, d] = -vel[above, d]

    def wrap_x(self, pos):
        """The wrap that `apply(keep_x=True)` left out: a periodic x of pos (N, dim) into [lo, hi), in place."""
        if self.kinds[0] == "periodic":
            self._wrap(pos[:, 0], 0)

    def _wrap(self, x, d):
        np.subtract(x, self.box[d] * np.floor((x - self.lo[d]) / self.box[d]), out=x)
        x[x >= self.hi[d]] = self.lo[d]

    def add_wall_ghosts(self, particles, cutoff):
        """Mirror every particle within `cutoff` of a reflecting wall (corners included).

        Axes are processed in turn over all current particles, ghosts included,
        so a particle near a corner gets its edge and corner images.
        """
        dim = particles.dim
        for d, kind in enumerate(self.kinds):
            if kind != "reflecting":
                continue
            x = particles.pos[: particles.n_total, d]
            for wall, near in ((self.lo[d], x - self.lo[d] < cutoff), (self.hi[d], self.hi[d] - x < cutoff)):
                src = np.nonzero(near)[0]
                sign = np.ones((len(src), dim))
                sign[:, d] = -1.0
                offset = np.zeros((len(src), dim))
                offset[:, d] = 2.0 * wall
                particles.add_ghosts(src, sign, offset)


@dataclass
class Geometry:
    """The box the neighbour search and force passes see: lower corner, sides, and the axes they wrap (on N
    ranks not x, whose periodic images come as shifted ghosts)."""
    lo: np.ndarray
    box: np.ndarray
    periodic: np.ndarray

    @property
    def box3(self):
        b = np.ones(3)
        b[: len(self.box)] = self.box
        return b

    @property
    def periodic3(self):
        p = np.zeros(3, dtype=np.bool_)
        p[: len(self.periodic)] = self.periodic
        return p
