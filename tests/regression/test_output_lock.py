"""Two runs on one --out: the second is refused with one line (exit 2) while the first holds DIR/.pasph.lock;
a lock left by a process that is gone is taken over; a finished run leaves no lock."""
import os
import socket
import subprocess
import sys

from pasph.cli import main


def test_a_second_run_on_the_same_out_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".pasph.lock").write_text(f"{socket.gethostname()} {holder.pid}\n")
        code = main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "time.t_end=0.01"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "in use by another run" in err[0] and str(holder.pid) in err[0]
        assert not (out / "snapshot_0000.h5").exists()
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_is_taken_over_and_released(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    (out / ".pasph.lock").write_text(f"{socket.gethostname()} {gone.pid}\n")
    assert main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "time.t_end=0.01"]) == 0
    assert (out / "summary.json").exists() and not os.path.exists(out / ".pasph.lock")
