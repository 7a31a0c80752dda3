"""`pasph plot DIR`: the last snapshot of a run against the scene's reference solution."""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.config import ConfigError  # noqa: E402
from ..core.fields import dataset  # noqa: E402
from ..io.hygiene import not_a_regular_file  # noqa: E402
from ..io.snapshot import read_snapshot  # noqa: E402

H_DATASET = dataset("H")      # the smoothing tensor's dataset


def snapshots(run_dir):
    """The run's snapshots in order: those its summary.json lists (so files left in the directory by
    an earlier, longer run are not taken for this one's), else every snapshot_NNNN.h5 there."""
    summary = os.path.join(run_dir, "summary.json")
    paths = []
    if os.path.lexists(summary):
        readable(summary)
        with open(summary) as fh:
            listed = json.load(fh).get("snapshots", [])
        paths = [os.path.join(run_dir, name) for name in listed if os.path.exists(os.path.join(run_dir, name))]
    if not paths:
        paths = sorted(glob.glob(os.path.join(run_dir, "snapshot_[0-9][0-9][0-9][0-9].h5")))
    if not paths:
        raise ConfigError("", f"{run_dir}: no snapshot_NNNN.h5 files to plot")
    for path in paths:
        readable(path)
    return paths


def readable(path):
    """ConfigError unless `path` is a regular file (a FIFO would block the reader for ever)."""
    problem = not_a_regular_file(path)
    if problem is not None:
        raise ConfigError("", f"{path}: {problem}")


def run_snapshots(run_dir, snapshot=None):
    """(the snapshots of a run directory up to its snapshot `snapshot` (default the last), or the one file
    `run_dir` names; the run directory)."""
    if os.path.lexists(run_dir) and not os.path.isdir(run_dir):
        readable(run_dir)
        paths, run_dir = [run_dir], os.path.dirname(os.path.abspath(run_dir))
    else:
        paths = snapshots(run_dir)
    if snapshot is not None:
        if not -len(paths) <= snapshot < len(paths):
            raise ConfigError("--snapshot", f"{run_dir} has snapshots 0..{len(paths) - 1} (got {snapshot})")
        paths = paths[: snapshot % len(paths) + 1]
    return paths, run_dir


def plot_run(run_dir, output=None, compare=(), snapshot=None, kind="figure", user_scene=None):
    """Draw the scene's figure from a run directory or one snapshot file (`snapshot`: its index in the run;
    default the last), with the last snapshots of the `compare` runs of the same scene overlaid where the
    figure supports it; kind "map" draws 2D maps instead, "log" the run.log time series.  Returns the PNG."""
    from ..core.start import scene_config_from_values
    from ..scenes import snapshot_scene

    paths, run_dir = run_snapshots(run_dir, None if kind == "log" else snapshot)
    if kind == "log":
        output = output or os.path.join(run_dir, "run_log.png")
        plot_log(run_dir, output)
        return output
    snap = read_snapshot(paths[-1])
    meta = snap.metadata
    name, config = snapshot_scene(meta, paths[-1], "plot", user_scene)
    scene = plotted_scene(name, config, snap)
    cfg = scene_config_from_values(scene, config, {})
    if kind == "map":
        output = output or os.path.join(run_dir, f"{scene.name}_map.png")
        plot_map(scene, cfg, snap, output)
        return output
    output = output or os.path.join(run_dir, f"{scene.name}.png")
    if scene.figure in ("pancake", "hdm"):
        others = []
        for other_dir in compare:
            other = read_snapshot(snapshots(other_dir)[-1])
            other_name, other_config = snapshot_scene(other.metadata, other_dir, "--compare")
            if other_name != name:
                raise ConfigError("--compare", f"{other_dir} ran {other_name!r}, not {scene.name}")
            other_cfg = scene_config_from_values(scene, other_config, {})
            label = f"{other_cfg.smoothing.method.upper()} ({other_cfg.viscosity.switch})"
            others.append((label, other_cfg, other))
        draw = plot_pancake if scene.figure == "pancake" else plot_hdm
        draw(scene, cfg, paths, snap, output, others)
        return output
    if compare:
        hint = "" if getattr(scene, "code_loaded", True) else \
            " (without its scene code: pass --scene FILE.py for the scene's own figure)"
        raise ConfigError("--compare", f"the {scene.figure} figure of {scene.name} draws one run{hint}")
    draw = {"profile": plot_profile, "plane_wave": plot_plane_wave, "rotational_flow": plot_rotational_flow,
            "cosmology": plot_cosmology}
    draw[scene.figure](scene, cfg, paths, snap, output)
    return output


