"""docs/tutorial.md: the scene file it shows is docs/tutorial/blob2d.py verbatim, and every command it shows
works: CLI run (1 and 2 ranks), plot, restart from the user's scene, the Python API; `pasph --version`
and `pasph scenes NAME --toml`."""
import json
import os
import re
import sys

import numpy as np
import pytest
from cli_runs import MPIEXEC, pasph_ok

import pasph

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE_FILE = os.path.join(ROOT, "docs", "tutorial", "blob2d.py")


def pasph_cli(*args, ranks=0):
    return pasph_ok(*args, ranks=ranks, timeout=300)


def test_the_tutorial_shows_the_scene_file_verbatim():
    text = open(os.path.join(ROOT, "docs", "tutorial.md")).read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks[0] == open(SCENE_FILE).read()


def test_tutorial_commands(tmp_path):
    out = tmp_path / "blob"
    pasph_cli("run", SCENE_FILE, "--out", str(out), "--quiet", "--set", "initial.contrast=20")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene"] == "blob2d" and summary["n_particles"] == 48 * 48
    assert abs(summary["conservation"]["energy"]) < 1e-3
    assert 0.1 < summary["diagnostics"]["shell_radius"] < 0.45       # the blast has left the centre
    if MPIEXEC:
        two = tmp_path / "two"
        pasph_cli("run", SCENE_FILE, "--out", str(two), "--quiet", "--set", "initial.contrast=20", ranks=2)
        a = pasph.load(out / "snapshot_0004.h5").gas
        b = pasph.load(two / "snapshot_0004.h5").gas
        oa, ob = np.argsort(a["ParticleIDs"]), np.argsort(b["ParticleIDs"])
        assert np.max(np.abs(a["Densities"][oa] - b["Densities"][ob])) <= 1e-10 * a["Densities"].max()
    pasph_cli("plot", str(out), "--scene", SCENE_FILE)
    assert (out / "blob2d.png").stat().st_size > 0
    more = tmp_path / "more"
    pasph_cli("run", str(out / "snapshot_0002.h5"), "--scene", SCENE_FILE, "--out", str(more), "--quiet",
              "--set", "time.t_end=0.15")
    assert json.loads((more / "summary.json").read_text())["final_time"] == pytest.approx(0.15)


def test_tutorial_python_api(tmp_path):
    sys.path.insert(0, os.path.dirname(SCENE_FILE))
    try:
        from blob2d import Blob2D
    finally:
        sys.path.pop(0)
    sim = pasph.Simulation.from_scene(Blob2D, initial={"contrast": 20.0}, time={"t_end": 0.05})
    summary = sim.run(out=str(tmp_path / "api"))
    assert summary["scene"] == "blob2d" and abs(summary["conservation"]["energy"]) < 1e-3
    assert sim.gas["rho"].shape == (48 * 48,) and sim.gas["pos"].shape == (48 * 48, 2)
    snap = pasph.load(tmp_path / "api" / "snapshot_0004.h5")
    assert np.array_equal(np.sort(snap.gas["Densities"]), np.sort(sim.gas["rho"]))
    resumed = pasph.Simulation.from_snapshot(str(tmp_path / "api" / "snapshot_0002.h5"), scene=Blob2D)
    assert resumed.config.initial.contrast == 20.0
    by_path = pasph.Simulation.from_scene(SCENE_FILE, initial={"contrast": 20.0}, time={"t_end": 0.05})
    again = by_path.run(out=str(tmp_path / "by_path"))
    assert again["n_steps"] == summary["n_steps"]


def test_version_and_toml_template(tmp_path):
    assert pasph_cli("--version").stdout.strip() == f"pasph {pasph.__version__}"
    template = pasph_cli("scenes", "sod1d", "--toml").stdout
    path = tmp_path / "tube.toml"
    path.write_text(template.replace("t_end = 0.2", "t_end = 0.02"))
    pasph_cli("run", str(path), "--out", str(tmp_path / "tube"), "--quiet")
    summary = json.loads((tmp_path / "tube" / "summary.json").read_text())
    assert summary["parameters"]["kernel"]["eta"] == 1.0 and summary["final_time"] == pytest.approx(0.02)
