"""Paper test 4.1: the 1D plane-wave collapse, kinematic (Shapiro et al. 1996, Fig. 1).

A growing-mode plane wave in the growth variable A = a / a_c about the centre x_c = 1/2 of the box
[0, 1): particles at Lagrangian q_i = i/N (one at the centre) follow x = q - A sin(k(q - x_c))/k
exactly from A_i = a_i / a_c = 1/4 to A = 0.975, where the central density is 40 rho_mean.  ASPH evolves
H with the exact dv/dx (so h_x follows 1/rho); SPH uses h ~ rho^-1/3 as in the paper
(`initial.sph_h_exponent`).  The smoothed rho and the pressure force F_p = -grad P / rho
(adiabatic P = P_mean (rho/rho_mean)^gamma, exact values fed to the SPH sums) are compared
with the exact solution.  Gaussian kernel, h = dx at the mean density (eta = 1.5: support 3h).
"""
import numpy as np

from ..analysis import plane_wave as wave
from ..core.config import PER_SIDE, Param, pos_float, pos_int
from .base import InitialState, Scene, require


class PlaneWave1D(Scene):
    name = "plane_wave1d"
    summary = "paper 4.1: kinematic 1D plane-wave collapse to a/a_c = 0.975, ASPH vs SPH vs exact"
    dimension = 1
    kinematic = True
    figure = "plane_wave"
    defaults = {"hydro": {"gamma": 5.0 / 3.0}, "time": {"t_end": 0.975},
                "kernel": {"name": "gaussian", "eta": 1.5}, "output": {"snapshots": 4}}
    initial = {
        "n_per_wavelength": pos_int(60, "particles along one wavelength", high=PER_SIDE[1]),
        "a_i": pos_float(1.0 / 28.0, "initial scale factor", low=1e-6, high=1.0),
        "a_c_over_a_i": Param(float, 4.0, "a_c / a_i: the caustic forms at a = a_c (time is A = a / a_c)",
                              bounds=(1.0, 1e6, True, False)),
        "rho_mean": pos_float(1.0, "mean density"),
        "P_mean": pos_float(1.0, "mean pressure of the adiabatic law"),
        "sph_h_exponent": pos_float(1.0 / 3.0, "SPH h ~ rho^-s (the paper's 1D test: 1/3)", low=0.01,
                                    high=10.0),
        "steps": pos_int(200, "H-evolution steps between outputs", high=10 ** 7),
    }

    def validate(self, cfg):
        require(cfg.time.t_end < 1.0, "time.t_end", "must be below 1: the caustic forms at A = a/a_c = 1")
        require(cfg.time.t_end > self.start_time(cfg), "time.t_end",
                f"must exceed the start A_i = {self.start_time(cfg):.4g}")
        require(cfg.initial.n_per_wavelength >= 8, "initial.n_per_wavelength", "needs at least 8 particles")

    def start_time(self, cfg):
        return 1.0 / cfg.initial.a_c_over_a_i

    def sph_h_exponent(self, cfg):
        return cfg.initial.sph_h_exponent

    def steps_per_output(self, cfg):
        return cfg.initial.steps

    def box(self, cfg):
        return np.zeros(self.dimension), np.ones(self.dimension)

    def lagrangian(self, cfg):
        """Lagrangian lattice over the box: N per wavelength along x (the centre, where the caustic forms,
        included), the same spacing across."""
        n = cfg.initial.n_per_wavelength
        axes = [np.arange(n) / n] + [(np.arange(self.cross(cfg)) + 0.5) / n for _ in range(self.dimension - 1)]
        grids = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    def particle_count(self, cfg):
        return cfg.initial.n_per_wavelength * self.cross(cfg) ** (self.dimension - 1), "initial.n_per_wavelength"

    def cross(self, cfg):
        return 1

    def initial_conditions(self, cfg):
        q = self.lagrangian(cfg)
        n = cfg.initial.n_per_wavelength
        cell = (1.0 / n) ** self.dimension
        mass = np.full(len(q), cfg.initial.rho_mean * cell)
        state = self.kinematics(cfg, np.array([self.start_time(cfg)]))
        return InitialState(pos=state["pos"][0], vel=state["vel"][0], mass=mass,
                            u=state["P"][0] / ((cfg.hydro.gamma - 1) * state["rho"][0]),
                            ids=np.arange(len(q), dtype=np.int64),
                            spacing=(mass / state["rho"][0]) ** (1.0 / self.dimension))

    def kinematics(self, cfg, times):
        """Exact states; the wave's q and x (analysis/plane_wave.py) are measured from the box centre."""
        i = cfg.initial
        q = self.lagrangian(cfg)
        centre = self.centre(cfg)[0]
        qx = q[None, :, 0] - centre
        A = np.asarray(times)[:, None]
        t, n, dim = len(times), len(q), self.dimension
        pos = np.broadcast_to(q, (t, n, dim)).copy()
        pos[..., 0] = centre + wave.positions(qx, A)
        vel = np.zeros((t, n, dim))
        vel[..., 0] = wave.velocity(qx, A)
        vgrad = np.zeros((t, n, dim, dim))
        vgrad[..., 0, 0] = wave.velocity_gradient(qx, A)
        force = np.zeros((t, n, dim))
        force[..., 0] = wave.pressure_force(qx, A, i.rho_mean, i.P_mean, cfg.hydro.gamma)
        rho = wave.density(qx, A, i.rho_mean) * np.ones((t, n))
        return {"pos": pos, "vel": vel, "vgrad": vgrad, "rho": rho, "force": force,
                "P": wave.pressure(qx, A, i.rho_mean, i.P_mean, cfg.hydro.gamma) * np.ones((t, n))}

    def kinematic_metrics(self, cfg, t, run, state, smoothed):
        # the particles at the centre, where the caustic forms
        centre = np.isclose(self.lagrangian(cfg)[:, 0], self.centre(cfg)[0], rtol=0.0, atol=1e-12)
        rho_exact = state["rho"][0]
        out = {"central_density_exact": float(rho_exact[centre].mean())}
        for method, (rho, _) in smoothed.items():
            out[f"central_density_{method}"] = float(rho[centre].mean())
        return out
