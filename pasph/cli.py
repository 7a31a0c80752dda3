"""Command line: `pasph run`, `pasph scenes`, `pasph plot`, `pasph export`, `pasph advise` (also
`python -m pasph`).

Bad input (a malformed scene file, an unknown key, a wrong type, an impossible
value, a corrupt snapshot) ends with one line naming the field and exit code 2,
before any output file is created; a run that fails on the way (a non-finite
state, a timestep below its floor, or an internal error: the traceback goes to
DIR/failure.txt) ends with one line and exit 3; SIGINT and
SIGTERM end it with one line and exit 128 + the signal (130, 143), leaving no
temporary file.  Data never runs code: scene code is imported only from a .py
file the user names (`pasph run FILE.py`, `--scene FILE.py`), never from what a
snapshot, scene file or fronts file says.  `pasph advise` that finds no setting meeting the request says so
in one line and exits 1.
"""
import argparse
import contextlib
import os
import re
import socket
import sys

import numpy as np

from . import __version__
from .core.config import (ConfigError, build_schema, check_cross_fields, merge, parse_set, parse_toml, resolve,
                          schema_table, toml_template)
from .core import stop
from .core.kinematic import KinematicRun
from .core.preflight import check_run, user_scene_frame
from .core.stop import Interrupted
from .core.simulation import Simulation, SimulationError
from .io.hygiene import not_a_regular_file, process_alive
from .io.initial_conditions import is_initial_conditions
from .io.snapshot import SnapshotError
from .parallel.comm import Comm
from .scenes import SCENES, get_scene, load_scene_file

EXIT_NO_ADVICE = 1      # `pasph advise`: no measured or extrapolated setting meets the target or budget
EXIT_BAD_INPUT = 2      # the input cannot be run: scene files, --set, snapshots, IC files, output paths
EXIT_RUNTIME = 3        # the run failed on the way: a non-finite state, a timestep below its floor


def lookup_scene(name, values=None):
    try:
        return get_scene(name, values)
    except KeyError as exc:
        raise ConfigError("scene.name", exc.args[0]) from None


def overrides_from_sets(assignments):
    out = {}
    for assignment in assignments:
        section, key, value = parse_set(assignment)
        out.setdefault(section, {})[key] = value
    return out


