"""Fuzzed input against the error contract (issue 12): generated `--set` values (every key of a scene's
schema and junk ones; wrong types, NaN, infinities, huge and negative numbers, strings, lists) and truncated
or scribbled-on snapshots end with exit 0, 2 (bad input) or 3 (a run that fails on the way, here the
`time.max_steps` guard every case ends with), one `pasph: error:` line and never a traceback.
Particle counts and meshes are drawn small: bounding sizes is a separate check."""
import itertools
import math
import os
import shutil

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pasph.cli import main  # noqa: E402
from pasph.core.config import build_schema  # noqa: E402
from pasph.scenes import SCENES  # noqa: E402

FUZZED_SCENES = ("sod1d", "sod2d", "noh2d", "gresho2d", "vacuum1d", "sedov2d", "pancake1d", "hdm2d_small")
SIZE_KEYS = {"n_dense", "n_side", "rows_dense", "n_gas", "mesh", "n_per_wavelength", "max_steps", "snapshots"}
COUNTER = itertools.count()
# `make bench-extremes` raises the counts (PASPH_FUZZ_SCALE=5: 500 --set cases, 125 damaged snapshots, 40 on 2 ranks)
SCALE = int(os.environ.get("PASPH_FUZZ_SCALE", "1"))

values = st.one_of(
    st.integers(min_value=-10, max_value=10 ** 12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e-300, 1e300, 0.5, 2.0]),
    st.text(max_size=8),
    st.booleans(),
    st.lists(st.integers(), max_size=2),
)


def toml_literal(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'
    return repr(value).replace("'", '"') if isinstance(value, list) else str(value)


def plausible(param):
    """Values of the parameter's own type near its default (a choice, a scaled number, a flipped flag)."""
    if param.choices:
        return st.sampled_from(list(param.choices))
    if param.kind is bool:
        return st.booleans()
    if param.kind is int:
        return st.integers(min_value=max(-2, param.default - 3), max_value=param.default + 3)
    if param.kind is float:
        return st.sampled_from([0.0, 0.1, 0.5, 0.9, 1.0, 1.1, 2.0, 10.0]).map(lambda f: f * (param.default or 1.0))
    return st.text(max_size=4)


@st.composite
def assignments(draw):
    scene = draw(st.sampled_from(FUZZED_SCENES))
    schema = build_schema(SCENES[scene]())
    keys = [(s, k) for s, entries in schema.items() for k in entries if s != "scene"]
    sets = []
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        section, key = draw(st.one_of(st.sampled_from(keys),
                                      st.tuples(st.sampled_from(["hydro", "bogus", "initial"]), st.text(
                                          alphabet="abcxyz_", min_size=1, max_size=6))))
        param = schema.get(section, {}).get(key)
        if key in SIZE_KEYS:
            value = draw(st.integers(min_value=-3, max_value=200))
        elif param is not None and draw(st.booleans()):
            value = draw(plausible(param))        # half the time near the default: runs that go on
        else:
            value = draw(values)
        sets.append(f"{section}.{key}={toml_literal(value)}")
    return scene, sets


def check_contract(code, err):
    assert code in (0, 2, 3), (code, err)
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if not line.startswith("pasph: ") or "error" in line]
    if code:
        errors = [line for line in err.strip().splitlines() if line.startswith("pasph: error:")]
        assert len(errors) == 1, err
    assert all(line.startswith("pasph:") for line in lines), err


@settings(max_examples=100 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(assignments())
def test_fuzzed_set_values_keep_the_error_contract(tmp_path, capsys, case):
    scene, sets = case
    out = tmp_path / f"run{next(COUNTER)}"
    args = ["run", scene, "--out", str(out), "--quiet"]
    for s in sets + ["time.max_steps=3", "output.snapshots=2"]:
        args += ["--set", s]
    code = main(args)
    check_contract(code, capsys.readouterr().err)
    shutil.rmtree(out, ignore_errors=True)


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    out = tmp_path_factory.mktemp("snap")
    assert main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "time.t_end=0.01",
                 "--set", "output.snapshots=3", "--set", "initial.n_dense=100"]) == 0
    return (out / "snapshot_0001.h5").read_bytes()


@settings(max_examples=25 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.one_of(st.tuples(st.just("truncate"), st.floats(min_value=0.0, max_value=0.999)),
                 st.tuples(st.just("scribble"), st.floats(min_value=0.0, max_value=0.999))))
def test_damaged_snapshots_keep_the_error_contract(tmp_path, capsys, snapshot, damage):
    how, where = damage
    data = bytearray(snapshot)
    cut = int(where * len(data))
    if how == "truncate":
        data = data[:cut]
    else:
        data[cut:cut + 64] = bytes(range(64))[: len(data) - cut]
    path = tmp_path / f"damaged{next(COUNTER)}.h5"
    path.write_bytes(bytes(data))
    code = main(["run", str(path), "--out", str(tmp_path / f"out{next(COUNTER)}"), "--quiet",
                 "--set", "time.max_steps=3"])
    check_contract(code, capsys.readouterr().err)


def test_fuzzed_set_values_on_two_ranks_end_every_rank():
    """Eight generated cases under mpiexec -n 2, each within a timeout: the same contract, and no rank left."""
    from cli_runs import MPIEXEC, pasph

    if MPIEXEC is None:
        pytest.skip("no mpiexec")
    cases = []

    @settings(max_examples=8 * SCALE, deadline=None, derandomize=True, database=None)
    @given(assignments())
    def collect(case):
        cases.append(case)

    collect()
    for k, (scene, sets) in enumerate(cases):
        out = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"pasph_fuzz2_{os.getpid()}_{k}")
        done = pasph("run", scene, "--quiet", "--out", out, ranks=2,
                     sets=sets + ["time.max_steps=3", "output.snapshots=2"])
        check_contract(done.returncode, done.stderr)
        shutil.rmtree(out, ignore_errors=True)
