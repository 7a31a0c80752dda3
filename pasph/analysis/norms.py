"""Error norms against reference solutions and conservation diagnostics."""
import numpy as np
from numba import njit


def l1_errors(rho, vel, pressure, ref):
    """Particle-averaged L1 norms: mean |rho - rho_ref|, mean |v - v_ref| (vector norm), mean |P - P_ref|."""
    if len(rho) == 0:
        return {"rho": 0.0, "v": 0.0, "P": 0.0}
    dv = np.sqrt(((vel - ref["vel"]) ** 2).sum(axis=1))
    return {
        "rho": float(np.mean(np.abs(rho - ref["rho"]))),
        "v": float(np.mean(dv)),
        "P": float(np.mean(np.abs(pressure - ref["P"]))),
    }


def totals(mass, vel, u):
    """Local sums: mass, momentum vector, total energy (kinetic + thermal), momentum scale sum m|v|."""
    sums = _compensated_totals(mass, vel, u)
    return {"mass": float(sums[0]), "momentum": sums[3:].copy(), "energy": float(sums[1]),
            "momentum_scale": float(sums[2])}


@njit(cache=True)
def _compensated_totals(mass, vel, u):
    """[mass, energy, momentum scale, momentum...] in one pass, each sum compensated (Neumaier): as
    accurate as NumPy's pairwise sums or better, without the temporaries (the run log sums every step)."""
    n, dim = vel.shape
    sums = np.zeros(3 + dim)
    carry = np.zeros(3 + dim)
    for i in range(n):
        m = mass[i]
        v2 = 0.0
        for d in range(dim):
            v2 += vel[i, d] * vel[i, d]
        _add(sums, carry, 0, m)
        _add(sums, carry, 1, m * (0.5 * v2 + u[i]))
        _add(sums, carry, 2, m * np.sqrt(v2))
        for d in range(dim):
            _add(sums, carry, 3 + d, m * vel[i, d])
    return sums + carry


@njit(cache=True, inline="always")
def _add(sums, carry, k, x):
    """sums[k] += x with the rounding error kept in carry[k] (Neumaier's variant of Kahan's sum)."""
    t = sums[k] + x
    if abs(sums[k]) >= abs(x):
        carry[k] += (sums[k] - t) + x
    else:
        carry[k] += (x - t) + sums[k]
    sums[k] = t


def relative_change(initial, final):
    """Relative change of mass and energy; momentum change over the larger momentum scale."""
    scale = max(initial["momentum_scale"], final["momentum_scale"])
    dp = float(np.sqrt(((np.asarray(final["momentum"]) - np.asarray(initial["momentum"])) ** 2).sum()))
    return {
        "mass": abs(final["mass"] - initial["mass"]) / abs(initial["mass"]),
        "momentum": dp / scale if scale > 0 else dp,
        "energy": abs(final["energy"] - initial["energy"]) / abs(initial["energy"]),
    }
