"""The last-resort handler (issue 26, item 5): an exception that no check catches, injected into each phase
(tests/regression/fault_runner.py), ends every rank with one line "pasph: internal error ...; details in
FILE" and exit 3, with the traceback in that file, the outputs already written kept, and summary.json
written (its `failed` naming the diagnostics) when the scene's diagnostics fail."""
import json
import os

import pytest
from cli_runs import MPIEXEC, command, launch

HERE = os.path.dirname(os.path.abspath(__file__))
RUN = ["run", "sod1d", "--quiet", "--set", "time.t_end=0.01", "--set", "output.snapshots=3"]
PHASES = {
    "setup": "pasph.core.simulation:Simulation.from_scene",
    "step": "pasph.core.integrator:TimeBins.advance",
    "snapshot": "pasph.core.output:Output.write_snapshot",
    "summary": "pasph.core.output:Output.summary",
    "diagnostics": "pasph.scenes.sod1d:Sod1D.diagnostics",
}


def inject(target, rank, args, ranks, cwd):
    """The run of `args` with `target` raising on `rank`; its system temporary directory is `cwd`."""
    return launch(command(target, rank, *args, ranks=ranks, script=os.path.join(HERE, "fault_runner.py")), cwd=cwd,
                  env={"TMPDIR": str(cwd)})


def internal_error(done, target):
    """Exit 3 and one pasph line naming the injected error and the file holding its traceback."""
    assert done.returncode == 3, done.stderr[-2000:]
    ours = [line for line in done.stderr.splitlines() if line.startswith("pasph:")]
    assert len(ours) == 1 and "internal error" in ours[0] and f"injected into {target}" in ours[0], done.stderr
    assert "Traceback" not in done.stderr
    report = ours[0].rsplit("details in ", 1)[1]
    text = open(report).read()
    assert "Traceback" in text and "RuntimeError" in text
    return report


CASES = [(phase, 0) for phase in PHASES] + [(phase, 2) for phase in ("step", "snapshot", "summary")]


@pytest.mark.parametrize("phase, ranks", CASES, ids=[f"{p}-{r or 1}rank" for p, r in CASES])
def test_an_exception_in_a_run_phase_ends_every_rank_with_one_line(tmp_path, phase, ranks):
    if ranks and MPIEXEC is None:
        pytest.skip("no mpiexec")
    out = tmp_path / "run"
    rank = 1 if ranks else 0                  # on 2 ranks the other rank is left waiting in a collective
    done = inject(PHASES[phase], rank, RUN + ["--out", str(out)], ranks, tmp_path)
    report = internal_error(done, PHASES[phase])
    if phase == "setup":                      # no output directory yet: the system's temporary directory
        assert os.path.dirname(report) == str(tmp_path)
    else:
        assert os.path.dirname(report) == str(out)
        assert (out / "snapshot_0000.h5").exists() or phase == "snapshot"
    if phase == "diagnostics":
        summary = json.loads((out / "summary.json").read_text())
        assert "injected" in summary["failed"]["diagnostics"] and summary["diagnostics"] == {}


@pytest.mark.parametrize("verb", ["plot", "export"])
def test_an_exception_in_plot_or_export_gives_one_line(tmp_path, verb):
    out = tmp_path / "run"
    assert inject(PHASES["step"], 99, RUN + ["--out", str(out)], 0, tmp_path).returncode == 0     # no rank 99
    target = {"plot": "pasph.analysis.plots:plot_profile", "export": "pasph.io.xdmf:write_xdmf"}[verb]
    args = ["plot", str(out)] if verb == "plot" else ["export", "xdmf", str(out)]
    internal_error(inject(target, 0, args, 0, tmp_path), target)
