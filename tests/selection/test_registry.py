"""The selector registry, the immutable selection input and the explicit VLM request limits."""
from __future__ import annotations

import dataclasses
import threading

import pytest

from panav.errors import InputError
from panav.maps import load_bundle
from panav.pipeline import PlanOptions, plan_candidates, selection_input
from panav.selection import (RateLimiters, VLMOptions, get_selector, register, run_selector, selector_names,
                             selectors_help)


@pytest.fixture(scope="module")
def inp(small_mapdir):
    b = load_bundle(small_mapdir)
    opts = PlanOptions()
    plan, pics = plan_candidates(b, "office_1", "WC_1", "send a classified file", opts)
    return selection_input(plan, b, pics.payload, pics.mime, opts)


def test_every_name_comes_from_the_registry():
    names = selector_names()
    assert names[:3] == ("shortest", "privacy", "vlm") and "privacy-path" in names
    assert set(selector_names(vlm=False)) == {n for n in names if "vlm" not in n}
    assert all(f"{n}:" in selectors_help() for n in names)
    with pytest.raises(ValueError, match="registered twice"):
        register("shortest", help="again")(lambda inp: None)
    with pytest.raises(InputError) as e:
        get_selector("privacy_path")
    assert "did you mean privacy-path" in e.value.hint
    assert get_selector("vlm:fast").name == "vlm:fast" and get_selector("vlm:fast").needs_vlm


def test_the_selection_input_is_immutable_and_its_copies_share_the_work(inp, monkeypatch):
    with pytest.raises(dataclasses.FrozenInstanceError):
        inp.plan = None
    import panav.selection.base as reg

    calls = []
    real = reg.exposure_layer
    monkeypatch.setattr(reg, "exposure_layer", lambda *a, **k: calls.append(1) or real(*a, **k))
    first = run_selector("privacy", inp)
    plan2 = inp.plan.with_selection(first)
    second = run_selector("privacy", inp.with_plan(plan2))  # a copy for the next selector: no new layer
    assert first.selected == second.selected and len(calls) <= 1
    assert inp.plan.selector is None  # the original plan is unchanged


def test_limiters_are_explicit_objects_with_no_shared_state():
    a = VLMOptions("m", base_url="http://127.0.0.1:1/v1", max_concurrency=1)
    b = dataclasses.replace(a, name="other")
    one, two = RateLimiters(), RateLimiters()
    assert one.for_options(a) is one.for_options(a)  # one profile, one budget within an object
    assert one.for_options(a) is not one.for_options(b)  # another profile, another budget
    assert one.for_options(a) is not two.for_options(a)  # nothing shared between objects (no process state)
    lim = one.for_options(a)
    assert lim.acquire(until=float("inf"))
    got = []
    t = threading.Thread(target=lambda: got.append(lim.acquire(until=0.0)))  # the only slot is taken
    t.start()
    t.join()
    assert got == [False]
    lim.release()
