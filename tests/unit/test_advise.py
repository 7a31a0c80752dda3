"""`pasph advise` and the front helpers on a small fixture fronts file: the cheapest setting that meets a
target, the most accurate within a budget, extrapolation flagged with its scaling, and bad input as one
line with its exit code."""
import json
import math

import pytest

from pasph.analysis.fronts import advise_budget, advise_target, compare_fronts, family_scaling, pareto_front
from pasph.cli import EXIT_BAD_INPUT, EXIT_NO_ADVICE, main


def point(n, method, wall, error, family):
    return {"sets": [f"initial.n_dense={n}", f"smoothing.method={method}"], "method": method, "resolution": n,
            "wall_s": wall, "error": error, "family": family}


# SPH: error ~ n^-1, cost ~ n^2 (32 -> 0.02 in 1 s, 64 -> 0.01 in 4 s); ASPH one costlier, sharper point
# whose family does not converge (its error rises with n), so it cannot be extrapolated
SPH = {"resolution": [32, 64], "wall_s": [1.0, 4.0], "error": [0.02, 0.01]}
ASPH = {"resolution": [32, 64], "wall_s": [6.0, 20.0], "error": [0.008, 0.009]}
ENTRY = {"error_label": "L1(rho)", "error_norm": "a test norm", "resolution": "initial.n_dense",
         "resolution_multiple": 8,
         "front": [point(32, "sph", 1.0, 0.02, SPH), point(64, "sph", 4.0, 0.01, SPH),
                   point(32, "asph", 6.0, 0.008, ASPH)]}


SPH_ONLY = dict(ENTRY, front=ENTRY["front"][:2])


@pytest.fixture
def fronts(tmp_path):
    path = tmp_path / "fronts.json"
    path.write_text(json.dumps({"measured": {"machine": "test box", "date": "2024-01-01"},
                                "scenes": {"sod2d": ENTRY}}))
    return str(path)


def advise(capsys, *args):
    """Exit code, stdout lines and stderr lines of `pasph advise ARGS` (argparse's mistakes exit by SystemExit)."""
    try:
        code = main(["advise", *args])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out.strip().splitlines(), out.err.strip().splitlines()


def test_pareto_front_keeps_only_the_non_dominated_points():
    pts = [{"wall_s": 1.0, "error": 0.5}, {"wall_s": 2.0, "error": 0.6}, {"wall_s": 3.0, "error": 0.2},
           {"wall_s": 3.5, "error": 0.2 * (1 - 1e-4)}, {"wall_s": 0.5, "error": float("nan")},
           {"wall_s": 4.0, "error": 0.1}]
    front = pareto_front(pts)
    assert [(p["wall_s"], p["error"]) for p in front] == [(1.0, 0.5), (3.0, 0.2), (4.0, 0.1)]


def test_target_picks_the_cheapest_point_that_meets_it():
    a = advise_target(ENTRY, 0.012)
    assert a.extrapolated is None and a.point["resolution"] == 64 and a.point["method"] == "sph"
    assert advise_target(ENTRY, 0.009).point["method"] == "asph"        # only ASPH reaches 0.009
    assert advise_target(ENTRY, 0.5).wall_s == 1.0


def test_budget_picks_the_most_accurate_point_within_it():
    assert advise_budget(ENTRY, 5.0).point["resolution"] == 64
    assert advise_budget(ENTRY, 6.2).point["method"] == "asph"     # SPH extrapolated to 6.2 s: 0.0089
    assert advise_budget(ENTRY, 0.5) is None


def test_extrapolation_follows_the_family_scaling():
    s = family_scaling(SPH)
    assert s.rate == pytest.approx(1.0) and s.cost_exponent == pytest.approx(2.0)
    # three levels, the coarsest dominated by a fixed cost: the rate fits all, the cost the two finest
    three = family_scaling({"resolution": [64, 16, 32], "wall_s": [4.0, 0.9, 1.0], "error": [0.01, 0.04, 0.02]})
    assert three.rate == pytest.approx(1.0) and three.cost_exponent == pytest.approx(2.0) and three.n_ref == 64
    assert family_scaling(ASPH) is None                     # its error grows with resolution
    a = advise_target(ENTRY, 0.004)                         # n = 64 * 0.01 / 0.004 = 160: a multiple of 8
    assert a.extrapolated is not None and a.sets[0] == "initial.n_dense=160"
    assert a.error == pytest.approx(0.004) and a.wall_s == pytest.approx(4.0 * 2.5 ** 2)
    # a budget: no extrapolation of SPH, whose finest error (0.01) is above ASPH's measured 0.008 ...
    assert advise_budget(ENTRY, 100.0).extrapolated is None and advise_budget(ENTRY, 100.0).error == 0.008
    # ... without the ASPH point, n fills 100 s at the top of the wall range: cost exponent up to 1.25 x 2,
    # the wall 25% over: n = 64 (100 / (4 x 1.25))^(1 / 2.5) = 212 -> 208, a multiple of 8
    b = advise_budget(SPH_ONLY, 100.0)
    assert b.extrapolated is not None and "initial.n_dense=208" in b.sets and b.error == pytest.approx(0.01 * 64 / 208)
    assert b.wall_range[1] <= 100.0


