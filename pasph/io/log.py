"""Rank-aware logging and progress: only rank 0 speaks at INFO; other ranks log warnings only."""
import logging
import sys

from tqdm import tqdm


class _StderrHandler(logging.StreamHandler):
    """Writes to sys.stderr as it is at each message, not as it was when the logger was made (a notebook
    or a test that redirects stderr between runs in one process)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, _):
        pass


def get_logger(comm):
    log = logging.getLogger(f"pasph.rank{comm.rank}")
    if not log.handlers:
        handler = _StderrHandler()
        prefix = "" if comm.size == 1 else f"[rank {comm.rank}] "
        handler.setFormatter(logging.Formatter(f"pasph: {prefix}%(message)s"))
        log.addHandler(handler)
        log.propagate = False
    log.setLevel(logging.INFO if comm.is_root else logging.WARNING)
    return log


class _NoBar:
    def update(self, *_):
        pass

    def close(self):
        pass


class ProgressBar:
    """tqdm over the run's clock (the scale factor in cosmological runs), with the step and dt beside it."""

    def __init__(self, start, end, label, unit):
        self.unit = unit
        self.bar = tqdm(total=end, initial=start, desc=label, unit=unit, file=sys.stderr,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| " + unit
                        + "={n:.4g}/{total:.4g} {postfix} [{elapsed}<{remaining}]")

    def update(self, clock, step, dt):
        self.bar.n = clock
        self.bar.set_postfix_str(f"step {step}, dt {dt:.3g}", refresh=False)
        self.bar.refresh()

    def close(self):
        self.bar.close()


def progress_bar(comm, enabled, end, start, label, unit="t"):
    """A progress bar on rank 0 when stderr is a terminal (over t, or a with unit "a"); a no-op elsewhere."""
    if not (enabled and comm.is_root and sys.stderr.isatty()):
        return _NoBar()
    return ProgressBar(start, end, label, unit)


class RunLog:
    """run.log as the run goes, on rank 0: a header, then one line per step, flushed every `flush_every`
    steps and at the end, so that a killed run leaves its log up to its last flush."""

    def __init__(self, path, comm, columns, flush_every=10):
        self.handle = None
        self.flush_every = flush_every
        self.rows = 0
        if comm.is_root:
            self.handle = open(path, "w")
            self.handle.write("# " + " ".join(columns) + "\n")
            self.handle.flush()

    def write(self, values):
        if self.handle is None:
            return
        self.handle.write(" ".join(v if isinstance(v, str) else f"{v:.17g}" if isinstance(v, float) else str(v)
                                   for v in values) + "\n")
        self.rows += 1
        if self.rows % self.flush_every == 0:
            self.handle.flush()

    def close(self):
        if self.handle is not None:
            self.handle.close()
            self.handle = None
