"""The matter power spectrum of a snapshot (`pasph power`): dark matter, gas and their total.

Each species is assigned to an n^D mesh over the periodic box by cloud-in-cell (mass-weighted), as a
density contrast delta = rho / mean - 1; its FFT gives P(k) = V |delta_k|^2 / W(k)^2, the CIC window
W = prod_i sinc(pi m_i / n)^2 deconvolved, averaged in shells of |m| = 1, 2, ... below the mesh's Nyquist
index n / 2 (k = 2 pi |m| / L, the shell's mean |k| reported).  Shot noise is not subtracted: it is
stated, V sum m^2 / (sum m)^2 (= V / N for equal masses).  Aliasing is not corrected: keep to k below
half the mesh's Nyquist wavenumber (the table marks it).  Linear theory, where the scene knows its P(k)
(`Scene.power`, e.g. cosmo3d), is D(a)^2 / D(1)^2 P(k) at the snapshot's a.
"""
import math
import os

import numpy as np


def cic_density_contrast(pos, mass, box, n):
    """delta on an n^D mesh of cell centres over [0, box) from positions (N, D) and masses, periodic."""
    dim = pos.shape[1]
    grid = np.zeros((n,) * dim)
    x = pos / box * n - 0.5                   # mesh coordinates of the cell centres
    base = np.floor(x).astype(np.int64)
    frac = x - base
    for corner in range(2 ** dim):
        offsets = [(corner >> d) & 1 for d in range(dim)]
        weight = mass.copy()
        index = []
        for d, o in enumerate(offsets):
            weight = weight * (frac[:, d] if o else 1.0 - frac[:, d])
            index.append((base[:, d] + o) % n)
        np.add.at(grid, tuple(index), weight)
    return grid / grid.mean() - 1.0


def power_spectrum(pos, mass, box, n):
    """dict(k, power, modes, shot_noise, k_nyquist) of one set of particles (box: per dimension, cubic)."""
    dim = pos.shape[1]
    side = float(box[0])
    volume = float(np.prod(box))
    delta = cic_density_contrast(pos, mass, side, n)
    dk = np.fft.rfftn(delta) / delta.size
    axes = [np.fft.fftfreq(n, 1.0 / n)] * (dim - 1) + [np.fft.rfftfreq(n, 1.0 / n)]
    m = np.meshgrid(*axes, indexing="ij")
    window = np.ones_like(m[0])
    for md in m:
        window *= np.sinc(md / n) ** 2
    norm = np.sqrt(sum(md * md for md in m))
    power = volume * np.abs(dk) ** 2 / window ** 2
    weight = np.full(norm.shape, 2.0)         # rfftn stores half the modes: the rest are conjugates
    weight[..., 0] = 1.0
    if n % 2 == 0:
        weight[..., -1] = 1.0
    shell = np.floor(norm + 0.5).astype(int)  # |m| rounded: shells 1, 2, ... n/2 - 1
    keep = (shell >= 1) & (shell < n // 2)
    counts = np.bincount(shell[keep], weights=weight[keep], minlength=n // 2)[1:]
    sums = np.bincount(shell[keep], weights=(weight * power)[keep], minlength=n // 2)[1:]
    ksum = np.bincount(shell[keep], weights=(weight * norm)[keep], minlength=n // 2)[1:]
    used = counts > 0
    k = 2.0 * math.pi / side * ksum[used] / counts[used]
    return {"k": k, "power": sums[used] / counts[used], "modes": counts[used],
            "shot_noise": volume * float(np.sum(mass ** 2)) / float(np.sum(mass)) ** 2,
            "k_nyquist": math.pi * n / side}


SPECIES = (("gas", ("PartType0",)), ("dark matter", ("PartType1",)), ("total", ("PartType0", "PartType1")))


def power_run(run_dir, output=None, snapshot=None, mesh=64):
    """`pasph power`: the P(k) of a run's snapshot (default the last) for each species and the total, with
    linear theory where the scene knows it; writes OUTPUT (PNG) and the table beside it (.json).  Returns
    both paths."""
    import json

    from ..core.config import ConfigError
    from ..core.start import scene_config_from_values
    from ..physics.cosmology import make_cosmology
    from ..scenes import snapshot_scene
    from .plots import plotted_scene, plt, run_snapshots
    from ..io.snapshot import read_snapshot

    if isinstance(mesh, bool) or not isinstance(mesh, int) or not 8 <= mesh <= 1024:
        raise ConfigError("--mesh", f"must be an integer in 8 .. 1024 (got {mesh!r})")
    paths, run_dir = run_snapshots(run_dir, snapshot)
    path = paths[-1]
    snap = read_snapshot(path)
    name, config = snapshot_scene(snap.metadata, path, "power")
    scene = plotted_scene(name, config, snap)
    cfg = scene_config_from_values(scene, config, {})
    box = np.asarray(snap.box_size, dtype=float)[: snap.dimension]
    if not np.allclose(box, box[0], rtol=1e-12, atol=0.0):
        raise ConfigError("power", f"{path}: the box is not a cube ({box.tolist()}): P(k) needs one mesh spacing")
    a = float(snap.scale_factor)
    table = {"snapshot": os.path.basename(path), "scale_factor": a, "mesh": mesh, "dimension": snap.dimension,
             "box": float(box[0]), "units": "k in 1/length, P in length^D (code units)", "species": {}}
    for label, types in SPECIES:
        present = [t for t in types if t in snap.species and len(snap.species[t]["Coordinates"])]
        if len(present) != len(types):
            continue
        pos = np.concatenate([snap.species[t]["Coordinates"][:, : snap.dimension] for t in present])
        mass = np.concatenate([snap.species[t]["Masses"] for t in present])
        spectrum = power_spectrum(np.mod(pos, box), mass, box, mesh)
        table["species"][label] = {key: (value.tolist() if isinstance(value, np.ndarray) else value)
                                   for key, value in spectrum.items()}
    linear = None
    if hasattr(scene, "power") and "cosmology" in scene.physics and snap.dimension == 3:
        cosmo = make_cosmology(cfg, scene)
        k = np.asarray(next(iter(table["species"].values()))["k"])
        linear = scene.power(cfg)(k) * (cosmo.growth(a) / cosmo.growth(1.0)) ** 2
        table["linear"] = {"k": k.tolist(), "power": linear.tolist(),
                           "source": f"{scene.name}'s linear P(k) times (D(a) / D(1))^2"}
    output = output or os.path.join(run_dir, f"power_{os.path.splitext(os.path.basename(path))[0]}.png")
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for label, spectrum in table["species"].items():
        k, p = np.asarray(spectrum["k"]), np.asarray(spectrum["power"])
        line, = ax.loglog(k, p, label=label)
        ax.axhline(spectrum["shot_noise"], color=line.get_color(), ls=":", lw=0.8)
    if linear is not None:
        ax.loglog(table["linear"]["k"], linear, "k--", label="linear theory")
    nyquist = math.pi * mesh / box[0]
    ax.axvline(0.5 * nyquist, color="0.6", lw=0.8)
    ax.set_xlabel("k (1 / code length)")
    ax.set_ylabel(f"P(k) (code length^{snap.dimension})")
    ax.set_title(f"{scene.name}, a = {a:.4g} (dotted: shot noise; grey: half the mesh Nyquist)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)
    table_path = os.path.splitext(output)[0] + ".json"
    with open(table_path, "w") as fh:
        json.dump(table, fh, indent=1)
    return output, table_path
