"""`python poison_runner.py STEP FIELD RANK PASPH-ARGS...`: pasph's command line with FIELD of the first local
particle set to NaN after step STEP on rank RANK (-1: every rank), to test the health check on broken states."""
import os
import sys

import numpy as np

from pasph.core import integrator

step, field, rank, argv = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), sys.argv[4:]
my_rank = int(os.environ.get("PMI_RANK", os.environ.get("OMPI_COMM_WORLD_RANK", "0")))
advance = integrator.TimeBins.advance


def poisoned(self, sim):
    dt = advance(self, sim)
    if sim.step == step and rank in (-1, my_rank):
        sim.p.arrays[field][0] = np.nan
    return dt


integrator.TimeBins.advance = poisoned

from pasph.cli import main  # noqa: E402

sys.exit(main(argv))
