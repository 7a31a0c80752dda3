"""The [viscosity] section: artificial-viscosity coefficients and the caustic switch.

Every switch fills the per-particle arrays the force kernel reads: `alpha`,
`balsara` (a multiplier, 1 when unused) and `heat` (1 where viscous heating
enters the energy equation).  The momentum equation always keeps the viscosity.

- `monaghan`: constant alpha, beta (standard SPH).
- `balsara`: times f = |div v| / (|div v| + |curl v| + 1e-4 c / h) (Balsara 1995).
- `morris_monaghan`: time-dependent alpha (Morris & Monaghan 1997),
  d alpha/dt = -(alpha - alpha_min) / tau + max(-div v, 0) (alpha_max - alpha), tau = h / (decay c).
- `cullen_dehnen`: alpha jumps to alpha_loc = alpha_max A / (A + v_sig^2 / h^2) with
  A = xi max(-d(div v)/dt, 0) and the shear limiter xi = (2 div v)^2 / ((2 div v)^2 + |S|^2)
  (Cullen & Dehnen 2010, with R = 0 and d(div v)/dt from the change of div v over the step),
  and decays toward it with tau = h / (2 decay v_sig) otherwise.
- `caustic`: the ASPH shock tracking of Shapiro et al. (1996).  With S the symmetric part of
  the velocity gradient, the axis k of H shrinks at the rate r_k = e_k . S . e_k (SPH: the
  smallest eigenvalue of S); it would reach zero after tau = -1/r_k.  A particle with
  min_k tau_k < caustic_steps * dt is flagged and only flagged particles are heated; with
  `caustic_persist` a flagged particle stays heated while div v < 0 (the deceleration through a
  shock outlasts the few steps in which H is about to invert: without it the pancake's accretion
  shock loses the energy of the unheated deceleration and sits at half the reference radius).

The caustic flag is computed wherever the velocity gradient is (ASPH, `caustic`, `cullen_dehnen`;
written as CausticFlag, zero elsewhere) so runs can be compared; only `caustic` uses it to gate the heating, which is why that switch does not conserve energy
exactly (measured in summary.json `conservation.energy`).
"""
import numpy as np

from ..kernels.hydro import UNHEATED_INVISCID, UNHEATED_LOST, UNHEATED_TO_CLOSER
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..kernels.tensors import collapse_rates

# viscosity.caustic_energy -> what the force kernel does with a pair that has no heated member
UNHEATED_MODES = {"lost": UNHEATED_LOST, "closer": UNHEATED_TO_CLOSER, "inviscid": UNHEATED_INVISCID}


class Viscosity:
    def __init__(self, cfg, dim):
        v = cfg.viscosity
        self.dim = dim
        self.switch = v.switch
        self.alpha = v.alpha
        self.alpha_min = v.alpha_min
        self.beta = v.beta
        self.eps2 = v.eps2
        kappa = float(KAPPA[kernel_id(cfg.kernel.name)])
        self.length = 0.5 * kappa if v.length == "support" else 1.0      # h_ij / (mean h) in mu_ij
        self.decay = v.decay
        self.caustic_steps = v.caustic_steps
        self.conductivity = v.conductivity
        self.caustic_persist = v.caustic_persist
        self.unheated = UNHEATED_MODES[v.caustic_energy] if v.switch == "caustic" else UNHEATED_LOST
        self.beta_over_alpha = v.beta / v.alpha if v.alpha > 0 else 0.0
        self.needs_gradient = self.switch in ("caustic", "cullen_dehnen")

    def initialise(self, p):
        n = p.n_local
        start = self.alpha_min if self.switch in ("morris_monaghan", "cullen_dehnen") else self.alpha
        p.alpha[:n] = start
        p.balsara[:n] = 1.0
        p.heat[:n] = 1.0
        p.caustic[:n] = 0
        p.inversion[:n] = 0.0
        p.dudt_lost[:n] = 0.0

    def update(self, p, smoothing, dt, rows=None):
        """Before the force pass: flags and limiters from the last velocity derivatives (block steps: of the
        slots `rows` only, `dt` their own steps)."""
        n = p.n_local
        sel = slice(0, n) if rows is None else rows
        if self.needs_gradient or smoothing.method == "asph":
            p.caustic[sel] = self.caustic_flags(p, smoothing, dt, sel)
        if self.switch == "caustic":
            if self.caustic_persist:
                # a flagged particle stays heated while it is still being compressed
                still = (p.heat[sel] > 0) & (p.divv[sel] < 0)
                p.heat[sel] = np.maximum(p.caustic[sel], still)
            else:
                p.heat[sel] = p.caustic[sel]
        elif self.switch == "balsara":
            div = np.abs(p.divv[sel])
            h_eff = smoothing.smallest_h(p, n)[sel]
            p.balsara[sel] = div / (div + p.curlv[sel] + 1e-4 * p.cs[sel] / h_eff)

    def caustic_flags(self, p, smoothing, dt, sel):
        """1 where an axis of H is predicted to collapse within caustic_steps timesteps; also sets
        `inversion` = 1/tau of the fastest-collapsing axis (0 where none collapses); of the slots `sel`."""
        n = p.n_local
        if np.all(np.asarray(dt) <= 0) or n == 0:
            p.inversion[sel] = 0.0
            return np.zeros(n, dtype=np.int8)[sel]
        rates = np.empty(n)
        collapse_rates(p.vgrad, p.optional("H"), n, self.dim, smoothing.method == "asph", rates)
        rates = rates[sel]
        p.inversion[sel] = np.maximum(-rates, 0.0)
        return (rates * self.caustic_steps * dt < -1.0).astype(np.int8)

    def after_forces(self, p, smoothing, dt, rows=None):
        """After the force pass: advance the time-dependent alphas with the new div v (block steps: of the
        slots `rows` only, `dt` their own steps)."""
        n = p.n_local
        sel = slice(0, n) if rows is None else rows
        if np.all(np.asarray(dt) <= 0) or self.switch not in ("morris_monaghan", "cullen_dehnen"):
            p.divv_old[sel] = p.divv[sel]
            return
        h_eff = smoothing.smallest_h(p, n)[sel]
        alpha = p.alpha[sel]
        divv, cs = p.divv[sel], p.cs[sel]
        if self.switch == "morris_monaghan":
            source = np.maximum(-divv, 0.0)
            rate = self.decay * cs / h_eff + source
            target = (self.decay * cs / h_eff * self.alpha_min + source * self.alpha) / rate
            p.alpha[sel] = target + (alpha - target) * np.exp(-rate * dt)
        else:
            vgrad, vsig = p.vgrad[sel], p.vsig[sel]
            ddiv = (divv - p.divv_old[sel]) / dt
            strain = 0.5 * (vgrad + np.swapaxes(vgrad, 1, 2))
            shear = strain - np.eye(self.dim) * (divv / self.dim)[:, None, None]
            shear2 = (shear ** 2).sum(axis=(1, 2))
            d2 = (2.0 * divv) ** 2
            xi = np.where(d2 + shear2 > 0, d2 / np.maximum(d2 + shear2, 1e-300), 0.0)
            a_term = xi * np.maximum(-ddiv, 0.0)
            support = 2.0 * h_eff
            local = self.alpha * a_term / (a_term + vsig ** 2 / support ** 2)
            local = np.maximum(local, self.alpha_min)
            tau = support / (2.0 * self.decay * vsig)
            decayed = local + (alpha - local) * np.exp(-dt / tau)
            p.alpha[sel] = np.where(alpha < local, local, decayed)
        p.divv_old[sel] = p.divv[sel]
