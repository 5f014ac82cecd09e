"""privacy-path-vlm against a real local OpenAI-compatible server: one image per request, median weights,
fallback to the rule weights, the weights in plan.json."""
from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import pytest
from PIL import Image

from panav.cli import main
from panav.errors import ExitStatus

from .conftest import Reply


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "noconfig"))


def weights_reply(sens: dict) -> Reply:
    return Reply("Let me look at the map.\n```json\n" + json.dumps(
        {"observation": "offices line the north corridor", "reasoning": "people work there",
         "sensitivity": sens}) + "\n```")


def run(capsys, mapdir, out, server, *extra):
    code = main(["plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "--instruction",
                 "send a classified file from the office to the HR office", "-o", str(out),
                 "--selector", "privacy-path-vlm", "--vlm-base-url", server.url, "--vlm-model", "test-vlm",
                 *map(str, extra)])
    cap = capsys.readouterr()
    p = Path(out) / "plan.json"
    return code, (json.loads(p.read_text()) if p.exists() else None), cap.err


def test_one_labelled_picture_per_request_and_the_median_weights_are_used(small_mapdir, tmp_path, capsys,
                                                                          vlm_server):
    from panav.maps import load_bundle

    b = load_bundle(small_mapdir)
    others = [r for r in b.rooms if r.type != "hallway" and r.name not in ("office_1", "WC_1")]
    target = others[0].name
    values = [0.2, 0.9, 0.4, 0.9, 0.1]
    vlm_server.script = lambda i, body: weights_reply({target: values[i % 5], "no_such_room": 0.5,
                                                       others[-1].name: "0.3"})
    code, plan, err = run(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0, err
    assert len(vlm_server.requests) == 5  # one request per sample
    for req in vlm_server.requests:
        system, user = req["body"]["messages"]
        assert "sensitivity" in system["content"] and "step by step" in system["content"]
        text = user["content"][0]["text"]
        assert "send a classified file" in text and all(f"- {r.name}: {r.type}" in text for r in others)
        assert "office_1:" not in text  # start and goal are not asked about
        images = [p for p in user["content"] if p["type"] == "image_url"]
        assert len(images) == 1
        head, data = images[0]["image_url"]["url"].split(",", 1)
        assert head == "data:image/jpeg;base64"
        assert Image.open(io.BytesIO(base64.b64decode(data))).format == "JPEG"
    rec = plan["selection"]["privacy_path"]
    assert plan["selector"] == "privacy-path-vlm" and rec["weights_source"].startswith("vlm")
    assert rec["room_weights"][target] == pytest.approx(0.4)  # the median of 0.2, 0.9, 0.4, 0.9, 0.1
    assert rec["room_weights"][others[-1].name] == pytest.approx(0.3)  # "0.3" is read as a number
    assert rec["weight_source_per_room"][target] == "vlm"
    assert len(rec["samples"]) == 5 and all(s["valid"] for s in rec["samples"])
    c = next(c for c in plan["candidates"] if c["id"] == plan["selected"])
    assert c["kind"] == "privacy-path"
    assert (tmp_path / "p" / f"candidate_{c['id']}.png").is_file()


def test_bad_answers_fall_back_to_the_rule_weights_and_say_so(small_mapdir, tmp_path, capsys, vlm_server):
    bad = [Reply("I cannot help with that."), weights_reply({"office_2": 7.0}), Reply(status=500),
           weights_reply({"office_2": -1}), Reply("")]
    vlm_server.script = lambda i, body: bad[i % len(bad)]
    code, plan, err = run(capsys, small_mapdir, tmp_path / "p", vlm_server, "--on-vlm-failure", "privacy-path",
                          "--vlm-retries", "0")
    assert code == 0, err
    rec = plan["selection"]["privacy_path"]
    assert rec["weights_source"] == "rule (fallback)"
    assert plan["selection"]["fallback"]["selector"] == "privacy-path" and "valid vote" in plan["selection"]["fallback"]["reason"]
    assert "warning" in err
    code, plan, err = run(capsys, small_mapdir, tmp_path / "r", vlm_server, "--on-vlm-failure", "privacy",
                          "--vlm-retries", "0")
    assert code == 0 and plan["selector"] == "privacy" and plan["selection"]["fallback"]["selector"] == "privacy"
    code, plan, err = run(capsys, small_mapdir, tmp_path / "q", vlm_server, "--vlm-retries", "0", "--no-cache")
    assert code == ExitStatus.VLM_FAILURE and "VLM room weights failed" in err


def test_weights_parser_accepts_only_numbers_in_range_for_known_rooms():
    from panav.selection import parse_sensitivities

    names = ["office_2", "WC_1"]
    w, err, _, _ = parse_sensitivities('{"sensitivity": {"office_2": 0.7, "WC_1": true, "x": 0.1}}', names)
    assert w == {"office_2": 0.7} and err is None
    for bad in ('{"sensitivity": {"office_2": 1.5}}', '{"sensitivity": {"office_2": "high"}}', "no json", "",
                '{"path_id": 1}', '{"sensitivity": {"office_2": 1e400}}'):
        assert parse_sensitivities(bad, names)[0] is None, bad
