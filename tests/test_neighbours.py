"""Cell-grid Verlet lists against the O(N M) brute-force search."""
import numpy as np
import pytest

from pfsph import neighbours, staleness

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


@pytest.mark.parametrize("name", list(PERIODICITIES))
@pytest.mark.parametrize("cells_per_cutoff", [1, 2])
def test_query_set_against_a_thin_plate(name, cells_per_cutoff):
    """Candidates in a plate (y in [1.2, 1.5]), queries everywhere, some outside the
    box: the query cells out of the plate's reach are skipped without scanning
    (``_within_reach``), and the list still equals brute force."""
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(29)
    query = _points(rng, 400, periodic)
    cand = _points(rng, 300, periodic)
    cand[:, 1] = rng.uniform(1.2, 1.5, 300)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic, cells_per_cutoff=cells_per_cutoff)
    got, nl = _listed_pairs(query, cand, grid, same_set=False)
    expect = _reference(query, cand, periodic, same_set=False)
    assert got == expect
    near_plate = {i for i, _ in expect}
    assert 50 < len(near_plate) < 350      # some queries reach the plate, some do not
    if not periodic[1] and cells_per_cutoff == 2:   # the skip is exercised (y cells 5)
        cells = neighbours.cell_index(query, grid)
        reach = np.ceil(CUTOFF / grid.cell_size - 1e-12).astype(np.int64)
        kept = neighbours._within_reach(np.unique(cells), cand, grid, reach)
        assert not kept.all()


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


@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_a_row_exactly_as_long_as_the_capacity_keeps_all_its_pairs(name):
    # the append writes every candidate to the row's next slot (or its last one, when
    # full): a row with exactly `capacity` neighbours must still be retried, or a
    # later rejected candidate overwrites its last neighbour
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(13)
    pts = _points(rng, 400, periodic)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic)
    _, first = _listed_pairs(pts, pts, grid, same_set=True)
    longest = int(first.count.max())
    got, nl = _listed_pairs(pts, pts, grid, same_set=True, capacity=longest)
    assert got == _reference(pts, pts, periodic, same_set=True)
    assert nl.capacity > longest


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
    # stable (the counting sort keeps the order within a cell: a sorted set maps to
    # the identity, which resuming from a checkpoint relies on)
    np.testing.assert_array_equal(order, np.argsort(neighbours.cell_index(pts, grid), kind="stable"))
    np.testing.assert_array_equal(neighbours.sort_by_cell(pts[order], grid)[0], np.arange(300))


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
    if not any(periodic):
        # rows come out ascending (physics.chunk_reach reads only their last entry)
        ascending = np.diff(cols) > 0
        assert np.all(ascending | (np.diff(rows) != 0))
    listed = list(zip(rows.tolist(), cols.tolist()))
    expect = {(i, j) for i, j in _reference(ps, ps, periodic, same_set=True) if j > i}
    assert len(expect) > 1000
    assert len(listed) == len(expect) and set(listed) == expect





