"""The [smoothing] section: standard SPH (scalar h) or ASPH (tensor H).

Both expose the same steps to the driver: the search support of every slot,
the density pass, the prediction of h/H over a drift, and the end-of-step
update.  SPH iterates h to rho h^D = m eta_k^D.  ASPH evolves the metric
M = G^T G = H^-2 with the velocity gradient L over each step,
M -> F^-T M F^-1 with F the Cayley (Crank–Nicolson) deformation over dt,
which is second order, keeps M symmetric positive definite, and includes the
rotation of the axes (it is the method note's G form with its Omega term);
then optionally corrects H toward the ideal H of its neighbours, and clamps
the axes (the limiter).
"""
import math

import numpy as np

from ..core.fields import dataset
from ..core.config import ConfigError
from ..kernels.hydro import PairList, aniso_density, density_h, h_solve, metric_squares
from ..kernels.rows import every_row, row_chunks, run_chunks
from ..kernels.sph_kernel import KAPPA
from ..kernels.tensors import (SHAPE_KINDS, advect_metric, axis_extremes, blend_to_shape, finish_metrics,
                               ideal_correction, mirror_response, moment_buffers, neighbour_mean, newton_shape,
                               real_shape, response_buffer, set_from_metric, shape_calibration, shape_moment,
                               shape_response, start_metrics)


class Limiter:
    """Bounds on the axes of H: h_min <= h_k <= h_max and h_k >= min_axis_ratio * max_k h_k.
    `actions` counts the particle-steps at which it changed H."""

    def __init__(self, h_min, h_max, min_axis_ratio):
        self.h_min = h_min
        self.h_max = h_max
        self.min_axis_ratio = min_axis_ratio
        self.actions = 0


class SPHSmoothing:
    """Scalar h from the density: rho_i h_i^D = m_i eta_k^D, solved by safeguarded Newton."""
    method = "sph"
    MAX_ROUNDS = 40     # list rebuilds one density pass may ask for (h grows 1.3x per round)
    density_changes = ("h",)      # the ghost fields of the smoothing that the density pass sets

    def __init__(self, cfg, dim, kid, h_max):
        self.dim = dim
        self.kid = kid
        self.kappa = float(KAPPA[kid])
        self.eta_k = 2.0 * cfg.kernel.eta / self.kappa
        sm = cfg.smoothing
        self.tol = sm.h_tolerance
        self.max_iter = sm.max_iterations
        self.h_min = sm.h_min
        self.h_max = h_max
        self.iterations = 0
        self.limiter = Limiter(self.h_min, self.h_max, 0.0)

    def initialise(self, p):
        """h is set by the first density pass."""

    def tensor_datasets(self, p, n):
        """The datasets of H = h I, G = I / h and det G = h^-D of slots [0, n), for snapshots and diagnostics
        (SPH carries only h)."""
        eye = np.eye(self.dim)
        return {dataset("H"): p.h[:n, None, None] * eye, dataset("G"): eye / p.h[:n, None, None],
                dataset("det_g"): p.h[:n] ** -self.dim}

    def support(self, p, n):
        """Search radius of slots [0, n): kappa h."""
        return self.kappa * p.h[:n]

    def smallest_h(self, p, n):
        """h in support-2h units for the Courant condition."""
        return 0.5 * self.kappa * p.h[:n]

    def density(self, view, clock):
        """Density and h of the local particles (block steps: of the active ones; `clock` is ASPH's); rebuilds
        the list while some h outgrows it."""
        p, nlist, comm = view.p, view.nlist, view.comm
        box3, per3 = view.geometry3
        for _round in range(self.MAX_ROUNDS):
            n = p.n_local
            outside = np.zeros(n, dtype=np.int8)
            usable = nlist.usable
            active = every_row(view.active_rows(), n)    # again after a build: it may have migrated particles
            chunks = row_chunks(nlist.offsets, n, view.threads, active)
            results = [None] * len(chunks)
            pairs = PairList(nlist.offsets, nlist.neighbours)
            solve = h_solve(self.eta_k, self.tol, self.max_iter, self.h_min, self.h_max)

            def chunk(c):
                results[c] = density_h(p.pos, p.mass, p.h, p.rho, n, pairs, usable, self.dim, box3, per3, self.kid,
                                       solve, outside, *chunks[c], active)

            run_chunks(chunk, len(chunks))
            n_out = sum(r[0] for r in results)
            iters = max(r[1] for r in results)
            self.iterations = max(self.iterations, iters)
            if comm.sum(n_out) == 0:
                return
            p.h[:n][outside == 1] *= 1.3        # their root lies beyond the list: search further
            nlist.build(p, view.geometry, view.boundaries, comm)
        raise ConfigError("smoothing.h_max", f"h did not settle after {self.MAX_ROUNDS} neighbour searches "
                                             "(a particle without neighbours?): set smoothing.h_max")

    # the integrator's three stages of a particle's step (core/integrator.py); rows None: every local slot
    def begin_steps(self, p, rows):
        """Nothing: h keeps no state from a step's start."""

    def predict(self, p, dt, elapsed):
        """First guess of h after a drift of dt: h ~ rho^(-1/D) and d rho/dt = -rho div v give
        dh/dt = +(h/D) div v (expansion grows h)."""
        n = p.n_local
        p.h[:n] *= np.exp(p.divv[:n] * dt / self.dim)

    def finish(self, p, rows, dt):
        """Nothing: h is already consistent with the density."""

    def corrections_due(self, p):
        """Whether a local particle's correction falls due at the top step's end: SPH has none."""
        return False