def test_fronts_compared_at_equal_cost_and_equal_error():
    a = [{"wall_s": 1.0, "error": 0.1}, {"wall_s": 10.0, "error": 0.01}]
    b = [{"wall_s": 1.0, "error": 0.2}, {"wall_s": 100.0, "error": 0.02}]
    c = compare_fronts(a, b)
    at_cost = c["error_ratio_at_equal_cost"]
    assert at_cost["range"] == [1.0, 100.0]              # beyond 10 s a keeps its best error, 0.01
    assert at_cost["min"] == pytest.approx(2.0)          # at 1 s and at 100 s
    assert at_cost["max"] == pytest.approx(0.02 * 10 ** 0.5 / 0.01)   # at 10 s b is at 0.02 x 10^(1/2)
    assert c["cost_ratio_at_equal_error"]["range"] == [0.02, 0.1]
    # at error 0.1 b needs 10^(2 log10 2) = 4 s against a's 1 s; at 0.02, 100 s against a's 5 s
    assert c["cost_ratio_at_equal_error"]["min"] == pytest.approx(4.0)
    assert c["cost_ratio_at_equal_error"]["max"] == pytest.approx(20.0)
    # a front that never reaches the other's errors: bounds from the measured ends
    worse = [{"wall_s": 50.0, "error": 0.5}]
    assert compare_fronts(a, worse)["cost_ratio_at_equal_error"] == {"lower_bound": 50.0}
    assert compare_fronts(worse, a)["cost_ratio_at_equal_error"] == {"upper_bound": 1.0 / 50.0}
    assert compare_fronts(a, worse)["error_ratio_at_equal_cost"]["min"] == pytest.approx(50.0)   # 0.5 / 0.01


def test_fronts_whose_common_errors_end_where_rounding_bites_compare():
    """The common error range [0.137, 0.339]: 0.137 x (0.339 / 0.137) rounds above 0.339, outside both
    fronts; the equal-error grid must end at 0.339 exactly (a make bench-trade run once died here)."""
    assert 0.137 * (0.339 / 0.137) > 0.339
    a = [{"wall_s": 1.0, "error": 0.339}, {"wall_s": 4.0, "error": 0.137}]
    b = [{"wall_s": 2.0, "error": 0.4}, {"wall_s": 8.0, "error": 0.339}, {"wall_s": 30.0, "error": 0.1}]
    at_error = compare_fronts(a, b)["cost_ratio_at_equal_error"]
    assert at_error["range"] == [0.137, 0.339]
    assert at_error["max"] == pytest.approx(8.0)         # at 0.339: 8 s against 1 s
    # at 0.137: b's cost log-log between 8 s (0.339) and 30 s (0.1), against a's 4 s
    b_cost = 8.0 * (30.0 / 8.0) ** (math.log(0.137 / 0.339) / math.log(0.1 / 0.339))
    assert at_error["min"] == pytest.approx(b_cost / 4.0)


def test_cli_prints_the_measured_setting_ready_to_paste(capsys, fronts):
    code, out, err = advise(capsys, "sod2d", "--target", "0.012", "--fronts", fronts)
    assert code == 0 and err == []
    assert out[1].strip() == "pasph run sod2d --set initial.n_dense=64 --set smoothing.method=sph"
    assert "4 s wall" in out[2] and "L1(rho) 0.01" in out[2] and "measured: test box" in out[2]
    assert not any("EXTRAPOLATED" in line for line in out)
    code, out, _ = advise(capsys, "sod2d", "--budget", "2", "--fronts", fronts)
    assert code == 0 and "initial.n_dense=32" in out[1]


