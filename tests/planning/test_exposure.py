"""The exposure layer: walking distance through doors, walls shield, units in metres."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from panav.errors import InputError
from panav.planning import exposure_layer, path_exposure


def _corridor(res=0.02):
    """An office (room 0) above a corridor (room 1), a wall between them with one 1 m door.

    Returns room_id, free, and the door's middle cell on the corridor side; 10 m x 6 m.
    """
    n = lambda m: int(round(m / res))  # noqa: E731
    H, W = n(6.0), n(10.0)
    room = np.full((H, W), -1, np.int32)
    free = np.zeros((H, W), bool)
    room[: n(3.0), :] = 0
    room[n(3.2):, :] = 1
    free[: n(3.0), :] = True
    free[n(3.2):, :] = True
    d0, d1 = n(4.5), n(5.5)
    room[n(3.0):n(3.2), d0:d1] = 0  # the door opening belongs to the office (its floor runs through)
    free[n(3.0):n(3.2), d0:d1] = True
    return room, free, (n(3.2), (d0 + d1) // 2)


def test_falls_off_linearly_with_walking_distance_from_the_door():
    res = 0.02
    room, free, (r, c) = _corridor(res)
    E = exposure_layer(room, free, np.array([1.0, 0.0]), resolution=res, range_m=3.0)
    assert E[r, c] == pytest.approx(1.0, abs=0.02)  # right outside the door
    assert E[r + 50, c] == pytest.approx(1 - 1.0 / 3.0, abs=0.02)  # 1 m further into the corridor
    assert E[r, c + 125] == pytest.approx(1 - 2.0 / 3.0, abs=0.03)  # 2 m along the wall from the door edge
    assert E[r, c + 175] == 0.0  # 3 m from the door edge: out of range
    assert E[:150, :].max() == pytest.approx(1.0) and (E[:150] == 1.0).mean() > 0.9  # inside the office
    assert E[~free].max() == 0.0


def test_walls_shield():
    res = 0.02
    room, free, (r, c) = _corridor(res)
    E = exposure_layer(room, free, np.array([1.0, 0.0]), resolution=res, range_m=3.0)
    # a corridor cell right across the 0.2 m wall from the office, 3.5 m along it from the door's edge
    cell = (r, c + 200)
    assert room[r - 11, c + 200] == 0 and free[r - 11, c + 200]  # the office is 0.22 m away as the crow flies
    assert E[cell] == 0.0  # but the walk round through the door is longer than the range
    # with no door at all the corridor sees nothing
    closed = free.copy()
    closed[150:160] = False
    E2 = exposure_layer(room, closed, np.array([1.0, 0.0]), resolution=res, range_m=3.0)
    assert E2[160:].max() == 0.0


def test_weights_add_up_and_excluded_rooms_count_nothing():
    res = 0.02
    room, free, (r, c) = _corridor(res)
    E1 = exposure_layer(room, free, np.array([1.0, 0.0]), resolution=res)
    Eh = exposure_layer(room, free, np.array([0.5, 0.0]), resolution=res)
    np.testing.assert_allclose(Eh, E1 / 2, atol=1e-6)
    assert exposure_layer(room, free, np.array([1.0, 0.0]), resolution=res, exclude=(0,)).max() == 0.0


@settings(max_examples=8, deadline=None)
@given(st.sampled_from([0.02, 0.04, 0.05]), st.floats(1.0, 4.0))
def test_parameters_are_metres_whatever_the_grid(res, range_m):
    room, free, (r, c) = _corridor(res)
    E = exposure_layer(room, free, np.array([1.0, 0.0]), resolution=res, range_m=range_m)
    probe = (r + int(round(0.8 / res)), c)  # 0.8 m out of the door
    # exact to one cell: the distance is measured from the centres of the opening's last cells
    assert E[probe] == pytest.approx(max(0.0, 1 - 0.8 / range_m), abs=res / range_m + 0.01)


def test_path_exposure_integrates_over_metres():
    E = np.ones((5, 5), np.float32)
    cells = np.array([[0, 0], [0, 1], [0, 2]])
    assert path_exposure(E, cells, 0.1) == pytest.approx(0.3)


@pytest.mark.parametrize("kw,match", [({"range_m": 0}, "exposure-range"), ({"range_m": float("nan")}, "exposure-range"),
                                      ({"resolution": -1}, "resolution")])
def test_bad_values(kw, match):
    room, free, _ = _corridor(0.05)
    args = {"resolution": 0.05, **kw}
    with pytest.raises(InputError, match=match):
        exposure_layer(room, free, np.array([1.0, 0.0]), **args)
    with pytest.raises(InputError, match="weights"):
        exposure_layer(room, free, np.array([2.0, 0.0]), resolution=0.05)
