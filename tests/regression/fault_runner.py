"""`python fault_runner.py MODULE:ATTR[.ATTR] RANK PASPH-ARGS...`: pasph's command line with MODULE's ATTR
(a function, or a class's method) replaced by one that raises RuntimeError on rank RANK (-1: every rank),
to test the last-resort handler of each phase."""
import importlib
import os
import sys

target, rank, argv = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
module_name, path = target.split(":")
owner = importlib.import_module(module_name)
*parents, name = path.split(".")
for parent in parents:
    owner = getattr(owner, parent)
my_rank = int(os.environ.get("PMI_RANK", os.environ.get("OMPI_COMM_WORLD_RANK", "0")))


def injected(*args, **kwargs):
    raise RuntimeError(f"injected into {target}")


if rank < 0 or rank == my_rank:
    setattr(owner, name, injected)

from pasph.cli import main  # noqa: E402

sys.exit(main(argv))
