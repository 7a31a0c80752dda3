"""What a scene declares: its physics, its parameters, its initial conditions, its reference.

A scene is one file holding one Scene subclass.  It overrides only what it
must (Athena++ style problem generators): the defaults it changes, the
`initial` parameters it adds, the box, the particles, and (where one exists)
the exact solution at time t.
"""
from dataclasses import dataclass

import numpy as np

from ..core.config import ConfigError
from ..core.preflight import check_initial_state
from ..core.units import UnitSystem


def part_range(n, part, parts):
    """[start, stop) of share `part` of `parts` near-equal shares of n global indices."""
    return n * part // parts, n * (part + 1) // parts


@dataclass
class InitialState:
    """Particles as a scene makes them: arrays over all particles of the scene (or over one part of them,
    `Scene.initial_part`), ids global."""
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    u: np.ndarray
    ids: np.ndarray
    spacing: np.ndarray             # local particle spacing: the first guess of h (density iteration fixes h)
    dark_matter: "CollisionlessState | None" = None     # scenes that declare dark_matter

    def part(self, part, parts):
        """Share `part` of `parts` by index (gas and dark matter each split alike)."""
        start, stop = part_range(len(self.ids), part, parts)
        dark = self.dark_matter.part(part, parts) if self.dark_matter is not None else None
        return InitialState(pos=self.pos[start:stop], vel=self.vel[start:stop], mass=self.mass[start:stop],
                            u=self.u[start:stop], ids=self.ids[start:stop], spacing=self.spacing[start:stop],
                            dark_matter=dark)


@dataclass
class CollisionlessState:
    """Dark-matter particles (gravity only): arrays over all of them, ids global and distinct from the gas's."""
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    ids: np.ndarray

    def part(self, part, parts):
        start, stop = part_range(len(self.ids), part, parts)
        return CollisionlessState(pos=self.pos[start:stop], vel=self.vel[start:stop], mass=self.mass[start:stop],
                                  ids=self.ids[start:stop])


class Scene:
    name = ""
    summary = ""
    dimension = 1
    physics = ("hydro",)
    defaults: dict = {}
    initial: dict = {}
    profile_label = "x"
    velocity_label = ""   # the profile velocity's name in plots (default v_<profile_label>)
    kinematic = False     # True: particles follow `kinematics` (core/kinematic.py), no forces integrated
    figure = "profile"    # what `pasph plot` draws: profile, plane_wave (paper Fig. 1), rotational_flow (Fig. 2)

    def validate(self, cfg):
        """Cross-field checks beyond the schema; raise ConfigError naming the field."""

    def box(self, cfg):
        """(lo, hi) arrays of length D; the built-in scenes take lo = 0, so that coordinates lie in
        [0, BoxSize) as SWIFT's do."""
        raise NotImplementedError

    def centre(self, cfg):
        """The box centre (lo + hi) / 2, where the centred scenes put their blast, vortex, implosion or wave."""
        lo, hi = self.box(cfg)
        return 0.5 * (lo + hi)

    def boundaries(self, cfg):
        """Boundary kind per dimension: 'periodic', 'reflecting' or 'open'."""
        return ("periodic",) * self.dimension

    def initial_conditions(self, cfg) -> InitialState:
        raise NotImplementedError

    def reference(self, cfg, t, pos):
        """Exact solution at the particle positions: dict(rho, vel (N, D), P), or None."""
        return None

    def profile_coordinate(self, cfg, pos):
        """1D coordinate for profile plots (x for tubes, r for blasts)."""
        return pos[:, 0]

    def profile_velocity(self, cfg, pos, vel):
        """Velocity component shown against the plot coordinate."""
        return vel[:, 0]

    def reference_profile(self, cfg, t, coord):
        """Exact solution along the plot coordinate: dict(rho, v, P) of arrays, or None."""
        return None

    def step_counts(self, cfg, p):
        """Per-step integer diagnostics of the local particles (summed over ranks; summary keeps the max)."""
        return {}

    def particle_count(self, cfg):
        """How many particles (gas + dark matter) the initial conditions will hold, without building them
        (the pre-flight memory check); (count, the parameter that sets it), or None when unknown.
        Default: initial.n_side per dimension, doubled with dark matter on the same lattice."""
        if "n_side" not in self.initial:
            return None
        n = cfg.initial.n_side ** self.dimension
        return (2 * n if "dark_matter" in self.physics else n), "initial.n_side"

    def initial_part(self, cfg, part, parts):
        """Share `part` of `parts` of the initial conditions, split by global index (each rank builds one;
        the first migration then takes every particle to its slab).  The values depend only on the global
        ids and seeds, never on the split.  The default builds them all and keeps the share; a scene that
        can build a share alone overrides this (`builds_parts`), so that memory per rank falls as ranks
        are added."""
        state = self.initial_conditions(cfg)
        check_initial_state(state, self.dimension)        # before slicing hides an array of the wrong length
        return state.part(part, parts)

    @property
    def builds_parts(self):
        """Whether `initial_part` builds only its share (a scene overrides it), not all and keeps a share."""
        return type(self).initial_part is not Scene.initial_part

    def initial_shape(self, cfg, ids):
        """ASPH: the shape of each particle's initial H (any scale; None: isotropic), from global ids:
        scenes whose initial conditions are a known deformation of a lattice give its Jacobian."""
        return None

    def unit_system(self, cfg):
        """The code units of this run (snapshots record them)."""
        return UnitSystem.from_name(cfg.units.system)

    def gravitational_constant(self, cfg):
        """G in code units (scenes that declare gravity)."""
        return 1.0

    def temperature(self, cfg, u):
        """Gas temperature in K from the specific internal energy, or None when the units are not physical."""
        return None

    def diagnostics(self, cfg, t, p):
        """Scene-specific numbers at the end of a run, from the local particles (single-rank scenes)."""
        return {}

    # ---- kinematic scenes only ----
    def start_time(self, cfg):
        return 0.0

    def kinematics(self, cfg, times):
        """Exact state at each of `times`: dict(pos, vel, vgrad, rho, P[, force]) with a leading time axis."""
        raise NotImplementedError

    def sph_h_exponent(self, cfg):
        """s in the SPH h = h0 (rho / rho0)^-s of a kinematic run."""
        return 1.0 / self.dimension

    def steps_per_output(self, cfg):
        return 100

    def kinematic_metrics(self, cfg, t, run, state, smoothed):
        """Scene-specific numbers for summary.json at each output of a kinematic run."""
        return {}


