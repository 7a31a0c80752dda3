"""The HDM universe's analysis: does H know the collapse?  The zoom of the paper's Fig. 4.

Collapse direction: the eigenvector of the most negative eigenvalue -lambda_1 of the Zel'dovich deformation
d psi / d q at the particle's Lagrangian site (the Jacobian I + a psi' is symmetric: the same axes in
Eulerian space).  "Collapsed" gas is the gas whose Zel'dovich map has shell-crossed by now, a lambda_1 >= 1.
The angle to the short axis of H (eigenvector of its smallest eigenvalue) lies in [0, 90] degrees.

The zoom (Fig. 4): of the side-`zoom_mpc` squares centred on a 64 x 64 grid over the box, the one holding the
most pairs of a post-caustic (a lambda_1 >= 1) and an incipient pancake (0.5 <= a lambda_1 < 1) at an
oblique angle: score = min(post-caustic gas, incipient gas whose collapse direction is >= 30 degrees from
the post-caustic gas's mean axis), ties to the most post-caustic gas.
"""
import numpy as np

ZOOM_MPC = 22.0
OBLIQUE_DEG = 30.0


def collapse_axes(scene, cfg, ids):
    """(lambda_1, unit collapse direction) from the z = 0 linear Zel'dovich deformation at the sites of `ids`."""
    w, v = np.linalg.eigh(scene.deformation(cfg, ids))
    return -w[:, 0], v[:, :, 0]


def short_axes(H):
    """Unit short axis and axis ratio (long / short) of each H."""
    w, v = np.linalg.eigh(0.5 * (H + np.swapaxes(H, 1, 2)))
    return v[:, :, 0], w[:, -1] / w[:, 0]


def axial_angle(u, v):
    """Angle in degrees between the lines along unit vectors u and v (0..90)."""
    c = np.abs(np.einsum("ij,ij->i", u, v))
    return np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))


def mean_axis(vectors):
    """Mean direction of a set of lines (the doubled-angle average)."""
    theta = 2.0 * np.arctan2(vectors[:, 1], vectors[:, 0])
    half = 0.5 * np.arctan2(np.sin(theta).sum(), np.cos(theta).sum())
    return np.array([np.cos(half), np.sin(half)])


def in_square(pos, centre, side):
    d = pos - centre
    d -= np.round(d)
    return np.all(np.abs(d) <= 0.5 * side, axis=1)


def choose_zoom(scene, cfg, a, pos, ids, grid=64):
    """Centre (box units) of the Fig. 4 zoom by the criterion of the module docstring."""
    side = ZOOM_MPC / cfg.initial.box_mpc
    lam, axis = collapse_axes(scene, cfg, ids)
    growth = a * lam
    post, incipient = growth >= 1.0, (growth >= 0.5) & (growth < 1.0)
    best, best_key = np.array([0.5, 0.5]), (-1, -1)
    for cx in (np.arange(grid) + 0.5) / grid:
        for cy in (np.arange(grid) + 0.5) / grid:
            centre = np.array([cx, cy])
            inside = in_square(pos, centre, side)
            n_post = int((inside & post).sum())
            if n_post == 0:
                continue
            ref = mean_axis(axis[inside & post])
            young = inside & incipient
            oblique = int((axial_angle(axis[young], np.broadcast_to(ref, axis[young].shape)) >= OBLIQUE_DEG).sum())
            key = (min(n_post, oblique), n_post)
            if key > best_key:
                best, best_key = centre, key
    return best


def shock_misclassification(scene, cfg, a, ids, shocked):
    """The fraction of the gas whose shock flag disagrees with Zel'dovich shell crossing at its Lagrangian
    site (shocked but a lambda_1 < 1, or a lambda_1 >= 1 but never shocked): the paper's claim, ASPH heats
    the caustics and nothing else, as one number.  Zel'dovich is approximate after shell crossing, so even
    a converged run keeps a floor."""
    lam, _ = collapse_axes(scene, cfg, ids)
    return float(np.mean((a * lam >= 1.0) != (np.asarray(shocked) == 1)))


def collapse_alignment(scene, cfg, a, pos, H, ids, rho):
    """Median angle between H's short axis and the collapse direction of the collapsed gas (whole box and
    zoom), and the median axis ratio in bins of the gas density contrast."""
    lam, axis = collapse_axes(scene, cfg, ids)
    short, ratio = short_axes(H)
    angle = axial_angle(short, axis)
    collapsed = a * lam >= 1.0
    centre = choose_zoom(scene, cfg, a, pos, ids)
    zoom = collapsed & in_square(pos, centre, ZOOM_MPC / cfg.initial.box_mpc)
    contrast = rho / cfg.initial.omega_b
    edges = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0, np.inf])
    bins = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (contrast >= lo) & (contrast < hi)
        if sel.any():
            bins.append({"contrast_lo": lo, "contrast_hi": hi if np.isfinite(hi) else None, "n": int(sel.sum()),
                         "median_axis_ratio": float(np.median(ratio[sel]))})

    def median(sel):
        return float(np.median(angle[sel])) if sel.any() else None

    return {"collapsed": int(collapsed.sum()), "median_angle_deg": median(collapsed),
            "zoom_centre": centre.tolist(), "zoom_mpc": ZOOM_MPC, "zoom_collapsed": int(zoom.sum()),
            "zoom_median_angle_deg": median(zoom), "axis_ratio_by_contrast": bins}
