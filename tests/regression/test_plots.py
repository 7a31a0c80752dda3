"""`pasph plot`: any snapshot (by index or path), 2D maps with the H-ellipse field, run.log time series,
and the errors a bad request gives."""
import pytest

from pasph.cli import main
from pasph.scenes import get_scene


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("plots") / "sedov"
    assert main(["run", "sedov2d", "--out", str(out), "--quiet", "--set", "initial.n_side=32",
                 "--set", "time.t_end=0.01", "--set", "smoothing.method=asph", "--set", "output.snapshots=3"]) == 0
    return out


@pytest.mark.parametrize("extra, name", [(["--map"], "sedov2d_map.png"), (["--log"], "run_log.png"),
                                         (["--snapshot", "1", "--output", "{dir}/s1.png"], "s1.png")])
def test_plot_kinds(run, extra, name, capsys):
    args = ["plot", str(run)] + [e.format(dir=run) for e in extra]
    assert main(args) == 0
    path = capsys.readouterr().out.strip()
    assert path.endswith(name) and (run / name).stat().st_size > 10_000


def test_plot_one_snapshot_file(run, tmp_path, capsys):
    assert main(["plot", str(run / "snapshot_0001.h5"), "--output", str(tmp_path / "one.png")]) == 0
    assert (tmp_path / "one.png").stat().st_size > 10_000


@pytest.mark.parametrize("extra, field", [(["--snapshot", "7"], "--snapshot")])
def test_bad_plot_requests(run, extra, field, capsys):
    assert main(["plot", str(run)] + extra) == 2
    assert capsys.readouterr().err.startswith(f"pasph: error: {field}")


def test_map_of_a_1d_run_is_refused(tmp_path, capsys):
    assert main(["run", "sod1d", "--out", str(tmp_path), "--quiet", "--set", "time.t_end=0.01"]) == 0
    assert main(["plot", str(tmp_path), "--map"]) == 2
    assert "1D" in capsys.readouterr().err


def test_gresho_labels_its_azimuthal_velocity():
    assert get_scene("gresho2d").velocity_label == r"v_\phi" and get_scene("sedov2d").velocity_label == ""
