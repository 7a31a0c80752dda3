"""Compile the kernels' main code paths into Numba's cache before the tests (`tests/conftest.py` runs the
groups below at once, one process each).  A fresh clone's cache is empty, and the test session would
otherwise compile each path in the first test that needs it, one after another on one core: about two
minutes of a cold `make test`.  Each group is a few short runs of one process: `python warm_up.py GROUP`.
"""
import os
import sys
import tempfile

PANCAKE = ["initial.n_side=8", "gravity.mesh=16", "cosmology.a_end=0.05", "output.snapshots=2"]
SHORT = ["output.snapshots=2"]
GROUPS = (
    # ASPH in 2D with PM gravity and dark matter (comoving), on block and global steps; the tensor pair average
    [("pancake2d_tilted", PANCAKE + ["time.stepping=block"]), ("pancake2d_tilted", PANCAKE),
     ("sod2d", SHORT + ["initial.n_dense=16", "time.t_end=0.01", "smoothing.method=asph",
                        "smoothing.pair_average=tensor"])],
    # SPH in 1D, 2D (block steps) and 3D (PM in 3D), cooling, and the switches that read the velocity gradient
    [("sod1d", SHORT + ["time.t_end=0.01"]), ("sedov2d", SHORT + ["initial.n_side=16", "time.t_end=0.005",
                                                                  "time.stepping=block"]),
     ("pancake3d", ["initial.n_side=8", "gravity.mesh=16", "cosmology.a_end=0.05", "output.snapshots=2",
                    "smoothing.method=sph", "viscosity.switch=monaghan"]),
     ("cooling_box", SHORT + ["time.t_end=1.0"]),
     ("noh2d", SHORT + ["initial.n_side=12", "time.t_end=0.01", "viscosity.switch=cullen_dehnen"])],
)


def main(group):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from pasph.cli import main as pasph

    with tempfile.TemporaryDirectory() as tmp:
        for k, (scene, sets) in enumerate(GROUPS[group]):
            args = ["run", scene, "--quiet", "--out", os.path.join(tmp, str(k))]
            for s in sets:
                args += ["--set", s]
            code = pasph(args)
            if code >= 128:                    # stopped by a signal: so is the warm-up
                return code
            if code:
                print(f"warm-up: {scene} {' '.join(sets)} did not run (the tests will say why)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
