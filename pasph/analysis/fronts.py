"""Speed/accuracy fronts: which measured settings are worth running, and `pasph advise`'s choice among them.

A point is one measured run: its `--set` options (`sets`), its cost `wall_s` and its `error` against the
scene's reference (the norm is the scene's, named in the fronts file).  A front is the points that no other
point beats on both (Pareto non-dominated).  Each front point carries its `family`: the same settings
measured at every resolution, from which the error's and the cost's scaling with resolution are fitted,
so that a target beyond the measured points can be reached by extrapolation, labelled as such.

The fronts file (`data/fronts.json`, written by `bench/trade.py`) holds, per scene: `error_norm` (what the
error is), `resolution` (the `--set` key that sets it), `resolution_multiple` (its allowed step) and
`front` (the points).  Nothing here knows about physics.
"""
import json
import math
import os
from dataclasses import dataclass

from ..io.hygiene import not_a_regular_file

FRONTS_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "fronts.json")


class FrontsError(Exception):
    """The fronts file cannot answer: missing, unreadable, or without the scene asked for."""


def pareto_front(points, cost="wall_s", error="error", rtol=1e-3):
    """The non-dominated points (no other point is at most as costly and as wrong, and better in one),
    cheapest first; points without a finite cost and error take no part.  A costlier point must lower the
    error by more than `rtol` relative (0.1%): runs equal but for round-off (a list rebuilt more often,
    grown by a chaotic flow) are not an improvement worth paying for."""
    usable = [p for p in points if _finite(p.get(cost)) and _finite(p.get(error))]
    usable.sort(key=lambda p: (p[cost], p[error]))
    front, best = [], math.inf
    for p in usable:
        if p[error] < best * (1.0 - rtol):
            front.append(p)
            best = p[error]
    return front


def _finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


def interpolate_log(xs, ys, x):
    """y at x by linear interpolation in log x and log y between the sorted points (xs, ys); None outside
    them."""
    if not xs or x < xs[0] or x > xs[-1]:
        return None
    lx, ly = [math.log(v) for v in xs], [math.log(v) for v in ys]
    t = math.log(x)
    for k in range(len(xs) - 1):
        if lx[k] <= t <= lx[k + 1]:
            w = 0.0 if lx[k + 1] == lx[k] else (t - lx[k]) / (lx[k + 1] - lx[k])
            return math.exp(ly[k] + w * (ly[k + 1] - ly[k]))
    return ys[-1]


def error_within(front, budget, cost="wall_s"):
    """The error a front reaches for `budget`: interpolated (log-log) between its points, its best beyond
    its costliest point (a larger budget still runs that setting); None below its cheapest point."""
    xs, ys = [p[cost] for p in front], [p["error"] for p in front]
    if not xs or budget < xs[0]:
        return None
    return ys[-1] if budget >= xs[-1] else interpolate_log(xs, ys, budget)


def _log_grid(lo, hi, samples):
    """`samples` log-spaced values from lo to hi, both ends exact (lo (hi/lo)^1 may round past hi)."""
    return [lo] if lo == hi else [lo * (hi / lo) ** (k / (samples - 1)) for k in range(samples - 1)] + [hi]


def _summary(ratios, lo, hi):
    return {"geometric_mean": math.exp(sum(math.log(v) for v in ratios) / len(ratios)), "min": min(ratios),
            "max": max(ratios), "range": [lo, hi]}


def compare_fronts(a, b, samples=9, cost="wall_s"):
    """How front `a` stands against front `b` (each one method's front, cheapest first), as ratios b / a:
    - error at equal cost, at `samples` log-spaced budgets from where both can afford a point to the
      costliest point of either (error_within: beyond its own front a method keeps its best error);
    - cost at equal error, over the errors both fronts reach; where they reach none in common, the bound
      the measured ends give instead ({"lower_bound"}: a is more accurate everywhere, so b needs more than
      its costliest point to match a's cheapest; {"upper_bound"}: the reverse).
    Each ratio is {"geometric_mean", "min", "max", "range"}; None where a front is empty."""
    if not a or not b:
        return {"error_ratio_at_equal_cost": None, "cost_ratio_at_equal_error": None}
    ca, ea = [p[cost] for p in a], [p["error"] for p in a]
    cb, eb = [p[cost] for p in b], [p["error"] for p in b]
    lo, hi = max(ca[0], cb[0]), max(ca[-1], cb[-1])
    grid = _log_grid(lo, hi, samples)
    at_cost = _summary([error_within(b, x, cost) / error_within(a, x, cost) for x in grid], lo, hi)
    lo, hi = max(ea[-1], eb[-1]), min(ea[0], eb[0])
    if lo <= hi:
        # along the error axis a front runs the other way (cheapest = least accurate): reversed, it is sorted
        at_error = _summary([interpolate_log(eb[::-1], cb[::-1], e) / interpolate_log(ea[::-1], ca[::-1], e)
                             for e in _log_grid(lo, hi, samples)], lo, hi)
    elif ea[0] < eb[-1]:
        at_error = {"lower_bound": cb[-1] / ca[0]}
    else:
        at_error = {"upper_bound": cb[0] / ca[-1]}
    return {"error_ratio_at_equal_cost": at_cost, "cost_ratio_at_equal_error": at_error}


