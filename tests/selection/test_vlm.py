"""VLM selection against a real local HTTP server, through the real openai SDK and the real CLI."""
from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from panav.cli import main
from panav.errors import ExitStatus

from .conftest import Reply, answer

SECRET = "sk-test-SECRET-0123456789"


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.delenv("PANAV_VLM_BASE_URL", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "noconfig"))


def plan_cli(capsys, mapdir, outdir, server, *extra, start="office_1", goal="WC_1"):
    code = main(["plan", str(mapdir), "--start", start, "--goal", goal, "--instruction",
                 "send a classified file from the office to the HR office", "-o", str(outdir), "--selector", "vlm",
                 "--vlm-base-url", server.url, "--vlm-model", "test-vlm", *map(str, extra)])
    cap = capsys.readouterr()
    plan = json.loads((Path(outdir) / "plan.json").read_text()) if (Path(outdir) / "plan.json").exists() else None
    return code, plan, cap.out, cap.err


def test_request_holds_instruction_temperature_and_one_image_per_candidate(small_mapdir, tmp_path, capsys,
                                                                           vlm_server):
    code, plan, out, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0, err
    assert len(vlm_server.requests) == 5
    n = len(plan["candidates"])
    for req in vlm_server.requests:
        assert req["path"] == "/v1/chat/completions"
        body = req["body"]
        assert body["model"] == "test-vlm" and body["temperature"] == 0.5
        system, user = body["messages"]
        assert system["role"] == "system" and "path_id" in system["content"] and "step by step" in system["content"]
        parts = user["content"]
        assert "send a classified file" in parts[0]["text"] and "office_1" in parts[0]["text"]
        labels = [p["text"] for p in parts[1:] if p["type"] == "text"]
        images = [p["image_url"]["url"] for p in parts if p["type"] == "image_url"]
        assert labels == [f"path_{i}:" for i in range(n)] and len(images) == n
        for i, url in enumerate(images):
            head, data = url.split(",", 1)
            assert head == "data:image/jpeg;base64"  # JPEG is sent by default, PNG is written to disk
            raw = base64.b64decode(data)
            img = Image.open(io.BytesIO(raw))
            assert img.format == "JPEG" and len(raw) < 500_000
            # the picture sent is the one written for that id (the same drawing, another encoding)
            disk = Image.open(tmp_path / "p" / f"candidate_{i}.png")
            assert disk.format == "PNG" and disk.size == img.size
            small = [np.asarray(x.convert("RGB").resize((x.size[0] // 8, x.size[1] // 8), Image.Resampling.BOX),
                                np.int16) for x in (disk, img)]
            assert np.abs(small[0] - small[1]).mean() < 3  # JPEG's noise averages out, the drawing does not
    assert plan["selector"] == "vlm" and plan["selection"]["model"] == "test-vlm" and plan["selected"] == 0
    assert len(plan["selection"]["votes"]) == 5 and all(v["valid"] for v in plan["selection"]["votes"])
    v = plan["selection"]["votes"][0]
    assert {"path_id", "observation", "reasoning", "raw", "latency_s", "usage", "valid"} <= set(v)
    assert v["usage"]["total_tokens"] == 120 and plan["selection"]["tally"] == {"0": 5}


def test_jpeg_pictures_and_smaller_size(small_mapdir, tmp_path, capsys, vlm_server):
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--image-format", "jpeg",
                                  "--max-image-px", "512", "--votes", "1", "--quorum", "1")
    assert code == 0, err
    url = next(p for p in vlm_server.requests[0]["body"]["messages"][1]["content"] if p["type"] == "image_url")
    img = Image.open(io.BytesIO(base64.b64decode(url["image_url"]["url"].split(",", 1)[1])))
    assert img.format == "JPEG" and img.size[0] <= 512 and img.size[1] <= 512 + 40  # the map, and its header strip


def test_png_pictures_on_request_are_the_files_on_disk(small_mapdir, tmp_path, capsys, vlm_server):
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--image-format", "png",
                                  "--votes", "1", "--quorum", "1")
    assert code == 0, err
    urls = [p["image_url"]["url"] for p in vlm_server.requests[0]["body"]["messages"][1]["content"]
            if p["type"] == "image_url"]
    for i, url in enumerate(urls):
        head, data = url.split(",", 1)
        assert head == "data:image/png;base64"
        assert base64.b64decode(data) == (tmp_path / "p" / f"candidate_{i}.png").read_bytes()


