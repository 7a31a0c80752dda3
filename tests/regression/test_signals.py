"""SIGTERM and SIGINT end a run with one line and exit 128 + signal (143, 130), no traceback, no temporary file
left, the snapshots written so far intact; under mpiexec every rank stops."""
import os
import signal
import subprocess
import sys
import time

import pytest
from cli_runs import MPI_ENV, MPIEXEC, command, needs_mpiexec

from pasph.io.snapshot import read_snapshot


def start(out, ranks, **popen):
    """A long Gresho run into `out` (under mpiexec for ranks > 0), its output piped."""
    cmd = command("run", "gresho2d", "--out", out, "--quiet", ranks=ranks,
                  sets=["initial.n_side=48", "output.snapshots=200"])
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=MPI_ENV, **popen)


@pytest.mark.parametrize("sig, code, ranks", [(signal.SIGTERM, 143, 0), (signal.SIGINT, 130, 0),
                                              (signal.SIGTERM, 143, 2)])
def test_a_signal_stops_the_run_cleanly(tmp_path, sig, code, ranks):
    if ranks and not MPIEXEC:
        pytest.skip("no mpiexec")
    out = tmp_path / "run"
    proc = start(out, ranks)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (out / "snapshot_0003.h5").exists():
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pasph: stopped by {signal.Signals(sig).name}"), err
    assert "Traceback" not in err
    assert not [f for f in os.listdir(out) if ".tmp-" in f]
    snaps = sorted(f for f in os.listdir(out) if f.startswith("snapshot_") and f.count(".") == 1)
    assert len(snaps) >= 4
    for name in snaps:
        read_snapshot(out / name)          # every snapshot that exists is complete
    assert not (out / "summary.json").exists()


def interpreter_start_s():
    """How long this machine's Python takes to start and find a module to run (`python -m` of a stdlib
    module): a signal before that lands in CPython's own start-up, before any code of pasph runs."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "this"], capture_output=True, check=True)
    return time.perf_counter() - t


@pytest.mark.parametrize("delay", [0.05, 0.3, 0.8])
def test_a_signal_during_start_up_gives_one_line(tmp_path, delay):
    """SIGINT while pasph's imports and the set-up run (before or after the run's own handlers are in
    place), `delay` after the interpreter itself has started."""
    start_up = interpreter_start_s()
    proc = start(tmp_path / "run", 0)
    time.sleep(start_up + delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pasph: stopped by SIGINT") and "Traceback" not in err


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "run"
    from pasph.cli import main
    assert main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "time.t_end=0.01"]) == 0
    return out


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("verb", ["plot", "export", "advise", "scenes"])
def test_the_verbs_that_read_stop_at_a_signal_with_its_exit_code(small_run, monkeypatch, capsys, verb, sig, code):
    """plot, export, advise and scenes end at SIGINT / SIGTERM with one line and 130 / 143 (they used to
    take the run's deferred handler, which nothing checked, and exit 0): the signal arrives while each
    is at work, from inside the function it calls."""
    import pasph.analysis.fronts as fronts
    import pasph.analysis.plots as plots
    import pasph.cli as cli
    import pasph.io.xdmf as xdmf

    def interrupted(*args, **kwargs):
        os.kill(os.getpid(), sig)
        time.sleep(5)                    # the handler raises before this ends
        raise AssertionError("the signal did not stop the verb")
    target, argv = {"plot": (plots, ["plot", str(small_run)]), "export": (xdmf, ["export", "xdmf", str(small_run)]),
                    "advise": (fronts, ["advise", "sod2d", "--target", "0.01"]),
                    "scenes": (cli, ["scenes", "sod1d"])}[verb]
    name = {"plot": "plot_run", "export": "write_xdmf", "advise": "load_fronts", "scenes": "build_schema"}[verb]
    monkeypatch.setattr(target, name, interrupted)
    before = signal.getsignal(signal.SIGINT)     # Python's own handler, or SIG_IGN under a background job
    assert cli.main(argv) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"pasph: {verb}: stopped by {signal.Signals(sig).name}"]
    assert signal.getsignal(signal.SIGINT) is before


def rank_pids(out):
    """The pids of the pasph processes of a run writing to `out` (the ranks under mpiexec)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                args = fh.read().split(b"\0")
        except OSError:
            continue
        if args and b"pasph" in args and str(out).encode() in args and b"mpiexec" not in args[0]:
            pids.append(int(entry))
    return pids


@needs_mpiexec
@pytest.mark.parametrize("attempt", range(3))
def test_a_second_signal_to_one_rank_ends_every_rank_at_once(tmp_path, attempt):
    """Two SIGINTs 5 ms apart to one rank of a 2-rank run: every rank ends within 10 s (the second signal
    used to leave that rank in MPI's finalize and the other in a collective, for ever)."""
    out = tmp_path / "run"
    proc = start(out, 2)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (out / "snapshot_0002.h5").exists():
        time.sleep(0.05)
    pids = rank_pids(out)
    assert len(pids) == 2, pids
    os.kill(pids[attempt % 2], signal.SIGINT)
    time.sleep(0.005)
    os.kill(pids[attempt % 2], signal.SIGINT)
    t0 = time.time()
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        for pid in rank_pids(out):
            os.kill(pid, signal.SIGKILL)
        proc.kill()
        proc.communicate()
        raise AssertionError("the ranks did not end within 10 s of the second signal") from None
    assert time.time() - t0 < 10, err
    assert proc.returncode != 0, err
    assert "Traceback" not in err
    assert "pasph: a second SIGINT: stopped at once" in err or "pasph: stopped by SIGINT" in err, err
    assert not rank_pids(out)


@needs_mpiexec
def test_a_signal_to_the_process_group_stops_a_two_rank_run(tmp_path):
    """SIGINT to the whole process group of `mpiexec -n 2` (a terminal's Ctrl-C): one clean stop."""
    proc = start(tmp_path / "run", 2, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (tmp_path / "run" / "snapshot_0002.h5").exists():
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "pasph: stopped by SIGINT" in err, err