def test_cli_flags_an_extrapolation_with_its_rate(capsys, fronts):
    code, out, _ = advise(capsys, "sod2d", "--target", "0.004", "--fronts", fronts)
    assert code == 0
    assert "EXTRAPOLATED to initial.n_dense = 160, 2.5x the finest measured (32, 64)" in out[0]
    assert "--set initial.n_dense=160" in out[1]
    assert "(extrapolated)" in out[2]
    assert "convergence rate 1.00" in out[3] and "initial.n_dense^2.00" in out[3]
    # the rate up to 1.25 x 1 (Roache's safety factor), down to 0 (the error stays at 64's 0.01); sod2d is 2D:
    # the cost may grow as n^3 (particles x steps); the wall times 25% wider (one timing's noise)
    assert "uncertainty: L1(rho) 0.00318 to 0.01 " in out[4] and "wall 18.8 to 78.1 s" in out[4], out[4]


def test_an_extrapolation_states_its_ranges():
    """The rate from 0 (no gain beyond the finest level) to 1.25 times the fastest local rate; the cost
    exponent from the finest local one to the asymptotic one, or 1.25 times the finest where that is more;
    the wall times 25% wider."""
    s = family_scaling({"resolution": [16, 32, 64], "wall_s": [0.5, 1.0, 4.0], "error": [0.08, 0.02, 0.01]},
                       asymptotic_cost=3.0)
    assert s.rate_range == (0.0, pytest.approx(2.5)) and s.cost_range == (pytest.approx(2.0), 3.0)
    assert s.error_range(128) == (pytest.approx(0.01 * 2 ** -2.5), pytest.approx(0.01))
    assert s.wall_range(128) == (pytest.approx(16.0 * 0.75), pytest.approx(32.0 * 1.25))
    # a cost already rising faster than the asymptotic exponent: up to 1.25 times its own
    fast = family_scaling({"resolution": [32, 64], "wall_s": [1.0, 16.0], "error": [0.02, 0.01]}, asymptotic_cost=3.0)
    assert fast.cost_range == (pytest.approx(4.0), pytest.approx(5.0))
    a = advise_target(ENTRY, 0.004, asymptotic_cost=3.0)
    assert a.error_range == (pytest.approx(0.01 * 2.5 ** -1.25), pytest.approx(0.01))
    assert a.wall_range == (pytest.approx(25.0 * 0.75), pytest.approx(4.0 * 2.5 ** 3 * 1.25))
    assert advise_target(ENTRY, 0.012).error_range == (0.01, 0.01)       # a measured point: as measured


@pytest.mark.parametrize("args, code, names", [
    (["nosuch", "--target", "0.1"], EXIT_BAD_INPUT, "unknown scene"),
    (["sedov2d", "--target", "0.1"], EXIT_BAD_INPUT, "no measured fronts for sedov2d"),
    (["sod2d", "--target", "0.1", "--budget", "5"], EXIT_BAD_INPUT, "not allowed with argument"),
    (["sod2d"], EXIT_BAD_INPUT, "one of the arguments --target --budget is required"),
    (["sod2d", "--target", "0"], EXIT_BAD_INPUT, "--target: must be a finite number > 0"),
    (["sod2d", "--target", "-0.001"], EXIT_BAD_INPUT, "--target: must be a finite number > 0"),
    (["sod2d", "--target", "nan"], EXIT_BAD_INPUT, "--target: must be a finite number > 0"),
    (["sod2d", "--budget", "soon"], EXIT_BAD_INPUT, "--budget: must be a positive number"),
    (["sod2d", "--budget", "0.5"], EXIT_NO_ADVICE, "the cheapest measured setting takes 1 s"),
])
def test_cli_bad_input_is_one_line_with_its_exit_code(capsys, fronts, args, code, names):
    got, out, err = advise(capsys, *args, "--fronts", fronts)
    assert got == code
    assert out == [] and len(err) == 1 and names in err[0] and "Traceback" not in err[0]


