"""Tolerant answer parsing."""
from __future__ import annotations

import pytest

from panav.selection import parse_answer, parse_id


@pytest.mark.parametrize("text,pid", [
    ('{"observation": "o", "reasoning": "r", "path_id": 2}', 2),
    ('```json\n{"observation": "o", "reasoning": "r", "path_id": "2"}\n```', 2),
    ('Let me think. Route 1 passes offices.\n{"path_id": "path_3", "reasoning": "quiet"}\nDone.', 3),
    ('{"reasoning": "a {nested} brace", "path_id": 1}', 1),
    ('first {"path_id": 0} then I changed my mind {"path_id": 4}', 4),
    ('```\n{"Path ID": "Path 2"}\n```', 2),
    ("I choose path_id: 3 because it avoids offices", 3),
    ("I'm sorry, I can't help with that.", None),
    ("", None),
    (None, None),
    ('{"path_id": "the second one"}', None),
    ('{"path_id": true}', None),
])
def test_parse_answer(text, pid):
    assert parse_answer(text).path_id == pid


def test_observation_and_reasoning_are_kept():
    a = parse_answer('{"observation": "seen", "reasoning": "why", "path_id": 1}')
    assert (a.observation, a.reasoning) == ("seen", "why")


def test_parse_id():
    assert [parse_id(v) for v in (2, 2.0, "2", "path_2", "PATH-2", " route 3 ", 2.5, "x2", None)] == \
        [2, 2, 2, 2, 2, 3, None, None, None]
