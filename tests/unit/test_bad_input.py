"""Bad input ends with one line naming the field, exit code 2, and no output written."""
import os

import pytest

from pasph.cli import main


def run_cli(args, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", *args, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err, out


@pytest.mark.parametrize("scene, sets, field", [
    ("sod1d", ["hydro.gama=1.4"], "hydro.gama"),
    ("sod1d", ["hydrox.gamma=1.4"], "hydrox"),
    ("sod1d", ["hydro.gamma='fast'"], "hydro.gamma"),
    ("sod1d", ["hydro.gamma=1.0"], "hydro.gamma"),
    ("sod1d", ["hydro.gamma=0.5"], "hydro.gamma"),
    ("sod1d", ["initial.rho_left=-1"], "initial.rho_left"),
    ("sod1d", ["initial.rho_left=nan"], "initial.rho_left"),
    ("sod1d", ["initial.n_dense=0"], "initial.n_dense"),
    ("sod1d", ["initial.n_dense=2.5"], "initial.n_dense"),
    ("sod1d", ["initial.rho_right=1e-6"], "initial.rho_right"),
    ("sod1d", ["kernel.name=quintic"], "kernel.name"),
    ("sod1d", ["output.snapshots=1"], "output.snapshots"),
    ("sod1d", ["time.courant=true"], "time.courant"),
    ("sod1d", ["viscosity.alpha=0"], "viscosity.beta"),
    ("sod1d", ["time.dt_min=0.5"], "time.dt_min"),
    ("sod1d", ["hydro"], "hydro"),
    ("sod1d", ["gravity.mesh=64"], "gravity"),                 # no gravity in a scene that does not declare it
    ("sod1d", ["cosmology.a_end=1"], "cosmology"),
    ("pancake1d", ["gravity.mesh=2"], "gravity.mesh"),
    ("pancake1d", ["cosmology.a_end=0.01"], "cosmology.a_end"),
    ("pancake1d", ["initial.a_caustic=0.01"], "initial.a_caustic"),
    ("pancake1d", ["initial.omega_b=1.5"], "initial.omega_b"),
    ("pancake1d", ["cosmology.H0=70"], "cosmology.H0"),
    ("pancake2d_tilted", ["gravity.fft_planner=fast"], "gravity.fft_planner"),
    ("pancake2d_tilted", ["time.t_end=1"], "time.t_end"),        # comoving runs end at cosmology.a_end
    ("pancake2d_tilted", ["gravity.assignment=ngp"], "gravity.assignment"),
    ("sod1d", ["time.t_end=0.3"], "time.t_end"),                # the two interfaces' waves meet at 0.285
    ("sod1d", ["initial.n_dense=1e9"], "initial.n_dense"),      # refused before anything is allocated
    ("sedov2d", ["initial.n_side=30000"], "initial.n_side"),        # within its bounds: the memory check
    ("sedov2d", ["initial.r_inject=40"], "initial.r_inject"),        # a deposit bigger than the box
    ("pancake3d", ["initial.n_side=2000"], "initial.n_side"),
    ("rotational_flow2d", ["initial.steps=10000000", "time.max_steps=1000000000"], "initial.n_side"),  # sub-steps
    ("plane_wave3d", ["initial.n_per_wavelength=20000"], "initial.n_per_wavelength"),  # the memory check
    ("hdm2d_small", ["initial.k_max=1e6"], "initial.k_max"),
    ("hdm2d_small", ["initial.gas_stride=1"], "initial.gas_stride"),
    ("hdm2d_small", ["initial.omega_b=0.2"], "initial.omega_b"),
    ("hdm2d_small", ["initial.k_min=1.2", "initial.k_max=1.3"], "initial.k_min"),
    ("hdm2d_small", ["shock_tracking.threshold=0.5"], "shock_tracking.threshold"),
    ("hdm2d_small", ["cosmology.a_start=0.9"], "cosmology.a_start"),
])
def test_bad_parameters_name_the_field(scene, sets, field, tmp_path, capsys):
    args = [scene]
    for s in sets:
        args += ["--set", s]
    code, err, out = run_cli(args, tmp_path, capsys)
    assert code == 2
    assert len(err) == 1 and err[0].startswith(f"pasph: error: {field}"), err
    assert not out.exists()


def test_malformed_toml(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    scene.write_text("[scene]\nname = 'sod1d'\n[hydro\ngamma = 1.4\n")
    code, err, out = run_cli([str(scene)], tmp_path, capsys)
    assert code == 2 and "malformed TOML" in err[0] and str(scene) in err[0]
    assert not out.exists()


def test_scene_file_must_name_its_scene(tmp_path, capsys):
    scene = tmp_path / "anon.toml"
    scene.write_text("[hydro]\ngamma = 1.4\n")
    code, err, _ = run_cli([str(scene)], tmp_path, capsys)
    assert code == 2 and err[0].startswith("pasph: error: scene.name")


def test_scene_file_with_a_wrong_type(tmp_path, capsys):
    scene = tmp_path / "typed.toml"
    scene.write_text("[scene]\nname = 'sedov2d'\n[initial]\nn_side = 'many'\n")
    code, err, out = run_cli([str(scene)], tmp_path, capsys)
    assert code == 2 and err[0].startswith("pasph: error: initial.n_side")
    assert not out.exists()


def test_unknown_scene(tmp_path, capsys):
    code, err, _ = run_cli(["sod7d"], tmp_path, capsys)
    assert code == 2 and "sod7d" in err[0] and "sod1d" in err[0]


def test_corrupt_snapshot_restart(tmp_path, capsys):
    bad = tmp_path / "snapshot_0003.h5"
    bad.write_bytes(b"not an hdf5 file at all")
    code = main(["run", str(bad), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and str(bad) in err[0]
    assert sorted(os.listdir(tmp_path)) == ["snapshot_0003.h5"]


def test_restart_of_a_pancake_snapshot_without_dark_matter_names_it(tmp_path, capsys):
    import h5py

    out = tmp_path / "run"
    assert main(["run", "pancake1d", "--out", str(out), "--quiet", "--set", "initial.n_side=16",
                 "--set", "gravity.mesh=64", "--set", "cosmology.a_end=0.04", "--set", "output.snapshots=2"]) == 0
    snap = out / "snapshot_0001.h5"
    with h5py.File(snap, "a") as f:
        del f["PartType1"]
    capsys.readouterr()
    code = main(["run", str(snap), "--out", str(tmp_path / "again"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "PartType1" in err[0], err
    assert not (tmp_path / "again").exists()