def fit_power(xs, ys):
    """Least-squares exponent s of y ~ x^s (log-log); None with fewer than two distinct x."""
    pairs = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0]
    if len({x for x, _ in pairs}) < 2:
        return None
    mx = sum(x for x, _ in pairs) / len(pairs)
    my = sum(y for _, y in pairs) / len(pairs)
    return sum((x - mx) * (y - my) for x, y in pairs) / sum((x - mx) ** 2 for x, _ in pairs)


@dataclass
class Scaling:
    """A family's measured scaling with resolution n: error ~ n^-rate, cost ~ n^cost_exponent, anchored
    at its finest measured level (n_ref, error_ref, wall_ref)."""
    rate: float
    cost_exponent: float
    n_ref: int
    error_ref: float
    wall_ref: float
    levels: list

    def error(self, n):
        return self.error_ref * (n / self.n_ref) ** -self.rate

    def wall(self, n):
        return self.wall_ref * (n / self.n_ref) ** self.cost_exponent


def family_scaling(family):
    """The Scaling of a front point's family, or None where it cannot extrapolate: fewer than two levels,
    or an error that does not fall with resolution (rate <= 0), or a cost that does not rise.  The rate is
    fitted to every level; the cost exponent to the two finest, where fixed costs (start-up, output) weigh
    least: fitted to all it would understate what more resolution costs."""
    order = sorted(range(len(family["resolution"])), key=lambda i: family["resolution"][i])
    n, err, wall = ([family[key][i] for i in order] for key in ("resolution", "error", "wall_s"))
    slope, cost = fit_power(n, err), fit_power(n[-2:], wall[-2:])
    if slope is None or cost is None or slope >= 0 or cost <= 0:
        return None
    return Scaling(-slope, cost, n[-1], err[-1], wall[-1], n)


@dataclass
class Advice:
    """What to run: the `--set` options, the expected cost and error, and how they were obtained
    (`extrapolated`: None for a measured point, else the Scaling assumed)."""
    sets: list
    wall_s: float
    error: float
    point: dict
    extrapolated: Scaling | None = None


def scene_fronts(fronts, scene):
    """The fronts entry of `scene`, or FrontsError naming the scenes that have one."""
    entry = fronts.get("scenes", {}).get(scene)
    if not entry or not entry.get("front"):
        have = ", ".join(sorted(fronts.get("scenes", {}))) or "none"
        raise FrontsError(f"no measured fronts for {scene} (fronts exist for: {have}; `make bench-trade` "
                          "measures them)")
    return entry


def load_fronts(path=FRONTS_PATH):
    """The fronts file as a dict; FrontsError with one line if it is missing, not a regular file or not
    fronts JSON."""
    problem = not_a_regular_file(path)
    if problem is not None:
        raise FrontsError(f"cannot read the fronts file {path}: {problem}")
    try:
        with open(path) as fh:
            data = json.load(fh)
    except OSError as exc:
        raise FrontsError(f"cannot read the fronts file {path}: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FrontsError(f"{path} is not a fronts file (invalid JSON: {exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("scenes"), dict):
        raise FrontsError(f"{path} is not a fronts file (no 'scenes' table)")
    return data


def with_resolution(sets, key, n):
    """`sets` with the resolution option `key` set to n (replaced in place where present, else appended)."""
    new = f"{key}={n}"
    out = [new if s.startswith(f"{key}=") else s for s in sets]
    return out if new in out else out + [new]


def _round(n, multiple, up):
    """n rounded up (or down) to a multiple of `multiple`; a value within round-off of one is that one."""
    m = max(int(multiple), 1)
    k = n / m
    if abs(k - round(k)) <= 1e-6 * k:
        k = round(k)
    return max(math.ceil(k) if up else math.floor(k), 1) * m


def advise_target(entry, target):
    """The cheapest front point with error <= target; else the cheapest extrapolation along a front
    point's resolution scaling that reaches it (None when no family converges)."""
    meeting = [p for p in entry["front"] if p["error"] <= target]
    if meeting:
        p = min(meeting, key=lambda q: q["wall_s"])
        return Advice(p["sets"], p["wall_s"], p["error"], p)
    options = []
    for p in entry["front"]:
        s = family_scaling(p["family"]) if p.get("family") else None
        if s is None:
            continue
        n = _round(s.n_ref * (s.error_ref / target) ** (1.0 / s.rate), entry.get("resolution_multiple", 1), up=True)
        options.append(Advice(with_resolution(p["sets"], entry["resolution"], n), s.wall(n), s.error(n), p, s))
    return min(options, key=lambda a: a.wall_s) if options else None


def advise_budget(entry, budget):
    """The most accurate front point costing <= budget; with a budget above every measured front point,
    the extrapolation along a front point's scaling that fills it, where that is predicted to be more
    accurate.  None when even the cheapest point costs more."""
    front = entry["front"]
    fits = [p for p in front if p["wall_s"] <= budget]
    if not fits:
        return None
    best = min(fits, key=lambda q: q["error"])
    advice = Advice(best["sets"], best["wall_s"], best["error"], best)
    if len(fits) < len(front):
        return advice
    for p in front:
        s = family_scaling(p["family"]) if p.get("family") else None
        if s is None:
            continue
        n = _round(s.n_ref * (budget / s.wall_ref) ** (1.0 / s.cost_exponent), entry.get("resolution_multiple", 1),
                   up=False)
        if n > s.n_ref and s.error(n) < advice.error:
            advice = Advice(with_resolution(p["sets"], entry["resolution"], n), s.wall(n), s.error(n), p, s)
    return advice
