"""The [cosmology] section: the expansion of an Einstein-de Sitter or a flat Lambda-CDM universe, and a
static one.

Comoving runs integrate in cosmic time t (code units, H0 given in them), with
a(t) = (3 H0 t / 2)^(2/3), H = H0 a^-3/2 (Einstein-de Sitter), or, flat with Omega_m + Omega_Lambda = 1 and
radiation neglected, a(t) = (Omega_m / Omega_Lambda)^(1/3) sinh(3/2 sqrt(Omega_Lambda) H0 t)^(2/3).  The state is comoving x, peculiar
v = a dx/dt and physical u.  With the canonical momentum p = a v,
  dp/dt = f_hydro + g / a,   dx/dt = p / a^2,
f_hydro the SPH acceleration from comoving density and pressure and g = -grad
phi~ with lap phi~ = 4 pi G (rho_c - mean), so a kick adds F dt to p and a
drift moves x by p * int dt / a^2 (in closed form for EdS; by 8-point Gauss-Legendre quadrature over the
step for Lambda-CDM, exact to round-off for steps with d ln a <= max_dlna).  Rates of comoving shape
change (the velocity gradient over a) enter the smoothing and the switches
through int dt / a.  The energy equation gains -3 H (gamma - 1) u, the
expansion of all three physical dimensions.  `Static` is the same interface
for scenes without cosmology: a = 1, and every factor is exactly dt.

The driver calls the same methods either way (it holds no comoving branch): the run's clock (span, output
times, what the progress bar counts), the change to and from the canonical momentum, the expansion terms
of the energy equation, and the physical length of a comoving one.
"""
import math

import numpy as np


class Static:
    """No expansion: a = 1, H = 0 (the factors return dt itself and the conversions do nothing, so
    non-cosmological runs are untouched)."""
    comoving = False
    clock_unit = "t"             # the progress bar counts t
    end_key = "time.t_end"

    def __init__(self, t_end):
        self.t_end = float(t_end)

    def span(self):
        """(t_start, t_end) of the run."""
        return 0.0, self.t_end

    def output_time(self, k, last):
        """Output k of last + 1, evenly spaced in t."""
        return self.t_end * k / last

    def clock(self, t):
        """What the progress bar and the restart messages count: t."""
        return t

    def describe(self, t):
        return f"t = {t:.6g}: a restart runs forward, from there to time.t_end = {self.t_end:g}"

    def to_canonical(self, vel, a):
        """v -> p = a v in place (a = 1: nothing)."""

    def to_peculiar(self, vel, a):
        """p -> v = p / a in place (a = 1: nothing)."""

    def expansion_rates(self, p, n, t, gamma, rows=None):
        """Comoving du/dt and the dropped viscous heating (none without expansion)."""

    def viscous_hubble(self, t):
        """The Hubble-flow velocity per comoving length the viscosity adds to pair velocities (none)."""
        return 0.0

    def physical_length(self, length, t):
        return length

    def a(self, t):
        return 1.0

    def hubble(self, t):
        return 0.0

    def drift(self, t, dt):
        return dt

    def rate_dt(self, t, dt):
        return dt

    def dt_limit(self, t):
        return math.inf


class EinsteinDeSitter:
    """Omega_m = 1: a(t) = (1.5 H0 t)^(2/3)."""
    comoving = True
    clock_unit = "a"             # the progress bar counts the scale factor
    end_key = "cosmology.a_end"

    def __init__(self, H0, a_start, a_end, max_dlna, viscous_hubble_flow=True):
        if not (H0 > 0 and 0 < a_start < a_end and max_dlna > 0):
            raise ValueError("need H0 > 0, 0 < a_start < a_end and max_dlna > 0")
        self.H0 = float(H0)
        self.a_start = float(a_start)
        self.a_end = float(a_end)
        self.max_dlna = float(max_dlna)
        self.viscous_hubble_flow = bool(viscous_hubble_flow)

    def span(self):
        return self.t_of_a(self.a_start), self.t_of_a(self.a_end)

    def output_time(self, k, last):
        """Output k of last + 1, evenly spaced in a."""
        return self.t_of_a(self.a_start + (self.a_end - self.a_start) * k / last)

    def clock(self, t):
        return self.a(t)

    def describe(self, t):
        a = self.a(t) if t > 0 else float("nan")
        return f"a = {a:.6g}: a restart runs forward, from there to cosmology.a_end = {self.a_end:g}"

    def to_canonical(self, vel, a):
        vel *= a

    def to_peculiar(self, vel, a):
        vel /= a

    def expansion_rates(self, p, n, t, gamma, rows=None):
        """du/dt = (SPH pdV and heating, per comoving length) / a - 3 H (gamma - 1) u (block steps: of the
        slots `rows` only, the ones the force pass computed)."""
        a, H = self.a(t), self.hubble(t)
        sel = slice(0, n) if rows is None else rows
        p.dudt[sel] = p.dudt[sel] / a - 3.0 * H * (gamma - 1.0) * p.u[sel]
        p.dudt_lost[sel] /= a

    def viscous_hubble(self, t):
        """a H when the viscosity sees the Hubble flow (cosmology.viscous_hubble_flow), else 0."""
        return self.a(t) * self.hubble(t) if self.viscous_hubble_flow else 0.0

    def physical_length(self, length, t):
        return length * self.a(t)

    def t_of_a(self, a):
        return 2.0 / (3.0 * self.H0) * a ** 1.5

    def a(self, t):
        return (1.5 * self.H0 * t) ** (2.0 / 3.0)

    def hubble(self, t):
        return 2.0 / (3.0 * t)

    def drift(self, t, dt):
        """int_t^{t+dt} dt' / a^2 = 3 (1.5 H0)^(-4/3) (t^(-1/3) - (t+dt)^(-1/3))."""
        x = math.log1p(dt / t)          # expm1 / log1p: no cancellation when dt << t
        return -3.0 * (1.5 * self.H0) ** (-4.0 / 3.0) * t ** (-1.0 / 3.0) * math.expm1(-x / 3.0)

    def rate_dt(self, t, dt):
        """int_t^{t+dt} dt' / a = 3 (1.5 H0)^(-2/3) ((t+dt)^(1/3) - t^(1/3))."""
        return 3.0 * (1.5 * self.H0) ** (-2.0 / 3.0) * t ** (1.0 / 3.0) * math.expm1(math.log1p(dt / t) / 3.0)

    def dt_limit(self, t):
        """The expansion limit: d ln a <= max_dlna per step."""
        return self.max_dlna / self.hubble(t)

    def growth(self, a):
        """The linear growing mode D(a), D -> a as a -> 0: a itself."""
        return a

    def growth_rate(self, a):
        """f = d ln D / d ln a: 1."""
        return 1.0


