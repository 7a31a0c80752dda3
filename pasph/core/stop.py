"""SIGINT and SIGTERM as a request to stop at the next step boundary: the handler only records the signal,
the run loop checks it collectively (every rank stops at the same step) and raises Interrupted there, so
no exception is thrown into arbitrary code (a destructor, an HDF5 write).  A second signal stops at once."""
import signal
import sys

_received = []


class Interrupted(Exception):
    """The run was asked to stop by a signal; exit 128 + signum."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _record(signum, frame):
    if _received:
        sys.exit(128 + signum)          # the second signal: now
    _received.append(signum)


def install():
    """Install the handlers; returns what to give back to `restore`."""
    _received.clear()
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
