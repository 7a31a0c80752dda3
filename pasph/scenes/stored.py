"""A stand-in for a scene whose code is not loaded: `pasph plot` of a user scene's run draws its particles
from the snapshot alone (no exact solution), so that reading data never imports the scene's file."""
import numpy as np

from ..core.config import BASE_SCHEMA, PHYSICS_SCHEMA, Param
from .base import Scene


class StoredParam(Param):
    """A schema entry that takes the stored value as it is (its type is the scene's business)."""

    def validate(self, name, value):
        return value


def _param(value):
    return StoredParam(object, value, "stored in the snapshot")


def safe_name(name):
    """The scene's name as the stand-in shows it and names its figure after: letters, digits, '_', '-' and
    '.' only (a name from data never becomes a path)."""
    text = "".join(c if c.isalnum() or c in "_-." else "_" for c in str(name))
    return text.strip(".") or "scene"


def stored_scene(name, values, snap):
    """Scene `name` as the snapshot `snap` describes it: its dimension, its box ([0, BoxSize), widened to the
    particles' extent), the parameters in `values` (the snapshot's config) and no reference solution."""
    values = values if isinstance(values, dict) else {}
    stored_initial = values.get("initial") if isinstance(values.get("initial"), dict) else {}
    pos = snap.gas["Coordinates"]
    lo = np.minimum(0.0, pos.min(axis=0)) if len(pos) else np.zeros(snap.dimension)
    hi = np.maximum(np.asarray(snap.box_size, dtype=float)[: snap.dimension], pos.max(axis=0) if len(pos) else 0)
    known = dict(BASE_SCHEMA, **PHYSICS_SCHEMA)
    sections = {s: v for s, v in values.items() if isinstance(v, dict) and s not in ("initial", "scene")}
    defaults = {s: {k: _param(v) for k, v in entries.items() if k not in known.get(s, {})}
                for s, entries in sections.items()}

    class StoredScene(Scene):
        summary = "a user scene's run, drawn from its snapshot (scene code not loaded)"
        dimension = snap.dimension
        physics = ("hydro",) + tuple(s for s in sections if s in PHYSICS_SCHEMA)
        initial = {k: _param(v) for k, v in stored_initial.items()}
        code_loaded = False

        def box(self, cfg):
            return lo.copy(), hi.copy()

    StoredScene.name = safe_name(name)
    StoredScene.defaults = {s: entries for s, entries in defaults.items() if entries}
    return StoredScene()
