"""The grid frame (Nav2 map_server convention): row 0 north, origin = lower-left corner."""
from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from panav.errors import InputError
from panav.maps import Grid

grids = st.builds(lambda res, ox, oy, h, w: Grid(res, (ox, oy), (h, w)),
                  st.sampled_from([0.01, 0.02, 0.05, 0.1, 0.25]), st.floats(-500, 500), st.floats(-500, 500),
                  st.integers(1, 3000), st.integers(1, 3000))


@given(grids, st.data())
def test_cell_to_world_to_cell_is_identity(grid, data):
    r = data.draw(st.integers(0, grid.height - 1))
    c = data.draw(st.integers(0, grid.width - 1))
    x, y = grid.cell_to_world(r, c)
    rr, cc = grid.world_to_cell(x, y)
    assert (int(rr), int(cc)) == (r, c)


@given(grids, st.floats(0.001, 0.999), st.floats(0.001, 0.999))
def test_world_point_lies_in_its_cell(grid, fx, fy):
    x0, x1, y0, y1 = grid.extent_m
    x, y = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
    r, c = grid.world_to_cell(x, y)
    assert grid.contains(r, c)
    cx, cy = grid.cell_to_world(r, c)
    assert abs(cx - x) <= grid.resolution / 2 + 1e-6 and abs(cy - y) <= grid.resolution / 2 + 1e-6


def test_row_zero_is_north_and_origin_is_lower_left():
    g = Grid(0.5, (10.0, 20.0), (4, 6))
    x, y = g.cell_to_world(3, 0)  # the lower-left cell
    assert (x, y) == (10.25, 20.25)
    _, y_top = g.cell_to_world(0, 0)
    assert y_top == 20.0 + 4 * 0.5 - 0.25
    assert g.world_to_cell(10.1, 21.9) == (0, 0)
    assert not g.contains(*g.world_to_cell(9.9, 20.1))


def test_bad_grids():
    with pytest.raises(InputError):
        Grid(0.0, (0, 0), (2, 2))
    with pytest.raises(InputError):
        Grid(0.1, (0, 0), (0, 2))
    with pytest.raises(InputError):
        Grid.from_dict({"resolution": 0.1})
