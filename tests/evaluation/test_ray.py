"""--executor ray: the same results as the local executor on a local Ray instance, resumable, VLM limits kept."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from panav.cli import main
from tests.selection.conftest import FakeVLM, Reply, answer


def _strip(res: dict) -> dict:
    return {"episodes": res["episodes"], "summary": res["summary"], "methods": res["methods"]}


@pytest.mark.slow  # starts a local Ray instance (15-20 s)
def test_ray_gives_the_local_results_and_keeps_a_profiles_limits(small_mapdir, tmp_path, capsys, monkeypatch):
    pytest.importorskip("ray")  # here, not at the module's top: importing Ray costs each test worker a second
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [
        {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1", "instruction": "send medicine"},
        {"area": str(small_mapdir), "start": "office_1", "goal": "conferenceRoom_1", "instruction": "a file"},
        {"area": str(small_mapdir), "start": "WC_1", "goal": "office_1", "instruction": "a file"}]}))
    server, other = FakeVLM(), FakeVLM()
    try:
        server.script = lambda i, body: Reply(answer(0).text, delay_s=0.2)
        other.script = lambda i, body: answer(1)
        cfg = tmp_path / "c.toml"
        cfg.write_text(f'[vlm.one]\nmodel = "m"\nbase_url = "{server.url}"\nvotes = 2\nmax_concurrency = 1\n'
                       f'[vlm.two]\nmodel = "n"\nbase_url = "{other.url}"\nvotes = 3\n')
        args = ["evaluate", "--episodes", str(eps), "--selectors", "shortest,privacy-path,vlm:one,vlm:two",
                "--config", str(cfg), "--no-cache"]
        assert main([*args, "-o", str(tmp_path / "local")]) == 0
        n_local = len(server.requests)
        assert main([*args, "-o", str(tmp_path / "ray"), "--executor", "ray"]) == 0
        capsys.readouterr()
        local = json.loads((tmp_path / "local" / "results.json").read_text())
        ray_ = json.loads((tmp_path / "ray" / "results.json").read_text())
        for ep in ray_["episodes"] + local["episodes"]:  # latency differs run to run; the rest must not
            for st in ep.get("vlm", {}).values():
                st.pop("latencies_s")
        for r in ray_["summary"]["leaderboard"] + local["summary"]["leaderboard"]:
            r.pop("latency_p50_s", None), r.pop("latency_p95_s", None)
        assert _strip(ray_) == _strip(local)
        board = {r["selector"]: r for r in ray_["summary"]["leaderboard"]}
        assert board["vlm:one"]["prompt_tokens"] == 3 * 2 * 100 and board["vlm:two"]["prompt_tokens"] == 3 * 3 * 100
        assert all(ep["methods"]["vlm:two"]["path_id"] == 1 for ep in ray_["episodes"])
        assert (tmp_path / "ray" / "report.html").is_file()
        ray_requests = server.requests[n_local:]
        assert len(ray_requests) == 3 * 2
        starts = sorted(r["t"] for r in ray_requests)
        assert min(b - a for a, b in zip(starts, starts[1:])) >= 0.19  # one in flight, across all Ray tasks
        # resumable the same way: a rerun computes nothing
        before = len(server.requests)
        assert main([*args, "-o", str(tmp_path / "ray"), "--executor", "ray"]) == 0
        assert len(server.requests) == before
    finally:
        server.close()
        other.close()


def test_unknown_executor_exits_2(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    assert main(["evaluate", "--episodes", str(eps), "-o", str(tmp_path / "x"), "--executor", "spark"]) == 2
    assert "--executor" in capsys.readouterr().err


@pytest.mark.slow  # starts a local Ray instance, then kills the run
def test_a_killed_ray_evaluation_takes_its_local_ray_instance_with_it(small_mapdir, tmp_path):
    pytest.importorskip("ray")
    import signal
    import subprocess
    import sys
    import time

    from panav.evaluation._reaper import session_pids

    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}] * 40}))
    before = {d.name for d in Path("/tmp/ray").glob("session_2*")} if Path("/tmp/ray").is_dir() else set()
    proc = subprocess.Popen([sys.executable, "-m", "panav", "-q", "evaluate", "--episodes", str(eps), "-o",
                             str(tmp_path / "ev"), "--executor", "ray", "--no-resume"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    session = None
    deadline = time.monotonic() + 90
    while session is None and time.monotonic() < deadline and proc.poll() is None:
        new = {d.name for d in Path("/tmp/ray").glob("session_2*")} - before if Path("/tmp/ray").is_dir() else set()
        session = next((s for s in new if session_pids(s)), None)
        time.sleep(0.5)
    assert session is not None, "no Ray session started"
    time.sleep(2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 30
    while session_pids(f"/tmp/ray/{session}") and time.monotonic() < deadline:
        time.sleep(0.5)
    assert session_pids(f"/tmp/ray/{session}") == []  # the agents too (they rename themselves ray::...)
