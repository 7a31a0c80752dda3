"""Every test directory imports the shared command-line helpers of `cli_runs.py` from here.  A session of
more than WARM_UP_AFTER tests first fills Numba's cache with the kernels' main code paths, the groups of
`warm_up.py` in parallel processes (~50 s on a fresh clone's empty cache, ~4 s when it is full; set
PASPH_WARM_UP=0 to skip it).  Under pytest-xdist (`make test` runs two workers) the first worker to take
the run's lock warms up and the others wait for it, so the cache is filled once, not once per worker."""
import fcntl
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

WARM_UP_AFTER = 50
WARM_UP_LIMIT = 300     # s, all groups together


def pytest_configure(config):
    """Under pytest-xdist every worker collects the same day's sample (tests/every_param.py), even across
    midnight UTC: the controller fixes the seed before the workers start."""
    if not hasattr(config, "workerinput") and "PASPH_PARAM_SEED" not in os.environ:
        from cli_runs import day_seed
        os.environ["PASPH_PARAM_SEED"] = str(day_seed())


def pytest_collection_finish(session):
    if (len(session.items) <= WARM_UP_AFTER or session.config.option.collectonly
            or os.environ.get("PASPH_WARM_UP") == "0"):
        return
    if not hasattr(session.config, "workerinput"):
        warm_up()
        return
    # an xdist worker's base temporary directory is <the run's>/popen-gwN: the parent is the run's own
    lock_path = session.config._tmp_path_factory.getbasetemp().parent / "warm-up.lock"
    with open(lock_path, "a+") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)      # released when its holder ends, even by a crash
        lock.seek(0)
        if lock.read() != "done":
            warm_up()
            lock.write("done")
            lock.flush()


def warm_up():
    """Run the groups of `warm_up.py` at once, one process each, within WARM_UP_LIMIT."""
    from warm_up import GROUPS

    script = os.path.join(HERE, "warm_up.py")
    runs = []
    try:
        for g in range(len(GROUPS)):
            runs.append(subprocess.Popen([sys.executable, script, str(g)], stdout=subprocess.DEVNULL,
                                         stderr=subprocess.PIPE, text=True))
        deadline = time.monotonic() + WARM_UP_LIMIT
        for g, run in enumerate(runs):
            try:
                _, err = run.communicate(timeout=max(1.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"warm-up: group {g} passed {WARM_UP_LIMIT} s and was stopped", file=sys.stderr)
                continue
            notes = [line for line in err.splitlines() if line.startswith("warm-up:")]
            if run.returncode:
                notes.append(f"warm-up: group {g} ended with {run.returncode}: {err.strip()[-500:]}")
            for line in notes:
                print(line, file=sys.stderr)
    finally:                         # a timeout or an interrupt leaves no warm-up running
        for run in runs:
            if run.poll() is None:
                run.kill()
                run.wait()