# 8-point Gauss-Legendre nodes and weights on [0, 1]
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(8)
GAUSS_X, GAUSS_W = 0.5 * (_NODES + 1.0), 0.5 * _WEIGHTS


class FlatLambdaCDM(EinsteinDeSitter):
    """Flat, Omega_m + Omega_Lambda = 1, radiation neglected: a(t) = (Omega_m / Omega_Lambda)^(1/3)
    sinh(3/2 sqrt(Omega_Lambda) H0 t)^(2/3), H = H0 sqrt(Omega_Lambda) coth(3/2 sqrt(Omega_Lambda) H0 t);
    the drift and rate integrals by quadrature over the step, the growing mode from the growth equation's
    integral solution D = 5/2 Omega_m E(a) int_0^a da' / (a' E(a'))^3 (Heath 1977), E = H / H0."""

    def __init__(self, H0, a_start, a_end, max_dlna, viscous_hubble_flow, omega_m, omega_lambda):
        super().__init__(H0, a_start, a_end, max_dlna, viscous_hubble_flow)
        if not (0 < omega_m and 0 < omega_lambda and abs(omega_m + omega_lambda - 1.0) < 1e-9):
            raise ValueError("need Omega_m > 0, Omega_Lambda > 0 and Omega_m + Omega_Lambda = 1 (flat)")
        self.omega_m = float(omega_m)
        self.omega_lambda = float(omega_lambda)
        self.rate = 1.5 * math.sqrt(self.omega_lambda) * self.H0
        self.scale = (self.omega_m / self.omega_lambda) ** (1.0 / 3.0)

    def t_of_a(self, a):
        return math.asinh((a / self.scale) ** 1.5) / self.rate

    def a(self, t):
        return self.scale * math.sinh(self.rate * t) ** (2.0 / 3.0)

    def hubble(self, t):
        return self.H0 * math.sqrt(self.omega_lambda) / math.tanh(self.rate * t)

    def integral(self, t, dt, power):
        """int_t^{t+dt} a^-power dt'."""
        return dt * sum(w * self.a(t + x * dt) ** -power for x, w in zip(GAUSS_X, GAUSS_W))

    def drift(self, t, dt):
        """int_t^{t+dt} dt' / a^2."""
        return self.integral(t, dt, 2)

    def rate_dt(self, t, dt):
        """int_t^{t+dt} dt' / a."""
        return self.integral(t, dt, 1)

    def e2(self, a):
        """(H / H0)^2 at scale factor a."""
        return self.omega_m * a ** -3 + self.omega_lambda

    def growth(self, a):
        from scipy.integrate import quad        # here: scipy.integrate adds 0.5 s to every run's start-up

        integral, _ = quad(lambda x: (x * math.sqrt(self.e2(x))) ** -3 if x > 0 else 0.0, 0.0, a,
                           epsabs=0.0, epsrel=1e-12, limit=200)
        return 2.5 * self.omega_m * math.sqrt(self.e2(a)) * integral

    def growth_rate(self, a):
        """f = d ln E / d ln a + 5 Omega_m / (2 a^2 E^2 D)."""
        e2 = self.e2(a)
        return -1.5 * self.omega_m * a ** -3 / e2 + 2.5 * self.omega_m / (a * a * e2 * self.growth(a))


def background(c, units, gas_mass, matter_mass):
    """A comoving run's background as SWIFT's Cosmology block states it (snapshots, IC files): the
    [cosmology] section `c`, Omega_b as the gas's share of the matter, h from H0 in the code units `units`."""
    from ..core.units import CM_PER_KM, CM_PER_MPC

    return {"Omega_m": c.Omega_m, "Omega_lambda": c.Omega_Lambda, "Omega_b": c.Omega_m * gas_mass / matter_mass,
            "h": c.H0 / units.time_cgs * CM_PER_MPC / CM_PER_KM / 100.0, "H0": c.H0}


def make_cosmology(cfg, scene):
    """Einstein-de Sitter (Omega_m = 1, the paper's tests) or flat Lambda-CDM when the scene declares
    cosmology, else Static."""
    if "cosmology" not in scene.physics:
        return Static(cfg.time.t_end)
    c = cfg.cosmology
    if c.Omega_Lambda == 0.0 and c.Omega_m == 1.0:
        return EinsteinDeSitter(c.H0, c.a_start, c.a_end, c.max_dlna, c.viscous_hubble_flow)
    return FlatLambdaCDM(c.H0, c.a_start, c.a_end, c.max_dlna, c.viscous_hubble_flow, c.Omega_m, c.Omega_Lambda)
