import json

import pytest

from pasph.cli import main


@pytest.fixture
def run_scene(tmp_path):
    """Run `pasph run SCENE --set ...` in-process; return (summary dict, output dir)."""
    def _run(scene, *sets, name="run"):
        out = tmp_path / name
        args = ["run", scene, "--out", str(out), "--quiet"]
        for s in sets:
            args += ["--set", s]
        assert main(args) == 0
        return json.loads((out / "summary.json").read_text()), out
    return _run


@pytest.fixture
def run_scenes(tmp_path):
    """Run several `pasph run SCENE --set ...` at once (`cli_runs.run_all`, two at a time); each case is
    (scene, [sets], name); returns [(summary dict, output dir)] in their order."""
    from cli_runs import command, run_all

    def _runs(*cases):
        outs = [tmp_path / name for _, _, name in cases]
        done = run_all([command("run", scene, "--out", out, "--quiet", sets=sets)
                        for (scene, sets, _), out in zip(cases, outs)])
        for (scene, sets, _), result in zip(cases, done):
            assert result.returncode == 0, f"{scene} {sets}: {result.stderr[-2000:]}"
        return [(json.loads((out / "summary.json").read_text()), out) for out in outs]
    return _runs
