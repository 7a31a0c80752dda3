"""1D reference solution of the cosmological pancake: Zel'dovich collapse of gas + dark matter in EdS.

What.  A planar Lagrangian solver to validate the 2D SPH pancake after the caustic, where no exact
solution exists.  Half a wavelength, x in [0, 1/2], lies between reflecting walls at the pancake
plane x = 0 and the void centre x = 1/2; a dark-matter sheet crossing a wall is reflected
(x, p -> -x, -p), which is exactly its mirror image entering.  Units are the SPH code's: comoving
length lambda, time 1/H0, mean comoving total density 1, so 4 pi G = 3/2; a = (3t/2)^(2/3),
H = a^-3/2.  u is physical, rho_c and P_c = (gamma - 1) rho_c u comoving, v = a dx/dt peculiar.

Equations, with the canonical momentum p = a v:
    dx/dt = p / a^2,      dp/dt = g / a - (1/rho_c) d(P_c + q)/dx   (dark matter: g / a only),
    g(x) = -4 pi G [M(0..x) - x]   (planar, symmetric about x = 0; a sheet counts half its own mass),
    du/dt = -(gamma - 1) u dln(a^3 dx)/dt - (q / rho_c) dln(a dx)/dt.
dp/dt = g / a, i.e. dv/dt = -H v + g / a^2, is what the Zel'dovich solution obeys (v = -a^1/2
sin(kq) / (k a_c) gives dp/dt = -1.5 sin(kq) / (k a_c) = g / a).  pdV is the work on the physical
volume a^3 dx (all three dimensions expand); the stress q acts along x only, so it dissipates
q times the physical strain rate along x, d ln(a dx)/dt, which is < 0 wherever q > 0.

Choices.
* Scheme: von Neumann-Richtmyer staggered Lagrangian hydro (velocities at interfaces, rho, u, P, q
  in cells, fixed masses), not a Godunov scheme: simpler, faster, and its viscosity can be
  switched off exactly in smooth compression.
* Viscosity q = (1 - psi) rho_c (C2 dv^2 - C1 c dv) for dv < 0, C1 = 0.5, C2 = 1, with
  dv = dp / a + a H dx the physical velocity jump across the cell (Hubble flow included) and psi
  the limiter of Caramana, Shashkov & Whalen (1998, JCP 144, 70) on the ratios of the jumps per
  unit mass of the neighbouring cells: psi = 1 (no q) for a velocity linear in mass.  The
  Zel'dovich flow is smooth in mass, so the preshock gas, 8 decades colder than the postshock
  gas, is not heated while it is squeezed (without psi, by a = 0.9 a_c, gas at the plane would
  be 270 times its adiabatic u with 512 cells, 18 times with 2048).
* Energy: Crank-Nicolson in u for pdV on V = a^3 dx, per cell update from V0 to V1,
      u1 (1 + (gamma-1) dV / (2 V1)) = u0 (1 - (gamma-1) dV / (2 V0)) + max(0, -qbar d(a dx) / (m abar)):
  both brackets stay positive (|dV| / V <~ 0.1 per update by the time step; checked) and the
  heating is >= 0, so u > 0 however cold; adiabatic gas keeps to its adiabat to O(dV^3) per
  update.  With a = 1 and one time-step level (uniform=True) it is the compatible update: energy
  is conserved up to the O(dt^2) leapfrog term (1e-10 relative in a cold collision).  Block steps
  (below) break that at level boundaries: 1e-5 (Sod), 1e-4 to 3e-4 (cold collision, 1024 to 256 cells).
* Time: kick-drift-kick leapfrog in (x, p), the EdS factors integral dt/a (gravity), integral dt
  (pressure) and integral dt/a^2 (drift) done analytically.  Coarse steps (r-RESPA): a gravity half
  kick, the hydro sub-cycled, the dark-matter drift, gravity, a gravity half kick; a coarse step
  has da/a <= 0.005 and moves no sheet by more than half the mean sheet spacing.  The hydro runs on
  power-of-two levels of the coarse step, one per interface (block steps, as in N-body codes):
  each needs C a dx / (c + (1 + 2 C2) |dv|) over its two cells and two more on each side, so no
  level boundary sits inside a shock; neighbouring levels differ by one at most, enforced by
  waking interfaces up early.  Without the levels the cold, dense gas left at the plane (density
  ~1.6e5 times the mean at any resolution) sets one global step: 30 (512 cells) to 40 (1024)
  times slower.  The price is an O(dt) error, 5e-4 in log u (L1) at C = 0.3, 1024 cells.
"""
import math

