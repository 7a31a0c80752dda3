"""run.log is written as the run goes: a run killed midway leaves its header and its steps so far, each
line with step, t, a, dt, the caustic count, list rebuilds, imbalance and the conserved totals."""
import os
import signal
import subprocess
import time

import numpy as np
from cli_runs import command

COLUMNS = "# step time scale_factor dt caustic_flagged neighbour_list_rebuilds imbalance mass momentum energy"


def test_a_killed_run_leaves_its_log(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(command("run", "gresho2d", "--out", out, "--quiet", sets=["initial.n_side=48"]), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "run.log"
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            if log.exists() and len(log.read_text().splitlines()) >= 21:
                break
            time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    lines = log.read_text().splitlines()
    assert lines[0] == COLUMNS and len(lines) >= 21
    rows = np.array([[float(x) for x in line.split()] for line in lines[1:21]])
    assert np.array_equal(rows[:, 0], np.arange(1, 21))                 # steps in order
    assert np.all(np.diff(rows[:, 1]) > 0) and np.all(rows[:, 2] == 1.0) and np.all(rows[:, 3] > 0)
    assert np.allclose(rows[:, 7], rows[0, 7], rtol=1e-14)              # mass
    assert np.allclose(rows[:, 9], rows[0, 9], rtol=1e-3)               # energy
    assert not (out / "summary.json").exists()
    assert not os.path.exists(out / "summary.json.tmp")
