"""A hostile or broken VLM server never hangs panav, crashes it, or poisons its cache; keys stay safe."""
from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from panav.cli import main
from panav.errors import ExitStatus

from .conftest import Reply, answer

SECRET = "sk-test-SECRET-0123456789"


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "noconfig"))


def plan(capsys, mapdir, out, url, *extra):
    code = main(["plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "--instruction", "send a file",
                 "-o", str(out), "--selector", "vlm", "--vlm-base-url", url, "--vlm-model", "m", *map(str, extra)])
    cap = capsys.readouterr()
    p = Path(out) / "plan.json"
    return code, (json.loads(p.read_text()) if p.exists() else None), cap.err


@pytest.mark.slow  # real timeouts: 4 tries of 2 s
def test_a_trickling_server_is_cut_off_at_the_timeout(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, body: Reply(answer(0).text, drip_s=1.0)  # headers, then a byte a second
    code, _, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, "--vlm-timeout", "2", "--votes", "1",
                        "--vlm-retries", "0")
    assert code == ExitStatus.VLM_FAILURE and "timed out" in err
    # the server's own clock: every try was cut off within its 2 s (plus backoff), long before the drip (~200 s)
    starts = [r["t"] for r in vlm_server.requests]
    assert len(starts) == 4 and not vlm_server.replied
    assert all(b - a < 2 + 30 for a, b in zip(starts, starts[1:]))


def test_a_reply_that_is_not_json_is_an_invalid_vote_and_fallbacks_apply(small_mapdir, tmp_path, capsys,
                                                                        vlm_server):
    vlm_server.script = lambda i, body: Reply(raw=b"<html>proxy error</html>")
    code, p, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, "--on-vlm-failure", "privacy",
                        "--vlm-retries", "0")
    assert code == 0, err
    assert p["selection"]["fallback"]["selector"] == "privacy" and "malformed" in p["selection"]["fallback"]["reason"]
    code, _, err = plan(capsys, small_mapdir, tmp_path / "q", vlm_server.url, "--vlm-retries", "0")
    assert code == ExitStatus.VLM_FAILURE and "internal error" not in err


def test_an_oversized_answer_is_refused(small_mapdir, tmp_path, capsys, vlm_server):
    big = json.dumps({"path_id": 0, "reasoning": "x" * 3_000_000})
    vlm_server.script = lambda i, body: Reply(big)
    code, p, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, "--votes", "1", "--vlm-retries", "0",
                        "--on-vlm-failure", "shortest")
    assert code == 0 and "larger than" in p["selection"]["fallback"]["reason"]
    assert (tmp_path / "p" / "plan.json").stat().st_size < 1_000_000


def test_empty_answers_are_not_cached_and_a_working_server_is_asked_again(small_mapdir, tmp_path, capsys,
                                                                         vlm_server):
    vlm_server.script = lambda i, body: Reply(no_choices=True)
    code, _, _ = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, "--vlm-retries", "0")
    assert code == ExitStatus.VLM_FAILURE
    n = len(vlm_server.requests)
    vlm_server.script = lambda i, body: answer(0)
    code, p, err = plan(capsys, small_mapdir, tmp_path / "q", vlm_server.url, "--vlm-retries", "0")
    assert code == 0, err
    assert len(vlm_server.requests) == n + 5 and p["selected"] == 0
    assert not any(v["cached"] for v in p["selection"]["votes"])


@pytest.mark.parametrize("raw", ['{"path_id": 1.5}', '{"path_id": 1e400}', '{"path_id": "1e400"}',
                                 'path_id: 1.5', '{"path_id": true}'])
def test_only_whole_ids_count_as_votes(raw):
    from panav.selection import parse_answer

    assert parse_answer(raw).path_id is None


@pytest.mark.parametrize("opt,val", [("--votes", "100000"), ("--votes", "0"), ("--vlm-retries", "-1"),
                                     ("--vlm-timeout", "nan"), ("--vlm-timeout", "inf"), ("--temperature", "nan")])
def test_out_of_range_vlm_values_exit_2_naming_the_option(small_mapdir, tmp_path, capsys, vlm_server, opt, val):
    code, _, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, opt, val)
    assert code == 2 and opt in err and not vlm_server.requests


def test_the_key_goes_only_over_https_or_to_loopback(monkeypatch, recwarn):
    from panav.selection.backend import NO_KEY, OpenAICompatibleBackend, key_may_be_sent

    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    monkeypatch.delenv("PANAV_ALLOW_INSECURE_KEY", raising=False)
    assert key_may_be_sent(None) and key_may_be_sent("https://api.example.com/v1")
    assert key_may_be_sent("http://127.0.0.1:8000/v1") and key_may_be_sent("http://localhost:11434/v1")
    assert key_may_be_sent("http://[::1]:8000/v1")
    assert not key_may_be_sent("http://gpu-box.lan:8000/v1")
    b = OpenAICompatibleBackend("m", base_url="http://gpu-box.lan:8000/v1")
    assert b._client.api_key == NO_KEY and SECRET not in str(recwarn[0].message)
    assert OpenAICompatibleBackend("m", base_url="http://127.0.0.1:1/v1")._client.api_key == SECRET
    monkeypatch.setenv("PANAV_ALLOW_INSECURE_KEY", "1")
    assert OpenAICompatibleBackend("m", base_url="http://gpu-box.lan:8000/v1")._client.api_key == SECRET


def test_query_strings_never_reach_the_outputs(small_mapdir, tmp_path, capsys, vlm_server):
    code, p, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url + "?api-key=" + SECRET)
    assert code == 0, err
    text = (tmp_path / "p" / "plan.json").read_text()
    assert SECRET not in text and "api-key" not in text


@pytest.mark.slow  # a real subprocess and signal
def test_ctrl_c_ends_a_pending_request_at_once_with_130(small_mapdir, tmp_path, vlm_server):
    import signal
    import subprocess
    import sys

    vlm_server.script = lambda i, body: Reply(answer(0).text, delay_s=30)
    proc = subprocess.Popen([sys.executable, "-m", "panav.cli", "plan", str(small_mapdir), "--start", "office_1",
                             "--goal", "WC_1", "-o", str(tmp_path / "p"), "--selector", "vlm", "--vlm-base-url",
                             vlm_server.url, "--vlm-model", "m"], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not vlm_server.requests and time.monotonic() < deadline:
        time.sleep(0.1)
    assert vlm_server.requests, "the request never arrived"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == ExitStatus.INTERRUPTED and "interrupted" in err
    assert not vlm_server.replied  # it quit while the server still held its 30 s answer
    assert not (tmp_path / "p").exists()
