"""Shock diagnostics of a pancake snapshot: where the accretion shocks are, how sharp, who was heated.

Per side of the plane (signed distance d from it), with T_ad = T_i (a_i / a)^2 (rho / mean)^(2/3)
the adiabatic temperature each gas particle would have without shocks:
- heated: T > 10 T_ad (the paper's Fig. 5 criterion);
- T_post: the hottest temperature on the side; the shock x_s: the largest |d| of a particle with
  T >= 0.1 T_post;
- intermediate (in the shock transition): 10 T_ad < T < 0.1 T_post and |d| >= x_s / 2 (the core,
  shocked early and cooler, is not part of the transition);
- preshock heated: heated and |d| > x_s;
- width: from x_s to the largest |d| of a heated particle (0 for a one-particle jump).

Against the 1D reference (`pancake_reference.py`), `postshock_misfit` is the mean |log10| ratio of T and of
rho over the resolved postshock gas, the after-the-caustic judge of the tests (`docs/validation.md`).
"""
import numpy as np


def adiabatic_temperature(T_i, a_start, a, rho_over_mean):
    return T_i * (a_start / a) ** 2 * rho_over_mean ** (2.0 / 3.0)


def shock_profile(d, T, rho_over_mean, T_i, a_start, a, per_row=1):
    """Dict of the diagnostics above, per side ('left': d < 0, 'right': d > 0) and summed;
    `per_row`: gas particles per lattice sheet parallel to the plane, so that `*_per_row` counts are
    per row of particles along the normal (the paper's "particles per shock")."""
    d, T = np.asarray(d), np.asarray(T)
    T_ad = adiabatic_temperature(T_i, a_start, a, np.asarray(rho_over_mean))
    heated = T > 10.0 * T_ad
    out = {"heated": int(heated.sum())}
    for side, mask in (("left", d < 0), ("right", d >= 0)):
        dist, temp, hot = np.abs(d[mask]), T[mask], heated[mask]
        if not hot.any():
            out[side] = {"x_shock": 0.0, "T_post": 0.0, "intermediate": 0, "preshock_heated": 0, "width": 0.0,
                         "T_pre": float(np.median(temp)) if len(temp) else 0.0}
            continue
        t_post = float(temp.max())
        x_s = float(dist[temp >= 0.1 * t_post].max())
        beyond = dist > x_s
        middle = hot & (temp < 0.1 * t_post) & (dist >= 0.5 * x_s)
        pre = beyond & ~hot
        out[side] = {
            "x_shock": x_s, "T_post": t_post,
            "T_pre": float(temp[pre][np.argmin(dist[pre])]) if pre.any() else 0.0,
            "intermediate": int(middle.sum()),
            "preshock_heated": int((hot & beyond).sum()),
            "width": float(dist[hot].max() - x_s),
        }
    out["intermediate_max"] = max(out["left"]["intermediate"], out["right"]["intermediate"])
    out["intermediate_per_row"] = out["intermediate_max"] / per_row
    out["preshock_heated"] = out["left"]["preshock_heated"] + out["right"]["preshock_heated"]
    out["width_max"] = max(out["left"]["width"], out["right"]["width"])
    return out


def postshock_misfit(d, T, rho_over_mean, ref, u_per_kelvin):
    """(T, rho) mean |log10| ratios to the reference `ref` (run_pancake_reference's dict) over the resolved
    postshock gas, 1e-3 < |d| < 0.8 x_shock of the reference (inside 1e-3 lies the unresolved cold cusp)."""
    d = np.abs(np.asarray(d))
    post = (d > 1e-3) & (d < 0.8 * ref["x_shock"])
    t_ref = np.interp(d[post], ref["x"], ref["u"]) / u_per_kelvin
    rho_ref = np.interp(d[post], ref["x"], ref["rho"])
    return (float(np.mean(np.abs(np.log10(np.asarray(T)[post] / t_ref)))),
            float(np.mean(np.abs(np.log10(np.asarray(rho_over_mean)[post] / rho_ref)))))
