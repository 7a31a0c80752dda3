"""The pieces of block timesteps: power-of-two bins that nest, the bin limiter and its wake-up."""
import numpy as np
import pytest

from pasph.cli import load_scene
from pasph.core.integrator import BIN_SLACK, TimeBins
from pasph.kernels.neighbours import ghost_rows
from pasph.kernels.steps import distinct_intervals, limited_ends, wake_ends
from pasph.kernels.tensors import advect_metric, finish_metrics, set_from_metric, start_metrics


def test_the_limiter_keeps_the_largest_power_of_two_within_its_cap_up_to_2_to_the_61():
    """A step as long as the top step next to one neighbour of step s (factor 1): it is cut to the largest
    power of two <= s, exactly (a float's frexp would round 2^53 + 1 up)."""
    caps = [1, 2, 3, 5, 7, 8, 9, 1023, 1024, 1025, 2**50 - 1, 2**50, 2**53 + 1, 2**61 - 1, 2**61]
    for cap in caps:
        offsets, neighbours = chain_list([(0, 1)], 2)
        begin = np.zeros(2, dtype=np.int64)
        end = np.array([2**62, cap], dtype=np.int64)
        out = np.empty(1, dtype=np.int64)
        limited_ends(np.array([0]), offsets, neighbours, begin, end, 1, 0, out)
        assert out[0] == 1 << (cap.bit_length() - 1), cap


def block_steps(max_bins=10, limiter=2):
    _, cfg = load_scene("sod1d", [f"time.max_bins={max_bins}", f"time.bin_limiter={limiter}",
                                  "time.stepping=block"])
    steps = TimeBins(cfg)
    steps.tick_dt = 1.0 / steps.ticks
    return steps


@pytest.mark.parametrize("tick", [0, 1, 6, 8, 96, 512, 1000, 1023])
def test_bins_are_powers_of_two_within_the_limit_that_nest(tick):
    steps = block_steps()
    rng = np.random.default_rng(tick)
    own = 10.0 ** rng.uniform(-3.5, 0.5, 500)              # limits from below a tick to above the top step
    ticks = steps.bin_ticks(own, tick)
    assert np.all(ticks >= 1) and np.array_equal(ticks & (ticks - 1), np.zeros_like(ticks))   # powers of two
    assert np.all(tick % ticks == 0)                                   # each starts on a multiple of itself
    assert np.all(tick + ticks <= steps.ticks)                         # and ends by the top step's end
    slack = own * (1.0 + BIN_SLACK)                   # a limit within round-off of a bin takes it
    within = slack >= steps.tick_dt
    assert np.all(ticks[within] * steps.tick_dt <= slack[within])
    # the longest such step: doubling it breaks the limit, the alignment or the top step's end
    doubled = 2 * ticks
    assert np.all((doubled * steps.tick_dt > slack) | (tick % doubled != 0) | (tick + doubled > steps.ticks)
                  | ~within)
    assert steps.counts["below_own_limit"] == np.count_nonzero(~within)


def chain_list(pairs, n):
    """A symmetric neighbour list (offsets, neighbours) over n slots from undirected pairs."""
    rows = [[] for _ in range(n)]
    for a, b in pairs:
        rows[a].append(b)
        rows[b].append(a)
    offsets = np.concatenate(([0], np.cumsum([len(r) for r in rows]))).astype(np.int64)
    return offsets, np.array([j for r in rows for j in r], dtype=np.int64)


def test_limiter_caps_a_new_step_at_four_times_the_shortest_neighbour():
    offsets, neighbours = chain_list([(0, 1), (1, 2), (2, 3)], 4)
    begin = np.array([0, 0, 0, 0], dtype=np.int64)
    end = np.array([64, 2, 64, 64], dtype=np.int64)
    ends = np.empty(4, dtype=np.int64)
    limited_ends(np.arange(4), offsets, neighbours, begin, end, 4, 0, ends)
    assert ends.tolist() == [8, 2, 8, 64]          # caps 8, 256, 8, 256 (4 x the shortest neighbour's step)


def test_wake_up_cuts_short_a_long_step_next_to_a_short_new_one():
    # 0 starts a 1-tick step at tick 8; 1 (its neighbour, mid-way through 64 ticks) must end by 8 + 4;
    # 2 is no neighbour of 0; 3 is, but its 4-tick step is within the limit
    offsets, neighbours = chain_list([(0, 1), (0, 3), (1, 2)], 4)
    begin = np.array([8, 0, 0, 8], dtype=np.int64)
    end = np.array([9, 64, 64, 12], dtype=np.int64)
    out = np.empty(4, dtype=np.int64)
    woken = wake_ends(4, 4, offsets, neighbours, *ghost_rows(offsets, neighbours, 4, 4), begin, end, 8, 4, out)
    assert woken == 1
    assert out.tolist() == [9, 12, 64, 12]


