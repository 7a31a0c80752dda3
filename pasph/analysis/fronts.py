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


# One timing's noise on the shared machine that measures the fronts: six settings timed twice, an hour apart,
# differed by 2-18%, and one by 47% as the load changed (bench/advise_beyond.json, docs/performance.md).
WALL_NOISE = 0.25


def _power(y, ratio, exponent):
    """y ratio^exponent in log space, capped below float overflow (a damaged fronts file's exponents)."""
    return y * math.exp(min(exponent * math.log(ratio), 700.0))


def local_exponents(xs, ys):
    """The exponent of y ~ x^s between each pair of consecutive x (sorted)."""
    return [math.log(ys[k + 1] / ys[k]) / math.log(xs[k + 1] / xs[k]) for k in range(len(xs) - 1)]


# Roache's factor of safety for a convergence study of three or more levels (the grid convergence index,
# J. Fluids Eng. 116, 405, 1994): the measured exponents are widened by it, beyond the levels they came from.
SAFETY = 1.25


@dataclass
class Scaling:
    """A family's measured scaling with resolution n: error ~ n^-rate, cost ~ n^cost_exponent, anchored
    at its finest measured level (n_ref, error_ref, wall_ref), and the range of each exponent that the
    extrapolation's uncertainty is stated from (`family_scaling`)."""
    rate: float
    cost_exponent: float
    n_ref: int
    error_ref: float
    wall_ref: float
    levels: list
    rate_range: tuple = None
    cost_range: tuple = None

    def error(self, n, rate=None):
        return _power(self.error_ref, n / self.n_ref, -(self.rate if rate is None else rate))

    def wall(self, n, exponent=None):
        return _power(self.wall_ref, n / self.n_ref, self.cost_exponent if exponent is None else exponent)

    def error_range(self, n):
        """(smallest, largest) error at n over the rate range: the largest at the lowest rate."""
        return self.error(n, self.rate_range[1]), self.error(n, self.rate_range[0])

    def wall_range(self, n):
        """(shortest, longest) wall time at n over the cost range, widened by one timing's noise."""
        return (self.wall(n, self.cost_range[0]) * (1 - WALL_NOISE),
                self.wall(n, self.cost_range[1]) * (1 + WALL_NOISE))


def family_scaling(family, asymptotic_cost=None):
    """The Scaling of a front point's family, or None where it cannot extrapolate: fewer than two levels,
    or an error that does not fall with resolution (rate <= 0), or a cost that does not rise.  The rate is
    fitted to every level; the cost exponent to the two finest, where fixed costs (start-up, output) weigh
    least: fitted to all it would understate what more resolution costs.

    The uncertainty of an extrapolation is stated from the ranges of the exponents. Three levels cannot say
    whether the rate holds beyond them (Sod's fell from 0.8 to ~0.26 above the finest measured level), so the
    rate ranges from 0 (more resolution does not make the error worse: at most the finest measured error)
    to SAFETY times the largest of the fit and the local rates between consecutive levels. The cost
    exponent ranges from the finest local one (fixed costs only fade with resolution) to the larger of
    `asymptotic_cost` (D + 1 for an explicit code: particles ~ n^D, steps ~ n) and SAFETY times the finest
    local one (Noh's step count grows faster than n); the wall times are widened by WALL_NOISE, one
    timing's noise."""
    order = sorted(range(len(family["resolution"])), key=lambda i: family["resolution"][i])
    n, err, wall = ([family[key][i] for i in order] for key in ("resolution", "error", "wall_s"))
    slope, cost = fit_power(n, err), fit_power(n[-2:], wall[-2:])
    if slope is None or cost is None or slope >= 0 or cost <= 0:
        return None
    local = [-r for r in local_exponents(n, err)] if all(e > 0 for e in err) else []
    rate_range = (0.0, SAFETY * max(local + [-slope]))
    cost_range = (cost, max(SAFETY * cost, asymptotic_cost or cost))
    return Scaling(-slope, cost, n[-1], err[-1], wall[-1], n, rate_range, cost_range)


@dataclass
class Advice:
    """What to run: the `--set` options, the expected cost and error, and how they were obtained
    (`extrapolated`: None for a measured point, else the Scaling assumed, whose ranges bound the error and
    the cost: `error_range`, `wall_range`)."""
    sets: list
    wall_s: float
    error: float
    point: dict
    extrapolated: Scaling | None = None
    n: int | None = None

    @property
    def error_range(self):
        return (self.error, self.error) if self.extrapolated is None else self.extrapolated.error_range(self.n)

    @property
    def wall_range(self):
        return (self.wall_s, self.wall_s) if self.extrapolated is None else self.extrapolated.wall_range(self.n)


def scene_fronts(fronts, scene):
    """The fronts entry of `scene`, checked (`check_entry`), or FrontsError naming the scenes that have one."""
    entry = fronts.get("scenes", {}).get(scene)
    if not entry or not isinstance(entry, dict) or not entry.get("front"):
        have = ", ".join(sorted(fronts.get("scenes", {}))) or "none"
        raise FrontsError(f"no measured fronts for {scene} (fronts exist for: {have}; `make bench-trade` "
                          "measures them)")
    check_entry(scene, entry)
    return entry


def _number(x, low, integer=False):
    """Whether x is a finite number >= low (an integer, where asked), below LEVEL_CAP; never a bool."""
    kinds = (int,) if integer else (int, float)
    return isinstance(x, kinds) and not isinstance(x, bool) and math.isfinite(x) and low <= x < LEVEL_CAP


