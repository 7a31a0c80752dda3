"""Fuzzed input against the error contract (issue 12): generated `--set` values (every key of a scene's
schema and junk ones; wrong types, NaN, infinities, huge and negative numbers, strings, lists) and truncated
or scribbled-on snapshots end with exit 0, 2 (bad input) or 3 (a run that fails on the way, here the
`time.max_steps` guard every case ends with), one `pasph: error:` line and never a traceback.  Issue 26's
new surfaces too: IC files of odd structure (other particle types and groups, odd header attributes and
datasets), user scene classes with wrong attributes and hook results, and per-rank snapshot sets whose
members were swapped, deleted, cut short or copied.
Particle counts and meshes are drawn small: bounding sizes is a separate check."""
import itertools
import math
import os
import shutil
import socket

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pasph.cli import main  # noqa: E402
from pasph.core.config import build_schema  # noqa: E402
from pasph.scenes import SCENES  # noqa: E402

FUZZED_SCENES = ("sod1d", "sod2d", "noh2d", "gresho2d", "vacuum1d", "sedov2d", "pancake1d", "hdm2d_small")
SIZE_KEYS = {"n_dense", "n_side", "rows_dense", "n_gas", "mesh", "n_per_wavelength", "max_steps", "snapshots"}
COUNTER = itertools.count()
# 221 cases in `make test`; `make bench-extremes` raises the counts five-fold (PASPH_FUZZ_SCALE=5: 500 --set
# cases, 125 damaged snapshots, 20 on 2 ranks, 150 IC files, 125 user scenes, 50 rank-file sets, 125 lock files)
SCALE = int(os.environ.get("PASPH_FUZZ_SCALE", "1"))
# Every generated run ends at the time.max_steps guard (exit 3) if nothing refuses it first; a run in parts (a
# checkpoint due before that guard), it is not refused for needing more steps than the guard allows.
GUARD = ["time.max_steps=3", "output.snapshots=2", "output.checkpoint_every=3"]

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
    for s in sets + GUARD:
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
                 "--set", "time.max_steps=3",
                 "--set", "output.checkpoint_every=3"])
    check_contract(code, capsys.readouterr().err)


def test_fuzzed_set_values_on_two_ranks_end_every_rank():
    """Four generated cases under mpiexec -n 2 (20 in make bench-extremes), each within a timeout: the same
    contract, and no rank left."""
    from cli_runs import MPIEXEC, pasph

    if MPIEXEC is None:
        pytest.skip("no mpiexec")
    cases = []

    @settings(max_examples=4 * SCALE, deadline=None, derandomize=True, database=None)
    @given(assignments())
    def collect(case):
        cases.append(case)

    collect()
    for k, (scene, sets) in enumerate(cases):
        out = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"pasph_fuzz2_{os.getpid()}_{k}")
        done = pasph("run", scene, "--quiet", "--out", out, ranks=2,
                     sets=sets + GUARD)
        check_contract(done.returncode, done.stderr)
        shutil.rmtree(out, ignore_errors=True)


# ---- issue 26, item 8: the new surfaces: IC files of odd structure, user scene classes, rank-file sets

IC_ROWS = 32


def base_ic(path):
    """A 1D periodic tube of equal-mass gas particles laid out as SWIFT writes ICs (N x 3, padded)."""
    import h5py
    import numpy as np

    x = (np.arange(IC_ROWS) + 0.5) / IC_ROWS
    with h5py.File(path, "w") as fh:
        header = fh.create_group("Header")
        header.attrs["BoxSize"] = np.array([1.0])
        header.attrs["Dimension"] = np.array([1])
        header.attrs["NumPart_Total"] = np.array([IC_ROWS, 0, 0, 0, 0, 0, 0])
        header.attrs["MassTable"] = np.array([1.0 / IC_ROWS, 0, 0, 0, 0, 0, 0])
        gas = fh.create_group("PartType0")
        gas["Coordinates"] = np.c_[x, np.zeros((IC_ROWS, 2))]
        gas["Velocities"] = np.zeros((IC_ROWS, 3))
        gas["Masses"] = np.full(IC_ROWS, 1.0 / IC_ROWS)
        gas["InternalEnergy"] = np.ones(IC_ROWS)
        gas["ParticleIDs"] = np.arange(IC_ROWS, dtype=np.int64)


IC_ATTRIBUTES = ["BoxSize", "Dimension", "NumPart_Total", "NumPart_ThisFile", "MassTable", "Time", "Redshift",
                 "Scale-factor", "Omega0", "HubbleParam", "Flag_Entropy_ICs", "NumFilesPerSnapshot", "Bogus"]
IC_DATASETS = ["Coordinates", "Velocities", "Masses", "InternalEnergy", "ParticleIDs", "SmoothingLengths",
               "Densities", "Potentials"]
odd_values = st.one_of(st.sampled_from([0, 1, 2, 3, 4, -1, 0.5, 1e300, float("nan"), float("inf")]),
                       st.lists(st.sampled_from([0, 1, 32, 33, -1, 0.5, float("nan")]), min_size=0, max_size=8))


