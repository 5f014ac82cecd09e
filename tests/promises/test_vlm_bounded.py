"""Promise: every VLM reply is bounded. Parsing is linear in a bounded reply, every request ends within
--vlm-timeout whatever the server trickles, and a file panav reads cannot make it do unbounded work
(issue 21, items 9-12)."""
from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from panav.cli import main
from panav.errors import DataFormatError, ExitStatus
from panav.selection.parse import json_objects, parse_answer
from tests.selection.conftest import Reply


def plan(capsys, mapdir, out, url, *extra):
    code = main(["plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(out), "--selector", "vlm",
                 "--vlm-base-url", url, "--vlm-model", "m", *map(str, extra)])
    cap = capsys.readouterr()
    p = Path(out) / "plan.json"
    return code, (json.loads(p.read_text()) if p.exists() else None), cap.err


def test_parsing_is_linear_in_the_reply():
    """A code fence and megabytes of spaces: each size costs about the same (bounded, one pass)."""
    costs = []
    for n in (40_000, 1_900_000):
        t = time.process_time()
        for _ in range(3):
            assert parse_answer("```" + " " * n).path_id is None
        costs.append(time.process_time() - t)
    assert costs[1] < 20 * costs[0] + 0.05  # quadratic would be ~2000x
    assert parse_answer("```json\n{\"path_id\": 2}\n```" + " " * 1_900_000).path_id == 2
    assert json_objects("{" * 100_000) == []


def test_a_trickled_reply_in_the_vlm_server_is_bounded(small_mapdir, tmp_path, capsys, vlm_server):
    spaces = "```" + " " * 1_900_000
    vlm_server.script = lambda i, body: Reply(spaces)
    code, p, err = plan(capsys, small_mapdir, tmp_path / "p", vlm_server.url, "--votes", "3", "--vlm-retries", "0",
                        "--on-vlm-failure", "shortest")
    assert code == 0 and p["selection"]["fallback"]["selector"] == "shortest"


class TricklingServer:
    """A TCP server on 127.0.0.1 that sends an HTTP status line and headers one byte at a time."""

    def __init__(self, every_s: float = 0.3):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.every_s = every_s
        self.connections: list[float] = []  # the server's clock at each connection
        self.closing = False
        threading.Thread(target=self._serve, daemon=True).start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.sock.getsockname()[1]}/v1"

    def _serve(self):
        while not self.closing:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.connections.append(time.monotonic())
            threading.Thread(target=self._drip, args=(conn,), daemon=True).start()

    def _drip(self, conn):
        head = b"HTTP/1.1 200 OK\r\ncontent-type: application/json\r\n" + b"x-pad: " + b"a" * 10_000
        try:
            for k in range(len(head)):
                if self.closing:
                    break
                conn.sendall(head[k:k + 1])
                time.sleep(self.every_s)
        except OSError:
            pass
        finally:
            conn.close()

    def close(self):
        self.closing = True
        self.sock.close()


@pytest.mark.slow  # real timeouts: 4 tries of 1 s
def test_a_server_trickling_its_headers_is_cut_off_at_the_timeout(small_mapdir, tmp_path, capsys):
    server = TricklingServer()
    try:
        code, _, err = plan(capsys, small_mapdir, tmp_path / "p", server.url, "--vlm-timeout", "1", "--votes", "1",
                            "--vlm-retries", "0")
    finally:
        server.close()
    assert code == ExitStatus.VLM_FAILURE and "timed out" in err
    # the server's clock: a new try began within the timeout (plus backoff) of the last, 4 tries in all
    gaps = np.diff(server.connections)
    assert len(server.connections) == 4 and (gaps < 1 + 0.25 + 30).all()


def test_a_yaml_alias_bomb_is_refused(small_mapdir, tmp_path, capsys):
    bomb = "\n".join(["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]",
                      *[f"{c}: &{c} [{', '.join(['*' + p] * 9)}]" for p, c in zip("abcde", "bcdef")],
                      f"episodes: [{{area: {small_mapdir}, start: office_1, goal: WC_1, instruction: *f}}]"])
    (tmp_path / "e.yaml").write_text(bomb)
    assert len(bomb) < 1000
    code = main(["evaluate", "--episodes", str(tmp_path / "e.yaml"), "-o", str(tmp_path / "ev")])
    err = capsys.readouterr().err
    assert code == 2 and "aliases" in err and not (tmp_path / "ev").exists()


def test_a_polygon_of_15000_vertices_is_checked_or_refused_quickly(tmp_path):
    from panav.ingest import load_rooms_file

    th = np.linspace(0, 2 * np.pi, 15_000, endpoint=False)
    ring = np.c_[np.cos(th), np.sin(th)] * 10
    (tmp_path / "r.json").write_text(json.dumps({"rooms": [{"name": "office_1", "type": "office",
                                                            "polygon": ring.round(4).tolist()}]}))
    assert len(load_rooms_file(tmp_path / "r.json")) == 1  # (pytest-timeout guards against a hang)
    big = np.c_[np.cos(np.linspace(0, 2 * np.pi, 30_000, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 30_000,
                                                                                              endpoint=False))]
    (tmp_path / "big.json").write_text(json.dumps({"rooms": [{"name": "a", "type": "office",
                                                              "polygon": big.round(5).tolist()}]}))
    with pytest.raises(DataFormatError, match="vertices"):
        load_rooms_file(tmp_path / "big.json")