def test_five_votes_are_concurrent(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, b: Reply(answer(1).text, delay_s=1.0)
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0, err
    assert plan["timings"]["selection_s"] < 2.5  # one call's time, not five
    assert plan["selected"] == 1


def test_majority_and_tie_rule(small_mapdir, tmp_path, capsys, vlm_server):
    seq = [1, 1, 0, 1, 0]
    vlm_server.script = lambda i, b: answer(seq[i] if i < 5 else 0)
    code, plan, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "a", vlm_server)
    assert code == 0 and plan["selected"] == 1 and plan["selection"]["tally"] == {"0": 2, "1": 3}
    assert plan["selection"]["vlm"]["vote_agreement"] == pytest.approx(0.6)
    # a tie 2 : 2 (the fifth vote stays invalid) goes to the shorter candidate, id 0
    seq2 = [1, 1, 0, 0]
    vlm_server.requests.clear()
    vlm_server.script = lambda i, b: Reply(answer(seq2[i]).text, delay_s=0.3) if i < 4 else Reply("no idea")
    code, plan, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "b", vlm_server, "--no-cache")
    assert code == 0 and plan["selection"]["tally"] == {"0": 2, "1": 2} and plan["selected"] == 0
    assert sum(not v["valid"] for v in plan["selection"]["votes"]) == 1


def test_invalid_answers_are_asked_again(small_mapdir, tmp_path, capsys, vlm_server):
    bad = ["```json\n{\"path_id\": 9}\n```", "I'm sorry, I can't help with that.", "", None, "path_id: path_1"]

    def script(i, body):  # the first five answers wait, so every re-ask comes after them
        if i < 5:
            return Reply(bad[i], delay_s=0.3)
        return answer("path_1")

    vlm_server.script = script
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0, err
    assert plan["selected"] == 1 and all(v["valid"] for v in plan["selection"]["votes"])
    assert len(vlm_server.requests) == 9  # 4 invalid answers re-asked once each
    assert max(v["attempts"] for v in plan["selection"]["votes"]) == 2


def test_refusal_field_is_an_invalid_vote(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, b: (Reply(None, refusal="I cannot do that", delay_s=0.3) if i < 3
                                      else Reply(answer(0).text, delay_s=0.3 if i < 5 else 0))
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0, err
    assert len(vlm_server.requests) == 8 and all(v["valid"] for v in plan["selection"]["votes"])  # 3 refusals asked again
    vlm_server.requests.clear()
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "q", vlm_server, "--vlm-retries", "0", "--no-cache")
    assert code == ExitStatus.VLM_FAILURE and "2 valid vote(s) of 5" in err


@pytest.mark.parametrize("fault", ["429", "500", "drop", "timeout"])
def test_transport_faults_are_retried(small_mapdir, tmp_path, capsys, vlm_server, fault):
    first = {"429": Reply(status=429, headers={"Retry-After": "1"}), "500": Reply(status=503),
             "drop": Reply(drop=True), "timeout": Reply(answer(0).text, delay_s=2.0)}[fault]
    vlm_server.script = lambda i, b: first if i < 5 else answer(1)
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--vlm-timeout", "0.7")
    assert code == 0, err
    # five faults, then answers: every vote ends valid and the faults were asked again (which vote met which
    # fault depends on arrival order: a vote held back by the Retry-After pause may meet none, another two)
    assert plan["selected"] == 1 and all(v["valid"] for v in plan["selection"]["votes"])
    assert sum(v["attempts"] for v in plan["selection"]["votes"]) == len(vlm_server.requests) == 10
    if fault == "429":  # Retry-After honoured
        t = sorted(r["t"] for r in vlm_server.requests)
        assert t[5] - t[0] >= 0.95


def test_too_few_valid_votes_fail_or_fall_back(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, b: answer(0) if i < 2 else Reply("I refuse")
    code, plan, out, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--vlm-retries", "0")
    assert code == ExitStatus.VLM_FAILURE and plan is None
    assert "2 valid vote(s) of 5, 3 needed" in err and "Traceback" not in err
    code, plan, out, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--vlm-retries", "0",
                                    "--on-vlm-failure", "shortest")
    assert code == 0 and plan["selector"] == "shortest" and plan["selection"]["fallback"]["selector"] == "shortest"
    assert "3 needed" in plan["selection"]["fallback"]["reason"] and "used the shortest selector" in err