@st.composite
def ic_changes(draw):
    """One to three changes to the base IC: an attribute set or removed, a dataset replaced (odd shape,
    dtype or values) or removed, another group added."""
    changes = []
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        kind = draw(st.sampled_from(["attribute", "no attribute", "dataset", "no dataset", "group"]))
        if kind in ("attribute", "no attribute"):
            changes.append((kind, draw(st.sampled_from(IC_ATTRIBUTES)), draw(odd_values)))
        elif kind in ("dataset", "no dataset"):
            rows = draw(st.sampled_from([IC_ROWS, IC_ROWS - 1, 0, 1]))
            shape = draw(st.sampled_from([(rows,), (rows, 1), (rows, 3), (rows, 2, 2)]))
            fill = draw(st.sampled_from([0.0, 1.0, -1.0, 0.25, float("nan"), "int", "text"]))
            changes.append((kind, draw(st.sampled_from(IC_DATASETS)), (shape, fill)))
        else:
            changes.append((kind, draw(st.sampled_from(["PartType1", "PartType4", "Cosmology", "Code", "Junk"])),
                            draw(st.sampled_from([0, 3]))))
    return changes


def apply_ic_changes(path, changes):
    import h5py
    import numpy as np

    with h5py.File(path, "r+") as fh:
        for kind, name, value in changes:
            if kind == "attribute":
                fh["Header"].attrs[name] = np.asarray(value, dtype=float) if isinstance(value, list) else value
            elif kind == "no attribute":
                fh["Header"].attrs.pop(name, None)
            elif kind in ("dataset", "no dataset"):
                fh["PartType0"].pop(name, None)
                if kind == "dataset":
                    shape, fill = value
                    if fill == "text":
                        fh["PartType0"][name] = np.full(shape, b"x")
                    else:
                        fh["PartType0"][name] = (np.arange(int(np.prod(shape))).reshape(shape) if fill == "int"
                                                 else np.full(shape, fill))
            elif name not in fh:
                group = fh.create_group(name)
                if value:
                    group["Coordinates"] = np.zeros((value, 3))


@settings(max_examples=30 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(ic_changes())
def test_fuzzed_ic_files_keep_the_error_contract(tmp_path, capsys, changes):
    path = tmp_path / f"ics{next(COUNTER)}.hdf5"
    base_ic(path)
    apply_ic_changes(path, changes)
    out = tmp_path / f"out{next(COUNTER)}"
    code = main(["run", str(path), "--out", str(out), "--quiet", "--set", "time.max_steps=2",
                 "--set", "output.checkpoint_every=2", "--set", "time.t_end=0.001"])
    check_contract(code, capsys.readouterr().err)
    shutil.rmtree(out, ignore_errors=True)


SCENE_SOURCE = '''
import numpy as np
from pasph import Scene
from pasph.core.config import pos_int
from pasph.scenes.base import InitialState


class Fuzzed(Scene):
    name = {name}
    dimension = {dimension}
    physics = {physics}
    defaults = {defaults}
    initial = {initial}

    def box(self, cfg):
        return {box}

    def initial_conditions(self, cfg):
        n = 16
        x = (np.arange(n) + 0.5) / n
        pos = np.c_[x, np.zeros((n, max(self.dimension, 1) - 1))] if self.dimension in (1, 2, 3) else x
        return {state}
'''
SCENE_PARTS = {
    "name": ['"fuzzed"', '"sod1d"', "5", '""', '"a/b"', "None"],
    "dimension": ["1", "2", "0", "4", "1.0", '"1"', "True"],
    "physics": ['("hydro",)', '"hydro"', '("hydro", "magic")', "()", "[1]"],
    "defaults": ['{"time": {"t_end": 0.001}}', '{"time": 5}', "[]", '{"time": {"nonsense": 1}}',
                 '{"time": {"t_end": -1.0}}'],
    "initial": ['{"n": pos_int(16, "count")}', '{"n": 16}', "[]", '{3: pos_int(16)}'],
    "box": ["np.zeros(self.dimension), np.ones(self.dimension)", "None", "0.0, 1.0",
            "np.ones(self.dimension), np.zeros(self.dimension)", "np.zeros(3), np.full(3, np.nan)"],
    "state": ["InitialState(pos=pos, vel=np.zeros_like(pos), mass=np.full(n, 1.0 / n), u=np.ones(n), "
              "ids=np.arange(n), spacing=np.full(n, 1.0 / n))",
              "None", "{}", "InitialState(pos=pos, vel=pos, mass=-np.ones(n), u=np.ones(n), ids=np.arange(n), "
              "spacing=np.ones(n))",
              "InitialState(pos=pos[:3], vel=pos, mass=np.ones(n), u=np.ones(n), ids=np.zeros(n, int), "
              "spacing=np.ones(n))"],
}


@settings(max_examples=25 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.fixed_dictionaries({key: st.sampled_from(options) for key, options in SCENE_PARTS.items()}))
def test_fuzzed_user_scenes_keep_the_error_contract(tmp_path, capsys, parts):
    path = tmp_path / f"scene{next(COUNTER)}.py"
    path.write_text(SCENE_SOURCE.format(**parts))
    out = tmp_path / f"out{next(COUNTER)}"
    code = main(["run", str(path), "--out", str(out), "--quiet", "--set", "time.max_steps=2",
                 "--set", "output.checkpoint_every=2"])
    check_contract(code, capsys.readouterr().err)
    shutil.rmtree(out, ignore_errors=True)


@pytest.fixture(scope="module")
def rank_set(tmp_path_factory):
    """A 2-rank run's per-rank snapshots (3 of them), or None without mpiexec."""
    from cli_runs import MPIEXEC, pasph

    if MPIEXEC is None:
        return None
    out = tmp_path_factory.mktemp("ranks") / "run"
    done = pasph("run", "sod2d", "--out", out, "--quiet", ranks=2,
                 sets=["initial.n_dense=32", "time.t_end=0.02", "output.snapshots=3"])
    assert done.returncode == 0, done.stderr
    return out


@settings(max_examples=10 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(["swap", "delete", "truncate", "scribble", "copy rank 0"]),
                          st.sampled_from([0, 1]), st.sampled_from([0, 2])), min_size=1, max_size=2))