IDEAL_MODES = {"evolve": 0.0, "ideal": 0.5}   # ideal: a half step of the fixed-point iteration per step


class ASPHSmoothing(SPHSmoothing):
    """Tensor H evolved with the flow, optionally corrected toward the ideal H, then limited."""
    method = "asph"
    density_changes = ()          # H and its axes change at a step's ends only

    def __init__(self, cfg, dim, kid, h_max):
        super().__init__(cfg, dim, kid, h_max)
        sm = cfg.smoothing
        self.mode = sm.h_evolution
        self.ideal_weight = IDEAL_MODES.get(self.mode, sm.ideal_weight)     # per step
        self.ideal_every = sm.ideal_every if self.mode == "evolve_correct" else 1
        self.correcting = self.ideal_weight > 0      # whether this step ends with the ideal-H correction
        self.corrected_gradient = sm.velocity_gradient == "corrected"
        self.limiter = Limiter(sm.h_min, h_max, sm.min_axis_ratio)
        self.due = None              # block steps: which of the active slots are corrected at this step's end
        # the ideal H's shape: the original normalised-moment step (ideal_correction), or a shape
        # estimate per particle (smoothing.ideal_shape), optionally averaged over its neighbours
        self.shape_estimate = self.ideal_weight > 0 and sm.ideal_shape != "normalised_moment"
        self.shape_average = sm.ideal_average == "neighbours" and self.shape_estimate
        self.shape_kinds = []           # (kind, calibration): the estimator, then a vortical one
        self.round_in_shear = False     # vortical_shape = round: the vortical shape is a circle
        if self.shape_estimate:
            blend = sm.vortical_shape not in ("same", sm.ideal_shape) and dim > 1     # 1D has no vorticity
            self.round_in_shear = blend and sm.vortical_shape == "round"
            kinds = [sm.ideal_shape] + ([sm.vortical_shape] if blend and not self.round_in_shear else [])
            self.shape_kinds = [(SHAPE_KINDS[k], shape_calibration(SHAPE_KINDS[k], dim, kid, self.eta_k))
                                for k in kinds]

    def initialise(self, p, shape=None):
        """Start from H = h S, h from the SPH density iteration and S the scene's initial shape
        (symmetric positive definite, scaled here to det S = 1), or S = I (isotropic)."""
        n = p.n_local
        if shape is None:
            metric = (p.h[:n] ** -2.0)[:, None, None] * np.eye(self.dim)
        else:
            unit = shape / np.linalg.det(shape)[:, None, None] ** (1.0 / self.dim)
            inverse = np.linalg.inv(unit)
            metric = (p.h[:n] ** -2.0)[:, None, None] * (inverse @ inverse)
        self.set_metric(p, metric, limit=False)

    def tensor_datasets(self, p, n):
        """None: H is the state already, and snapshots write it as it is."""
        return {}

    def axis_extremes(self, p, n):
        """Smallest and largest axes of slots [0, n): kept by `set_metric` and copied to ghosts with H."""
        return p.h_lo[:n], p.h_hi[:n]

    def refresh_axes(self, p):
        """The axes of the local particles from H as it stands (a restart reads H, not its axes)."""
        axis_extremes(p.H, p.n_local, self.dim, p.h_lo, p.h_hi)

    def support(self, p, n):
        """Search radius: kappa times the largest axis of H."""
        return self.kappa * self.axis_extremes(p, n)[1]

    def smallest_h(self, p, n):
        return 0.5 * self.kappa * self.axis_extremes(p, n)[0]

    def velocity_gradient(self, p, n, rows=None):
        """L of the local particles (`rows`: of those slots, in order): the SPH estimate, or linearly
        corrected L C^-1 (each particle's own solve: a subset has the bits it has in the whole)."""
        sel = slice(0, n) if rows is None else rows
        if not self.corrected_gradient:
            return p.vgrad[sel]
        c = p.vcorr[sel]
        ok = np.abs(np.linalg.det(c)) > 1e-6
        out = p.vgrad[sel].copy()
        out[ok] = np.swapaxes(np.linalg.solve(np.swapaxes(c[ok], 1, 2), np.swapaxes(out[ok], 1, 2)), 1, 2)
        return out

    def density(self, view, clock):
        """Density (and the neighbours' moment or the shape estimate, where the ideal-H correction falls at the
        end of this step) of the local particles; block steps: of the active ones.  `clock` (the integrator's
        `PassClock`) says where the pass falls in the correction schedule."""
        p = view.p
        box3, per3 = view.geometry3
        rows = view.active_rows()
        if rows is None:
            # the correction comes every `ideal_every` steps, by the step count (a restart keeps the schedule)
            self.correcting = self.ideal_weight > 0 and (clock.step + 1) % self.ideal_every == 0
        else:
            self.due, self.correcting = self.block_corrections(p, rows, clock)    # the shape estimate is collective
        want_moment = self.correcting and not self.shape_estimate      # the original step reads the pass's moment
        rows = every_row(rows, p.n_local)
        chunks = row_chunks(view.nlist.offsets, p.n_local, view.threads, rows)
        pairs = PairList(view.nlist.offsets, view.nlist.neighbours)
        run_chunks(lambda c: aniso_density(p.pos, p.mass, p.G, p.det_g, p.rho, p.moment, p.n_local, pairs, self.dim,
                                           box3, per3, self.kid, want_moment, *chunks[c], rows), len(chunks))
        if self.shape_estimate and self.correcting:
            self.shape_targets(view)

    def block_corrections(self, p, rows, clock):
        """Block steps: the active slots whose ideal-H correction falls at the end of this step.  Corrections
        come at the ticks that are multiples of `ideal_every` times the shortest active step (every
        `ideal_every`-th step of the deepest bin; a particle on a step at least that long, at each of its
        ends) and, at the top step's end, to the particles `ideal_every` of whose own steps have gone
        uncorrected (a top step of one or two bins: every `ideal_every`-th, as on the global step); each is
        weighted by the steps it stands for, the count kept across top steps and in snapshots
        (`UncorrectedSteps`).  The shape estimate is computed once per correction tick, as the global scheme
        computes it once per `ideal_every` steps.  Returns (a mask over `rows`, whether any rank corrects: the
        integrator's `plan` knows, from the shortest step ending now and the counts)."""
        if self.ideal_weight > 0 and clock.tick % (self.ideal_every * clock.stride_step) == 0:
            return np.ones(len(rows), dtype=bool), True       # every rank's active rows (some rank has some)
        if self.ideal_weight > 0 and clock.tick == clock.top_end:
            return p.uncorrected[rows] + 1 >= self.ideal_every, clock.due_at_top_end
        return np.zeros(len(rows), dtype=bool), False

    def corrections_due(self, p):
        """Block steps: whether a local particle has gone `ideal_every` own steps without the ideal-H correction
        (it comes at the top step's end, `block_corrections`)."""
        n = p.n_local
        return self.ideal_weight > 0 and "uncorrected" in p.arrays and bool(np.any(p.uncorrected[:n] + 1 >=
                                                                                   self.ideal_every))

    def shape_targets(self, view):
        """`self.shape_target` of the local particles, the log of each one's unit-determinant ideal H,
        from the moment of `smoothing.ideal_shape`: real_moment's calibrated estimate, or the
        normalised-frame kinds' Newton step on y = dev ln P with y's response A to H (on the traceless
        basis).  With `smoothing.ideal_average = "neighbours"` the response is first averaged over the
        neighbours (a single particle's is noisy on a disordered arrangement, of either sign), and then
        the estimates are.  With `smoothing.vortical_shape` the shape is blended by the vorticity fraction
        (`vorticity_fraction`) toward a circle (round) or toward a second estimator's shape.  The arrays
        live from here to `finish` (no particle moves between)."""
        n = view.p.n_local
        targets = [self.shape_of_kind(view, kind, calibration) for kind, calibration in self.shape_kinds]
        if len(targets) == 1 and not self.round_in_shear:
            self.shape_target = targets[0]
        else:
            p = view.p
            f = vorticity_fraction(self.velocity_gradient(p, n), 1e-4 * p.cs[:n] / p.h[:n])[:, None, None]
            vortical = targets[1] if len(targets) > 1 else 0.0      # round: the log shape of a circle
            self.shape_target = (1.0 - f) * targets[0] + f * vortical

    def shape_of_kind(self, view, kind, calibration):
        """The log unit-determinant ideal H of the local particles from the estimator `kind`."""
        p, nlist = view.p, view.nlist
        box3, per3 = view.geometry3
        n, total, dim = p.n_local, p.n_total, self.dim
        moment, quartic = moment_buffers(kind, n, dim)
        inside = np.empty(len(nlist.neighbours), dtype=np.bool_)
        chunks = row_chunks(nlist.offsets, n, view.threads)
        run_chunks(lambda c: shape_moment(p.pos, p.G, n, nlist.offsets, nlist.neighbours, dim, box3, per3, self.kid,
                                          kind, moment, quartic, inside, *chunks[c]), len(chunks))
        target = np.zeros((total, dim, dim))        # ghost slots too, for the neighbour means
        if kind == SHAPE_KINDS["real_moment"]:
            real_shape(moment, n, dim, *calibration, target)
        else:
            response = response_buffer(total, dim)
            shape_response(moment, quartic, n, dim, target, response)
            if self.shape_average:
                self.neighbour_mean(view, response, inside, mirror_response)
            newton_shape(p.G, target, response, n, dim, target)
        if self.shape_average:
            self.neighbour_mean(view, target, inside)
        return target[:n]

    def neighbour_mean(self, view, field, inside, mirror=None):
        """Replace the local rows of `field` (one per slot, ghosts included) by their means over each
        particle's neighbours inside its support (`inside`, per list entry, from the moment pass).
        The ghosts' rows are refreshed first by the driver's ghost refresh, the field lent to the
        particle store for it: a D x D tensor is mapped to wall mirrors by the refresh, any other field
        (the response A) is copied and then mapped by `mirror`."""
        p, nlist = view.p, view.nlist
        n, total = p.n_local, p.n_total
        p.arrays["_shape_estimate"] = field
        try:
            view.refresh(["_shape_estimate"], mirrored=mirror is None)
        finally:
            del p.arrays["_shape_estimate"]
        if mirror is not None and total > n:
            mirror(field[n:total], p.ghost_sign[n:total])
        flat = field[:total].reshape(total, int(np.prod(field.shape[1:])))
        mean = np.empty((n, flat.shape[1]))
        chunks = row_chunks(nlist.offsets, n, view.threads)
        run_chunks(lambda c: neighbour_mean(flat, n, nlist.offsets, nlist.neighbours, inside, mean, *chunks[c]),
                   len(chunks))
        field[:n] = mean.reshape((n,) + field.shape[1:])

    def advect(self, metric, vgrad, dt):
        """M advected with constant L over dt: one step for all rows, or one per row (block steps)."""
        out = np.empty_like(metric)
        dts = np.broadcast_to(np.asarray(dt, dtype=np.float64), (len(metric),))
        advect_metric(np.ascontiguousarray(metric), np.ascontiguousarray(vgrad), len(metric), self.dim,
                      np.ascontiguousarray(dts), out)
        return out

    def begin_steps(self, p, rows):
        """The metric M0 = G^2 and velocity gradient L0 at the start of the steps of slots `rows` (None:
        every local one; `ideal` mode, where H does not follow the flow: M0 only)."""
        n = p.n_local
        if rows is None:
            metric_squares(p.G, n, self.dim, p.M0)
            if self.mode != "ideal":
                p.L0[:n] = self.velocity_gradient(p, n)
            return
        start_metrics(p.G, rows, self.dim, p.M0)
        p.L0[rows] = self.velocity_gradient(p, n, rows)

    def predict(self, p, dt, elapsed):
        """H of every local particle at the end of a substep: its step's starting metric advected with the
        starting L over `elapsed` (the time since its step began: one number on global steps, per particle
        on block steps; the end-of-step update replaces it).  In `ideal` mode H does not follow the flow: it
        stays until the end-of-step correction."""
        if self.mode == "ideal":
            return
        n = p.n_local
        self.set_metric(p, self.advect(p.M0[:n], p.L0[:n], elapsed), limit=False)

    def finish(self, p, rows, dt):
        """The end of the steps of slots `rows` (None: every local one), their own steps dt: M over the step
        with L at its start and end (half each), the ideal-H correction of those due, then the limiter."""
        if rows is None:
            self.finish_all(p, dt)
        else:
            self.finish_rows(p, rows, dt)

    def finish_all(self, p, dt):
        """`finish` of every local slot: the correction every `ideal_every` steps, by the weight of that
        many steps (`density`)."""
        n = p.n_local
        if self.mode != "ideal":
            metric = self.advect(self.advect(p.M0[:n], p.L0[:n], 0.5 * dt),
                                 self.velocity_gradient(p, n), 0.5 * dt)
            self.set_metric(p, metric, limit=not self.correcting)
        if self.correcting:
            weight = self.ideal_weight
            if self.ideal_every > 1:
                weight = 1.0 - (1.0 - weight) ** self.ideal_every
            metric = np.empty((n, self.dim, self.dim))
            if self.shape_estimate:
                blend_to_shape(p.H, self.shape_target, p.mass, p.rho, n, self.dim, self.eta_k, weight, metric)
            else:
                ideal_correction(p.H, p.moment, p.mass, p.rho, n, self.dim, self.eta_k, weight, metric)
            self.set_metric(p, metric, limit=True)

    def finish_rows(self, p, rows, dt):
        """`finish` of the slots `rows` on block steps: the ideal-H correction of those due
        (`block_corrections`), each by the weight of the steps it stands for."""
        due = self.due
        if self.mode != "ideal" and len(rows):
            lim = self.limiter
            lim.actions += finish_metrics(p.M0, p.L0, self.velocity_gradient(p, p.n_local, rows), rows, 0.5 * dt, due,
                                          self.dim, lim.h_min, lim.h_max, lim.min_axis_ratio, p.H, p.G, p.det_g, p.h,
                                          p.h_lo, p.h_hi)
        corrected = rows[due]
        counts = p.uncorrected[corrected] + 1
        for count in np.unique(counts):
            group = corrected[counts == count]
            weight = 1.0 - (1.0 - self.ideal_weight) ** int(count)
            metric = np.empty((len(group), self.dim, self.dim))
            hten, mass, rho = p.H[group], p.mass[group], p.rho[group]
            if self.shape_estimate:
                blend_to_shape(hten, np.ascontiguousarray(self.shape_target[group]), mass, rho, len(group), self.dim,
                               self.eta_k, weight, metric)
            else:
                ideal_correction(hten, p.moment[group], mass, rho, len(group), self.dim, self.eta_k, weight, metric)
            self.set_metric_rows(p, group, metric, limit=True)
        p.uncorrected[rows] += 1
        p.uncorrected[corrected] = 0

    def set_metric_rows(self, p, rows, metric, limit):
        """`set_metric` for the slots `rows` only."""
        k, dim = len(rows), self.dim
        if not k:
            return
        hten, gten, det_g = np.empty((k, dim, dim)), np.empty((k, dim, dim)), np.empty(k)
        h, h_lo, h_hi = np.empty(k), np.empty(k), np.empty(k)
        lim = self.limiter
        lim.actions += set_from_metric(np.ascontiguousarray(metric), k, dim, lim.h_min, lim.h_max, lim.min_axis_ratio,
                                       limit, hten, gten, det_g, h, h_lo, h_hi)
        p.H[rows], p.G[rows], p.det_g[rows], p.h[rows], p.h_lo[rows], p.h_hi[rows] = hten, gten, det_g, h, h_lo, h_hi

    def set_metric(self, p, metric, limit):
        """H, G, det G and h of the local particles from the metric M = G^2."""
        lim = self.limiter
        changed = set_from_metric(np.ascontiguousarray(metric), p.n_local, self.dim, lim.h_min, lim.h_max,
                                  lim.min_axis_ratio, limit, p.H, p.G, p.det_g, p.h, p.h_lo, p.h_hi)
        lim.actions += changed


