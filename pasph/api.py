"""The Python API a notebook uses: the same runs as `pasph run`, driven from Python.

    import pasph
    sim = pasph.Simulation.from_scene("sod1d", initial={"n_dense": 200}, time={"t_end": 0.1})
    summary = sim.run(out="out/x")
    sim.gas["rho"], sim.gas["pos"]            # this rank's particles, by field name
    snap = pasph.load("out/x/snapshot_0004.h5")

A scene is a built-in name, a Scene subclass (or instance) from the user's own code, or a path to a .py
file defining one; `register_scene` makes a class runnable by name from the command line too.  Parameters
come as one dict per section (the sections of `pasph scenes NAME`), or `sets=["section.key=value"]`.
"""
import inspect
import os

from .cli import check_no_clobber, overrides_from_sets, run_directory
from .core.config import ConfigError
from .core.config import build_schema, check_cross_fields, merge, resolve
from .core.kinematic import KinematicRun
from .core.preflight import check_run
from .core.simulation import Simulation as _Driver
from .io.snapshot import read_snapshot
from .parallel.comm import Comm
from .scenes import get_scene, load_scene_file, register_scene
from .scenes.base import Scene

__all__ = ["Simulation", "load", "register_scene", "Scene"]


def load(path):
    """A snapshot (`io.snapshot.Snapshot`: `.gas`, `.species`, `.time`, `.units`, `.metadata`)."""
    return read_snapshot(path)


def _scene_for(scene, values):
    """The scene to run: a built-in (or registered) name, or a user's scene (`_scene_class`), built for
    `values`."""
    user = isinstance(scene, Scene) or (inspect.isclass(scene) and issubclass(scene, Scene)) or \
        (isinstance(scene, str) and scene.endswith(".py"))
    return get_scene(_scene_class(scene).name if user else scene, values)


def _scene_class(scene):
    """The registered class of a Scene subclass, instance or .py file (registered, not built: a restart
    builds it from the snapshot's values); a class records the file it was defined in, which its
    snapshots name (never imported from them)."""
    if isinstance(scene, Scene):
        scene = type(scene)
    if inspect.isclass(scene) and issubclass(scene, Scene):
        register_scene(scene)
        if not getattr(scene, "source_file", ""):
            source = inspect.getsourcefile(scene)
            if source and not source.startswith(os.path.dirname(os.path.abspath(__file__))):
                scene.source_file = os.path.abspath(source)
        return scene
    if isinstance(scene, str) and scene.endswith(".py"):
        return load_scene_file(scene)
    raise TypeError(f"scene must be a scene name, a Scene subclass, an instance of one or a .py file, not {scene!r}")


class Simulation:
    """One run: built from a scene and parameters (or a snapshot), run to its end by `run(out)`."""

    def __init__(self, driver, comm, snapshot=None):
        self._driver = driver
        self.comm = comm
        self._snapshot = snapshot      # the snapshot a restart came from (never written over)
        self._ran = False

    @classmethod
    def from_scene(cls, scene, sets=(), comm=None, **sections):
        """A fresh run of `scene` with parameters `sections` (e.g. initial={...}, time={"t_end": 1.0})."""
        comm = comm or Comm.world()
        values = merge(sections, overrides_from_sets([sets] if isinstance(sets, str) else sets))
        instance = _scene_for(scene, values)
        cfg = resolve(build_schema(instance), values)
        check_cross_fields(cfg)
        instance.validate(cfg)
        if instance.kinematic:
            return cls(KinematicRun(instance, cfg, comm), comm)
        return cls(_Driver.from_scene(instance, cfg, comm), comm)

    @classmethod
    def from_snapshot(cls, path, sets=(), comm=None, scene=None, **sections):
        """Continue a run from one of its snapshots (parameters given here override the stored ones).  A user
        scene's run needs its scene: registered already, or given here (`scene`: the Scene subclass or its
        .py file); the file the snapshot names is never imported."""
        comm = comm or Comm.world()
        overrides = merge(sections, overrides_from_sets([sets] if isinstance(sets, str) else sets))
        user_scene = None if scene is None else _scene_class(scene)
        driver = _Driver.from_snapshot(path, comm, overrides, user_scene)
        return cls(driver, comm, snapshot=path)

    @property
    def scene(self):
        return self._driver.scene

    @property
    def config(self):
        """The validated configuration (`config.hydro.gamma`; `config.to_dict()`)."""
        return self._driver.cfg

    @property
    def time(self):
        return getattr(self._driver, "t", None)

    def run(self, out, force=False):
        """Run to the end, writing snapshots, summary.json and run.log into `out`; returns the summary.
        A Simulation runs once; a restart does not write into its snapshot's own run without force=True,
        and a run into a folder holding another run's files is refused (force=True removes them first)."""
        if self._ran:
            raise ConfigError("run", "this Simulation has run: build a new one (or from_snapshot) to run again")
        if self._snapshot is not None:
            check_no_clobber(self._snapshot, out, force)
        self._ran = True
        self._driver.cfg.values["output"]["progress"] = False
        if not isinstance(self._driver, KinematicRun):
            check_run(self._driver)
        with run_directory(out, self.comm, force, self._snapshot):
            return self._driver.run(out)

    def _fields(self, particles):
        n = particles.n_local
        return {name: values[:n] for name, values in particles.arrays.items()}

    @property
    def gas(self):
        """This rank's gas particles: {field: array} (pos, vel, mass, u, rho, pressure, h, ids, ...; H, G and
        the velocity gradient only where the run carries them: ASPH, and the switches that read the gradient)."""
        return self._fields(self._driver.p)

    @property
    def dark_matter(self):
        """This rank's dark-matter particles, or None."""
        module = self._driver.module("dark_matter") if hasattr(self._driver, "module") else None
        return None if module is None else self._fields(module.collisionless)
