"""The risk field pinned against direct computations on small hand-made grids."""
from __future__ import annotations

import numpy as np
import pytest

from panav.evaluation import p_risk, risk_field


def _corridor():
    """One row: office (id 0) | hallway (id 1) x 9 | WC (id 2); plus an unroomed cell."""
    room_id = np.array([[0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, -1]], np.int32)
    return room_id, ["office", "hallway", "WC"]


def test_corridor_field_is_the_formula():
    room_id, types = _corridor()
    f = risk_field(room_id, types, start_id=2, goal_id=2, sigma_d=15)  # start = goal = the WC
    # domain: office + hallway; d = 0 on the office, then 1, 2, ... cells along the hallway
    d = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9], float)
    sigma = (9 + 1) / 15
    np.testing.assert_allclose(f.d[0, :10], d, atol=1e-9)
    np.testing.assert_allclose(f.G[0, :10], np.exp(-d ** 2 / (2 * sigma ** 2)), rtol=1e-9)
    assert f.sigma == pytest.approx(sigma)
    far = np.exp(-15 ** 2 / 2)
    assert f.G[0, 10] == pytest.approx(far) and f.G[0, 11] == pytest.approx(far)  # excluded WC, unroomed cell
    assert f.G[0, 0] == 1.0


def test_start_and_goal_rooms_are_excluded_even_if_they_are_offices():
    room_id = np.array([[0, 1, 1, 1, 2]], np.int32)
    f = risk_field(room_id, ["office", "hallway", "office"], start_id=0, goal_id=2)
    assert not f.sensitive.any() and (f.G == np.exp(-15 ** 2 / 2)).all()
    f2 = risk_field(room_id, ["office", "hallway", "office"], start_id=0, goal_id=1)
    assert f2.sensitive[0, 4] and not f2.domain[0, 0] and not f2.domain[0, 1]
    assert f2.G[0, 4] == 1.0 and f2.G[0, 0] == pytest.approx(np.exp(-15 ** 2 / 2))


def test_sigma_rule_and_2d_fast_marching_against_skfmm_directly():
    import skfmm

    rng = np.random.default_rng(3)
    room_id = rng.integers(-1, 5, (30, 40)).astype(np.int32)
    room_id[5:12, 5:15] = 0  # an office block
    room_id[20:28, 25:35] = 3  # a conference room
    types = ["office", "hallway", "hallway", "conferenceRoom", "WC"]
    f = risk_field(room_id, types, start_id=4, goal_id=2, sigma_d=10)
    domain = (room_id >= 0) & (room_id != 4) & (room_id != 2)
    sens = domain & np.isin(room_id, [0, 3])
    phi = np.ma.MaskedArray(np.where(sens, 0.0, 1.0), mask=~domain)
    d = np.ma.filled(skfmm.distance(phi, dx=1.0).astype(float), np.nan)
    d[sens] = 0
    ok = domain & np.isfinite(d)
    mu = d[ok].max() + 1
    d = np.where(ok, d, mu)
    sigma = mu / 10
    G = np.where(domain, np.exp(-d ** 2 / (2 * sigma ** 2)), np.exp(-10 ** 2 / 2))
    np.testing.assert_allclose(f.G, G, rtol=1e-12)
    assert f.sigma == pytest.approx(sigma)
    assert f.G.max() == 1.0 and (f.G[sens] == 1.0).all()


def test_p_risk_of_a_known_path_counts_every_visit():
    room_id, types = _corridor()
    f = risk_field(room_id, types, start_id=2, goal_id=2)
    cells = np.array([[0, 3], [0, 2], [0, 1], [0, 2], [0, 3]])  # passes cell 2 twice
    sigma = 10 / 15
    g = lambda k: np.exp(-k ** 2 / (2 * sigma ** 2))
    assert p_risk(f.G, cells) == pytest.approx(2 * g(3) + 2 * g(2) + g(1))
    assert p_risk(f.G, np.empty((0, 2), int)) == 0.0


def test_bad_sigma_d():
    room_id, types = _corridor()
    with pytest.raises(Exception, match="sigma-d"):
        risk_field(room_id, types, 2, 2, sigma_d=0)


def test_a_room_not_yet_labelled_is_a_source_as_an_office_is():
    """``--rooms auto`` types every room ``room`` until it is labelled: the field takes it for an office (occupied,
    as the privacy rule does), so an unlabelled map's P_risk is not zero everywhere; named alone, ``room`` is a
    source too, and without ``office`` among the sources it is not."""
    room_id, _ = _corridor()
    labelled = risk_field(room_id, ["office", "hallway", "WC"], start_id=2, goal_id=2)
    auto = risk_field(room_id, ["room", "hallway", "room"], start_id=2, goal_id=2)
    np.testing.assert_allclose(auto.G, labelled.G)
    assert auto.sensitive[0, 0] and not auto.sensitive[0, 1:].any()
    assert risk_field(room_id, ["room", "hallway", "room"], 2, 2, sensitive_types=("room",)).sensitive[0, 0]
    assert not risk_field(room_id, ["room", "hallway", "room"], 2, 2,
                          sensitive_types=("conferenceRoom",)).sensitive.any()
    with pytest.raises(Exception, match="--sensitive"):
        risk_field(room_id, ["room", "hallway", "room"], 2, 2, sensitive_types=("rooms",))