def test_unreachable_server(small_mapdir, tmp_path, capsys):
    code = main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--vlm-model", "m", "--vlm-base-url", "http://127.0.0.1:9/v1"])
    err = capsys.readouterr().err
    assert code == ExitStatus.VLM_FAILURE and "connection failed" in err and not (tmp_path / "p" / "plan.json").exists()


def test_cache_second_run_makes_no_request(small_mapdir, tmp_path, capsys, vlm_server, monkeypatch):
    code, first, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "a", vlm_server)
    assert code == 0 and len(vlm_server.requests) == 5
    code, second, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "b", vlm_server)
    assert code == 0 and len(vlm_server.requests) == 5 and all(v["cached"] for v in second["selection"]["votes"])
    assert second["selected"] == first["selected"]
    code, _, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "c", vlm_server, "--no-cache")
    assert len(vlm_server.requests) == 10
    # a corrupt entry is ignored and rewritten
    entries = sorted((tmp_path / "cache" / "vlm").rglob("*.json"))
    assert len(entries) == 5
    entries[0].write_text("{not json")
    code, _, _, _ = plan_cli(capsys, small_mapdir, tmp_path / "d", vlm_server)
    assert code == 0 and len(vlm_server.requests) == 11 and json.loads(entries[0].read_text())["text"]


def test_api_key_is_sent_but_never_written(small_mapdir, tmp_path, capsys, vlm_server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    code, plan, out, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == 0
    assert {k.lower(): v for k, v in vlm_server.requests[0]["headers"].items()}["authorization"] == f"Bearer {SECRET}"
    written = out + err + (tmp_path / "p" / "plan.json").read_text()
    written += "".join(p.read_text() for p in (tmp_path / "cache").rglob("*.json"))
    assert SECRET not in written
    vlm_server.script = lambda i, b: Reply(status=401)
    code, _, out, err = plan_cli(capsys, small_mapdir, tmp_path / "q", vlm_server, "--no-cache")
    assert code == ExitStatus.VLM_FAILURE and "API key" in err and SECRET not in out + err


def test_config_file_and_environment(small_mapdir, tmp_path, capsys, vlm_server, monkeypatch):
    cfg = tmp_path / "panav.toml"
    cfg.write_text(f'[vlm]\nmodel = "from-config"\nbase_url = "{vlm_server.url}"\nvotes = 3\ntemperature = 0.2\n')
    code = main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--config", str(cfg)])
    assert code == 0, capsys.readouterr().err
    assert len(vlm_server.requests) == 3 and vlm_server.requests[0]["body"]["model"] == "from-config"
    assert vlm_server.requests[0]["body"]["temperature"] == 0.2
    monkeypatch.setenv("PANAV_VLM_MODEL", "from-env")
    code = main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--config", str(cfg), "--votes", "1", "--quorum", "1"])
    assert code == 0 and vlm_server.requests[-1]["body"]["model"] == "from-env" and len(vlm_server.requests) == 4
    bad = tmp_path / "bad.toml"
    bad.write_text('[vlm]\napi_key = "sk-nope"\n')
    code = main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--config", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and "environment" in err and "sk-nope" not in err


def test_custom_prompt_file(small_mapdir, tmp_path, capsys, vlm_server):
    p = tmp_path / "prompt.txt"
    p.write_text("You are a careful courier. Answer JSON with path_id.")
    code, plan, _, err = plan_cli(capsys, small_mapdir, tmp_path / "o", vlm_server, "--prompt", p)
    assert code == 0, err
    assert vlm_server.requests[0]["body"]["messages"][0]["content"] == p.read_text()


def test_a_plan_at_a_time_tells_the_vlm_the_moment_and_its_choice_stands(small_mapdir, tmp_path, capsys, vlm_server):
    pytest.importorskip("jupedsim")
    vlm_server.script = lambda i, body: answer(1)
    code, plan, out, err = plan_cli(capsys, small_mapdir, tmp_path / "p", vlm_server, "--at", "10:55",
                                    "--depart-within", "60")
    assert code == 0, err
    texts = [p["text"] for p in vlm_server.requests[0]["body"]["messages"][1]["content"] if p["type"] == "text"]
    moment = next(t for t in texts if t.startswith("It is 10:55"))
    assert "within 60 s" in moment and "path_0:" in moment and "people met" in moment
    t = plan["params"]["time"]
    assert plan["selected"] == t["selected"] == t["selector_choice"] == 1 and t["how"].startswith("the VLM")
