"""SIGINT and SIGTERM as a request to stop at the next step boundary: the handler only records the signal,
the run loop checks it collectively (every rank stops at the same step) and raises Interrupted there, so
no exception is thrown into arbitrary code (a destructor, an HDF5 write).  A second signal stops at once:
with one line, and on N ranks by ending the process without MPI's finalize, so that mpiexec ends the
other ranks instead of leaving them in a collective.  The verbs that only read (plot, export, advise,
scenes) stop at the first signal (`immediate`).  Before `install` (the imports) and after `restore` (the
interpreter's shutdown) the entry point's handlers stand: `starting` and `finishing`."""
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


def _say(line):
    """One line written straight to stderr's descriptor (a handler may interrupt a write to sys.stderr)."""
    try:
        os.write(2, f"pasph: {line}\n".encode())
    except OSError:
        pass


def _handle_with(handler):
    """`handler` for SIGINT and SIGTERM; returns the handlers it replaced."""
    return {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}


def _stopped_while_starting(signum, frame):
    """One line and exit 128 + signum, at once.  The signal may land inside an import, where a raised
    SystemExit can be caught and lost; nothing has been written before `install`, so there is nothing to
    clean up."""
    try:
        _say(f"stopped by {signal.Signals(signum).name} while starting")
    finally:
        os._exit(128 + signum)


def _stopped_while_finishing(signum, frame):
    """One line, and exit 128 + signum through the interpreter's own shutdown, which flushes what stdout
    still holds."""
    _say(f"stopped by {signal.Signals(signum).name} while finishing")
    raise SystemExit(128 + signum)


def starting():
    """The handlers of the start-up, before the imports of the run's code."""
    _handle_with(_stopped_while_starting)


def finishing():
    """The handlers once the command has returned."""
    _handle_with(_stopped_while_finishing)


def _record(signum, frame):
    if _mode["immediate"]:
        raise Interrupted(signum)
    if _received:                       # the second signal: now
        _say(f"a second {signal.Signals(signum).name}: stopped at once (a snapshot being written may be "
             "incomplete)")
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
    return _handle_with(_record)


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
