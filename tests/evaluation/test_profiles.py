"""Many VLMs in one evaluation: [vlm.NAME] profiles against two local servers, the leaderboard, rate limits."""
from __future__ import annotations

import json
import time

import pytest

from panav.cli import main

from tests.selection.conftest import FakeVLM, Reply, answer


@pytest.fixture
def two_servers():
    a, b = FakeVLM(), FakeVLM()
    yield a, b
    a.close()
    b.close()


@pytest.fixture
def episodes(small_mapdir, tmp_path):
    f = tmp_path / "e.json"
    f.write_text(json.dumps({"episodes": [
        {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1", "instruction": "send medicine"},
        {"area": str(small_mapdir), "start": "office_1", "goal": "conferenceRoom_1", "instruction": "a file"}]}))
    return f


def _config(tmp_path, a, b, extra_a="", extra_b=""):
    cfg = tmp_path / "panav.toml"
    cfg.write_text(f"""
[vlm.fast]
model = "fast-vlm"
base_url = "{a.url}"
api_key_env = "FAST_KEY"
votes = 3
price_per_1k_input_tokens = 0.01
price_per_1k_output_tokens = 0.03
{extra_a}

[vlm.slow]
model = "slow-vlm"
base_url = "{b.url}"
votes = 5
{extra_b}
""")
    return cfg


def test_two_profiles_in_one_evaluation_give_two_rows_and_a_leaderboard(two_servers, episodes, tmp_path, capsys,
                                                                        monkeypatch):
    a, b = two_servers
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("FAST_KEY", "sk-fast-SECRET")
    a.script = lambda i, body: answer(0)
    b.script = lambda i, body: Reply(answer(1).text, delay_s=0.05) if i % 5 else Reply("no idea")
    out = tmp_path / "ev"
    cfg = _config(tmp_path, a, b, extra_b="retries = 0")  # a profile's settings are its own
    code = main(["evaluate", "--episodes", str(episodes), "-o", str(out), "--config", str(cfg),
                 "--selectors", "shortest,vlm:fast,vlm:slow"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == ["astar", "shortest", "vlm:fast", "vlm:slow", "oracle"]
    assert {r["body"]["model"] for r in a.requests} == {"fast-vlm"} and len(a.requests) == 2 * 3
    assert {r["body"]["model"] for r in b.requests} == {"slow-vlm"} and len(b.requests) == 2 * 5
    def auth(r):
        return next((v for k, v in r["headers"].items() if k.lower() == "authorization"), "")

    assert all(auth(r) == "Bearer sk-fast-SECRET" for r in a.requests)  # the profile's own key variable
    assert not any("sk-fast-SECRET" in auth(r) for r in b.requests)
    board = {r["selector"]: r for r in res["summary"]["leaderboard"]}
    fast, slow = board["vlm:fast"], board["vlm:slow"]
    assert fast["prompt_tokens"] == 6 * 100 and fast["completion_tokens"] == 6 * 20  # the fake server's usage
    assert fast["cost"] == pytest.approx(0.6 * 0.01 + 0.12 * 0.03)
    assert slow["cost"] is None and slow["valid_votes"] == pytest.approx(0.8)  # one answer in five is unreadable
    assert fast["valid_votes"] == 1.0 and fast["vote_agreement"] == 1.0
    assert slow["latency_p50_s"] >= 0.04 and slow["latency_p95_s"] >= slow["latency_p50_s"]
    for ep in res["episodes"]:
        assert ep["methods"]["vlm:fast"]["path_id"] == 0 and ep["methods"]["vlm:slow"]["path_id"] == 1
    import csv

    rows = {r["selector"]: r for r in csv.DictReader((out / "leaderboard.csv").open())}
    assert set(rows) == {"shortest", "vlm:fast", "vlm:slow"} and rows["vlm:fast"]["prompt_tokens"] == "600"
    assert rows["shortest"]["prompt_tokens"] == ""
    md = (out / "results.md").read_text()
    assert "Leaderboard" in md and "| vlm:fast |" in md and "| vlm:slow |" in md
    text = (out / "report.html").read_text() + md + (out / "results.json").read_text()
    assert "sk-fast-SECRET" not in text


def test_unknown_profiles_and_keys_in_files_are_refused(two_servers, episodes, tmp_path, capsys):
    a, b = two_servers
    cfg = _config(tmp_path, a, b)
    code = main(["evaluate", "--episodes", str(episodes), "-o", str(tmp_path / "x"), "--config", str(cfg),
                 "--selectors", "vlm:missing"])
    assert code == 2 and "profiles: fast, slow" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[vlm.x]\nmodel = "m"\napi_key = "sk-123"\n')
    assert main(["evaluate", "--episodes", str(episodes), "-o", str(tmp_path / "y"), "--config", str(bad),
                 "--selectors", "vlm:x"]) == 2
    assert "API keys are not read from files" in capsys.readouterr().err


def test_a_profile_keeps_to_its_concurrency_and_rate_across_episodes(two_servers, episodes, tmp_path, capsys,
                                                                    monkeypatch):
    a, b = two_servers
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("FAST_KEY", "k")
    a.script = lambda i, body: Reply(answer(0).text, delay_s=0.2)
    cfg = _config(tmp_path, a, b, extra_a="max_concurrency = 1\nrequests_per_minute = 600")
    t0 = time.monotonic()
    assert main(["evaluate", "--episodes", str(episodes), "-o", str(tmp_path / "ev"), "--config", str(cfg),
                 "--selectors", "vlm:fast", "--workers", "2", "--no-cache"]) == 0
    capsys.readouterr()
    starts = sorted(r["t"] for r in a.requests)
    assert len(starts) == 6
    gaps = [b_ - a_ for a_, b_ in zip(starts, starts[1:])]
    assert min(gaps) >= 0.19  # one in flight at a time (each takes 0.2 s), across both episodes' threads
    assert time.monotonic() - t0 >= 6 * 0.2