def check_entry(scene, entry):
    """Everything advise reads of a scene's entry, or FrontsError naming the first field that is wrong:
    a resolution key and multiple; per front point its `--set` strings, method, resolution (a positive
    integer), wall time (> 0) and error (>= 0), all finite; its family's three lists as long as each other."""
    where = f"fronts entry {scene}"
    if not isinstance(entry.get("resolution"), str) or not isinstance(entry.get("error_label", ""), str):
        raise FrontsError(f"{where}: its resolution key and error label must be strings")
    if not _number(entry.get("resolution_multiple", 1), 1, integer=True):
        raise FrontsError(f"{where}: resolution_multiple must be an integer >= 1")
    if not isinstance(entry["front"], list):
        raise FrontsError(f"{where}: its front must be a list of points")
    for k, p in enumerate(entry["front"]):
        at = f"{where}, front point {k}"
        if not isinstance(p, dict) or not isinstance(p.get("sets"), list) or not all(
                isinstance(x, str) for x in p["sets"]) or not isinstance(p.get("method"), str):
            raise FrontsError(f"{at}: needs its sets (a list of strings) and its method")
        for key, low, integer in (("resolution", 1, True), ("wall_s", 1e-9, False), ("error", 0, False)):
            if not _number(p.get(key), low, integer):
                raise FrontsError(f"{at}: {key} must be a finite number >= {low:g} (got {p.get(key)!r})")
        family = p.get("family")
        if family is None:
            continue
        lists = [family.get(key) if isinstance(family, dict) else None for key in ("resolution", "wall_s", "error")]
        if not all(isinstance(x, list) and x and len(x) == len(lists[0]) for x in lists) or not (
                all(_number(n, 1, True) for n in lists[0]) and len(set(lists[0])) == len(lists[0])
                and all(_number(w, 1e-9) for w in lists[1]) and all(_number(e, 5e-324) for e in lists[2])):
            raise FrontsError(f"{at}: its family needs resolution (distinct integers >= 1), wall_s (>= 1e-9) and "
                              "error (> 0) lists of one length, all finite")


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


LEVEL_CAP = 2 ** 62        # a resolution beyond any parameter's bound: the scene's check refuses it in one line


def _level(n_ref, log_factor):
    """n_ref times e^log_factor, capped at LEVEL_CAP (a target of 1e-300 or a budget of 1e308 must not overflow)."""
    return n_ref * math.exp(min(log_factor, math.log(LEVEL_CAP / n_ref)))


def _round(n, multiple, up):
    """n rounded up (or down) to a multiple of `multiple`; a value within round-off of one is that one."""
    m = max(int(multiple), 1)
    k = n / m
    if abs(k - round(k)) <= 1e-6 * k:
        k = round(k)
    return max(math.ceil(k) if up else math.floor(k), 1) * m


def advise_target(entry, target, asymptotic_cost=None):
    """The cheapest front point with error <= target; else the cheapest extrapolation along a front
    point's resolution scaling that reaches it (None when no family converges). `asymptotic_cost`: the
    cost exponent the extrapolated cost may grow to (`family_scaling`)."""
    meeting = [p for p in entry["front"] if p["error"] <= target]
    if meeting:
        p = min(meeting, key=lambda q: q["wall_s"])
        return Advice(p["sets"], p["wall_s"], p["error"], p)
    options = []
    for p in entry["front"]:
        s = family_scaling(p["family"], asymptotic_cost) if p.get("family") else None
        if s is None:
            continue
        n = _round(_level(s.n_ref, math.log(s.error_ref / target) / s.rate), entry.get("resolution_multiple", 1),
                   up=True)
        options.append(Advice(with_resolution(p["sets"], entry["resolution"], n), s.wall(n), s.error(n), p, s, n))
    return min(options, key=lambda a: a.wall_s) if options else None


def advise_budget(entry, budget, asymptotic_cost=None, n_max=None, extrapolate=True):
    """The most accurate front point costing <= budget; with a budget above every measured front point
    (and `extrapolate`), the extrapolation along a front point's scaling whose wall time, at the top of its
    stated range, fills the budget, where that is predicted to be more accurate (a family whose finest
    measured error is already at or below the best answer), its resolution at most `n_max` (the
    parameter's upper bound: a budget beyond it buys the largest run the scene takes).  None when even the
    cheapest point costs more."""
    front = entry["front"]
    fits = [p for p in front if p["wall_s"] <= budget]
    if not fits:
        return None
    best = min(fits, key=lambda q: q["error"])
    advice = Advice(best["sets"], best["wall_s"], best["error"], best)
    if len(fits) < len(front) or not extrapolate:
        return advice
    measured_best = advice.error
    for p in front:
        s = family_scaling(p["family"], asymptotic_cost) if p.get("family") else None
        if s is None or s.error_ref > measured_best:
            continue
        multiple = entry.get("resolution_multiple", 1)
        top = s.cost_range[1]
        n = _round(_level(s.n_ref, math.log(budget / (s.wall_ref * (1 + WALL_NOISE))) / top), multiple, up=False)
        if n_max is not None and n > n_max:
            n = _round(n_max, multiple, up=False)
        if n > s.n_ref and s.error(n) < advice.error:
            advice = Advice(with_resolution(p["sets"], entry["resolution"], n), s.wall(n), s.error(n), p, s, n)
    return advice