def _hair_cases(grid, periodic, rng):
    """Query points placed so that a cell boundary lies 5e-9 cutoffs inside the
    cutoff along +-x, +-y or +-z, with a candidate just past that boundary (2.5e-9
    inside the cutoff: must be listed) and one 1e-7 outside it; plus shells of
    candidates a hair inside and outside the cutoff around random points."""
    queries, cands, must = [], [], []
    cs = grid.cell_size
    for axis in range(3):
        for sign in (1.0, -1.0):
            for boundary in (1, 2, grid.dims[axis] - 1):       # near the edges too
                q = LOWER + rng.uniform(0.2, 0.8, 3) * (UPPER - LOWER)
                wall = LOWER[axis] + boundary * cs[axis]
                q[axis] = wall - sign * CUTOFF * (1 - 5e-9)
                queries.append(q)
                for f, listed in ((1 - 2.5e-9, True), (1 + 1e-7, False)):
                    c = q.copy()
                    c[axis] += sign * CUTOFF * f
                    cands.append(c)
                    must.append((len(queries) - 1, len(cands) - 1, listed))
    for _ in range(6):
        q = _points(rng, 1, periodic, spill=0.7)[0]
        queries.append(q)
        d = rng.normal(size=(100, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        for f, listed in ((1 - 1e-7, True), (1 + 1e-7, False)):
            for c in q + CUTOFF * f * d:
                cands.append(c)
                must.append((len(queries) - 1, len(cands) - 1, listed))
    queries, cands = np.array(queries), np.array(cands)
    for pts in (queries, cands):     # periodic axes: wrap into the box
        for a in range(3):
            if periodic[a]:
                pts[:, a] = LOWER[a] + np.mod(pts[:, a] - LOWER[a], UPPER[a] - LOWER[a])
    return queries, cands, must


@pytest.mark.parametrize("cells_per_cutoff", [1, 2, 3])
@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_pairs_a_hair_inside_the_cutoff_are_found(name, cells_per_cutoff):
    """The scan trims each query's rows to its sphere (rows out of reach skipped, x
    cut to the chord).  Candidates a hair inside the cutoff just past a cell
    boundary, in every axis direction, near the grid edges, across periodic
    boundaries and on shells, are all listed and those a hair outside are not, in
    cross-set and in half lists.  Fails for a chord or row test short by 1e-8."""
    periodic = PERIODICITIES[name]
    rng = np.random.default_rng(41)
    grid = neighbours.make_grid(LOWER, UPPER, CUTOFF, periodic, cells_per_cutoff=cells_per_cutoff)
    queries, cands, must = _hair_cases(grid, periodic, rng)
    got, _ = _listed_pairs(queries, cands, grid, same_set=False)
    expect = _reference(queries, cands, periodic, same_set=False)
    assert all(((i, j) in expect) == listed for i, j, listed in must)
    assert got == expect
    # the same points as one set, in a half list (each pair once, j > i)
    pts = np.concatenate([queries, cands])
    order, start = neighbours.sort_by_cell(pts, grid)
    ps = np.ascontiguousarray(pts[order])
    nl = neighbours.verlet_list(ps, start, ps, start, grid, CUTOFF, same_set=True, half=True)
    rows, cols = nl.pairs()
    listed = [(min(a, b), max(a, b)) for a, b in zip(order[rows].tolist(), order[cols].tolist())]
    nq, listed_set = len(queries), set(listed)
    assert all(((i, nq + j) in listed_set) == ok for i, j, ok in must)
    ref = {(min(a, b), max(a, b)) for a, b in _reference(pts, pts, periodic, same_set=True)}
    assert len(listed) == len(ref) and listed_set == ref

# ------------------------------------------------------------------ staleness test
def _near_pairs(sim):
    """(fluid, fluid) and (fluid, solid) pairs of the interacting lists, by particle id."""
    rows, cols = sim._near_ff.pairs()
    a, b = sim.fluid_id[rows], sim.fluid_id[cols]
    ff = set(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist()))
    rows, cols = sim._near_fs.pairs()
    fs = set(zip(sim.fluid_id[rows].tolist(), sim.solid_id[cols].tolist()))
    return ff, fs


def _brute_near_pairs(sim):
    """The same sets by brute force: all pairs with 0 < r < h (minimum image)."""
    def close(p, q):
        d = p[:, None, :] - q[None, :, :]
        for axis in range(3):
            if sim.periodic[axis]:
                d[..., axis] -= sim.length[axis] * np.round(d[..., axis] / sim.length[axis])
        r2 = np.einsum("ijk,ijk->ij", d, d)
        return (r2 < sim.h ** 2) & (r2 > 0.0)
    i, j = np.nonzero(np.triu(close(sim.fluid_pos, sim.fluid_pos), 1))
    a, b = sim.fluid_id[i], sim.fluid_id[j]
    ff = set(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist()))
    i, j = np.nonzero(close(sim.fluid_pos, sim.solid_pos))
    fs = set(zip(sim.fluid_id[i].tolist(), sim.solid_id[j].tolist()))
    return ff, fs


