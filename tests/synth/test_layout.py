"""Layout geometry on its own: rectangles, the side table, facing intervals, openings, validation."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from panav.synth.archetypes import place_doors, split_hallways
from panav.synth.layout import SIDES, Layout, Rect, Region, facing, hallway_conflict, wall_thickness
from panav.synth.sampling import door_strip, wall_segment
from panav.synth.truth import derive_truth

t = wall_thickness


def test_side_table_is_consistent():
    for name, s in SIDES.items():
        assert SIDES[s.opposite].opposite == name
        assert SIDES[s.opposite].normal == (-s.normal[0], -s.normal[1])
        assert s.axis == (0 if s.normal[0] == 0 else 1)


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(0.5, 20), st.floats(0.5, 20), st.sampled_from("SNWE"),
       st.floats(0.0, 1.0))
def test_facing_finds_a_neighbour_placed_beyond_each_side(x, y, w, h, side, gap):
    a = Rect(x, x + w, y, y + h)
    n = SIDES[side].normal
    b = a.shifted(n[0] * (w + gap), n[1] * (h + gap))
    iv = facing(a, side, b, gap)
    assert iv == pytest.approx(a.span(SIDES[side].axis))
    assert facing(a, SIDES[side].opposite, b, gap) is None
    assert a.gap(b) == pytest.approx(gap, abs=1e-9)


def _tiny() -> Layout:
    """A corridor with one office on each side; the office south of it opens north."""
    hall = Region("hallway_1", "hallway", Rect(0, 12, 0, 2))
    north = Region("office_1", "office", Rect(0, 4, 2 + t, 6), ("S",))
    south = Region("office_2", "office", Rect(6, 10, -4, -t), ("N",))
    return Layout("test", (hall, north, south))


def test_doors_open_onto_the_hallway_in_front_and_leave_holes_on_both_sides():
    lay = place_doors(_tiny(), np.random.default_rng(0))
    assert {(d.room, d.hallway, d.side) for d in lay.doors} == {("office_1", "hallway_1", "S"),
                                                              ("office_2", "hallway_1", "N")}
    lay.validate()
    holes = lay.openings(lay.region("hallway_1"))
    assert len(holes["N"]) == 1 and len(holes["S"]) == 1 and not holes["W"] and not holes["E"]
    d = next(d for d in lay.doors if d.room == "office_2")
    assert lay.openings(lay.region("office_2"))["N"] == [(*d.interval_m, "door")]
    x0, x1, y0, y1 = door_strip(lay.region("office_2").rect, "N", *d.interval_m)
    assert (y0, y1) == pytest.approx((-t, 0.0))
    assert wall_segment(lay.region("office_2").rect, "N") == ((6, -t), (10, -t))


def test_split_keeps_doors_on_the_piece_in_front_and_truth_joins_the_pieces():
    lay = place_doors(_tiny(), np.random.default_rng(1))
    lay2 = split_hallways(lay, 2, np.random.default_rng(0))
    halls = lay2.by_kind("hallway")
    assert len(halls) == 2
    for d in lay2.doors:
        iv = facing(lay2.region(d.room).rect, d.side, lay2.region(d.hallway).rect, t)
        assert iv and iv[0] <= d.interval_m[0] and d.interval_m[1] <= iv[1]
    truth = derive_truth(lay2)
    assert sorted(h.name for h in halls) in [sorted(e) for e in truth["edges"]]
    assert len(truth["junctions"]) == 1


def test_validation_rejects_overlaps_bad_doors_and_ambiguous_hallways():
    a = Region("hallway_1", "hallway", Rect(0, 10, 0, 2))
    with pytest.raises(ValueError, match="overlaps"):
        Layout("x", (a, Region("office_1", "office", Rect(5, 8, 1, 5)))).validate()
    near = Region("hallway_2", "hallway", Rect(0, 10, 5.5, 7.5))  # 3.5 m apart, no junction
    assert "junction" in hallway_conflict([a, near])
    far = Region("hallway_2", "hallway", Rect(0, 10, 6.5, 8.5))
    assert hallway_conflict([a, far]) is None
    with pytest.raises(ValueError, match="faces no hallway"):
        place_doors(Layout("x", (a, Region("office_1", "office", Rect(0, 4, 3, 6), ("S",)))), np.random.default_rng(0))


def test_mirroring_flips_rectangles_and_door_sides():
    lay = _tiny().mirrored(1)
    assert lay.region("office_1").door_sides == ("N",)
    assert lay.region("office_1").rect.y1 < lay.region("hallway_1").rect.y0
    place_doors(lay, np.random.default_rng(0)).validate()
