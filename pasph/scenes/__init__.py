"""Built-in scenes by name; each lives in its own module.  A user's scene (a Scene subclass in their own
file) joins them through `register_scene` or `load_scene_file`, and only when the user names it: no
snapshot, scene file or fronts file makes pasph import code (docs/running.md, "What pasph trusts")."""
import importlib.util
import inspect
import os

from .base import Scene
from .contract import enforce
from .cooling_box import CoolingBox
from .cosmo3d import Cosmo3D
from .from_file import FromFile
from .gresho2d import Gresho2D
from .hdm2d import Hdm2D, Hdm2DSmall
from .hdm3d import Hdm3D
from .kelvin_helmholtz2d import KelvinHelmholtz2D
from .noh2d import Noh2D, Noh3D
from .pancake1d import Pancake1D
from .pancake2d_tilted import Pancake2DTilted
from .pancake3d import Pancake3D
from .plane_wave1d import PlaneWave1D
from .plane_wave2d import PlaneWave2D
from .plane_wave3d import PlaneWave3D
from .rayleigh_taylor2d import RayleighTaylor2D
from .rotational_flow2d import RotationalFlow2D
from .sedov2d import Sedov2D
from .sod1d import Sod1D
from .sod2d import Sod2D
from .vacuum1d import Vacuum1D
from .vacuum2d import Vacuum2D

SCENES = {cls.name: cls for cls in (Sod1D, Sod2D, Sedov2D, Noh2D, Noh3D, Gresho2D, PlaneWave1D, PlaneWave2D,
                                    PlaneWave3D, RotationalFlow2D, Vacuum1D, Vacuum2D,
                                    Pancake1D, Pancake2DTilted, Pancake3D, KelvinHelmholtz2D, Hdm2D, Hdm2DSmall,
                                    FromFile, RayleighTaylor2D, CoolingBox, Cosmo3D, Hdm3D)}


def get_scene(name, values=None, snapshot=None):
    """The scene registered under `name`, for the configuration `values` (a scene whose shape comes from its
    input, from_file, reads it there; a restart or a plot passes the snapshot it reads); KeyError lists
    the built-ins.  It never imports anything: a user's scene must be registered first."""
    try:
        cls = SCENES[name]
    except KeyError:
        raise KeyError(f"unknown scene {name!r}; built-in scenes: {', '.join(sorted(SCENES))}") from None
    if hasattr(cls, "for_values"):
        return cls.for_values(values or {}, snapshot)
    return cls()


def snapshot_scene(meta, path, field, user_scene=None):
    """(scene name, stored parameter table) from a snapshot's metadata, the name checked against
    `user_scene` (the class the user loaded with --scene); ConfigError(`field`) in one line when the
    metadata lacks either, or names another scene than the user's."""
    from ..core.config import ConfigError

    name = meta.get("scene") if isinstance(meta, dict) else None
    config = meta.get("config") if isinstance(meta, dict) else None
    if not isinstance(name, str) or not name or not isinstance(config, dict):
        raise ConfigError(field, f"{path}: not a pasph snapshot (its metadata lacks a scene name or a parameter "
                                 "table, config)")
    if user_scene is not None and user_scene.name != name:
        raise ConfigError("--scene", f"{getattr(user_scene, 'source_file', '') or user_scene.__name__} defines "
                          f"the scene {user_scene.name!r}, but {path} was written by {name!r}")
    return name, config


def register_scene(cls):
    """Make a Scene subclass runnable by name (`pasph run`, `plot` and restarts find it); returns it, so it
    also works as a class decorator.  A user's class is held to the scene contract (`contract.py`): its
    attributes now, what its hooks return at each call."""
    if not (inspect.isclass(cls) and issubclass(cls, Scene)) or not isinstance(cls.name, str) or not cls.name:
        raise TypeError(f"{cls!r} is not a Scene subclass with a name")
    known = SCENES.get(cls.name)
    if known is not None and known is not cls and known.__module__.startswith(__name__):
        raise ValueError(f"scene name {cls.name!r} is a built-in scene's")
    if not cls.__module__.startswith(__name__):
        enforce(cls)
    SCENES[cls.name] = cls
    return cls


def load_scene_file(path):
    """Import a user's Python file and register the Scene subclasses it defines; returns the one it defines
    (ValueError when it defines none or several)."""
    from ..core.config import ConfigError

    from ..io.hygiene import not_a_regular_file

    path = os.path.abspath(path)
    problem = not_a_regular_file(path)
    if problem is not None:
        raise ConfigError("scene", f"{path}: {'no such scene file' if problem == 'no such file' else problem}")
    module_name = "pasph_user_scene_" + os.path.splitext(os.path.basename(path))[0].replace("-", "_")
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:     # the user's code: say where it failed, in one line
        raise ConfigError("scene", f"{path}: importing it failed: {type(exc).__name__}: {exc}") from None
    found = [obj for obj in vars(module).values()
             if inspect.isclass(obj) and issubclass(obj, Scene) and obj.__module__ == module_name
             and isinstance(obj.name, str) and obj.name]
    if len(found) != 1:
        raise ConfigError("scene", f"{path}: must define exactly one Scene subclass with a name "
                          f"(found {len(found)}: {[c.__name__ for c in found]})")
    found[0].source_file = path
    try:
        return register_scene(found[0])
    except ValueError as exc:                  # a built-in's name
        raise ConfigError("scene", f"{path}: {found[0].__name__}.name: {exc}") from None
