"""The user-scene contract (issue 26, item 4): a user's Scene subclass is checked when it is registered, its
class attributes at once and what its hooks return at each call, and every breach ends with one line
naming the scene file, the attribute or hook, and the problem (exit 2), never a traceback.  Built-in scenes
are the project's own and are tested instead."""
import re

import numpy as np

from ..core.boundaries import KINDS
from ..core.config import ConfigError, Param
from .base import InitialState, check_initial_state

NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def where(cls):
    """The scene file of a user's class, or its name."""
    return getattr(cls, "source_file", "") or cls.__qualname__


def breach(cls, what, problem):
    return ConfigError("scene", f"{where(cls)}: {cls.__name__}.{what} {problem}")


def check_scene_class(cls):
    """The class attributes: a name, a dimension of 1-3, physics names, Params, per-section defaults."""
    if not isinstance(cls.name, str) or not NAME.match(cls.name):
        raise breach(cls, "name", f"must be an identifier (letters, digits, _), not {cls.name!r}")
    if not isinstance(cls.summary, str):
        raise breach(cls, "summary", f"must be a string, not {type(cls.summary).__name__}")
    if type(cls.dimension) is not int or cls.dimension not in (1, 2, 3):
        raise breach(cls, "dimension", f"must be the integer 1, 2 or 3, not {cls.dimension!r}")
    if not isinstance(cls.physics, (tuple, list)) or not all(isinstance(p, str) for p in cls.physics):
        raise breach(cls, "physics", f"must be a tuple of physics names, not {cls.physics!r}")
    if not isinstance(cls.initial, dict):
        raise breach(cls, "initial", f"must be a dict of Params, not {type(cls.initial).__name__}")
    for key, value in cls.initial.items():
        if not isinstance(key, str) or not NAME.match(key) or not isinstance(value, Param):
            raise breach(cls, f"initial[{key!r}]", f"must be a Param (pasph.core.config.Param, pos_float, ...) "
                         f"under an identifier, not {type(value).__name__}")
        try:
            value.validate(f"initial.{key}", value.default)
        except ConfigError as exc:
            raise breach(cls, f"initial[{key!r}]", f"its default does not pass its own check: {exc}") from None
    if not isinstance(cls.defaults, dict) or not all(isinstance(s, str) and isinstance(v, dict)
                                                     for s, v in cls.defaults.items()):
        raise breach(cls, "defaults", "must map section names to dicts of parameter values, e.g. "
                     "{'hydro': {'gamma': 1.4}}")


def checked(cls, hook, check):
    """`cls.hook` wrapped so that what it returns is checked (`check(scene, result)` returns the problem or
    None); exceptions raised by the user's own code pass through to the run's handlers."""
    method = cls.__dict__[hook]

    def call(self, *args, **kwargs):
        result = method(self, *args, **kwargs)
        problem = check(self, result)
        if problem is not None:
            raise breach(cls, f"{hook}()", problem)
        return result

    call.contract_checked = True
    call.__doc__, call.__name__, call.__wrapped__ = method.__doc__, method.__name__, method
    return call


def box_problem(scene, result):
    if not isinstance(result, (tuple, list)) or len(result) != 2:
        return f"must return (lo, hi), two arrays of {scene.dimension} numbers (returned {type(result).__name__})"
    for label, corner in zip(("lo", "hi"), result):
        try:
            values = np.asarray(corner, dtype=float)
        except (TypeError, ValueError):
            return f"returned a {label} corner that is not numbers ({corner!r})"
        if values.shape != (scene.dimension,) or not np.all(np.isfinite(values)):
            return f"must return {scene.dimension} finite numbers per corner ({label} is {corner!r})"
    if not np.all(np.asarray(result[1], dtype=float) > np.asarray(result[0], dtype=float)):
        return f"must return hi > lo on every axis (returned lo {result[0]!r}, hi {result[1]!r})"
    return None


def boundaries_problem(scene, result):
    if (not isinstance(result, (tuple, list)) or len(result) != scene.dimension
            or not all(isinstance(k, str) and k in KINDS for k in result)):
        return f"must return {scene.dimension} of {', '.join(KINDS)} (returned {result!r})"
    return None


def state_problem(scene, result):
    if not isinstance(result, InitialState):
        return f"must return a pasph.scenes.base.InitialState (returned {type(result).__name__})"
    try:
        check_initial_state(result, scene.dimension)
    except ConfigError as exc:
        return f"returned {exc}"
    return None


HOOKS = {"box": box_problem, "boundaries": boundaries_problem, "initial_conditions": state_problem}


def enforce(cls):
    """Check a user's scene class and make its hooks check what they return (once per class)."""
    check_scene_class(cls)
    for hook, check in HOOKS.items():
        method = cls.__dict__.get(hook)
        if method is not None and not getattr(method, "contract_checked", False):
            setattr(cls, hook, checked(cls, hook, check))
    return cls