import numpy as np
from numba import njit

FOUR_PI_G = 1.5          # 4 pi G rho_mean = 3/2 H0^2 with rho_mean = 1, H0 = 1
C1_VISC = 0.5            # linear viscosity coefficient
C2_VISC = 1.0            # quadratic viscosity coefficient
WINDOW = 2               # a level covers the Courant limit of this many extra cells on each side
L_MAX = 40               # level l steps by dt_coarse / 2^l
_K = 2.0 * math.pi


def scale_factor(t):
    """EdS a(t) = (3t/2)^(2/3), H0 = 1."""
    return (1.5 * np.asarray(t, dtype=float)) ** (2.0 / 3.0)


def cosmic_time(a):
    """EdS t(a) = (2/3) a^(3/2)."""
    return (2.0 / 3.0) * np.asarray(a, dtype=float) ** 1.5


def zeldovich(q, a, a_c):
    """Exact pre-caustic solution for Lagrangian coordinates q at scale factor a (caustic at a_c).

    Returns (x, v, rho_over_mean): comoving position, peculiar velocity a dx/dt and comoving
    density over its mean, the same for gas and dark matter.
    """
    q = np.asarray(q, dtype=float)
    amp = a / a_c
    x = q - amp * np.sin(_K * q) / _K
    v = -math.sqrt(a) / a_c * np.sin(_K * q) / _K
    return x, v, 1.0 / (1.0 - amp * np.cos(_K * q))


# ---- Numba kernels ------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def _a_of_t(t, cosmo):
    return (1.5 * t) ** (2.0 / 3.0) if cosmo else 1.0


@njit(cache=True, error_model="numpy")
def _kick_gravity(t0, t1, cosmo):
    """Integral dt / a over [t0, t1] (EdS: 2 (a1^1/2 - a0^1/2))."""
    if not cosmo:
        return t1 - t0
    return 2.0 * (math.sqrt(_a_of_t(t1, True)) - math.sqrt(_a_of_t(t0, True)))


@njit(cache=True, error_model="numpy")
def _drift_var(t, cosmo):
    """S(t) with dS = dt / a^2: the drift of a comoving position is p (S1 - S0)."""
    return -2.0 / math.sqrt(_a_of_t(t, True)) if cosmo else t


@njit(cache=True, error_model="numpy")
def _width_jump(x0, p0, s0, x1, p1, s1, s, a, ah):
    """Width of a cell at drift variable s (its interfaces are drifted lazily from their last
    kicks, at s0 and s1) and its physical velocity jump dp / a + a H dx."""
    w = x1 + p1 * (s - s1) - x0 - p0 * (s - s0)
    return w, (p1 - p0) / a + ah * w