def test_cli_unreadable_fronts_file(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    for path in (bad, tmp_path / "missing.json"):
        code, out, err = advise(capsys, "sod2d", "--target", "0.1", "--fronts", str(path))
        assert code == EXIT_BAD_INPUT and out == [] and len(err) == 1 and str(path) in err[0]


def test_cli_refuses_an_extrapolation_the_scene_cannot_run(capsys, tmp_path):
    entry = dict(ENTRY, resolution="initial.n_bogus",
                 front=[dict(p, sets=["initial.n_bogus=32" if s.startswith("initial.") else s for s in p["sets"]])
                        for p in ENTRY["front"]])
    path = tmp_path / "fronts.json"
    path.write_text(json.dumps({"scenes": {"sod2d": entry}}))
    code, out, err = advise(capsys, "sod2d", "--target", "0.001", "--fronts", str(path))
    assert code == EXIT_NO_ADVICE and out == [] and len(err) == 1 and "initial.n_bogus" in err[0]


def test_the_shipped_fronts_answer_every_scene(capsys):
    """The measured fronts file installed with pasph holds every scene of bench/trade.py, and advise reads it."""
    from pasph.analysis.fronts import load_fronts

    scenes = load_fronts()["scenes"]
    assert set(scenes) >= {"plane_wave2d", "sod2d", "noh2d", "kelvin_helmholtz2d", "pancake2d_tilted", "hdm2d_small"}
    for name, entry in scenes.items():
        best = min(p["error"] for p in entry["front"])
        code, out, _ = advise(capsys, name, "--target", repr(best))
        assert code == 0 and out[1].startswith(f"  pasph run {name} --set ")


def test_fronts_files_at_type_extremes_end_with_one_line(capsys, tmp_path):
    """Each field advise reads, set to a value at the extremes of its type (NaN, +-1e308, the smallest
    subnormal, 2^63, 0, a negative, a string, null, a list, a table): exit 0, 1 or 2 with at most one line on
    stderr, never an internal error, for a target met, one extrapolated and a budget."""
    import copy

    def changed(path, value):
        entry = copy.deepcopy(ENTRY)
        *parents, last = path
        node = entry
        for key in parents:
            node = node[key]
        node[last] = value
        return entry

    fields = [("front", 0, "error"), ("front", 0, "wall_s"), ("front", 1, "resolution"), ("front", 0, "sets"),
              ("front", 1, "family"), ("front", 1, "family", "resolution", 0), ("front", 1, "family", "error", 0),
              ("front", 1, "family", "wall_s", 0), ("resolution_multiple",), ("resolution",), ("front",)]
    values = [math.nan, -1.0, 0.0, 1e308, -1e308, 5e-324, 2 ** 63, "x", None, [], {}]
    path = tmp_path / "fronts.json"
    # a family measured twice at one resolution, and one whose finest error is 0 (log-log fits of both fail)
    twice = changed(("front", 1, "family", "resolution"), [32, 32])
    exact = changed(("front", 1, "family", "error"), [0.02, 0.0])
    for entry in (twice, exact):
        path.write_text(json.dumps({"scenes": {"sod2d": entry}}))
        code, out, err = advise(capsys, "sod2d", "--target", "0.004", "--fronts", str(path))
        assert code == EXIT_BAD_INPUT and len(err) == 1 and "family" in err[0], err
    for field in fields:
        for value in values:
            path.write_text(json.dumps({"scenes": {"sod2d": changed(field, value)}}))
            for ask in (["--target", "0.5"], ["--target", "0.004"], ["--budget", "100"]):
                code, out, err = advise(capsys, "sod2d", *ask, "--fronts", str(path))
                assert code in (0, EXIT_NO_ADVICE, EXIT_BAD_INPUT) and len(err) <= 1, (field, value, ask, err)
                assert not any("internal error" in line for line in err), (field, value, ask, err)


def test_a_budget_beyond_the_largest_run_buys_the_largest_run(capsys, tmp_path):
    """A budget whose extrapolation passes the resolution's upper bound is met at that bound (sod2d's
    initial.n_dense <= 32768), not refused; where the scene refuses even that, the measured best answers."""
    path = tmp_path / "fronts.json"
    path.write_text(json.dumps({"scenes": {"sod2d": SPH_ONLY}}))
    code, out, err = advise(capsys, "sod2d", "--budget", "1e300", "--fronts", str(path))
    assert code == 0 and "EXTRAPOLATED to initial.n_dense = 32768" in out[0] and "--set initial.n_dense=32768" in out[1]
    b = advise_budget(SPH_ONLY, 1e300, n_max=1000)               # multiples of 8: 1000 itself
    assert "initial.n_dense=1000" in b.sets
    refused_beyond = dict(SPH_ONLY, resolution="initial.rows_dense")       # sod2d takes rows_dense <= 32768 ...
    path.write_text(json.dumps({"scenes": {"sod2d": dict(refused_beyond, front=[
        dict(p, sets=[s.replace("n_dense", "rows_dense") for s in p["sets"]]) for p in SPH_ONLY["front"]])}}))
    code, out, err = advise(capsys, "sod2d", "--budget", "1e300", "--fronts", str(path))
    assert code == 0 and "the most accurate measured setting" in out[0], (out, err)  # ... not at rows 32768