def test_fuzzed_rank_file_sets_keep_the_error_contract(tmp_path, capsys, rank_set, changes):
    """A per-rank snapshot whose members were swapped for another snapshot's, deleted, cut short, scribbled
    on or copied from another rank: the restart from its master runs (nothing changed it) or is refused."""
    if rank_set is None:
        pytest.skip("no mpiexec")
    run = tmp_path / f"run{next(COUNTER)}"
    shutil.copytree(rank_set, run)
    member = lambda k, r: run / f"snapshot_{k:04d}.rank{r:04d}.h5"      # noqa: E731
    for how, rank, other in changes:
        target = member(1, rank)
        if how == "swap" and member(other, rank).exists():
            shutil.copy(member(other, rank), target)
        elif how == "delete":
            target.unlink(missing_ok=True)
        elif how in ("truncate", "scribble") and target.exists():
            data = bytearray(target.read_bytes())
            if how == "truncate":
                data = data[: len(data) // 2]
            else:
                data[len(data) // 3: len(data) // 3 + 64] = bytes(range(64))
            target.write_bytes(bytes(data))
        elif how == "copy rank 0" and member(1, 0).exists():
            shutil.copy(member(1, 0), member(1, 1))
    out = tmp_path / f"out{next(COUNTER)}"
    code = main(["run", str(run / "snapshot_0001.h5"), "--out", str(out), "--quiet", "--set", "time.max_steps=3",
                 "--set", "output.checkpoint_every=3"])
    check_contract(code, capsys.readouterr().err)


def lock_text(host, pid):
    return f"{host} {pid}\n".encode()


LOCKS = st.one_of(
    st.tuples(st.just("file"), st.binary(max_size=80)),
    st.tuples(st.just("file"), st.builds(lock_text, st.sampled_from([socket.gethostname(), "elsewhere", "", "a b"]),
                                         st.one_of(st.integers(min_value=-2 ** 70, max_value=2 ** 70),
                                                   st.sampled_from([os.getpid(), 1, 0, -1, 2 ** 31 - 1, 2 ** 22 + 7,
                                                                    2 ** 63])))),
    st.tuples(st.sampled_from(["directory", "fifo", "dangling link", "link to a lock"]), st.just(b"")),
)


@settings(max_examples=25 * SCALE, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(LOCKS)
@example(("file", lock_text(socket.gethostname(), 2 ** 70)))      # no such pid: os.kill overflows
@example(("fifo", b""))                                           # reading it would block
def test_fuzzed_lock_files_keep_the_error_contract(tmp_path, capsys, lock):
    """A `.pasph.lock` of any content or kind in --out: the run takes it over when its process is gone on
    this host (exit 0), else is refused in one line (exit 2); never a traceback, never a blocked read."""
    kind, data = lock
    out = tmp_path / f"out{next(COUNTER)}"
    out.mkdir()
    path = out / ".pasph.lock"
    if kind == "file":
        path.write_bytes(data)
    elif kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "dangling link":
        path.symlink_to(tmp_path / "nowhere")
    else:
        (tmp_path / "elsewhere.lock").write_bytes(lock_text(socket.gethostname(), 2 ** 22 + 7))
        path.symlink_to(tmp_path / "elsewhere.lock")
    code = main(["run", "sod1d", "--out", str(out), "--quiet", "--set", "initial.n_dense=50",
                 "--set", "time.t_end=0.005", "--set", "output.snapshots=2"])
    err = capsys.readouterr().err
    check_contract(code, err)
    assert code in (0, 2), (lock, err)
    assert (code == 2) == os.path.lexists(path) or kind == "link to a lock", (lock, code, err)