@njit(cache=True, error_model="numpy")
def _update_cells(cells, nc, xg, pg, sj, mg, u, q, pc, dxl, al, sig, s, a, ah, gamma, c1, c2):
    """Bring the cells listed to the current time: limited viscosity, Crank-Nicolson energy, pressure.
    (Loops live inside the kernels: a call per cell would cost more in array reference counting.)"""
    n = mg.size
    gm1 = gamma - 1.0
    for m in range(nc):
        i = cells[m]
        dx1, d = _width_jump(xg[i], pg[i], sj[i], xg[i + 1], pg[i + 1], sj[i + 1], s, a, ah)
        if not dx1 > 0.0:
            raise RuntimeError("pancake reference: a cell turned inside out")
        rho = mg[i] / dx1
        qn = 0.0
        if d < 0.0:
            rl = rr = d                                   # mirror ghosts at the walls
            if i > 0:
                rl = _width_jump(xg[i - 1], pg[i - 1], sj[i - 1], xg[i], pg[i], sj[i], s, a, ah)[1]
                rl *= mg[i] / mg[i - 1]
            if i < n - 1:
                rr = _width_jump(xg[i + 1], pg[i + 1], sj[i + 1], xg[i + 2], pg[i + 2], sj[i + 2], s, a, ah)[1]
                rr *= mg[i] / mg[i + 1]
            psi = max(0.0, max(0.5 * (rl + rr), 2.0 * rl, 2.0 * rr, d) / d)   # min of the ratios (d < 0)
            qn = (1.0 - psi) * rho * (c2 * d * d - c1 * math.sqrt(gamma * gm1 * u[i]) * d)
        a0 = al[i]
        v0 = a0 * a0 * a0 * dxl[i]
        v1 = a * a * a * dx1
        h = 0.5 * gm1 * (v1 - v0)
        if not (v0 - h > 0.0 and v1 + h > 0.0):
            raise RuntimeError("pancake reference: volume change too large in one step")
        heat = max(0.0, -(q[i] + qn) * (a * dx1 - a0 * dxl[i]) / (mg[i] * (a0 + a)))
        u[i] = (u[i] * (v0 - h) * v1 + heat * v0 * v1) / (v0 * (v1 + h))
        q[i] = qn
        pc[i] = gm1 * rho * u[i]
        dxl[i] = dx1
        al[i] = a
        sig[i] = math.sqrt(gamma * gm1 * u[i]) + (1.0 + 2.0 * c2) * abs(d)


@njit(cache=True, error_model="numpy")
def _levels_needed(act, na, need, n, dxl, sig, a, courant, dt):
    """Finest level each active interface needs: Courant over its two cells and WINDOW more on
    each side (so that a level boundary never sits in a shock); returns the finest of them."""
    top = 0
    for m in range(na):
        j = act[m]
        s = 0.0
        w = math.inf
        for i in range(max(j - 1 - WINDOW, 0), min(j + WINDOW + 1, n)):
            s = max(s, sig[i])
            w = min(w, dxl[i])
        ratio = dt * s / (courant * a * w)
        lev = 0
        if ratio > 1.0:
            lev = int(math.ceil(math.log2(ratio)))
            if lev > L_MAX:
                raise RuntimeError("pancake reference: time step below dt_coarse / 2^L_MAX")
        need[j] = lev
        top = max(top, lev)
    return top


@njit(cache=True, error_model="numpy")
def _bin_move(j, lev_new, lev, bins, bcnt, slot):
    if lev[j] >= 0:                              # remove from the old bin
        b = lev[j]
        last = bins[b, bcnt[b] - 1]
        bins[b, slot[j]] = last
        slot[last] = slot[j]
        bcnt[b] -= 1
    bins[lev_new, bcnt[lev_new]] = j
    slot[j] = bcnt[lev_new]
    bcnt[lev_new] += 1
    lev[j] = lev_new


@njit(cache=True, error_model="numpy")
def _gravity(xg, mg, xd, md, order, gg, gd):
    """Planar g = -4 pi G [M(0..x) - x] at the gas interfaces (gg) and the sheets (gd)."""
    nd = xd.size
    for r in range(1, nd):                       # insertion sort: the order barely changes per step
        k = order[r]
        x = xd[k]
        s = r - 1
        while s >= 0 and xd[order[s]] > x:
            order[s + 1] = order[s]
            s -= 1
        order[s + 1] = k
    n = mg.size
    r = 0
    mgas = 0.0
    for j in range(n + 1):
        while r < nd and xd[order[r]] < xg[j]:
            r += 1
        gg[j] = -FOUR_PI_G * (mgas + r * md - xg[j])
        if j < n:
            mgas += mg[j]
    j = 0
    mgas = 0.0
    for r in range(nd):
        k = order[r]
        x = xd[k]
        while j < n and xg[j + 1] <= x:
            mgas += mg[j]
            j += 1
        below = mgas + (mg[j] * (x - xg[j]) / (xg[j + 1] - xg[j]) if j < n else 0.0)
        gd[k] = -FOUR_PI_G * (below + (r + 0.5) * md - x)