def load_scene(spec, sets):
    """(scene, Config) from a built-in name or a TOML scene file, plus --set overrides."""
    overrides = overrides_from_sets(sets)
    file_values = {}
    if spec.endswith(".toml") or (os.path.sep in spec and not spec.endswith(".py")):
        problem = not_a_regular_file(spec)
        if problem is not None:
            raise ConfigError("", f"cannot read scene file {spec}: {problem}")
        try:
            with open(spec, "rb") as fh:
                text = fh.read().decode("utf-8")
        except OSError as exc:
            raise ConfigError("", f"cannot read scene file {spec}: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise ConfigError("", f"{spec}: not a UTF-8 text file") from None
        file_values = parse_toml(text, spec)
        name = file_values.get("scene", {}).get("name") if isinstance(file_values.get("scene"), dict) else None
        if not isinstance(name, str) or not name:
            raise ConfigError("scene.name", f"{spec}: the file must say which scene it configures "
                                            f"([scene] name = ...; one of {sorted(SCENES)})")
        path = (file_values.get("initial") or {}).get("file")
        if name == "from_file" and isinstance(path, str) and path and not os.path.isabs(path):
            file_values["initial"]["file"] = os.path.join(os.path.dirname(os.path.abspath(spec)), path)
    elif spec.endswith(".py"):
        name = load_scene_file(spec).name
    else:
        name = spec
    values = merge(file_values, overrides)
    scene = lookup_scene(name, values)
    cfg = resolve(build_schema(scene), values)
    check_cross_fields(cfg)
    scene.validate(cfg)
    return scene, cfg


def cmd_run(args, comm):
    if args.scene.endswith((".h5", ".hdf5")) and is_initial_conditions(args.scene):
        if any(entry.split("=", 1)[0].strip() == "initial.file" for entry in args.set):
            raise ConfigError("initial.file", f"pasph run {args.scene} runs that file; --set initial.file names "
                              "one too: give the file once")
        args.set = [f"initial.file={os.path.abspath(args.scene)!r}"] + list(args.set)
        args.scene = "from_file"
    if args.scene.endswith((".h5", ".hdf5")):
        overrides = overrides_from_sets(args.set)
        sim = Simulation.from_snapshot(args.scene, comm, overrides, user_scene_code(args))
        check_cross_fields(sim.cfg)
        sim.scene.validate(sim.cfg)
        out = args.out or restart_directory(args.scene, sim.next_output - 1, comm)
        check_no_clobber(args.scene, out, args.force)
    else:
        if args.scene_code:
            raise ConfigError("--scene", f"names the scene file of a snapshot to restart or plot; {args.scene} is "
                              "not a snapshot (run a scene file itself: pasph run FILE.py)")
        scene, cfg = load_scene(args.scene, args.set)
        if args.quiet:
            cfg.values["output"]["progress"] = False
        out = args.out or os.path.join("out", scene.name)
        if scene.kinematic:
            run = KinematicRun(scene, cfg, comm)
            with run_directory(out, comm, args.force):
                run.run(out)
            return 0
        sim = Simulation.from_scene(scene, cfg, comm)
    check_run(sim)          # an impossible first timestep or end time fails before any file exists
    with run_directory(out, comm, args.force, args.scene):
        sim.run(out)
    return 0


@contextlib.contextmanager
def run_directory(out, comm, force, source=None):
    """A run's output directory, made, locked (`output_lock`) and cleared of another run's files
    (`clear_other_run`), except that a restart into its snapshot's own run (`source`, the snapshot it
    started from) keeps them: it overwrites its later outputs."""
    make_output_dir(out, comm)
    with output_lock(out, comm):
        if source is None or not own_run_directory(source, out):
            clear_other_run(out, comm, force)
        yield


def own_run_directory(scene, out):
    """Whether `out` is the directory of the snapshot `scene` names (a restart into its own run)."""
    return (scene.endswith((".h5", ".hdf5")) and os.path.isdir(out)
            and os.path.samefile(out, os.path.dirname(os.path.abspath(scene))))


def user_scene_code(args):
    """The Scene class of the file the user named with --scene (imported on every rank), or None: the only
    way a restart or a plot runs scene code."""
    return load_scene_file(args.scene_code) if args.scene_code else None


def restart_directory(snapshot, index, comm):
    """Where a restart writes by default: a new directory beside the snapshot, never over its run or an
    earlier restart's (restart_from_NNNN, then restart_from_NNNN_2, _3, ...; chosen on rank 0)."""
    base = os.path.join(os.path.dirname(os.path.abspath(snapshot)), f"restart_from_{index:04d}")
    choice = None
    if comm.is_root:
        choice, k = base, 2
        while os.path.lexists(choice):
            choice, k = f"{base}_{k}", k + 1
    return comm.bcast(choice)


def check_no_clobber(snapshot, out, force):
    """A restart into the snapshot's own run directory would overwrite that run's later snapshots and its
    summary: refused unless --force."""
    if force or not os.path.isdir(out):
        return
    if os.path.samefile(out, os.path.dirname(os.path.abspath(snapshot))):
        raise ConfigError("--out", f"{out} holds the run {os.path.basename(snapshot)} belongs to: restarting into "
                          "it overwrites its later snapshots and summary.json (pass --force to do so, or "
                          "another --out)")


# What a run writes into its directory (a restart's own directory, restart_from_NNNN, is a new one)
RUN_FILES = re.compile(r"(snapshot_\d{4}|checkpoint_\d{8}|failed_step_\d{8})(\.rank\d{4})?\.h5|summary\.json|run\.log"
                       r"|failure(\.rank\d{4})?\.txt|run(_dark_matter)?\.xdmf|xdmf_points\.h5")


def clear_other_run(out, comm, force):
    """A run into a directory that holds another run's files would leave them mixed with its own (a shorter
    run beside the old run's later snapshots): refused, or with --force those files removed first."""
    problem = None
    if comm.is_root:
        found = sorted(name for name in os.listdir(out) if RUN_FILES.fullmatch(name))
        if found and not force:
            shown = ", ".join(found[:3]) + (f" and {len(found) - 3} more" if len(found) > 3 else "")
            problem = (f"{out} holds another run's files ({shown}): pass --force to remove them first, or choose "
                       "another --out")
        for name in found if force else ():
            try:
                os.remove(os.path.join(out, name))
            except OSError as exc:
                problem = f"cannot remove {os.path.join(out, name)}: {exc.strerror or exc}"
                break
    problem = comm.bcast(problem)
    if problem is not None:
        raise ConfigError("--out", problem)


@contextlib.contextmanager
def output_lock(out, comm):
    """DIR/.pasph.lock (host and pid) while a run writes into DIR: a second run on the same --out is refused
    (one line, exit 2) instead of the two overwriting each other; a lock whose process is gone is taken over."""
    path = os.path.join(out, ".pasph.lock")
    problem = None
    if comm.is_root:
        problem = _take_lock(path, out)
    problem = comm.bcast(problem)
    if problem is not None:
        raise ConfigError("--out", problem)
    try:
        yield
    finally:
        if comm.is_root:
            try:
                os.remove(path)
            except FileNotFoundError:
                pass


def _take_lock(path, out):
    me = f"{socket.gethostname()} {os.getpid()}"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            why = not_a_regular_file(path)           # a FIFO would block the read below
            if why == "no such file" and not os.path.islink(path):
                continue                             # its run removed it meanwhile: try again
            if why is not None:
                return (f"{path}: {why.removeprefix('is ')}, where a lock file should be: remove it, or choose "
                        "another --out")
            try:
                with open(path, errors="replace") as fh:
                    host, pid = fh.read(256).split()
                pid = int(pid)
            except (OSError, ValueError):
                host, pid = "", 0
            if host == socket.gethostname() and pid > 0 and not process_alive(pid):
                os.remove(path)               # stale: its run is gone
                continue
            return (f"{out} is in use by another run (pid {pid} on {host or 'an unknown host'}); wait for it, "
                    f"choose another --out, or remove {path} if that run is gone")
        except OSError as exc:
            return f"cannot write {path}: {exc.strerror or exc}"
        with os.fdopen(fd, "w") as fh:
            fh.write(me + "\n")
        return None
    return f"cannot take the lock {path}"


def make_output_dir(out, comm):
    """Create the output directory on rank 0; a failure there ends every rank with the same message."""
    problem = None
    if comm.is_root:
        try:
            os.makedirs(out, exist_ok=True)
        except OSError as exc:
            why = "it is a file" if os.path.isfile(out) else (exc.strerror or str(exc))
            problem = f"cannot use {out!r} as the output directory: {why}"
    problem = comm.bcast(problem)
    if problem is not None:
        raise ConfigError("--out", problem)


def cmd_scenes(args, comm):
    if not comm.is_root:
        return 0
    if args.name:
        if args.name not in SCENES:
            lookup_scene(args.name)          # the error lists the built-ins
        scene = SCENES[args.name]()
        if args.toml:
            print(toml_template(scene), end="")
            return 0
        print(f"{scene.name}: {scene.summary}\n")
        print(schema_table(build_schema(scene)))
        return 0
    width = max(len(n) for n in SCENES)
    for name in sorted(SCENES):
        print(f"{name:<{width}}  {SCENES[name].summary}")
    return 0


def cmd_plot(args, comm):
    from .analysis.plots import plot_run

    user_scene = user_scene_code(args)
    if comm.is_root:
        kind = "map" if args.map else "log" if args.log else "figure"
        try:
            path = plot_run(args.dir, args.output, args.compare, args.snapshot, kind, user_scene)
        except (OSError, ValueError) as exc:        # matplotlib: an unwritable or unknown --output
            raise ConfigError("--output", f"cannot write the figure: {exc}") from None
        print(path)
    return 0


def cmd_export(args, comm):
    from .analysis.plots import snapshots
    from .io.xdmf import write_xdmf

    if comm.is_root:
        try:
            print("\n".join(write_xdmf(args.dir, snapshots(args.dir), args.output)))
        except OSError as exc:
            raise ConfigError("--output", f"cannot write the descriptor: {exc}") from None
    return 0


def cmd_ics(args, comm):
    """Write a scene's initial conditions as an IC file in SWIFT's convention (io/ic_writer.py)."""
    from .core.preflight import check_initial_state
    from .io.ic_writer import write_initial_conditions
    from .physics.cosmology import background

    scene, cfg = load_scene(args.scene, args.set)
    if scene.kinematic:
        raise ConfigError("scene.name", f"{scene.name} is kinematic (its particles follow a prescribed flow): "
                          "it has no initial conditions to run")
    if os.path.lexists(args.out) and not args.force:
        raise ConfigError("--out", f"{args.out} exists (--force replaces it)")
    if os.path.isdir(args.out):
        raise ConfigError("--out", f"{args.out} is a directory: name the IC file")
    if not comm.is_root:
        return 0
    state = scene.initial_conditions(cfg)
    check_initial_state(state, scene.dimension)
    units = scene.unit_system(cfg)
    cosmology = None
    if "cosmology" in scene.physics:
        gas = float(np.sum(state.mass))
        total = gas + (float(np.sum(state.dark_matter.mass)) if state.dark_matter is not None else 0.0)
        cosmology = dict(background(cfg.cosmology, units, gas, total), a=cfg.cosmology.a_start)
    lo, hi = scene.box(cfg)
    if np.any(lo != 0):
        raise ConfigError("scene.name", f"{scene.name}'s box starts at {np.asarray(lo).tolist()}: an IC file's "
                          "box is [0, BoxSize)")
    tmp = f"{args.out}.tmp-{os.getpid()}"
    try:
        write_initial_conditions(tmp, state, scene.dimension, np.asarray(hi, dtype=float), units, cosmology)
        os.replace(tmp, args.out)
    except OSError as exc:
        raise ConfigError("--out", f"cannot write {args.out}: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print(args.out)
    return 0


def cmd_power(args, comm):
    from .analysis.power import power_run

    if comm.is_root:
        try:
            print("\n".join(power_run(args.dir, args.output, args.snapshot, args.mesh)))
        except (OSError, ValueError) as exc:
            raise ConfigError("--output", f"cannot write the figure: {exc}") from None
    return 0


def cmd_advise(args, comm):
    from .analysis.fronts import FrontsError, advise_budget, advise_target, load_fronts, scene_fronts

    if not comm.is_root:
        return 0
    if args.scene not in SCENES:
        lookup_scene(args.scene)             # the error lists the built-ins
    try:
        fronts = load_fronts(args.fronts) if args.fronts else load_fronts()
        entry = scene_fronts(fronts, args.scene)
    except FrontsError as exc:
        raise ConfigError("advise", str(exc)) from None
    label = entry.get("error_label", "error")
    asymptotic = SCENES[args.scene].dimension + 1          # particles ~ n^D, steps ~ n
    if args.target is not None:
        advice = advise_target(entry, args.target, asymptotic)
        ask, chosen = f"{label} <= {args.target:.3g}", "the cheapest measured setting that meets it"
        missing = "no measured setting converges with resolution, so none can be extrapolated to it"
    else:
        section, key = entry["resolution"].split(".", 1) if "." in entry["resolution"] else ("", "")
        param = build_schema(SCENES[args.scene]()).get(section, {}).get(key)
        bound = param.bounds[1] if param is not None and param.bounds is not None else None
        advice = advise_budget(entry, args.budget, asymptotic, n_max=bound)
        ask, chosen = f"wall time <= {args.budget:.3g} s", "the most accurate measured setting within it"
        cheapest = min(entry["front"], key=lambda p: p["wall_s"])
        missing = f"the cheapest measured setting takes {cheapest['wall_s']:.3g} s"
    if advice is None:
        print(f"pasph: advise: nothing meets {ask} for {args.scene}: {missing}", file=sys.stderr)
        return EXIT_NO_ADVICE
    if advice.extrapolated is not None:
        try:
            load_scene(args.scene, advice.sets)
        except ConfigError as exc:
            if args.target is not None:
                print(f"pasph: advise: the setting extrapolated to {ask} for {args.scene} cannot run: {exc}",
                      file=sys.stderr)
                return EXIT_NO_ADVICE
            advice = advise_budget(entry, args.budget, asymptotic, extrapolate=False)    # the measured best
    print(advice_text(args.scene, entry, advice, ask, chosen, fronts.get("measured", {})))
    return 0


def advice_text(scene, entry, advice, ask, chosen, measured):
    """The advice as a few lines: what was asked and how it was answered (`chosen` for a measured point,
    else the extrapolation and the scaling it assumes), the command to paste, the expected cost and error,
    and the error norm."""
    import shlex

    from .analysis.fronts import SAFETY, WALL_NOISE

    label, key, s = entry.get("error_label", "error"), entry["resolution"], advice.extrapolated
    sets = " ".join(f"--set {shlex.quote(x)}" for x in advice.sets)
    expected = f"  expected: {advice.wall_s:.3g} s wall, {label} {advice.error:.3g}"
    if s is None:
        where = ", ".join(str(measured[k]) for k in ("machine", "date") if measured.get(k))
        lines = [f"{scene}: {ask} -- {chosen}", f"  pasph run {scene} {sets}",
                 f"{expected} (measured{': ' + where if where else ''})"]
    else:
        levels = ", ".join(str(n) for n in s.levels)
        n = advice.n
        (e_lo, e_hi), (w_lo, w_hi), (r_lo, r_hi), (c_lo, c_hi) = (advice.error_range, advice.wall_range,
                                                                  s.rate_range, s.cost_range)
        spread = (f"  uncertainty: {label} {e_lo:.3g} to {e_hi:.3g} (convergence rate {r_hi:.2f}, {SAFETY:g} x the "
                  f"fastest measured, to {r_lo:.0f}, no gain beyond {key} = {s.n_ref}), wall {w_lo:.3g} to "
                  f"{w_hi:.3g} s (cost exponent {c_lo:.2f}, the finest measured, to {c_hi:.2f}, the larger of D + 1 "
                  f"and {SAFETY:g} x the finest; +-{WALL_NOISE:.0%} for one timing)")
        lines = [f"{scene}: {ask} -- EXTRAPOLATED to {key} = {n}, {n / s.n_ref:.2g}x the finest measured "
                 f"({levels})",
                 f"  pasph run {scene} {sets}", f"{expected} (extrapolated)",
                 f"  extrapolation: assumes {label} ~ {key}^-{s.rate:.2f} (convergence rate {s.rate:.2f}, fitted to "
                 f"this setting at {key} = {levels}) and wall time ~ {key}^{s.cost_exponent:.2f} (fitted to its two "
                 f"finest), from {label} {s.error_ref:.3g} in {s.wall_ref:.3g} s measured at {key} = {s.n_ref}",
                 spread]
    lines.append(f"  error norm: {entry.get('error_norm', label)}")
    return "\n".join(lines)


def positive_number(text):
    """argparse type: a finite number > 0 (the target error, the budget in seconds)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, not {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, not {text!r}")
    return value


class OneLineParser(argparse.ArgumentParser):
    """Command-line mistakes end like every other bad input: one line, exit 2."""

    def error(self, message):
        print(f"pasph: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def build_parser():
    parser = OneLineParser(prog="pasph", description="SPH and ASPH hydrodynamics")
    parser.add_argument("--version", action="version", version=f"pasph {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = sub.add_parser("run", help="run a scene (built-in name, TOML scene file, or a snapshot to restart from)")
    run.add_argument("scene", help="built-in scene name, a .toml scene file, a .py file defining a Scene, a "
                     "snapshot .h5/.hdf5 to restart, or HDF5 initial conditions")
    run.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override one scene parameter (repeatable)")
    run.add_argument("--out", help="output directory (default out/SCENE; for a restart, DIR/restart_from_NNNN[_K] "
                     "beside the snapshot)")
    run.add_argument("--scene", dest="scene_code", metavar="FILE.py",
                     help="restart a user scene's snapshot: the scene file to import (a snapshot never makes "
                     "pasph import code; docs/running.md)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--force", action="store_true",
                     help="remove another run's files from --out first (snapshots, checkpoints, summary.json, "
                     "run.log), or let a restart write into its snapshot's own run directory (over its later "
                     "outputs)")
    run.set_defaults(func=cmd_run)
    scenes = sub.add_parser("scenes", help="list the built-in scenes, or one scene's parameters")
    scenes.add_argument("name", nargs="?", help="print this scene's parameters with their defaults")
    scenes.add_argument("--toml", action="store_true", help="print them as a scene file to edit and run")
    scenes.set_defaults(func=cmd_scenes)
    plot = sub.add_parser("plot", help="plot the last snapshot of a run against the reference solution")
    plot.add_argument("dir", help="run directory holding snapshot_NNNN.h5, or one snapshot file")
    plot.add_argument("--output", help="PNG path (default DIR/SCENE.png)")
    plot.add_argument("--compare", action="append", default=[], metavar="DIR",
                      help="overlay another run of the same scene (pancakes: SPH beside ASPH; repeatable)")
    plot.add_argument("--snapshot", type=int, metavar="N", help="the run's snapshot N instead of the last")
    plot.add_argument("--scene", dest="scene_code", metavar="FILE.py",
                      help="a user scene's run: import this scene file to draw its figure and exact solution "
                      "(without it the particles are drawn from the snapshot alone)")
    plot.add_argument("--map", action="store_true", help="2D maps of density and temperature (and H ellipses)")
    plot.add_argument("--log", action="store_true", help="run.log as time series: dt, conservation, caustic flags")
    plot.set_defaults(func=cmd_plot)
    export = sub.add_parser("export", help="describe a run for other tools: xdmf (ParaView, VisIt)")
    export.add_argument("format", choices=("xdmf",), help="xdmf: DIR/run.xdmf, a time series of point clouds")
    export.add_argument("dir", help="run directory holding snapshot_NNNN.h5")
    export.add_argument("--output", help="descriptor path (default DIR/run.xdmf)")
    export.set_defaults(func=cmd_export)
    ics = sub.add_parser("ics", help="write a scene's initial conditions as an HDF5 IC file in SWIFT's convention "
                         "(for pasph run FILE, SWIFT or swiftsimio)")
    ics.add_argument("scene", help="built-in scene name or a .toml scene file")
    ics.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override one scene parameter (repeatable)")
    ics.add_argument("--out", required=True, help="the IC file to write")
    ics.add_argument("--force", action="store_true", help="replace --out if it exists")
    ics.set_defaults(func=cmd_ics)
    power = sub.add_parser("power", help="the matter power spectrum of a run's snapshot: gas, dark matter and "
                           "total (CIC, window deconvolved), with linear theory where the scene has it")
    power.add_argument("dir", help="run directory holding snapshot_NNNN.h5, or one snapshot file")
    power.add_argument("--snapshot", type=int, metavar="N", help="the run's snapshot N instead of the last")
    power.add_argument("--mesh", type=int, default=64, metavar="N", help="CIC mesh cells per side (default 64)")
    power.add_argument("--output", help="PNG path (default DIR/power_snapshot_NNNN.png; the table beside it as .json)")
    power.set_defaults(func=cmd_power)
    advise = sub.add_parser("advise", help="the cheapest measured setting that reaches an error, or the most "
                            "accurate within a wall-time budget (from make bench-trade's fronts)")
    advise.add_argument("scene", help="built-in scene name (one with measured fronts)")
    goal = advise.add_mutually_exclusive_group(required=True)
    goal.add_argument("--target", type=positive_number, metavar="ERROR",
                      help="the error to reach, in the scene's error norm (printed with the advice)")
    goal.add_argument("--budget", type=positive_number, metavar="SECONDS", help="the wall time to stay within")
    advise.add_argument("--fronts", metavar="FILE", help="a fronts file (default: the measured one shipped with "
                        "pasph, pasph/analysis/data/fronts.json)")
    advise.set_defaults(func=cmd_advise)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    comm = Comm.world()
    handlers = stop.install(comm.size, immediate=args.command != "run")
    np.seterr(all="ignore")       # a non-finite state is caught by the health check, with one line
    try:
        return args.func(args, comm)
    except (ConfigError, SnapshotError) as exc:
        if comm.is_root:
            print(f"pasph: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        if comm.is_root:
            print(f"pasph: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except Interrupted as exc:
        if args.command != "run":
            print(f"pasph: {args.command}: stopped by {exc}", file=sys.stderr)
        elif comm.is_root:
            where = getattr(exc, "checkpoint", None)
            tail = f"; continue with: pasph run {where}" if where else ""
            print(f"pasph: stopped by {exc}: the snapshots written so far are complete{tail}", file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:
        raise                     # the reader closed the pipe: __main__ ends it as SIGPIPE would (141)
    except Exception as exc:
        where = user_scene_frame(exc)
        if where is None:
            return internal_error(exc, args, comm)
        if comm.is_root:
            print(f"pasph: error: scene: {where}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        stop.restore(handlers)


def internal_error(exc, args, comm):
    """The last resort for an exception no check caught (a defect of pasph): its traceback to
    DIR/failure.txt (DIR the run's output directory when it exists, else a new file in the temporary
    directory; rank r > 0: failure.rankRRRR.txt), one line naming it, and exit 3 on every rank (on N ranks
    by MPI_Abort, since the other ranks may wait in a collective for this one)."""
    import tempfile
    import traceback

    out = getattr(args, "out", None) or getattr(args, "dir", None)
    name = "failure.txt" if comm.rank == 0 else f"failure.rank{comm.rank:04d}.txt"
    text = f"pasph {__version__}: {' '.join(sys.argv)}\nrank {comm.rank} of {comm.size}\n\n" + \
        "".join(traceback.format_exception(exc))
    try:
        if out and os.path.isdir(out):
            path = os.path.join(out, name)
            with open(path, "w") as fh:
                fh.write(text)
        else:
            fd, path = tempfile.mkstemp(prefix="pasph-failure-", suffix=".txt")
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
        details = f"details in {path}"
    except OSError as write_error:
        details = f"the traceback could not be written ({write_error.strerror or write_error})"
    where = f" on rank {comm.rank}" if comm.size > 1 else ""
    message = " ".join(str(exc).split())
    print(f"pasph: internal error{where}: {type(exc).__name__}: {message}; {details}", file=sys.stderr, flush=True)
    if comm.size > 1:
        comm.abort(EXIT_RUNTIME)
    return EXIT_RUNTIME


if __name__ == "__main__":
    sys.exit(main())