@pytest.mark.parametrize("periodic", [False, True])
def test_lists_skip_rebuilds_yet_hold_every_interacting_pair(periodic, monkeypatch):
    # A coarse droplet starting 0.5 dx above a plate at 0.6 m/s downwards, from the
    # lattice: the violent start and the impact move particles by more than the skin
    # within a few steps.  Every alarm ("two largest displacements > skin") goes to the
    # exact test here (no limit on the number of movers); the test must answer both
    # ways, and at every step the interacting lists must still equal the brute-force
    # set of pairs with 0 < r < h, fluid-fluid and fluid-solid.  Periodic: a 1.2 mm
    # box with the droplet on its corner, so that pairs straddle both boundaries.
    from pfsph import simulation
    from pfsph.case import case_from_dict
    monkeypatch.setattr(simulation, "MAX_SUSPECTS", 10 ** 9)
    answers = []
    exact = staleness.missed_pair

    def recording(*args):
        answers.append(bool(exact(*args)))
        return answers[-1]
    monkeypatch.setattr(staleness, "missed_pair", recording)
    dx = 1e-4
    half = 6e-4 if periodic else 1.2e-3
    centre = [5.5e-4, 4.5e-4, 5.5e-4] if periodic else [0.0, 4.5e-4, 0.0]
    case = case_from_dict({
        "resolution": {"lattice_spacing": dx},
        "bodies": [{"kind": "fluid_sphere", "centre": centre, "radius": 4e-4,
                    "velocity": [0.0, -0.6, 0.0]},
                   {"kind": "solid_plate", "x_range": [-half, half - (dx if periodic else 0.0)],
                    "z_range": [-half, half - (dx if periodic else 0.0)],
                    "top": 0.0, "thickness": 4e-4}],
        "domain": ({"periodic_x": True, "periodic_z": True, "lower": [-half, -1e-3, -half],
                    "upper": [half, 1.5e-3, half]} if periodic else {}),
        "time": {"time_step": 2e-6, "steps": 60},
        "guard": {"max_speed": 50.0, "max_compression": 2.0},
    })
    sim = simulation.Simulation.from_case(case)
    for _ in range(60):
        sim.step()
        assert _near_pairs(sim) == _brute_near_pairs(sim)
    assert sim.n_rebuilds - 1 == sum(answers)   # every build came from a True answer
    assert sum(answers) >= 2 and answers.count(False) >= 2
    if periodic:
        rows, cols = sim._near_ff.pairs()
        raw = np.abs(sim.fluid_pos[rows] - sim.fluid_pos[cols])
        assert np.any(raw[:, 0] > 0.5 * sim.length[0]) and np.any(raw[:, 2] > 0.5 * sim.length[2])


