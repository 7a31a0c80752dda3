"""The [viscosity] section: artificial-viscosity coefficients and the switches.

Every switch fills the per-particle arrays the force kernel reads: `alpha`, `balsara` (a multiplier, 1
when unused) and `heat` (1 where viscous heating enters the energy equation).  The momentum equation
always keeps the viscosity.  A switch is a `Switch` class registered under its name with
`viscosity_switch` (monaghan, balsara, morris_monaghan, morris_monaghan_balsara, cullen_dehnen, caustic
below); the names are the choices of `viscosity.switch`.

The caustic switch is the ASPH shock tracking of Shapiro et al. (1996).  With S the symmetric part of
the velocity gradient, the axis k of H shrinks at the rate r_k = e_k . S . e_k (SPH: the smallest
eigenvalue of S); it would reach zero after tau = -1/r_k.  A particle with min_k tau_k < caustic_steps * dt
is flagged and only flagged particles are heated; with `caustic_persist` a flagged particle stays heated
while div v < 0 (the deceleration through a shock outlasts the few steps in which H is about to invert:
without it the pancake's accretion shock loses the energy of the unheated deceleration and sits at half the
reference radius).  The caustic flag is computed wherever the velocity gradient is (ASPH, `caustic`,
`cullen_dehnen`; written as CausticFlag, zero elsewhere) so runs can be compared; only `caustic` uses it to
gate the heating, which is why that switch does not conserve energy exactly (measured in summary.json
`conservation.energy`).
"""
import numpy as np

from ..kernels.hydro import UNHEATED_INVISCID, UNHEATED_LOST, UNHEATED_TO_CLOSER
from ..kernels.sph_kernel import KAPPA, kernel_id
from ..kernels.tensors import collapse_rates

# viscosity.caustic_energy -> what the force kernel does with a pair that has no heated member
UNHEATED_MODES = {"lost": UNHEATED_LOST, "closer": UNHEATED_TO_CLOSER, "inviscid": UNHEATED_INVISCID}


# viscosity.switch -> its class (`viscosity_switch`); config.py offers these names
SWITCHES = {}


def viscosity_switch(name):
    """Register a switch class under `name` (the value of `viscosity.switch`)."""
    def register(cls):
        cls.name = name
        SWITCHES[name] = cls
        return cls
    return register


class Switch:
    """What a switch does to the arrays the force pass reads (`alpha`, `balsara`, `heat`); each hook is
    optional.  Class attributes: whether it reads the velocity gradient (the force pass then sums it),
    whether its alpha evolves (it then starts at alpha_min) and whether it gates the viscous heating (the
    caustic switch: `viscosity.caustic_energy` then applies)."""
    needs_gradient = False
    time_dependent = False
    gates_heating = False

    def __init__(self, viscosity):
        self.viscosity = viscosity

    def before_forces(self, p, smoothing, sel):
        """Flags and limiters from the last velocity derivatives, of the slots `sel`."""

    def evolve_alpha(self, p, smoothing, dt, sel):
        """Advance alpha over the step `dt` with the new div v, of the slots `sel`."""


@viscosity_switch("monaghan")
class Monaghan(Switch):
    """Constant alpha and beta (standard SPH)."""


@viscosity_switch("balsara")
class Balsara(Switch):
    """Times f = |div v| / (|div v| + |curl v| + 1e-4 c / h) (Balsara 1995)."""

    def before_forces(self, p, smoothing, sel):
        div = np.abs(p.divv[sel])
        h_eff = smoothing.smallest_h(p, p.n_local)[sel]
        p.balsara[sel] = div / (div + p.curlv[sel] + 1e-4 * p.cs[sel] / h_eff)


@viscosity_switch("morris_monaghan")
class MorrisMonaghan(Switch):
    """d alpha/dt = -(alpha - alpha_min) / tau + max(-div v, 0) (alpha_max - alpha), tau = h / (decay c),
    integrated exactly over the step (Morris & Monaghan 1997)."""
    time_dependent = True

    def evolve_alpha(self, p, smoothing, dt, sel):
        v = self.viscosity
        h_eff = smoothing.smallest_h(p, p.n_local)[sel]
        alpha = p.alpha[sel]
        divv, cs = p.divv[sel], p.cs[sel]
        source = np.maximum(-divv, 0.0)
        rate = v.decay * cs / h_eff + source
        target = (v.decay * cs / h_eff * v.alpha_min + source * v.alpha) / rate
        p.alpha[sel] = target + (alpha - target) * np.exp(-rate * dt)