@njit(cache=True, error_model="numpy")
def _integrate(xg, pg, mg, u, xd, pd, md, t, t_end, gamma, courant, c1, c2, cosmo, grav,
               dm_courant, dlna_max, uniform, max_ticks):
    """Advance the state in place from t to t_end.  Returns (fine ticks, interface kicks, coarse steps).

    A coarse step (r-RESPA): gravity half kick; hydro sub-cycled in KDK on power-of-two levels per
    interface (lazy drifts; a cell is updated whenever one of its interfaces is kicked); dark-matter
    drift; gravity; gravity half kick."""
    n = mg.size
    nd = xd.size
    x_hi = xg[n]
    kend = np.int64(1) << L_MAX
    s0 = _drift_var(t, cosmo)
    sj = np.full(n + 1, s0)
    fg = np.zeros(n + 1)
    gg = np.zeros(n + 1)
    gd = np.zeros(nd)
    lev = np.full(n + 1, -1, np.int64)
    klast = np.zeros(n + 1, np.int64)
    knext = np.zeros(n + 1, np.int64)
    stack = np.zeros(4 * (n + 1), np.int64)
    bins = np.zeros((L_MAX + 1, n + 1), np.int64)
    bcnt = np.zeros(L_MAX + 1, np.int64)
    slot = np.zeros(n + 1, np.int64)
    need = np.zeros(n + 1, np.int64)
    act = np.zeros(n + 1, np.int64)
    cells = np.zeros(n, np.int64)
    mark = np.full(n, -1, np.int64)
    q = np.zeros(n)
    pc = np.zeros(n)
    sig = np.zeros(n)
    dxl = xg[1:] - xg[:-1]
    a = _a_of_t(t, cosmo)
    al = np.full(n, a)
    cells[:] = np.arange(n)                      # q, P and signal speeds of the initial state
    _update_cells(cells, n, xg, pg, sj, mg, u, q, pc, dxl, al, sig, s0, a, a ** -0.5 if cosmo else 0.0,
                  gamma, c1, c2)
    for j in range(1, n):
        fg[j] = (pc[j - 1] + q[j - 1] - pc[j] - q[j]) / (0.5 * (mg[j - 1] + mg[j]))
    order = np.argsort(xd)
    spacing = x_hi / max(nd, 1)
    if grav:
        _gravity(xg, mg, xd, md, order, gg, gd)
    ticks = 0
    kicks = 0
    coarse = 0
    eid = 0
    while t < t_end:
        a = _a_of_t(t, cosmo)
        dt = t_end - t
        vmax = 0.0
        for i in range(nd):
            vmax = max(vmax, abs(pd[i]))
        if vmax > 0.0:
            dt = min(dt, dm_courant * spacing * a * a / vmax)
        if cosmo:
            dt = min(dt, dlna_max * a ** 1.5)
        t1 = t + dt
        if t1 >= t_end or t_end - t1 < 1e-3 * dt:
            t1 = t_end
            dt = t1 - t
        th = t + 0.5 * dt
        if grav:
            kg = _kick_gravity(t, th, cosmo)
            for j in range(1, n):
                pg[j] += kg * gg[j]
            for i in range(nd):
                pd[i] += kg * gd[i]
        dtick = dt / kend
        k = np.int64(0)
        while True:
            tk = t1 if k == kend else t + k * dtick
            ak = _a_of_t(tk, cosmo)
            s = _drift_var(tk, cosmo)
            na = 0
            if k == 0 or k == kend:
                for j in range(1, n):
                    act[na] = j
                    na += 1
            else:
                tz = 0
                while (k >> tz) & 1 == 0:
                    tz += 1
                for b in range(L_MAX - tz, L_MAX + 1):
                    for m in range(bcnt[b]):
                        act[na] = bins[b, m]
                        na += 1
            if k > 0:                             # cells of the active interfaces, then their forces
                for m in range(na):               # woken up early: shorten the opening kick
                    j = act[m]
                    if knext[j] != k:
                        pg[j] -= fg[j] * 0.5 * (knext[j] - k) * dtick
                eid += 1
                nc = 0
                for m in range(na):
                    for i in (act[m] - 1, act[m]):
                        if mark[i] != eid:
                            mark[i] = eid
                            cells[nc] = i
                            nc += 1
                ah = ak ** -0.5 if cosmo else 0.0
                _update_cells(cells, nc, xg, pg, sj, mg, u, q, pc, dxl, al, sig, s, ak, ah, gamma, c1, c2)
                for m in range(na):
                    j = act[m]
                    fg[j] = (pc[j - 1] + q[j - 1] - pc[j] - q[j]) / (0.5 * (mg[j - 1] + mg[j]))
            if k < kend:                          # levels for the next step of each active interface
                top = _levels_needed(act, na, need, n, dxl, sig, ak, courant, dt)
                if k == 0 and not uniform:       # neighbouring levels differ by at most one
                    for j in range(2, n):
                        need[j] = max(need[j], need[j - 1] - 1)
                    for j in range(n - 2, 0, -1):
                        need[j] = max(need[j], need[j + 1] - 1)
                for m in range(na):
                    j = act[m]
                    want = top if uniform else need[j]
                    if k > 0 and not uniform:
                        if j > 1:
                            want = max(want, lev[j - 1] - 1)
                        if j < n - 1:
                            want = max(want, lev[j + 1] - 1)
                    if k > 0 and want < lev[j]:  # coarsen one level, on a common step boundary only
                        want = lev[j] - 1
                        if k % (np.int64(1) << (L_MAX - want)) != 0:
                            want = lev[j]
                    need[j] = want
            for m in range(na):                   # kicks: closing half of the old step, opening of the new
                j = act[m]
                xg[j] += pg[j] * (s - sj[j])
                sj[j] = s
                if k > 0:
                    pg[j] += fg[j] * 0.5 * (k - klast[j]) * dtick
                if k < kend:
                    if k == 0 or need[j] != lev[j]:
                        _bin_move(j, need[j], lev, bins, bcnt, slot)
                    step = np.int64(1) << (L_MAX - lev[j])
                    pg[j] += fg[j] * 0.5 * step * dtick
                    klast[j] = k
                    knext[j] = k + step
            if k < kend and not uniform:          # wake-ups: neighbouring levels differ by at most one
                nw = 0
                for m in range(na):
                    stack[nw] = act[m]
                    nw += 1
                while nw > 0:
                    nw -= 1
                    j = stack[nw]
                    for jj in (j - 1, j + 1):
                        if 0 < jj < n and lev[jj] < lev[j] - 1 and nw < stack.size:
                            _bin_move(jj, lev[j] - 1, lev, bins, bcnt, slot)
                            stack[nw] = jj
                            nw += 1
            kicks += na
            ticks += 1
            if ticks > max_ticks:
                raise RuntimeError("pancake reference: max_steps exceeded")
            if k == kend:
                break
            b = L_MAX
            while bcnt[b] == 0:
                b -= 1
            sh = L_MAX - b
            k = ((k >> sh) + 1) << sh
        for b in range(L_MAX + 1):
            bcnt[b] = 0
        lev[:] = -1
        ds = _drift_var(t1, cosmo) - _drift_var(t, cosmo)
        for i in range(nd):
            xd[i] += pd[i] * ds
            if xd[i] < 0.0:                       # mirror through the pancake plane
                xd[i] = -xd[i]
                pd[i] = -pd[i]
            elif xd[i] > x_hi:                    # and through the void centre
                xd[i] = 2.0 * x_hi - xd[i]
                pd[i] = -pd[i]
        if grav:
            _gravity(xg, mg, xd, md, order, gg, gd)
            kg = _kick_gravity(th, t1, cosmo)
            for j in range(1, n):
                pg[j] += kg * gg[j]
            for i in range(nd):
                pd[i] += kg * gd[i]
        t = t1
        coarse += 1
    return ticks, kicks, coarse


