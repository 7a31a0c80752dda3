"""`python -m pasph` and the `pasph` command.  A signal during start-up (the imports take a second or two,
before the run's own handlers are in place) ends it with one line, not a traceback; so does a reader that
closes the pipe early (`pasph scenes | head`): exit 141, as a shell tool killed by SIGPIPE."""
import os
import signal
import sys

# One BLAS thread a process, set before NumPy loads: pasph's threads are its own (`parallel.threads`), and with
# a rank per core OpenBLAS's pools would put ranks x cores threads on the cores (its dot product over more
# than 10 000 particles then waits milliseconds for them when the cores are busy).  A user's setting of any
# of the variables OpenBLAS reads stands.
if not any(name in os.environ for name in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")):
    os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _say_stopped(signum, when):
    """The one line, written straight to stderr's descriptor (a handler may interrupt a write to sys.stderr)."""
    try:
        os.write(2, f"pasph: stopped by {signal.Signals(signum).name} {when}\n".encode())
    except OSError:
        pass


def _stopped_at_start(signum, frame):
    """One line and exit 128 + signum, at once.  The signal may land inside an import, where a raised
    SystemExit can be caught and lost; nothing has been written before `cli.main` installs the run's own
    handlers, so there is nothing to clean up."""
    try:
        _say_stopped(signum, "while starting")
    finally:
        os._exit(128 + signum)


def _stopped_at_end(signum, frame):
    """After `cli.main` has returned: one line, and exit 128 + signum through the interpreter's own shutdown,
    which flushes what stdout still holds."""
    _say_stopped(signum, "while finishing")
    raise SystemExit(128 + signum)


def run():
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stopped_at_start)
    from .cli import main

    try:
        code = main()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _stopped_at_end)
        sys.stdout.flush()
    except BrokenPipeError:
        # nothing more reaches the reader; point stdout at /dev/null so the interpreter's own final
        # flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    return code


if __name__ == "__main__":
    sys.exit(run())
