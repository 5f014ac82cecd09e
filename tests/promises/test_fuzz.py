"""Promise check by mutation (see :mod:`tests.promises.fuzzing`): a short run in ``make test``, a long one in
``make test-slow``. Every failure a run finds becomes a plain regression test in the promise files."""
from __future__ import annotations

import os
import threading

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.promises import fuzzing as F
from tests.selection.conftest import FakeVLM, Reply

KINDS = ["pcd_ascii", "pcd_binary", "pcd_compressed", "ply", "las", "e57", "obj", "glb", "map_yaml", "map_pgm",
         "map_png", "rooms_yaml", "episodes", "vlm_reply"]


class Fuzz(tuple):
    """(cases, run), with a short repr (hypothesis prints the test's arguments on a failure)."""

    def __new__(cls, cases, run):
        return super().__new__(cls, (cases, run))

    def __repr__(self) -> str:
        return "fuzz"


@pytest.fixture(scope="module")
def fuzz(small_mapdir, tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz")
    cases = F.seeds(base, small_mapdir)
    worker = F.Worker(F.env_for(base))
    server = FakeVLM()
    reply = {"text": b""}
    server.script = lambda i, body: Reply(reply["text"].decode("utf-8", "replace"))
    counter = iter(range(10 ** 9))
    lock = threading.Lock()

    def run(kind, data):
        with lock:
            root = base / f"case_{next(counter)}"
        reply["text"] = data if kind == "vlm_reply" else b""
        return F.check(cases[kind], data if kind != "vlm_reply" else cases[kind].files["reply.txt"], worker, root,
                       vlm_url=server.url)

    yield Fuzz(cases, run)
    worker.close()
    server.close()


@pytest.mark.parametrize("kind", KINDS)
def test_every_seed_is_valid(fuzz, kind):
    """The unmutated inputs build (or plan, or evaluate): the mutations start from files panav reads."""
    cases, run = fuzz
    r = run(kind, cases[kind].files[cases[kind].target])
    assert r["code"] == 0, r["err"]


def _fuzz(fuzz, data, kinds):
    cases, run = fuzz
    kind = data.draw(st.sampled_from(kinds), label="kind")
    ops = data.draw(F.mutation, label="edits")
    run(kind, F.mutate(cases[kind].files[cases[kind].target], ops))


short = settings(max_examples=int(os.environ.get("PANAV_FUZZ_EXAMPLES", "14")), deadline=None, derandomize=True,
                 database=None, suppress_health_check=list(HealthCheck), print_blob=True)
long = settings(max_examples=int(os.environ.get("PANAV_FUZZ_EXAMPLES_SLOW", "300")), deadline=None,
                derandomize=True, database=None, suppress_health_check=list(HealthCheck), print_blob=True)


@short
@given(data=st.data())
def test_mutated_inputs_keep_the_promise(fuzz, data):
    _fuzz(fuzz, data, KINDS)


@pytest.mark.slow
@pytest.mark.timeout(1800)
@long
@given(data=st.data())
def test_mutated_inputs_keep_the_promise_long(fuzz, data):
    _fuzz(fuzz, data, KINDS)
