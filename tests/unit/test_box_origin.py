"""Every built-in scene's box starts at 0 and its initial particles lie in [0, BoxSize), as SWIFT's do (so
swiftsimio's maps and spatial masks see the box the way SWIFT's tools expect)."""
import numpy as np
import pytest

from pasph.cli import load_scene
from pasph.scenes import SCENES

SMALL = {"pancake3d": ["initial.n_side=8", "gravity.mesh=32"]}


@pytest.mark.parametrize("name", sorted(set(SCENES) - {"from_file"}))      # from_file's box is its file's
def test_initial_particles_lie_in_the_box_from_zero(name):
    scene, cfg = load_scene(name, SMALL.get(name, []))
    lo, hi = scene.box(cfg)
    np.testing.assert_array_equal(lo, 0.0)
    state = scene.initial_conditions(cfg)
    species = [state.pos] + ([state.dark_matter.pos] if state.dark_matter is not None else [])
    for pos in species:
        assert pos.shape[1] == scene.dimension
        assert np.all(pos >= 0.0) and np.all(pos < hi), (pos.min(axis=0), pos.max(axis=0), hi)
