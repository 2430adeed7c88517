"""Cell-grid Verlet lists against the O(N M) brute-force search."""
import numpy as np
import pytest

from pfsph import neighbours

CUTOFF = 1.0
LOWER = np.zeros(3)
UPPER = np.array([4.5, 3.7, 5.2])     # 4, 3 and 5 cells of >= 1 cutoff

PERIODICITIES = {
    "none": (False, False, False),
    "xz": (True, False, True),
    "xyz": (True, True, True),
}


def _points(rng, n, periodic, spill=1.5):
    """Uniform points; on non-periodic axes some lie up to ``spill`` cutoffs outside
    the grid box (they are clamped into the edge cells and must still be found)."""
    pts = np.empty((n, 3))
    for a in range(3):
        if periodic[a]:
            pts[:, a] = rng.uniform(LOWER[a], UPPER[a], n)
        else:
            pts[:, a] = rng.uniform(LOWER[a] - spill, UPPER[a] + spill, n)
    return pts


def _listed_pairs(query, cand, grid, same_set, capacity=None):
    """Verlet list of (query, cand) as a set of pairs in the callers' original indices."""
    q_order, q_start = neighbours.sort_by_cell(query, grid)
    if same_set:
        c_order, c_start = q_order, q_start
    else:
        c_order, c_start = neighbours.sort_by_cell(cand, grid)
    qs = np.ascontiguousarray(query[q_order])
    cs = qs if same_set else np.ascontiguousarray(cand[c_order])
    nl = neighbours.verlet_list(qs, q_start, cs, c_start, grid, CUTOFF, same_set=same_set,
                                capacity=capacity)
    rows, cols = nl.pairs()
    assert rows.size == nl.n_pairs
    listed = list(zip(q_order[rows].tolist(), c_order[cols].tolist()))
    assert len(set(listed)) == len(listed), "a pair is listed twice"
    return set(listed), nl


def _reference(query, cand, periodic, same_set):
    return neighbours.brute_force_pairs(query, cand, CUTOFF, box_length=UPPER - LOWER,
                                        periodic=periodic, same_set=same_set)


@pytest.mark.parametrize("cells_per_cutoff", [1, 2])
@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_same_set_matches_brute_force(name, cells_per_cutoff):
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(11)
    pts = _points(rng, 500, periodic)
    if not all(periodic):
        assert np.any((pts < LOWER) | (pts >= UPPER)), "test must include points outside the grid"
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic, cells_per_cutoff=cells_per_cutoff)
    got, nl = _listed_pairs(pts, pts, grid, same_set=True)
    expect = _reference(pts, pts, periodic, same_set=True)
    assert len(expect) > 2000            # a meaningful number of pairs
    assert got == expect
    assert all(i != j for i, j in got)
    # symmetric: j is a neighbour of i iff i is a neighbour of j
    assert got == {(j, i) for i, j in got}
    if any(periodic):
        # some pairs are found only through a periodic image
        d = pts[:, None, :] - pts[None, :, :]
        direct = np.einsum("ijk,ijk->ij", d, d) < CUTOFF**2
        assert any(not direct[i, j] for i, j in got)


@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_query_set_against_other_candidates(name):
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(23)
    query = _points(rng, 180, periodic)
    cand = _points(rng, 420, periodic)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic)
    got, nl = _listed_pairs(query, cand, grid, same_set=False)
    assert got == _reference(query, cand, periodic, same_set=False)
    assert nl.count.shape == (180,)


def test_coincident_points_of_different_sets_are_neighbours():
    # same_set=False must not drop j == i: here query k and candidate k coincide
    rng = np.random.default_rng(5)
    pts = _points(rng, 200, (False, False, False))
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF)
    got, _ = _listed_pairs(pts, pts.copy(), grid, same_set=False)
    assert all((k, k) in got for k in range(200))
    assert got == _reference(pts, pts, (False, False, False), same_set=False)


def test_far_outside_points_on_non_periodic_axis():
    # a cluster 10 cutoffs beyond the upper x face, y and z inside: all clamped into
    # the last x cells, all pairs among them and none with the bulk
    rng = np.random.default_rng(3)
    bulk = _points(rng, 200, (False, True, True), spill=0.0)
    far = rng.uniform([14.0, 0.0, 0.0], [15.0, 3.7, 5.2], (60, 3))
    pts = np.vstack([bulk, far])
    periodic = (False, True, True)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic)
    got, _ = _listed_pairs(pts, pts, grid, same_set=True)
    expect = _reference(pts, pts, periodic, same_set=True)
    assert any(i >= 200 for i, _ in expect)
    assert got == expect


@pytest.mark.parametrize("name", ["none", "xyz"])
def test_capacity_overflow_retries(name):
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(7)
    pts = _points(rng, 400, periodic)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic)
    got, nl = _listed_pairs(pts, pts, grid, same_set=True, capacity=2)
    expect = _reference(pts, pts, periodic, same_set=True)
    assert got == expect
    assert nl.capacity > 2 and nl.capacity >= nl.count.max()
    assert nl.count.max() > 2             # the first pass really overflowed
    np.testing.assert_array_equal(nl.start, np.arange(400) * nl.capacity)