# ---- Drivers ------------------------------------------------------------------------------------

def shock_positions(x, u, u_adiabatic, factor=10.0, behind=10):
    """(foot, mid) of the outermost shock; (NaN, NaN) if no cell has u > factor * u_adiabatic.

    foot: the outermost x where u = factor * u_adiabatic, interpolated in log(u / u_adiabatic)
    between cell centres.  It is the leading edge of the numerically spread shock, about two
    preshock cells ahead of the jump at any resolution.  mid: the outermost x where u falls to
    half its maximum over the `behind` cells inside the foot (interpolated linearly): the middle
    of the jump, which converges to a small fraction of a cell.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    ratio = np.log(u / np.asarray(u_adiabatic, dtype=float))
    hot = np.nonzero(ratio > math.log(factor))[0]
    if hot.size == 0:
        return math.nan, math.nan
    i = hot[-1]
    if i == len(x) - 1:
        return float(x[i]), float(x[i])
    w = (ratio[i] - math.log(factor)) / (ratio[i] - ratio[i + 1])
    foot = x[i] + w * (x[i + 1] - x[i])
    half = 0.5 * u[max(i - behind, 0):i + 1].max()
    k = np.nonzero(u[:i + 1] >= half)[0][-1]
    w = min(max((u[k] - half) / (u[k] - u[k + 1]), 0.0), 1.0) if u[k] > u[k + 1] else 0.0
    return float(foot), float(x[k] + w * (x[k + 1] - x[k]))


def run_pancake_reference(a_end, n_cells=2048, n_sheets=8192, a_i=1.0 / 28.0, a_c=1.0 / 7.0, f_b=0.5,
                          gamma=5.0 / 3.0, u_i=5e-8, courant=0.3, gravity=True, cosmology=True,
                          c1=C1_VISC, c2=C2_VISC, dm_courant=0.5, dlna_max=0.005, uniform=False,
                          max_steps=100_000_000):
    """Evolve the pancake from the Zel'dovich state at a_i to a_end.

    n_cells equal-mass gas cells and n_sheets equally spaced dark-matter sheets (in q) on [0, 1/2].
    cosmology=False freezes a = 1 (H = 0) over the same cosmic-time interval, a diagnostic;
    uniform=True puts all interfaces on the finest level needed (one global step).
    Returns a dict: 'x' cell-centre comoving distance from the plane (sorted), 'q' their Lagrangian
    coordinates, 'rho' comoving gas density / mean gas density, 'v' peculiar velocity at cell
    centres (negative = towards the plane), 'u' physical specific energy, 'u_adiabatic'
    u_i (a_i/a)^(3 (gamma-1)) rho^(gamma-1), 'm' cell masses, 'x_faces', 'v_faces', 'q_faces' (gas
    interfaces), 'x_dm', 'v_dm', 'q_dm' (sheets, in q order), 'a', 'steps' (finest-level ticks),
    'kicks' (interface updates), 'coarse_steps', 'x_shock' and 'x_shock_mid' (shock_positions'
    foot and mid; NaN before the shock).
    """
    if not (0.0 < a_i <= a_end and n_cells >= 2 and n_sheets >= 1 and 0.0 < f_b <= 1.0 and u_i > 0.0):
        raise ValueError("need 0 < a_i <= a_end, n_cells >= 2, n_sheets >= 1, 0 < f_b <= 1, u_i > 0")
    half = 0.5
    q_faces = np.linspace(0.0, half, n_cells + 1)
    q_dm = (np.arange(n_sheets) + 0.5) * (half / n_sheets)
    xg, vg, _ = zeldovich(q_faces, a_i, a_c)
    xg[0], xg[-1], vg[0], vg[-1] = 0.0, half, 0.0, 0.0
    xd, vd, _ = zeldovich(q_dm, a_i, a_c)
    mg = np.full(n_cells, f_b * half / n_cells)
    md = (1.0 - f_b) * half / n_sheets
    u = u_i * (mg / np.diff(xg) / f_b) ** (gamma - 1.0)
    a_run = a_i if cosmology else 1.0
    pg, pd = a_run * vg, a_run * vd
    steps, kicks, coarse = _integrate(xg, pg, mg, u, xd, pd, md, float(cosmic_time(a_i)),
                                      float(cosmic_time(a_end)), gamma, courant, c1, c2, cosmology, gravity,
                                      dm_courant, dlna_max, uniform, max_steps)
    a = a_end if cosmology else 1.0
    rho = mg / np.diff(xg) / f_b
    x = 0.5 * (xg[:-1] + xg[1:])
    vf = pg / a
    u_ad = u_i * (a_i / a if cosmology else 1.0) ** (3.0 * (gamma - 1.0)) * rho ** (gamma - 1.0)
    foot, mid = shock_positions(x, u, u_ad)
    return {"x": x, "q": 0.5 * (q_faces[:-1] + q_faces[1:]), "rho": rho, "v": 0.5 * (vf[:-1] + vf[1:]),
            "u": u, "u_adiabatic": u_ad, "m": mg, "x_faces": xg, "v_faces": vf, "q_faces": q_faces,
            "x_dm": xd, "v_dm": pd / a, "q_dm": q_dm, "a": float(a_end), "steps": int(steps),
            "kicks": int(kicks), "coarse_steps": int(coarse), "x_shock": foot, "x_shock_mid": mid}


def gas_energy(res):
    """Gas energy sum m (u + v^2 / 2) of a result (velocities at interfaces, interface masses)."""
    m = res["m"]
    node = np.concatenate([[0.5 * m[0]], 0.5 * (m[:-1] + m[1:]), [0.5 * m[-1]]])
    return float(np.sum(m * res["u"]) + 0.5 * np.sum(node * res["v_faces"] ** 2))


def sod_test(n_cells=400, t_end=0.2, gamma=1.4, left=(1.0, 0.0, 1.0), right=(0.125, 0.0, 0.1), x0=0.5,
             courant=0.3, c1=C1_VISC, c2=C2_VISC, uniform=False):
    """The same hydro scheme with cosmology and gravity off (a = 1, H = 0) on a shock tube in [0, 1]
    between walls; equal cell widths, states (rho, v, P).  Returns a dict with 'x', 'rho', 'v', 'u',
    'P' (cell centres), 'x_faces', 'v_faces', 'm', 'steps', 'kicks', 'E0' and 'E1' (gas energy at
    the start and the end)."""
    xg = np.linspace(0.0, 1.0, n_cells + 1)
    xc = 0.5 * (xg[:-1] + xg[1:])
    is_left = xc < x0
    rho = np.where(is_left, left[0], right[0])
    mg = rho * np.diff(xg)
    u = np.where(is_left, left[2], right[2]) / ((gamma - 1.0) * rho)
    vc = np.where(is_left, left[1], right[1])
    pg = np.concatenate([[0.0], 0.5 * (vc[:-1] + vc[1:]), [0.0]])
    e0 = gas_energy({"m": mg, "u": u, "v_faces": pg})
    empty = np.zeros(0)
    steps, kicks, _ = _integrate(xg, pg, mg, u, empty, empty.copy(), 0.0, 0.0, float(t_end), gamma, courant,
                                 c1, c2, False, False, 0.5, 0.005, uniform, 100_000_000)
    res = {"x": 0.5 * (xg[:-1] + xg[1:]), "rho": mg / np.diff(xg), "v": 0.5 * (pg[:-1] + pg[1:]), "u": u,
           "x_faces": xg, "v_faces": pg, "m": mg, "steps": int(steps), "kicks": int(kicks), "E0": e0}
    res["P"] = (gamma - 1.0) * res["rho"] * u
    res["E1"] = gas_energy(res)
    return res
