"""The dark matter of a pasph IC file (SWIFT's convention: `pasph ics cosmo3d`) evolved by JaxPM, an
independent PM code (run in its own venv by bench/independent_check.py): positions to jaxpm's mesh units
(it paints one particle per cell, so each particle goes in as COPIES^3 coincident copies, which feel the
same force and move together: its mesh is then COPIES x n per side for n^3 particles, COPIES = 2 as pasph's
cosmo3d mesh), peculiar velocities v to its momentum p = a v / (H0 cell), the run's flat Lambda-CDM as a
jax_cosmo Cosmology (no radiation, as pasph), integrated to a = 1 by its odeint (rtol = atol = 1e-5).
Writes the final positions (Mpc, comoving, one per particle) to OUT.npz.  Usage: jaxpm_run.py ICS OUT
[COPIES]."""
import sys

import h5py
import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import jax_cosmo as jc  # noqa: E402
from jax.experimental.ode import odeint  # noqa: E402
from jaxpm.pm import make_ode_fn  # noqa: E402


def main(ics, out, copies=2):
    with h5py.File(ics) as fh:
        a0 = float(np.ravel(fh["Header"].attrs["Scale-factor"])[0])
        box = float(np.ravel(fh["Header"].attrs["BoxSize"])[0])
        c = {k: float(np.ravel(fh["Cosmology"].attrs[k])[0]) for k in ("Omega_m", "Omega_b", "h")}
        pos = fh["PartType1/Coordinates"][:]
        vel = fh["PartType1/Velocities"][:]
    n = round(len(pos) ** (1.0 / 3.0))
    assert n ** 3 == len(pos), "jaxpm paints one particle per mesh cell: the dark matter must be n^3"
    mesh = copies * n
    cell = box / mesh
    pos, vel = np.repeat(pos, copies ** 3, axis=0), np.repeat(vel, copies ** 3, axis=0)
    h0 = 100.0 * c["h"]                                   # km/s/Mpc: the file's units are Mpc and km/s
    cosmo = jc.Cosmology(Omega_c=c["Omega_m"] - c["Omega_b"], Omega_b=c["Omega_b"], h=c["h"], n_s=0.965,
                         sigma8=0.8, Omega_k=0.0, w0=-1.0, wa=0.0)
    state = [jnp.asarray(pos / cell), jnp.asarray(a0 * vel / (h0 * cell))]
    result = odeint(make_ode_fn([mesh] * 3), state, jnp.array([a0, 1.0]), cosmo, rtol=1e-5, atol=1e-5)
    final = np.mod(np.asarray(result[0][-1]) * cell, box)[:: copies ** 3]
    np.savez(out, positions=final, box=box, mesh=mesh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(v) for v in sys.argv[3:]))
