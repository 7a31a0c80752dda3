"""The flat Lambda-CDM clock (issue 25, item 2) against independent codes: H(a) and t(a) against astropy's
FlatLambdaCDM (no radiation), the growing mode D(a) against colossus's growth factor; its drift and rate
integrals against quadrature; the Einstein-de Sitter limit; f(a) against d ln D / d ln a."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from pasph.physics.cosmology import EinsteinDeSitter, FlatLambdaCDM

astropy_cosmology = pytest.importorskip("astropy.cosmology")
colossus = pytest.importorskip("colossus.cosmology.cosmology")

H0_KMS = 70.0
SECONDS_PER_GYR = 3.15576e16
A_VALUES = np.array([0.02, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0])


@pytest.mark.parametrize("omega_m", [0.3, 0.05, 0.9])
def test_hubble_rate_and_age_match_astropy(omega_m):
    ours = FlatLambdaCDM(1.0, 0.02, 1.0, 0.01, True, omega_m, 1.0 - omega_m)    # code units: H0 = 1
    theirs = astropy_cosmology.FlatLambdaCDM(H0=H0_KMS, Om0=omega_m, Tcmb0=0.0)
    hubble_time_gyr = 977.792221 / H0_KMS              # 1 / H0 in Gyr for H0 in km/s/Mpc
    for a in A_VALUES:
        z = 1.0 / a - 1.0
        t = ours.t_of_a(a)
        assert ours.a(t) == pytest.approx(a, rel=1e-13)
        assert ours.hubble(t) == pytest.approx(theirs.efunc(z), rel=1e-10)
        assert t * hubble_time_gyr == pytest.approx(theirs.age(z).to("Gyr").value, rel=1e-6)


@pytest.mark.parametrize("omega_m", [0.3, 0.05, 0.9])
def test_growth_factor_matches_colossus(omega_m):
    ours = FlatLambdaCDM(1.0, 0.02, 1.0, 0.01, True, omega_m, 1.0 - omega_m)
    theirs = colossus.setCosmology(f"flat{omega_m}", flat=True, H0=H0_KMS, Om0=omega_m, Ob0=0.01 * omega_m,
                                   sigma8=0.8, ns=0.96, relspecies=False, persistence="")
    for a in A_VALUES:
        # colossus normalises D(z = 0) = 1; the ratio D(a) / D(1) is what a run's modes grow by
        assert ours.growth(a) / ours.growth(1.0) == pytest.approx(theirs.growthFactor(1.0 / a - 1.0), rel=1e-4)
    assert ours.growth(1e-4) == pytest.approx(1e-4, rel=1e-3)          # D -> a in the matter era


def test_growth_rate_is_the_log_derivative_of_the_growth():
    ours = FlatLambdaCDM(1.0, 0.02, 1.0, 0.01, True, 0.3, 0.7)
    for a in (0.1, 0.5, 1.0):
        step = 1e-4
        slope = (math.log(ours.growth(a * math.exp(step))) - math.log(ours.growth(a * math.exp(-step)))) / (2 * step)
        assert ours.growth_rate(a) == pytest.approx(slope, rel=1e-7)
        assert ours.growth_rate(a) == pytest.approx((0.3 / a ** 3 / (0.3 / a ** 3 + 0.7)) ** 0.55, rel=0.01)


def test_drift_and_rate_integrals_over_a_step():
    ours = FlatLambdaCDM(1.0, 0.02, 1.0, 0.01, True, 0.3, 0.7)
    for a in (0.03, 0.3, 0.9):
        t = ours.t_of_a(a)
        dt = 0.01 / ours.hubble(t)                        # the largest step max_dlna allows
        exact2, _ = quad(lambda s: ours.a(s) ** -2, t, t + dt, epsabs=0.0, epsrel=1e-13)
        exact1, _ = quad(lambda s: ours.a(s) ** -1, t, t + dt, epsabs=0.0, epsrel=1e-13)
        assert ours.drift(t, dt) == pytest.approx(exact2, rel=1e-12)
        assert ours.rate_dt(t, dt) == pytest.approx(exact1, rel=1e-12)


def test_nearly_einstein_de_sitter_approaches_it():
    eds = EinsteinDeSitter(1.0, 0.02, 1.0, 0.01)
    near = FlatLambdaCDM(1.0, 0.02, 1.0, 0.01, True, 1.0 - 1e-9, 1e-9)
    for a in (0.05, 0.5, 1.0):
        t = eds.t_of_a(a)
        assert near.t_of_a(a) == pytest.approx(t, rel=1e-8)
        assert near.hubble(t) == pytest.approx(eds.hubble(t), rel=1e-8)
        assert near.growth(a) == pytest.approx(a, rel=1e-8)
        assert near.drift(t, 0.01 * t) == pytest.approx(eds.drift(t, 0.01 * t), rel=1e-8)