def plotted_scene(name, config, snap):
    """The scene a snapshot names (`snapshot_scene`): a registered one (the built-ins, or a user's scene the
    command line loaded with --scene), else a stand-in built from the snapshot alone; never an import."""
    from ..scenes import SCENES, get_scene
    from ..scenes.stored import stored_scene

    if name in SCENES:
        return get_scene(name, config, snapshot=snap)
    return stored_scene(name, config, snap)


def plot_profile(scene, cfg, paths, snap, output):
    """rho, v, P and u of the last snapshot against the exact solution."""
    gas = snap.gas
    missing = [k for k in ("Coordinates", "Velocities", "Densities", "Pressures", "InternalEnergies") if k not in gas]
    if missing:
        raise ConfigError("plot", f"{snap.path}: PartType0 lacks {', '.join(missing)}, which the profile shows")
    pos, vel = gas["Coordinates"], gas["Velocities"]
    coord = scene.profile_coordinate(cfg, pos)
    values = {
        "rho": gas["Densities"],
        "v": scene.profile_velocity(cfg, pos, vel),
        "P": gas["Pressures"],
        "u": gas["InternalEnergies"],
    }
    lo, hi = scene.box(cfg)
    grid = np.linspace(0.0 if scene.profile_label == "r" else lo[0],
                       0.5 * (hi[0] - lo[0]) if scene.profile_label == "r" else hi[0], 2000)
    ref = scene.reference_profile(cfg, snap.time, grid)
    if ref is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            ref["u"] = ref["P"] / ((cfg.hydro.gamma - 1.0) * ref["rho"])
    labels = {"rho": r"density $\rho$", "v": f"velocity ${scene.velocity_label or 'v_' + scene.profile_label}$",
              "P": "pressure $P$", "u": "internal energy $u$"}
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, key in zip(axes.ravel(), ("rho", "v", "P", "u")):
        ax.plot(coord, values[key], ".", ms=2, color="C0", alpha=0.6, label=f"pasph ({cfg.smoothing.method})")
        if ref is not None:
            ax.plot(grid, ref[key], "-", lw=1.2, color="k", label="exact")
        ax.set_ylabel(labels[key])
        if key == "u" and values[key].max() > 100 * values[key].min() > 0:
            ax.set_yscale("log")          # a blast spans decades in u
            ax.set_ylim(0.5 * values[key].min(), 2 * values[key].max())
    for ax in axes[1]:
        ax.set_xlabel(scene.profile_label)
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{scene.name}: t = {snap.time:.4g}, {len(coord)} particles, "
                 f"{cfg.kernel.name} kernel, {cfg.viscosity.switch} viscosity"
                 + ("" if getattr(scene, "code_loaded", True) else
                    "\n(scene code not loaded: pass --scene FILE for its exact solution)"))
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def plot_plane_wave(scene, cfg, paths, snap, output):
    """Paper Fig. 1: rho and F_p against the Lagrangian coordinate q from the box centre (the caustic),
    ASPH, SPH and exact."""
    gas = snap.gas
    q = scene.lagrangian(cfg)[gas["ParticleIDs"], 0] - scene.centre(cfg)[0]
    order = np.argsort(q)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, label in ((axes[0], "Density", r"$\rho / \bar\rho$"), (axes[1], "PressureForce", r"$F_p$")):
        pick = (lambda a: a) if key == "Density" else (lambda a: a[:, 0])
        ax.plot(q[order], pick(gas[f"{key}Exact"])[order], "-", color="k", lw=1.2, label="exact")
        ax.plot(q, pick(gas[f"{key}ASPH"]), "o", mfc="none", color="C0", ms=5, label="ASPH")
        ax.plot(q, pick(gas[f"{key}SPH"]), "x", color="C3", ms=5, label=f"SPH (h ~ rho^-{scene.sph_h_exponent(cfg):.3g})")
        ax.set_xlabel("q (from the centre)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    m = snap.metadata["metrics"]
    fig.suptitle(f"{scene.name}: a/a_c = {snap.time:.4g}, {len(q)} particles; central rho: exact "
                 f"{m['central_density_exact']:.3g}, ASPH {m['central_density_asph']:.3g}, "
                 f"SPH {m['central_density_sph']:.3g}")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def plot_rotational_flow(scene, cfg, paths, snap, output):
    """Paper Fig. 2: the ASPH ellipse and the SPH circle of the centre particle (the paper's origin), with
    its initial neighbours, at each snapshot."""
    from matplotlib.patches import Circle, Ellipse

    snaps = [read_snapshot(p) for p in paths]
    o = scene.origin(cfg)
    first = snaps[0].gas
    r0 = np.linalg.norm(first["Coordinates"] - first["Coordinates"][o], axis=1)
    support0 = 3.0 * first["SmoothingLengthsSPH"][o]
    neighbours = (r0 < support0) & (r0 > 0)
    cols = min(len(snaps), 4)
    rows = (len(snaps) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 3.3 * rows), squeeze=False)
    for ax in axes.ravel()[len(snaps):]:
        ax.axis("off")
    for ax, s in zip(axes.ravel(), snaps):
        gas = s.gas
        pos = gas["Coordinates"] - gas["Coordinates"][o]
        ax.plot(pos[~neighbours, 0], pos[~neighbours, 1], ".", color="0.7", ms=2)
        ax.plot(pos[neighbours, 0], pos[neighbours, 1], ".", color="k", ms=4)
        lam, vec = np.linalg.eigh(gas[H_DATASET][o])
        angle = np.degrees(np.arctan2(vec[1, 1], vec[0, 1]))
        ax.add_patch(Ellipse((0, 0), 2 * 3.0 * lam[1], 2 * 3.0 * lam[0], angle=angle, fill=False, color="C0",
                             lw=1.5, label="ASPH"))
        ax.add_patch(Circle((0, 0), 3.0 * gas["SmoothingLengthsSPH"][o], fill=False, color="C3", ls="--",
                            lw=1.2, label="SPH"))
        lim = 2.2 * support0
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        m = s.metadata["metrics"]
        ax.set_title(f"t = {s.time:.2f}: kept {m['neighbours_kept_asph']:.0%} / {m['neighbours_kept_sph']:.0%}",
                     fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle("rotational_flow2d: centre particle's ASPH ellipse (blue) and SPH circle (red), "
                 "initial neighbours in black; kept ASPH / SPH")
    fig.tight_layout()
    fig.savefig(output, dpi=100)
    plt.close(fig)


REFERENCE_CELLS = 4096      # cells of the 1D reference drawn in Fig. 3 (about 13 s, cached per run)


def pancake_reference(scene, cfg, a, run_dir):
    """The 1D Lagrangian reference (analysis.pancake_reference) at scale factor a, cached in run_dir."""
    from .pancake_reference import run_pancake_reference

    i, c = cfg.initial, cfg.cosmology
    u_i = i.T_i * scene.u_per_kelvin(cfg)
    key = np.array([a, c.a_start, i.a_caustic, i.omega_b, cfg.hydro.gamma, u_i, REFERENCE_CELLS])
    cache = os.path.join(run_dir, "pancake_reference.npz")
    if os.path.exists(cache):
        with np.load(cache) as stored:
            if np.array_equal(stored["key"], key):
                return {name: stored[name] for name in stored.files if name != "key"}
    print(f"pasph: computing the 1D pancake reference at a = {a:.4g} (up to a minute; cached in {cache})",
          file=sys.stderr, flush=True)
    ref = run_pancake_reference(a, n_cells=REFERENCE_CELLS, n_sheets=4 * REFERENCE_CELLS, a_i=c.a_start,
                                a_c=i.a_caustic, f_b=i.omega_b, gamma=cfg.hydro.gamma, u_i=u_i)
    out = {"x": ref["x"], "rho": ref["rho"], "v": ref["v"], "u": ref["u"]}
    tmp = f"{cache}.tmp-{os.getpid()}.npz"
    np.savez(tmp, key=key, **out)
    os.replace(tmp, cache)
    return out


def plot_pancake(scene, cfg, paths, snap, output, others=()):
    """The paper's Fig. 3: density, temperature and velocity against the distance from the pancake
    plane, this run (and `others`: (label, cfg, snap)) against the 1D reference solution."""
    a = snap.scale_factor
    ref = pancake_reference(scene, cfg, a, os.path.dirname(paths[-1]))
    runs = [(f"{cfg.smoothing.method.upper()} ({cfg.viscosity.switch})", cfg, snap)] + list(others)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    markers = ("o", "x", "+", "s")
    for k, (label, run_cfg, run_snap) in enumerate(runs):
        gas = run_snap.gas
        d = scene.distance(run_cfg, gas["Coordinates"])
        side = d >= 0
        ax_d = np.abs(d)
        style = dict(ls="none", marker=markers[k % 4], ms=3.5, mfc="none", alpha=0.7, label=label,
                     zorder=3 if run_cfg.smoothing.method == "asph" else 2)      # ASPH drawn above SPH
        axes[0].plot(ax_d, gas["Densities"] / run_cfg.initial.omega_b, **style)
        axes[1].plot(ax_d, gas["Temperatures"], **style)
        v = scene.profile_velocity(run_cfg, gas["Coordinates"], gas["Velocities"])
        axes[2].plot(ax_d, np.where(side, v, -v), **style)
    t_ref = ref["u"] / scene.u_per_kelvin(cfg)
    for ax, values in zip(axes, (ref["rho"], t_ref, ref["v"])):
        ax.plot(ref["x"], values, "-", color="k", lw=1.2, label="1D reference")
        ax.set_xscale("log")
        ax.set_xlim(1e-4, 0.5)
        ax.set_xlabel(r"distance from the pancake plane $|d| / \lambda$")
    axes[0].set_yscale("log")
    axes[1].set_yscale("log")
    axes[0].set_ylabel(r"gas density $\rho / \bar\rho_{gas}$")
    axes[1].set_ylabel("temperature [K]")
    axes[2].set_ylabel(r"velocity away from the plane $v \cdot \hat n$ [$\lambda H_0$]")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{scene.name}: a / a_c = {a / cfg.initial.a_caustic:.3g} "
                 f"({snap.gas['ParticleIDs'].size} gas particles, {cfg.gravity.mesh}^{scene.dimension} mesh)")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def plot_hdm(scene, cfg, paths, snap, output, others=()):
    """The paper's Fig. 5 (every gas particle at the last snapshot, the shocked ones marked: filled for ASPH,
    open for SPH, one panel per run) to `output`, and Fig. 4 (the zoom of analysis/hdm.py: dark matter, and
    the gas H ellipses, the axes of H scaled by 0.15) of the first ASPH run to `output` with `_zoom`."""
    from matplotlib.collections import EllipseCollection

    from ..analysis.hdm import ZOOM_MPC, choose_zoom, in_square

    runs = [(cfg, snap)] + [(c, s) for _, c, s in others]
    box = cfg.initial.box_mpc
    fig, axes = plt.subplots(1, len(runs), figsize=(6.2 * len(runs), 6.4), squeeze=False)
    for ax, (run_cfg, run_snap) in zip(axes[0], runs):
        gas = run_snap.gas
        xy = gas["Coordinates"] * box
        hot = gas["ShockedFlags"] == 1
        method = run_cfg.smoothing.method.upper()
        filled = run_cfg.smoothing.method == "asph"
        ax.plot(xy[~hot, 0], xy[~hot, 1], ".", ms=1.5, color="0.6", label="not shocked")
        ax.plot(xy[hot, 0], xy[hot, 1], "o", ms=3, mfc="C3" if filled else "none", mec="C3", mew=0.6,
                label=f"shocked, T > {run_cfg.shock_tracking.threshold:g} T_ad ({hot.mean():.1%})")
        ax.set_title(f"{method} ({run_cfg.viscosity.switch}), z = {1 / run_snap.scale_factor - 1:.2f}")
        ax.set_aspect("equal")
        ax.set_xlim(0, box)
        ax.set_ylim(0, box)
        ax.set_xlabel("x [Mpc]")
        ax.set_ylabel("y [Mpc]")
        ax.legend(loc="upper right", fontsize=8, markerscale=2)
    fig.suptitle(f"{scene.name}: gas particles, shock-heated ones marked (paper Fig. 5)")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)

    asph = [(c, s) for c, s in runs if c.smoothing.method == "asph"]
    if not asph:
        return
    run_cfg, run_snap = asph[0]
    gas, dark = run_snap.gas, run_snap.species["PartType1"]
    a = run_snap.scale_factor
    centre = choose_zoom(scene, run_cfg, a, gas["Coordinates"], gas["ParticleIDs"])
    side = ZOOM_MPC / box
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.2))
    for ax, pos in zip(axes, (dark["Coordinates"], gas["Coordinates"])):
        d = pos - centre
        d -= np.round(d)
        inside = in_square(pos, centre, side)
        local = d[inside] * box
        if ax is axes[0]:
            ax.plot(local[:, 0], local[:, 1], ".", ms=1.5, color="k")
            ax.set_title("dark matter")
        else:
            H = gas[H_DATASET][inside] * box
            w, v = np.linalg.eigh(0.5 * (H + np.swapaxes(H, 1, 2)))
            support = 0.15
            angles = np.degrees(np.arctan2(v[:, 1, 1], v[:, 0, 1]))
            hot = gas["ShockedFlags"][inside] == 1
            ellipses = EllipseCollection(2 * support * w[:, 1], 2 * support * w[:, 0], angles, units="xy",
                                         offsets=local, offset_transform=ax.transData,
                                         facecolors=np.where(hot[:, None], [[0.8, 0.2, 0.2, 0.6]],
                                                             [[0.2, 0.3, 0.8, 0.4]]), edgecolors="none")
            ax.add_collection(ellipses)
            ax.set_title("gas H ellipses (axes of H x 0.15; red: shocked)")
        ax.set_xlim(-0.5 * ZOOM_MPC, 0.5 * ZOOM_MPC)
        ax.set_ylim(-0.5 * ZOOM_MPC, 0.5 * ZOOM_MPC)
        ax.set_aspect("equal")
        ax.set_xlabel("x - x_c [Mpc]")
        ax.set_ylabel("y - y_c [Mpc]")
    fig.suptitle(f"{scene.name}: {ZOOM_MPC:g} Mpc zoom at ({centre[0] * box:.1f}, {centre[1] * box:.1f}) Mpc, "
                 f"z = {1 / a - 1:.2f} (paper Fig. 4)")
    fig.tight_layout()
    fig.savefig(zoom_path(output), dpi=110)
    plt.close(fig)