@pytest.mark.parametrize("name", list(PERIODICITIES))
def test_missed_pair_equals_brute_force(name):
    # random build positions (some outside the box on non-periodic axes), random moves
    # (most within skin/2, a few larger; in every third trial two particles that were
    # just beyond the list cutoff approach each other): missed_pair must say whether some
    # fluid-fluid or fluid-solid pair is now within h but was at least h + skin apart
    # at the build, exactly as the brute-force search over all pairs says
    from pfsph.neighbours import inverse_lengths, make_grid, sort_by_cell
    from pfsph.staleness import missed_pair
    periodic = PERIODICITIES[name]
    h, skin = 0.9, 0.1
    cutoff = h + skin
    grid = make_grid(LOWER, UPPER, cutoff, periodic, cells_per_cutoff=2)
    length = UPPER - LOWER
    inv = inverse_lengths(grid)
    rng = np.random.default_rng(11)

    def image(d):
        return np.where(periodic, d - length * np.round(d / length), d)

    outcomes = []
    for trial in range(120):
        ref = _points(rng, 150, periodic, spill=0.5)
        solid = _points(rng, 60, periodic, spill=0.5)
        order, start = sort_by_cell(ref, grid)
        ref = ref[order].copy()
        s_order, s_start = sort_by_cell(solid, grid)
        solid = solid[s_order].copy()
        move = rng.normal(0.0, 0.012, ref.shape)
        fast = rng.choice(len(ref), rng.integers(1, 4), replace=False)
        move[fast] = rng.normal(0.0, 0.15, (len(fast), 3))
        if trial % 3 == 0:
            # two particles from just outside the list cutoff move towards each other,
            # both by more than skin/2: only the suspect-suspect test can see them meet
            then = np.linalg.norm(image(ref[:, None] - ref[None]), axis=2)
            i, j = np.argwhere((then >= cutoff) & (then < cutoff + 0.25))[trial % 7]
            towards = image(ref[j] - ref[i])
            step = 0.5 * (then[i, j] - 0.8 * h) / then[i, j] * towards
            move[i], move[j] = step, -step
        pos = ref + move
        pos = np.where(periodic, LOWER + np.mod(pos - LOWER, length), pos)
        disp = np.linalg.norm(image(pos - ref), axis=1)
        mask = disp > 0.5 * skin
        suspects = np.flatnonzero(mask).astype(np.int64)
        got = missed_pair(suspects, mask, pos, ref, start, solid, s_start,
                          disp[suspects] > skin, grid.lower, grid.cell_size, grid.dims,
                          grid.periodic, grid.box_length, inv, h, 0.5 * skin,
                          cutoff ** 2 * (1 - 1e-9))
        now = np.linalg.norm(image(pos[:, None] - pos[None]), axis=2)
        then = np.linalg.norm(image(ref[:, None] - ref[None]), axis=2)
        now_s = np.linalg.norm(image(pos[:, None] - solid[None]), axis=2)
        then_s = np.linalg.norm(image(ref[:, None] - solid[None]), axis=2)
        np.fill_diagonal(now, np.inf)
        expect = bool(np.any((now < h) & (then >= cutoff)) or np.any((now_s < h) & (then_s >= cutoff)))
        assert got == expect, f"trial {trial}"
        outcomes.append(expect)
    assert 0.2 < np.mean(outcomes) < 0.8, np.mean(outcomes)   # both answers, often


def test_missed_pair_finds_a_pair_that_came_within_reach():
    from pfsph.neighbours import inverse_lengths, make_grid, sort_by_cell
    from pfsph.staleness import missed_pair
    h, skin = 1.0, 0.1
    grid = make_grid([0, 0, 0], [10, 10, 10], h + skin, cells_per_cutoff=2)
    ref = np.array([[2.0, 5.0, 5.0], [3.2, 5.0, 5.0], [8.0, 5.0, 5.0]])   # 1.2 apart: unlisted
    order, start = sort_by_cell(ref, grid)
    ref = ref[order].copy()
    solid = np.array([[5.0, 2.0, 5.0]])
    s_order, s_start = sort_by_cell(solid, grid)
    inv = inverse_lengths(grid)

    def call(pos, moved):
        mask = np.zeros(len(pos), dtype=np.bool_)
        mask[moved] = True
        d2 = ((pos - ref) ** 2).sum(axis=1)
        return missed_pair(np.asarray(moved, dtype=np.int64), mask, pos, ref, start, solid,
                           s_start, d2[moved] > skin * skin, grid.lower, grid.cell_size,
                           grid.dims, grid.periodic, grid.box_length, inv, h, 0.5 * skin,
                           (h + skin) ** 2 * (1 - 1e-9))
    i0 = int(np.flatnonzero(order == 0)[0])
    i2 = int(np.flatnonzero(order == 2)[0])
    pos = ref.copy()
    pos[i0, 0] += 0.25                      # 0.95 from the other: within h, unlisted
    assert call(pos, [i0])
    pos = ref.copy()
    pos[i0, 0] -= 0.25                      # moved away: nothing new within h
    assert not call(pos, [i0])
    pos = ref.copy()
    pos[i2] = [5.0, 2.6, 5.0]               # the far particle flew to 0.6 above the solid
    assert call(pos, [i2])
    pos[i2] = [5.0, 3.3, 5.0]               # 1.3 above it: within no one's reach
    assert not call(pos, [i2])
