"""The promise tests share the VLM test server of the selection tests (a real HTTP server on 127.0.0.1)."""
from __future__ import annotations

import pytest

from tests.selection.conftest import FakeVLM


@pytest.fixture
def vlm_server():
    s = FakeVLM()
    yield s
    s.close()
