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


def run():
    from .core import stop

    stop.starting()
    from .cli import main

    try:
        code = main()
        stop.finishing()
        sys.stdout.flush()
    except BrokenPipeError:
        # nothing more reaches the reader; point stdout at /dev/null so the interpreter's own final
        # flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    return code


if __name__ == "__main__":
    sys.exit(run())
