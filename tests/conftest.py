"""Every test directory imports the shared command-line helpers of `cli_runs.py` from here.  A session of
more than WARM_UP_AFTER tests first fills Numba's cache with the kernels' main code paths, the groups of
`warm_up.py` in parallel processes (~50 s on a fresh clone's empty cache, ~4 s when it is full; set
PASPH_WARM_UP=0 to skip it)."""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

WARM_UP_AFTER = 50


def pytest_collection_finish(session):
    if len(session.items) <= WARM_UP_AFTER or os.environ.get("PASPH_WARM_UP") == "0":
        return
    from warm_up import GROUPS

    script = os.path.join(HERE, "warm_up.py")
    runs = [subprocess.Popen([sys.executable, script, str(g)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True) for g in range(len(GROUPS))]
    for run in runs:
        _, err = run.communicate(timeout=600)
        for line in err.splitlines():
            if line.startswith("warm-up:"):
                print(line, file=sys.stderr)