def row_side_wake(n, offsets, neighbours, begin, end, now, factor):
    """The wake-up as its definition reads, row by row: each local slot in mid-step against the shortest new
    step among the slots of its list."""
    out = end[:n].copy()
    for i in range(n):
        starting = [end[j] - begin[j] for j in neighbours[offsets[i]:offsets[i + 1]] if begin[j] == now]
        if end[i] > now and starting and end[i] - begin[i] > factor * min(starting):
            out[i] = min(end[i], now + factor * min(starting))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_the_wake_up_read_from_the_new_steps_side_equals_the_row_by_row_one(seed):
    """The kernel visits the neighbours of the steps starting now (local ones through the symmetric list,
    ghosts through `ghost_rows`): on random lists with ghosts it wakes exactly what a row-by-row reading of
    the rule wakes."""
    rng = np.random.default_rng(seed)
    n, n_ghost, now, factor = 40, 15, 16, 4
    local = {(a, b) for a, b in rng.integers(0, n, (120, 2)) if a != b}
    rows = [[] for _ in range(n)]
    for a, b in local:
        rows[a].append(b)
        rows[b].append(a)
    for a, g in zip(rng.integers(0, n, 50), rng.integers(n, n + n_ghost, 50)):
        rows[a].append(g)
    offsets = np.concatenate(([0], np.cumsum([len(r) for r in rows]))).astype(np.int64)
    neighbours = np.array([j for r in rows for j in r], dtype=np.int32)
    step = 2 ** rng.integers(0, 6, n + n_ghost)
    begin = np.where(rng.random(n + n_ghost) < 0.3, now, now - step // 2 * (rng.random(n + n_ghost) < 0.5))
    end = (begin + step).astype(np.int64)
    begin = begin.astype(np.int64)
    out = np.empty(n, dtype=np.int64)
    wake_ends(n, n + n_ghost, offsets, neighbours, *ghost_rows(offsets, neighbours, n, n + n_ghost), begin, end,
              now, factor, out)
    expected = row_side_wake(n, offsets, neighbours, begin, end, now, factor)
    assert out.tolist() == expected.tolist()
    assert (expected != end[:n]).any()


@pytest.mark.parametrize("common", [0.05, 0.3, 0.44, 0.8, 0.95, 0.999])
def test_a_top_step_clipped_by_the_common_limit_keeps_the_shortest_step_and_its_ticks(common):
    """The common limit clips a top step of 2^k shortest limits (limits over 2000x: k = max_bins - 2):
    it never exceeds the limit, its end stays within 2^max_bins ticks (row_rates packs tick pairs on that
    base), and the shortest particle's bin is 0.9 of its limit where the clipped length holds it; a
    limit shorter than that bin, or within the headroom, cuts 2^max_bins ticks into the limit as before."""
    from pasph.core.integrator import CLIPPED_HEADROOM

    steps = block_steps(max_bins=12)
    span = 2.0 ** 10
    top = steps.set_ticks(2000.0, 1.0, 1e9, common * span)
    assert top <= common * span and 1 <= steps.end <= steps.ticks
    assert top == pytest.approx(steps.end * steps.tick_dt, rel=1e-15)
    shortest = steps.bin_ticks(np.array([1.0]), 0)[0] * steps.tick_dt
    if steps.end < steps.ticks:                         # clipped: the shortest bin at 0.9 of its limit
        assert shortest == pytest.approx(CLIPPED_HEADROOM) and top > common * span - steps.tick_dt
    else:                                               # the old cut: the top step is the limit itself
        assert top == common * span and shortest <= 1.0
    assert (steps.end < steps.ticks) == (CLIPPED_HEADROOM * 1.0 <= common * span < CLIPPED_HEADROOM * span)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_the_step_start_metric_has_the_bits_of_numpys_matmul(dim):
    """M0 = G G of the rows that start a step (`start_metrics`) rounds as `G[rows] @ G[rows]` does (the bits
    the block runs had before it replaced the matmul), over a wide range of scales, other rows untouched."""
    rng = np.random.default_rng(dim)
    g = rng.normal(size=(20000, dim, dim)) * rng.lognormal(sigma=3.0, size=(20000, 1, 1))
    g[:10000] = 0.5 * (g[:10000] + np.swapaxes(g[:10000], 1, 2))       # G is symmetric; the rest are not
    g[::7, 0, -1] = -0.0                                                # signed zeros, and products that underflow
    g[::11] *= 1e-160
    g[5, 0, 0] = np.nan
    rows = np.flatnonzero(rng.random(20000) < 0.4)
    out = np.full_like(g, -7.0)
    start_metrics(g, rows, dim, out)
    assert np.array_equal(out[rows].view(np.uint64), (g[rows] @ g[rows]).view(np.uint64))   # every bit, zeros' sign too
    untouched = np.setdiff1d(np.arange(20000), rows)
    assert np.all(out[untouched] == -7.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_step_end_metrics_equal_advecting_and_setting_the_gathered_rows(dim):
    """`finish_metrics` (one kernel over the rows) gives the bits of advecting the gathered rows twice and
    setting H from them, limited except where `due`, and counts the same limiter actions."""
    rng = np.random.default_rng(10 + dim)
    n = 3000
    g = rng.normal(size=(n, dim, dim)) * 0.2
    metric = g @ np.swapaxes(g, 1, 2) + np.eye(dim) * rng.lognormal(sigma=2.0, size=(n, 1, 1))
    grad0, grad1 = rng.normal(size=(n, dim, dim)), rng.normal(size=(n, dim, dim))
    rows = np.flatnonzero(rng.random(n) < 0.5)
    due = rng.random(len(rows)) < 0.3
    half = rng.random(len(rows)) * 0.2
    h_min, h_max, ratio = 0.05, 3.0, 0.1
    got = [np.zeros((n, dim, dim)), np.zeros((n, dim, dim))] + [np.zeros(n) for _ in range(4)]
    changed = finish_metrics(metric, grad0, grad1[rows], rows, half, due, dim, h_min, h_max, ratio, *got)
    mid, end = np.empty((len(rows), dim, dim)), np.empty((len(rows), dim, dim))
    advect_metric(metric[rows], grad0[rows], len(rows), dim, half, mid)
    advect_metric(mid, grad1[rows], len(rows), dim, half, end)
    want = [np.zeros((n, dim, dim)), np.zeros((n, dim, dim))] + [np.zeros(n) for _ in range(4)]
    expected = 0
    for limit, pick in ((True, ~due), (False, due)):
        k = int(pick.sum())
        parts = [np.empty((k, dim, dim)), np.empty((k, dim, dim))] + [np.empty(k) for _ in range(4)]
        expected += set_from_metric(np.ascontiguousarray(end[pick]), k, dim, h_min, h_max, ratio, limit, *parts)
        for full, part in zip(want, parts):
            full[rows[pick]] = part
    assert changed == expected > 0
    assert all(np.array_equal(a, b) for a, b in zip(got, want))


def test_the_distinct_intervals_scan_agrees_with_a_sort():
    """`distinct_intervals` finds each row's interval among the distinct ones (or says there are too many)."""
    rng = np.random.default_rng(5)
    begin = rng.choice([0, 8, 16, 64, 96], 5000).astype(np.int64)
    end = begin + rng.choice([8, 32], 5000).astype(np.int64)
    keys, inverse = np.empty(64, dtype=np.int64), np.empty(5000, dtype=np.int64)
    count = distinct_intervals(begin, end, 4097, keys, inverse)
    assert count == len(np.unique(begin * 4097 + end))
    assert np.array_equal(keys[:count][inverse], begin * 4097 + end)
    assert distinct_intervals(begin, end, 4097, np.empty(3, dtype=np.int64), inverse) == -1


@pytest.mark.parametrize("common, one", [(0.3, True), (0.95, False), (3.0, False), (1e9, False)])
def test_a_top_step_is_one_bin_exactly_when_its_shortest_limit_takes_all_of_it(common, one):
    """`one_bin` (the top step's plan without the limiter's collective) holds exactly when every particle's
    own bin, and so the one its shortest limit takes, is the whole top step."""
    steps = block_steps(max_bins=12)
    steps.end = steps.ticks
    steps.set_ticks(1.5, 1.0, 1e9, common)
    own = np.array([1.0, 1.2, 1.5])
    whole = bool(np.all(steps.bin_ticks(own, 0) == steps.end))
    assert steps.one_bin(1.0) == whole == one      # clipped below the limits, or a top step of two bins
