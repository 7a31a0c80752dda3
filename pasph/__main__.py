"""`python -m pasph` and the `pasph` command.  A signal during start-up (the imports take a second or two,
before the run's own handlers are in place) ends it with one line, not a traceback."""
import signal
import sys


def _stopped_at_start(signum, frame):
    print(f"pasph: stopped by {signal.Signals(signum).name} while starting", file=sys.stderr)
    sys.exit(128 + signum)


def run():
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stopped_at_start)
    from .cli import main

    return main()


if __name__ == "__main__":
    sys.exit(run())