def test_sort_by_cell_is_a_sorting_permutation():
    rng = np.random.default_rng(1)
    pts = _points(rng, 300, (False, False, False))
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF)
    order, start = neighbours.sort_by_cell(pts, grid)
    assert sorted(order.tolist()) == list(range(300))
    cells = neighbours.cell_index(pts[order], grid)
    assert np.all(np.diff(cells) >= 0)
    assert start[0] == 0 and start[-1] == 300 and start.size == grid.n_cells + 1
    for c in np.unique(cells):
        assert np.all(cells[start[c]:start[c + 1]] == c)
    np.testing.assert_array_equal(neighbours.cell_starts(pts[order], grid), start)


def test_make_grid_cells_and_periodic_length_check():
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, (True, True, True))
    np.testing.assert_array_equal(grid.dims, [4, 3, 5])
    assert np.all(grid.cell_size >= CUTOFF)
    np.testing.assert_allclose(grid.cell_size * grid.dims, UPPER - LOWER)
    with pytest.raises(ValueError, match="periodic axis y"):
        neighbours.make_grid(LOWER, [4.5, 2.9, 5.2], CUTOFF, (False, True, False))
    with pytest.raises(ValueError, match="periodic axis x"):
        neighbours.make_grid(LOWER, [2.5, 4.0, 4.0], CUTOFF, (True, False, False))
    with pytest.raises(ValueError):
        neighbours.make_grid(LOWER, [4.0, 4.0, 2.8], CUTOFF, (False, False, True),
                             cells_per_cutoff=2)
    # the same short length is fine on a non-periodic axis (one cell)
    g = neighbours.make_grid(LOWER, [4.5, 0.5, 5.2], CUTOFF, (True, False, True))
    assert g.dims[1] == 1


def test_minimum_image_helpers():
    L = 4.5
    for d in (-4.0, -2.3, -0.2, 0.0, 1.9, 2.4, 4.4):
        expect = d - L * round(d / L)
        assert neighbours.minimum_image(d, L, True) == pytest.approx(expect, abs=1e-14)
        assert neighbours.wrap(d, L, 1.0 / L) == pytest.approx(expect, abs=1e-14)
        assert abs(neighbours.wrap(d, L, 1.0 / L)) <= 0.5 * L + 1e-14
        assert neighbours.minimum_image(d, L, False) == d
        assert neighbours.wrap(d, L, 0.0) == d


def test_thin_non_periodic_axis_lists_each_pair_once():
    # Periodic x and z with 3 cells each, and a non-periodic y axis thinner than the
    # cutoff (one cell of 0.5 cutoffs; points spill beyond it and are clamped).  The
    # search reach must still be one cell along x and z: scanning two cells there
    # visits the same periodic cells twice and lists pairs more than once, which
    # doubles their weight in every density and force sum.
    periodic = (True, False, True)
    upper = np.array([3.5, 0.5, 3.5])
    rng = np.random.default_rng(17)
    pts = np.column_stack([rng.uniform(0, 3.5, 300), rng.uniform(-0.5, 1.0, 300),
                           rng.uniform(0, 3.5, 300)])
    grid = neighbours.make_grid(LOWER, upper, CUTOFF, periodic)
    np.testing.assert_array_equal(grid.dims, [3, 1, 3])
    order, start = neighbours.sort_by_cell(pts, grid)
    ps = np.ascontiguousarray(pts[order])
    nl = neighbours.verlet_list(ps, start, ps, start, grid, CUTOFF, same_set=True)
    rows, cols = nl.pairs()
    listed = list(zip(rows.tolist(), cols.tolist()))
    expect = neighbours.brute_force_pairs(ps, ps, CUTOFF, box_length=upper - LOWER,
                                          periodic=periodic, same_set=True)
    assert set(listed) == expect
    assert len(listed) == len(expect), "pairs listed more than once"


def test_balanced_parts_split_weights_evenly_and_cover_everything():
    rng = np.random.default_rng(3)
    # a dense droplet's cells (many particles) followed by many splash cells of one each
    weights = np.concatenate([rng.integers(5, 12, 300), np.ones(3000, dtype=np.int64)])
    offsets = neighbours.balanced_parts(weights, 8)
    assert offsets[0] == 0 and offsets[-1] == weights.size
    assert np.all(np.diff(offsets) > 0)
    sums = np.add.reduceat(weights, offsets[:-1])
    assert sums.sum() == weights.sum()
    # each part is within one item of the ideal share
    assert np.all(np.abs(sums - weights.sum() / 8) <= weights.max())
    # fewer items than parts: one part per item, none empty
    np.testing.assert_array_equal(neighbours.balanced_parts(np.array([4, 1]), 8), [0, 1, 2])


@pytest.mark.parametrize("cells_per_cutoff", [1, 2])
@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_half_list_holds_every_pair_once(name, cells_per_cutoff):
    # half lists (j > i, each unordered pair once) are what the solver uses for
    # fluid-fluid pairs: none may be lost or listed twice
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(29)
    pts = _points(rng, 600, periodic)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic, cells_per_cutoff=cells_per_cutoff)
    order, start = neighbours.sort_by_cell(pts, grid)
    ps = np.ascontiguousarray(pts[order])
    nl = neighbours.verlet_list(ps, start, ps, start, grid, CUTOFF, same_set=True, half=True)
    rows, cols = nl.pairs()
    assert np.all(cols > rows)
    listed = list(zip(rows.tolist(), cols.tolist()))
    expect = {(i, j) for i, j in _reference(ps, ps, periodic, same_set=True) if j > i}
    assert len(expect) > 1000
    assert len(listed) == len(expect) and set(listed) == expect

