"""Cell-list neighbour search against brute force: periodic, open, variable radii, ghosts."""
import numpy as np
import pytest

from pasph.kernels.neighbours import PairBuffers, neighbour_pairs


def brute_force(pos, n_local, radius, box, periodic):
    d = pos[:, None, :] - pos[None, :, :]
    for k in range(pos.shape[1]):
        if periodic[k]:
            d[..., k] -= box[k] * np.round(d[..., k] / box[k])
    r = np.sqrt((d ** 2).sum(axis=2))
    reach = np.maximum(radius[:, None], radius[None, :])
    hit = (r < reach) & ~np.eye(len(pos), dtype=bool)
    return [set(np.nonzero(hit[i])[0].tolist()) for i in range(n_local)]


def as_sets(offsets, neighbours, n_local):
    out = []
    for i in range(n_local):
        row = neighbours[offsets[i]:offsets[i + 1]].tolist()
        assert len(row) == len(set(row)), f"particle {i} lists a neighbour twice"
        out.append(set(row))
    return out


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic_axes", ["all", "none", "first"])
def test_matches_brute_force(dim, periodic_axes):
    rng = np.random.default_rng(dim)
    n = {1: 300, 2: 500, 3: 600}[dim]
    box = np.array([1.0, 0.7, 0.9][:dim])
    lo = np.array([-0.5, 0.0, 0.2][:dim])
    periodic = np.array({"all": [True] * dim, "none": [False] * dim,
                         "first": [True] + [False] * (dim - 1)}[periodic_axes])
    pos = lo + rng.random((n, dim)) * box
    # radii spanning a factor 8, as at a Sod contact
    base = {1: 0.01, 2: 0.04, 3: 0.08}[dim]
    radius = base * np.exp(rng.uniform(0, np.log(8.0), n))
    radius = np.minimum(radius, 0.3 * box.min())
    n_local = int(0.8 * n)  # the rest act as ghosts: searched, never owners
    offsets, neighbours = neighbour_pairs(pos, n_local, radius, dim, lo, box, periodic)
    assert as_sets(offsets, neighbours, n_local) == brute_force(pos, n_local, radius, box, periodic)


def test_periodic_wrap_finds_pairs_across_the_edge():
    pos = np.array([[0.01, 0.5], [0.99, 0.5], [0.5, 0.995], [0.5, 0.005]])
    radius = np.full(4, 0.05)
    offsets, neighbours = neighbour_pairs(pos, 4, radius, 2, np.zeros(2), np.ones(2), np.array([True, True]))
    sets = as_sets(offsets, neighbours, 4)
    assert sets == [{1}, {0}, {3}, {2}]
    offsets, neighbours = neighbour_pairs(pos, 4, radius, 2, np.zeros(2), np.ones(2), np.array([False, False]))
    assert as_sets(offsets, neighbours, 4) == [set(), set(), set(), set()]


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_coordinates_just_outside_a_periodic_box_still_pair(dim):
    """A coordinate a little outside [lo, hi) (inputs are accepted to 1e-9 of the box outside it) pairs
    with its neighbours across the edge: the scan from the far side visits only the cells its radius
    reaches, and must find it there."""
    rng = np.random.default_rng(10 + dim)
    n = 60
    pos = rng.random((n, dim))
    pos[0, 0], pos[1, 0] = -0.005, 0.93          # -0.005 is 0.995 across the edge: 0.065 from 0.93
    pos[0, 1:], pos[1, 1:] = 0.5, 0.5
    pos[2, -1] = 1.0 + 1e-10
    radius = np.full(n, 0.068)
    box, periodic = np.ones(dim), np.ones(dim, dtype=bool)
    offsets, neighbours = neighbour_pairs(pos, n, radius, dim, np.zeros(dim), box, periodic)
    sets = as_sets(offsets, neighbours, n)
    assert 0 in sets[1] and 1 in sets[0]
    assert sets == brute_force(pos, n, radius, box, periodic)


def test_pair_found_when_only_the_larger_support_reaches():
    pos = np.array([[0.0], [0.3]])
    radius = np.array([0.05, 0.5])
    offsets, neighbours = neighbour_pairs(pos, 2, radius, 1, np.zeros(1), np.ones(1), np.array([False]))
    assert as_sets(offsets, neighbours, 2) == [{1}, {0}]


def test_support_beyond_half_a_periodic_box_is_refused():
    pos = np.array([[0.1], [0.6]])
    with pytest.raises(ValueError, match="half the periodic box"):
        neighbour_pairs(pos, 2, np.array([0.6, 0.1]), 1, np.zeros(1), np.ones(1), np.array([True]))


@pytest.mark.parametrize("threads", [1, 2])
def test_kept_pair_buffers_give_the_same_lists_and_grow_when_short(threads):
    """A PairBuffers reused from search to search (the list build keeps one) gives the lists of fresh
    buffers; a dense clump (every particle within every other's radius: more pairs than the first guess of
    32 per particle) makes the kept buffers grow, and a sparser search after it reuses them."""
    rng = np.random.default_rng(4)
    box, lo, periodic = np.ones(2), np.zeros(2), np.array([False, False])
    buffers = PairBuffers()
    clump = 0.45 + 0.1 * rng.random((80, 2))
    sparse = rng.random((400, 2))
    for pos, radius in ((clump, np.full(80, 0.3)), (sparse, np.full(400, 0.06))):
        n = len(pos)
        kept = neighbour_pairs(pos, n, radius, 2, lo, box, periodic, threads=threads, buffers=buffers)
        fresh = neighbour_pairs(pos, n, radius, 2, lo, box, periodic, threads=threads)
        assert as_sets(*kept, n) == as_sets(*fresh, n) == brute_force(pos, n, radius, box, periodic)
        assert np.array_equal(kept[0], fresh[0]) and np.array_equal(kept[1], fresh[1])
        assert buffers.owner.shape[0] >= len(kept[1])
        assert len(kept[1]) > 32 * n or pos is sparse       # the clump overflowed the first guess
    held = buffers.owner
    neighbour_pairs(sparse, 400, np.full(400, 0.05), 2, lo, box, periodic, threads=threads, buffers=buffers)
    assert buffers.owner is held
