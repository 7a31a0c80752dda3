"""One run of an installed PySPH example for bench/peers.py, under .venv-pysph (pasph is not importable there).

    python bench/pysph_driver.py MODULE:CLASS RESULT.npz EXAMPLE_ARGS...

The example's application is set up (PySPH compiles or loads its generated code there), then only
`Solver.solve` is timed: the step loop, as pasph's `wall_s` is.  The final output file is read back with
PySPH's own loader and its fluid's x, y, rho saved as plain arrays, with the time, steps and wall time,
for bench/peers.py to judge.
"""
import importlib
import sys
import time

import numpy as np


def main(target, result, args):
    module, name = target.split(":")
    app = getattr(importlib.import_module(module), name)()
    app.setup(args)
    t0 = time.perf_counter()
    app.solver.solve(show_progress=False)
    wall = time.perf_counter() - t0

    from pysph.solver.utils import load

    data = load(app.output_files[-1])
    fluid = data["arrays"]["fluid"]
    np.savez(result, x=fluid.x, y=fluid.y, rho=fluid.rho, t=data["solver_data"]["t"], wall_s=wall,
             n_steps=app.solver.count, n_particles=fluid.get_number_of_particles())


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