CONVERGING_WEIGHT = 5.0     # how much more a converging flow's div v counts against its vorticity


def vorticity_fraction(vgrad, floor):
    """f = |w| / (|w| + c |div v| + floor), c = 1 where the flow expands and CONVERGING_WEIGHT where it
    converges (|w| the vorticity's magnitude; `floor` per particle, Balsara's 1e-4 c / h, keeps a flow at
    rest at f = 0 instead of a ratio of round-off that differs between rank counts): about 1 in shear
    and rotation, where neighbours are replaced as the flow shears, small in compression (a collapse, a
    shock's approach), where the evolved H holds the arrangement's real deformation."""
    spin = 0.5 * (vgrad - np.swapaxes(vgrad, 1, 2))
    vort = np.sqrt(2.0 * (spin * spin).sum(axis=(1, 2)))
    div = np.trace(vgrad, axis1=1, axis2=2)
    denom = vort + np.where(div < 0.0, -CONVERGING_WEIGHT * div, div) + floor
    return np.where(denom > 0.0, vort / np.where(denom > 0.0, denom, 1.0), 0.0)


def make_smoothing(cfg, dim, kid, periodic, box):
    """The run's smoothing scheme, its largest h smoothing.h_max or less: at most 0.45 of a periodic side
    over the list's reach kappa (1 + skin), so that a particle never meets its own periodic image."""
    h_max = cfg.smoothing.h_max or math.inf
    for d in range(dim):
        if periodic[d]:
            h_max = min(h_max, 0.45 * box[d] / (float(KAPPA[kid]) * (1.0 + cfg.neighbours.skin)))
    return {"sph": SPHSmoothing, "asph": ASPHSmoothing}[cfg.smoothing.method](cfg, dim, kid, h_max)
