"""Place cells (docs/model.md section 2): layouts, activations, the centre table."""

from types import SimpleNamespace

import numpy as np
import pytest
from authors_format import REFERENCE, needs_reference

from pcnav.config import PlaceCellConfig, WorldConfig
from pcnav.core.place_cells import PlaceCellError, PlaceCells, uncovered_spot, uniform_shape
from pcnav.errors import PcnavError
from pcnav.sim.world import World

ARENA = WorldConfig().arena


@pytest.fixture(scope="module")
def uniform():
    return PlaceCells.uniform(PlaceCellConfig(), ARENA)


def brute_force(cells, xy):
    d2 = ((cells.centres - xy) ** 2).sum(axis=1)
    raw = np.where(d2 < cells.radii ** 2, cells.alpha ** (d2 / cells.radii ** 2), 0.0)
    return raw


def test_uniform_layout_is_the_20_by_28_grid(uniform):
    assert uniform.centres.shape == (560, 2) and len(uniform) == 560
    np.testing.assert_array_equal(uniform.centres[:20, 0], np.linspace(-1.1, 1.1, 20))
    np.testing.assert_array_equal(uniform.centres[::20, 1], np.linspace(-1.5, 1.5, 28))
    assert (uniform.radii == 0.16).all() and uniform.alpha == 0.001


def test_activation_is_one_at_centre_alpha_at_border_zero_outside(uniform):
    centre = uniform.centres[250]
    idx, raw, _ = uniform.activations(centre)
    assert raw[idx == 250][0] == 1.0
    east = np.array([1.0, 0.0])
    idx, raw, _ = uniform.activations(centre + 0.16 * (1 - 1e-9) * east)
    assert raw[idx == 250][0] == pytest.approx(0.001, rel=1e-6)
    for d in (0.16, 0.17):
        idx, _, _ = uniform.activations(centre + d * east)
        assert 250 not in idx


def test_normalised_activations_sum_to_one(uniform):
    for xy in ([0.0, 0.0], [-1.1, -1.5], [0.33, -0.71]):
        _, raw, p = uniform.activations(xy)
        assert p.sum() == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(p, raw / raw.sum())


@pytest.mark.parametrize("mixed", [False, True])
def test_sparse_activations_equal_brute_force(uniform, mixed):
    rng = np.random.default_rng(7)
    cells = uniform
    if mixed:  # several radii mixed, and a layout that is not a grid
        cells = PlaceCells(rng.uniform([-1.1, -1.5], [1.1, 1.5], (300, 2)),
                           rng.choice([0.08, 0.16, 0.3], 300), 0.001)
    for xy in rng.uniform([-1.2, -1.6], [1.2, 1.6], (1000, 2)):
        idx, raw, p = cells.activations(xy)
        assert idx.dtype == np.int64 and (np.diff(idx) > 0).all()
        expected = brute_force(cells, xy)
        np.testing.assert_array_equal(idx, np.flatnonzero(expected))
        np.testing.assert_allclose(raw, expected[idx], rtol=0, atol=1e-12)
        if len(idx):
            np.testing.assert_allclose(p, expected[idx] / expected.sum(), rtol=0, atol=1e-12)


def test_no_active_cell_gives_empty_arrays(uniform):
    for xy in ([5.0, 5.0], [-1.3, 0.0]):
        idx, raw, p = uniform.activations(xy)
        assert len(idx) == len(raw) == len(p) == 0 and idx.dtype == np.int64


def test_centre_table_matches_activations_at_each_centre(uniform):
    table = uniform.centre_activations()
    assert table.indptr.shape == (561,)
    for i in (0, 19, 250, 559):
        lo, hi = table.indptr[i], table.indptr[i + 1]
        idx, raw, p = uniform.activations(uniform.centres[i])
        assert i in table.indices[lo:hi]
        np.testing.assert_array_equal(table.indices[lo:hi], idx)
        np.testing.assert_array_equal(table.raw[lo:hi], raw)
        np.testing.assert_array_equal(table.normalised[lo:hi], p)


def test_csv_layout_and_config(tmp_path):
    (tmp_path / "cells.csv").write_text("x,y,r\n0,0,0.1\n\n0.05,0,0.2\n")
    cells = PlaceCells.from_config(PlaceCellConfig(layout="cells.csv"), ARENA, tmp_path)
    np.testing.assert_array_equal(cells.centres, [[0, 0], [0.05, 0]])
    np.testing.assert_array_equal(cells.radii, [0.1, 0.2])
    idx, raw, _ = cells.activations([0.0, 0.0])
    np.testing.assert_allclose(raw, [1.0, 0.001 ** (0.05 ** 2 / 0.2 ** 2)])


@pytest.mark.parametrize("text, reason", [
    ("", "empty file"),
    ("a,b,c\n0,0,1\n", ":1: header must be x,y,r"),
    ("x,y,r\n0,0,0.1\n0,0\n", ":3: expected 3 values"),
    ("x,y,r\n0,zero,0.1\n", ":2: not a number"),
    ("x,y,r\n0,0,-0.1\n", ":2: radius must be > 0"),
    ("x,y,r\n0,nan,0.1\n", ":2: values must be finite"),
    ("x,y,r\n", "no cells"),
])
def test_bad_csv_names_file_line_and_reason(tmp_path, text, reason):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(PlaceCellError, match=reason) as err:
        PlaceCells.from_csv(path, 0.001)
    assert str(path) in str(err.value) and isinstance(err.value, PcnavError)