def zoom_path(output):
    """Where Fig. 4 goes beside the Fig. 5 of `output`."""
    stem, ext = os.path.splitext(output)
    return f"{stem}_zoom{ext}"


def plot_map(scene, cfg, snap, output):
    """2D maps of the density and the temperature (or u) of one snapshot, and for ASPH the H-ellipse field
    (axes of H x 0.3): every particle of a 2D run, the slab |z - z_mid| < one mean spacing of a 3D one."""
    from matplotlib.collections import EllipseCollection

    if scene.dimension == 1:
        raise ConfigError("--map", f"{scene.name} is 1D: its figure is the profile (pasph plot without --map)")
    gas = snap.gas
    pos = gas["Coordinates"]
    keep = np.ones(len(pos), dtype=bool)
    if scene.dimension == 3:
        z = pos[:, 2]
        mid = 0.5 * (z.min() + z.max())
        keep = np.abs(z - mid) < (np.ptp(z) + 1e-300) / len(pos) ** (1.0 / 3.0)
    xy = pos[keep, :2]
    heat = gas["Temperatures"] if "Temperatures" in gas else gas["InternalEnergies"]
    heat_label = "temperature [K]" if "Temperatures" in gas else "internal energy u"
    asph = H_DATASET in gas and cfg.smoothing.method == "asph"
    panels = 3 if asph else 2
    fig, axes = plt.subplots(1, panels, figsize=(5.6 * panels, 5.0))
    for ax, values, label in ((axes[0], gas["Densities"][keep], "density"), (axes[1], heat[keep], heat_label)):
        logscale = values.min() > 0 and values.max() > 30 * values.min()
        shown = np.log10(values) if logscale else values
        art = ax.scatter(xy[:, 0], xy[:, 1], c=shown, s=min(20.0, max(1.0, 2e4 / len(xy))), cmap="viridis",
                         linewidths=0)
        fig.colorbar(art, ax=ax, label=("log10 " if logscale else "") + label)
    if asph:
        H = gas[H_DATASET][keep][:, :2, :2]
        w, v = np.linalg.eigh(0.5 * (H + np.swapaxes(H, 1, 2)))
        angles = np.degrees(np.arctan2(v[:, 1, 1], v[:, 0, 1]))
        axes[2].add_collection(EllipseCollection(0.6 * w[:, 1], 0.6 * w[:, 0], angles, units="xy", offsets=xy,
                                                 offset_transform=axes[2].transData, facecolors="C0",
                                                 edgecolors="none", alpha=0.5))
        axes[2].set_title("H ellipses (axes x 0.3)")
    lo, hi = scene.box(cfg)
    for ax in axes:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(f"{scene.name}: t = {snap.time:.4g}" + (f", a = {snap.scale_factor:.4g}" if snap.scale_factor != 1
                                                          else "") + (", mid-plane slab" if scene.dimension == 3
                                                                      else ""))
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def plot_cosmology(scene, cfg, paths, snap, output):
    """A cosmological box at one snapshot: the dark matter's and the gas's surface density projected along z
    (mass per pixel over the mean; a 2D run: the plane itself), the gas's mass-weighted temperature along
    the same lines of sight, where the gas is tracked for shock heating the shocked particles (the paper's
    Fig. 5, projected), and the gas's phase diagram (density over the mean against temperature,
    mass-weighted).  Temperatures come from the snapshot's Temperatures (the scene's units), else u."""
    from matplotlib.colors import LogNorm

    gas = snap.gas
    heat = gas["Temperatures"] if "Temperatures" in gas else gas["InternalEnergies"]
    heat_label = "T [K]" if "Temperatures" in gas else "u (code units)"
    lo, hi = scene.box(cfg)
    def grid(part, weights):
        """Mass-weighted 2D histogram on as many pixels per side as the species has particles (8 .. 256)."""
        pixels = int(np.clip(round(len(part["Masses"]) ** (1.0 / scene.dimension)), 8, 256))
        edges = [np.linspace(lo[d], hi[d], pixels + 1) for d in range(2)]
        return np.histogram2d(part["Coordinates"][:, 0], part["Coordinates"][:, 1], bins=edges, weights=weights)[0]

    maps = []
    species = [("gas", gas)] + [("dark matter", snap.species["PartType1"])] * ("PartType1" in snap.species)
    for label, part in species:
        surface = grid(part, part["Masses"])
        maps.append((f"{label}: projected density / mean", surface / surface.mean(), LogNorm()))
    mass, weighted = grid(gas, gas["Masses"]), grid(gas, gas["Masses"] * heat)
    with np.errstate(invalid="ignore", divide="ignore"):
        temperature = np.where(mass > 0, weighted / mass, np.nan)
    maps.append((f"gas: mass-weighted {heat_label}", temperature, LogNorm() if np.nanmin(temperature) > 0 else None))
    shocked = gas.get("ShockedFlags")
    panels = len(maps) + 1 + (shocked is not None)
    fig, axes = plt.subplots(1, panels, figsize=(4.8 * panels, 4.4))
    if shocked is not None:        # the paper's Fig. 5: where the shock-heated gas is (projected)
        ax = axes[len(maps)]
        hot = shocked.astype(bool)
        pos = gas["Coordinates"]
        ax.scatter(pos[~hot, 0], pos[~hot, 1], s=0.3, color="0.75", linewidths=0)
        ax.scatter(pos[hot, 0], pos[hot, 1], s=0.6, color="C3", linewidths=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"shocked gas (red): {hot.mean():.3f} of the particles", fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    for ax, (title, values, norm) in zip(axes, maps):
        shown = np.where(values > 0, values, np.nan) if norm is not None else values
        art = ax.imshow(shown.T, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), norm=norm, cmap="magma")
        fig.colorbar(art, ax=ax, fraction=0.046)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    rho = gas["Densities"] / np.average(gas["Densities"], weights=gas["Masses"])
    ax = axes[-1]
    positive = (rho > 0) & (heat > 0)
    ax.hist2d(np.log10(rho[positive]), np.log10(heat[positive]), bins=64, weights=gas["Masses"][positive],
              norm=LogNorm(), cmap="viridis")
    ax.set_xlabel("log10 density / mass-weighted mean")
    ax.set_ylabel(f"log10 {heat_label}")
    ax.set_title("gas phase diagram (mass-weighted)", fontsize=9)
    fig.suptitle(f"{scene.name}: a = {snap.scale_factor:.4g} (z = {1.0 / snap.scale_factor - 1.0:.3g})"
                 + (", projected along z" if scene.dimension == 3 else ""))
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def plot_log(run_dir, output):
    """run.log as time series: the timestep, the conserved totals' drift and the caustic flags."""
    path = os.path.join(run_dir, "run.log")
    if not os.path.exists(path):
        raise ConfigError("--log", f"{run_dir}: no run.log")
    with open(path) as fh:
        header = fh.readline().lstrip("# ").split()
    data = np.loadtxt(path, ndmin=2)
    if data.size == 0:
        raise ConfigError("--log", f"{path}: no steps logged yet")
    col = {name: data[:, k] for k, name in enumerate(header)}
    clock = col["scale_factor"] if np.ptp(col["scale_factor"]) > 0 else col["time"]
    clock_label = "scale factor a" if np.ptp(col["scale_factor"]) > 0 else "time"
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    axes[0].semilogy(clock, col["dt"])
    axes[0].set_ylabel("dt")
    for name in ("mass", "energy"):
        ref = col[name][0]
        axes[1].plot(clock, (col[name] - ref) / abs(ref) if ref else col[name], label=name)
    axes[1].set_ylabel("relative change since the first logged step")
    axes[1].legend()
    axes[2].plot(clock, col["caustic_flagged"])
    axes[2].set_ylabel("caustic-flagged particles")
    for ax in axes:
        ax.set_xlabel(clock_label)
    fig.suptitle(f"{run_dir}: {len(data)} steps")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)
