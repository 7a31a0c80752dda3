"""The user-scene contract (issue 26, item 4): a user's scene file whose class attributes or hook results
have the wrong type, shape or value ends with one line naming the file, the attribute or hook and the
problem, exit 2 (it used to end in a traceback or an internal error); the tutorial's scene still runs."""
import os

import pytest

from pasph.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TUTORIAL = open(os.path.join(ROOT, "docs", "tutorial", "blob2d.py")).read()
SMALL = TUTORIAL.replace('"n_side": pos_int(48', '"n_side": pos_int(16').replace('"t_end": 0.1', '"t_end": 0.002')

STATE = "        return InitialState(pos=pos"
CASES = {   # case: (what the tutorial's scene says, what the broken one says instead, words of the line)
    "box returns None": ("        return np.zeros(2), np.ones(2)", "        return None", ["Blob2D.box()", "NoneType"]),
    "box returns scalars": ("        return np.zeros(2), np.ones(2)", "        return 0.0, 1.0",
                            ["Blob2D.box()", "2 finite numbers per corner"]),
    "box upside down": ("        return np.zeros(2), np.ones(2)", "        return np.ones(2), np.zeros(2)",
                        ["Blob2D.box()", "hi > lo"]),
    "initial not Params": ('        "width": pos_float(0.05, "Gaussian width of the excess, box units"),',
                           '        "width": 0.05,', ["Blob2D.initial['width']", "must be a Param"]),
    "initial_conditions returns None": (STATE, "        return None\n" + STATE,
                                        ["Blob2D.initial_conditions()", "InitialState", "NoneType"]),
    "initial_conditions returns a dict": (STATE, '        return {"pos": pos}\n' + STATE,
                                          ["Blob2D.initial_conditions()", "returned dict"]),
    "a built-in's name": ('    name = "blob2d"', '    name = "sod1d"', ["Blob2D.name", "built-in"]),
    "a name with a path in it": ('    name = "blob2d"', '    name = "../blob"', ["Blob2D.name", "identifier"]),
    "four dimensions": ("    dimension = 2", "    dimension = 4", ["Blob2D.dimension", "1, 2 or 3"]),
    "physics as a string": ("    dimension = 2", '    dimension = 2\n    physics = "hydro"',
                            ["Blob2D.physics", "tuple"]),
    "defaults not per section": ('    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.002}}',
                                 '    defaults = {"hydro": 5}', ["Blob2D.defaults"]),
    "positions of the wrong shape": (STATE + ", vel", STATE + "[:, :1], vel",
                                     ["Blob2D.initial_conditions()", "pos has shape (256, 1)"]),
    "negative masses": ("mass=np.full(n, 1.0 / n)", "mass=np.full(n, -1.0 / n)",
                        ["Blob2D.initial_conditions()", "mass must be finite and > 0"]),
    "real ids": ("ids=np.arange(n, dtype=np.int64)", "ids=np.arange(n) * 1.5",
                 ["Blob2D.initial_conditions()", "integers"]),
    "boundaries of another dimension": ("    def box(self, cfg):",
                                        '    def boundaries(self, cfg):\n        return ("periodic",)\n\n'
                                        "    def box(self, cfg):", ["Blob2D.boundaries()", "2 of periodic"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_broken_user_scene_ends_with_one_line_naming_its_file_and_hook(tmp_path, capsys, case):
    good, bad, words = CASES[case]
    assert good in SMALL, case
    path = tmp_path / "my_scene.py"
    path.write_text(SMALL.replace(good, bad))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("pasph: error: scene: "), lines
    assert str(path) in lines[0] and all(w in lines[0] for w in words), lines[0]
    assert "Traceback" not in lines[0]


def test_the_tutorial_scene_keeps_the_contract(tmp_path, capsys):
    path = tmp_path / "my_scene.py"
    path.write_text(SMALL)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
