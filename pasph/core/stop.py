"""SIGINT and SIGTERM as a request to stop at the next step boundary: the handler only records the signal,
the run loop checks it collectively (every rank stops at the same step) and raises Interrupted there, so
no exception is thrown into arbitrary code (a destructor, an HDF5 write).  A second signal stops at once:
with one line, and on N ranks by ending the process without MPI's finalize, so that mpiexec ends the
other ranks instead of leaving them in a collective.  The verbs that only read (plot, export, advise,
scenes) stop at the first signal (`immediate`)."""
import os
import signal
import sys

_received = []
_mode = {"ranks": 1, "immediate": False}


class Interrupted(Exception):
    """The run was asked to stop by a signal; exit 128 + signum."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _record(signum, frame):
    if _mode["immediate"]:
        raise Interrupted(signum)
    if _received:                       # the second signal: now
        name = signal.Signals(signum).name
        os.write(2, f"pasph: a second {name}: stopped at once (a snapshot being written may be incomplete)\n"
                 .encode())
        if _mode["ranks"] > 1:
            os._exit(128 + signum)      # no finalize: mpiexec ends the other ranks
        sys.exit(128 + signum)
    _received.append(signum)


def install(ranks=1, immediate=False):
    """Install the handlers (`ranks`: the run's rank count; `immediate`: the first signal raises
    Interrupted where the code is, for verbs that write nothing a stop could leave half done); returns
    what to give back to `restore`."""
    _received.clear()
    _mode.update(ranks=ranks, immediate=immediate)
    return {sig: signal.signal(sig, _record) for sig in (signal.SIGINT, signal.SIGTERM)}


def restore(previous):
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def requested():
    """The signal number received on this rank, or 0."""
    return _received[0] if _received else 0


def check(comm):
    """Collective: raise Interrupted on every rank if any rank received a signal."""
    signum = comm.max(requested())
    if signum:
        raise Interrupted(int(signum))