class RadialScene(Scene):
    """A 2D or 3D scene whose exact solution depends on the distance r from the box centre (a blast, an
    implosion): the profile is along r, its velocity v_r."""
    profile_label = "r"

    def profile_coordinate(self, cfg, pos):
        """r from the box centre."""
        d = pos - self.centre(cfg)
        return np.hypot(d[:, 0], d[:, 1]) if self.dimension == 2 else np.sqrt((d * d).sum(axis=1))

    def profile_velocity(self, cfg, pos, vel):
        r = self.profile_coordinate(cfg, pos)
        return ((pos - self.centre(cfg)) * vel).sum(axis=1) / np.maximum(r, 1e-300)


class PlanarScene(Scene):
    """A scene whose exact solution is a 1D profile along x (`tube_profile`: rho, v_x, P at x)."""

    def tube_profile(self, cfg, t, x):
        raise NotImplementedError

    def reference_profile(self, cfg, t, coord):
        rho, v, p = self.tube_profile(cfg, t, coord)
        return {"rho": rho, "v": v, "P": p}

    def reference(self, cfg, t, pos):
        rho, v, p = self.tube_profile(cfg, t, pos[:, 0])
        vel = np.zeros_like(pos)
        vel[:, 0] = v
        return {"rho": rho, "vel": vel, "P": p}


def lattice_at(n_per_dim, lo, hi, index):
    """Points `index` (flat, in `lattice` order) of the lattice, without building the rest: the same
    numbers as lattice(n_per_dim, lo, hi)[index]."""
    cell = np.unravel_index(np.asarray(index), tuple(int(n) for n in n_per_dim))
    return np.stack([lo[d] + (cell[d] + 0.5) * (hi[d] - lo[d]) / n_per_dim[d] for d in range(len(n_per_dim))],
                    axis=1)


def lattice(n_per_dim, lo, hi):
    """Cell-centred lattice of n_per_dim[d] points over [lo, hi) in each dimension, x fastest-varying last."""
    return _grid([lo[d] + (np.arange(n_per_dim[d]) + 0.5) * (hi[d] - lo[d]) / n_per_dim[d]
                  for d in range(len(n_per_dim))])


def centred_lattice(n_per_dim, lo, hi):
    """The same lattice built outwards from the box centre, so that with an odd count per side the centre
    is a lattice point exactly (for scenes whose particle there must see r = 0)."""
    mid = 0.5 * (np.asarray(lo) + np.asarray(hi))
    return _grid([mid[d] + (np.arange(n_per_dim[d]) - 0.5 * (n_per_dim[d] - 1)) * (hi[d] - lo[d]) / n_per_dim[d]
                  for d in range(len(n_per_dim))])


def _grid(axes):
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def require(condition, field_name, message):
    if not condition:
        raise ConfigError(field_name, message)