@viscosity_switch("morris_monaghan_balsara")
class MorrisMonaghanBalsara(MorrisMonaghan):
    """Morris & Monaghan's decaying alpha, times Balsara's shear limiter: alpha falls away from shocks and
    what is left is cut where the flow shears (the combination Gadget-2-era codes use)."""
    before_forces = Balsara.before_forces


@viscosity_switch("cullen_dehnen")
class CullenDehnen(Switch):
    """alpha jumps to alpha_loc = alpha_max A / (A + v_sig^2 / h^2), A = xi max(-d(div v)/dt, 0), with the
    shear limiter xi = (2 div v)^2 / ((2 div v)^2 + |S|^2), and decays toward it with tau = h / (2 decay
    v_sig) otherwise (Cullen & Dehnen 2010, R = 0, d(div v)/dt from the change of div v over the step)."""
    needs_gradient = True
    time_dependent = True

    def evolve_alpha(self, p, smoothing, dt, sel):
        v = self.viscosity
        h_eff = smoothing.smallest_h(p, p.n_local)[sel]
        alpha = p.alpha[sel]
        divv = p.divv[sel]
        vgrad, vsig = p.vgrad[sel], p.vsig[sel]
        ddiv = (divv - p.divv_old[sel]) / dt
        strain = 0.5 * (vgrad + np.swapaxes(vgrad, 1, 2))
        shear = strain - np.eye(v.dim) * (divv / v.dim)[:, None, None]
        shear2 = (shear ** 2).sum(axis=(1, 2))
        d2 = (2.0 * divv) ** 2
        xi = np.where(d2 + shear2 > 0, d2 / np.maximum(d2 + shear2, 1e-300), 0.0)
        a_term = xi * np.maximum(-ddiv, 0.0)
        support = 2.0 * h_eff
        local = v.alpha * a_term / (a_term + vsig ** 2 / support ** 2)
        local = np.maximum(local, v.alpha_min)
        tau = support / (2.0 * v.decay * vsig)
        decayed = local + (alpha - local) * np.exp(-dt / tau)
        p.alpha[sel] = np.where(alpha < local, local, decayed)


@viscosity_switch("caustic")
class Caustic(Switch):
    """Heat only the particles whose H is about to invert (the caustic flag; with `caustic_persist`, also
    while a flagged particle is still being compressed)."""
    needs_gradient = True
    gates_heating = True

    def before_forces(self, p, smoothing, sel):
        if self.viscosity.caustic_persist:
            # a flagged particle stays heated while it is still being compressed
            still = (p.heat[sel] > 0) & (p.divv[sel] < 0)
            p.heat[sel] = np.maximum(p.caustic[sel], still)
        else:
            p.heat[sel] = p.caustic[sel]


class Viscosity:
    def __init__(self, cfg, dim):
        v = cfg.viscosity
        self.dim = dim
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
        self.switch = SWITCHES[v.switch](self)
        self.unheated = UNHEATED_MODES[v.caustic_energy] if self.switch.gates_heating else UNHEATED_LOST
        self.beta_over_alpha = v.beta / v.alpha if v.alpha > 0 else 0.0
        self.needs_gradient = self.switch.needs_gradient

    def initialise(self, p):
        n = p.n_local
        p.alpha[:n] = self.alpha_min if self.switch.time_dependent else self.alpha
        p.balsara[:n] = 1.0
        p.heat[:n] = 1.0
        p.caustic[:n] = 0
        p.inversion[:n] = 0.0
        p.dudt_lost[:n] = 0.0

    def update(self, p, smoothing, dt, rows=None):
        """Before the force pass: flags and limiters from the last velocity derivatives (block steps: of the
        slots `rows` only, `dt` their own steps)."""
        sel = slice(0, p.n_local) if rows is None else rows
        if self.needs_gradient or smoothing.method == "asph":
            p.caustic[sel] = self.caustic_flags(p, smoothing, dt, sel)
        self.switch.before_forces(p, smoothing, sel)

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
        sel = slice(0, p.n_local) if rows is None else rows
        if not np.all(np.asarray(dt) <= 0):
            self.switch.evolve_alpha(p, smoothing, dt, sel)
        p.divv_old[sel] = p.divv[sel]