def test_missing_csv_and_bad_alpha(tmp_path):
    with pytest.raises(PcnavError, match="no such place-cell file"):
        PlaceCells.from_csv(tmp_path / "missing.csv", 0.001)
    with pytest.raises(PcnavError, match="alpha"):
        PlaceCells.uniform(PlaceCellConfig(alpha=0.0), ARENA)


def test_the_uniform_grid_written_as_a_csv_loads_as_itself(uniform, tmp_path):
    path = tmp_path / "grid.csv"
    rows = zip(uniform.centres, uniform.radii, strict=True)
    path.write_text("x,y,r\n" + "".join(f"{float(x)!r},{float(y)!r},{float(r)!r}\n"
                                        for (x, y), r in rows))
    cells = PlaceCells.from_csv(path, 0.001)
    np.testing.assert_array_equal(cells.centres, uniform.centres)
    np.testing.assert_array_equal(cells.radii, uniform.radii)


@needs_reference
def test_authors_layout_is_the_uniform_grid(uniform):
    cells = PlaceCells.from_csv(REFERENCE / "u16_20.csv", 0.001)
    np.testing.assert_allclose(cells.centres, uniform.centres, atol=1e-12)
    np.testing.assert_allclose(cells.radii, uniform.radii)


def test_a_world_that_names_its_layout_runs_with_it_unless_the_config_names_one(tmp_path):
    (tmp_path / "own.csv").write_text("x,y,r\n0.0,0.0,0.2\n0.1,0.1,0.2\n")
    (tmp_path / "config.csv").write_text("x,y,r\n0.5,0.5,0.3\n")
    arena = WorldConfig().arena
    world = SimpleNamespace(arena=arena, place_cells=str(tmp_path / "own.csv"),
                            source=str(tmp_path / "w.toml"))
    plain = SimpleNamespace(arena=arena, place_cells=None, source=str(tmp_path / "w.toml"))
    grid = PlaceCellConfig()
    np.testing.assert_array_equal(PlaceCells.for_world(grid, world).centres,
                                  [[0.0, 0.0], [0.1, 0.1]])
    assert len(PlaceCells.for_world(grid, plain)) == 20 * 28
    # A CSV layout of the config wins over the world's, and is relative to the world file.
    csv_layout = PlaceCellConfig(layout="config.csv")
    for w in (world, plain):
        np.testing.assert_array_equal(PlaceCells.for_world(csv_layout, w).centres, [[0.5, 0.5]])


def open_world(arena, walls=(), thickness=0.01):
    return World("open", arena, np.array(walls, dtype=float).reshape(-1, 4),
                 np.array([[0.0, 0.0]]), np.array([0.5, 0.5]), 0.1, thickness)


def test_the_default_grid_keeps_the_papers_density_at_two_arena_sizes():
    paper = PlaceCells.for_world(PlaceCellConfig(), open_world(ARENA))
    assert len(paper) == 560  # exactly the paper's 20 x 28 grid, as in Table I
    np.testing.assert_array_equal(paper.centres, PlaceCells.uniform(
        PlaceCellConfig(columns=20, rows=28), ARENA).centres)
    big = (-2.2, 2.2, -3.0, 3.0)  # twice as wide and long: four times the area
    cells = PlaceCells.for_world(PlaceCellConfig(), open_world(big))
    assert uniform_shape(PlaceCellConfig(), big) == (39, 55) and len(cells) == 2145
    # Grid squares per m^2 (the borders' extra row and column aside) as in the paper's.
    assert 38 * 54 / (4.4 * 6.0) == pytest.approx(19 * 27 / (2.2 * 3.0))
    spacing = np.diff(np.unique(cells.centres[:, 0]))[0], np.diff(np.unique(cells.centres[:, 1]))[0]
    assert spacing == pytest.approx((2.2 / 19, 3.0 / 27)) and (cells.radii == 0.16).all()
    # Explicit columns and rows stay honoured, one of them alone too.
    assert uniform_shape(PlaceCellConfig(columns=10, rows=12), big) == (10, 12)
    assert uniform_shape(PlaceCellConfig(columns=10), big) == (10, 55)


def test_the_coverage_check_refuses_a_stretched_grid():
    big = open_world((-2.2, 2.2, -3.0, 3.0))
    stretched = PlaceCells.uniform(PlaceCellConfig(columns=20, rows=28), big.arena)
    (x, y), depth = uncovered_spot(stretched, big)
    # The centre of a grid square: 0.1605 m from its four corners' centres, 0.16 m fields.
    assert depth == pytest.approx(np.hypot(4.4 / 38, 6.0 / 54) - 0.16)
    assert np.isclose((x + 2.2) % (4.4 / 19), 2.2 / 19) and np.isclose((y + 3.0) % (6.0 / 27),
                                                                          3.0 / 27)
    assert uncovered_spot(PlaceCells.for_world(PlaceCellConfig(), big), big) is None
    # Space inside a wall box needs no field: a wall 0.05 m thick over the gap between
    # two fields (|x| < 0.023 m) leaves none free.
    cells = PlaceCells(np.array([[-0.5, 0.0], [0.5, 0.0]]), np.array([0.48, 0.48]), 0.001)
    arena = (-0.9, 0.9, -0.05, 0.05)
    assert abs(uncovered_spot(cells, open_world(arena))[0][0]) < 0.023
    assert uncovered_spot(cells, open_world(arena, [[0.0, -0.05, 0.0, 0.05]], 0.05)) is None
