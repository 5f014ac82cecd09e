"""A real HTTP server on 127.0.0.1 speaking the Chat Completions API, with scripted answers and faults."""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Callable

import pytest


@dataclass
class Reply:
    """What the server does for one request."""

    text: str | None = None  # the assistant's content
    status: int = 200
    delay_s: float = 0.0
    headers: dict = field(default_factory=dict)
    drop: bool = False  # close the connection without answering
    refusal: str | None = None
    raw: bytes | None = None  # send this body as it is (status 200), instead of a chat completion
    drip_s: float = 0.0  # send the body one byte every drip_s seconds
    no_choices: bool = False  # a chat completion with an empty choices list


def answer(path_id, reasoning="the corridor is quiet") -> Reply:
    return Reply(json.dumps({"observation": "three routes", "reasoning": reasoning, "path_id": path_id}))


class FakeVLM:
    """Records every request; ``script(i, body)`` -> Reply decides the i-th answer."""

    def __init__(self):
        self.requests: list[dict] = []
        self.replied: list[float] = []  # the server's clock [s] when each whole answer was sent
        self.closing = False
        self.script: Callable[[int, dict], Reply] = lambda i, body: answer(0)
        self._lock = threading.Lock()
        fake = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a):
                pass

            def do_POST(self):
                n = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(n) or b"{}")
                with fake._lock:
                    i = len(fake.requests)
                    fake.requests.append({"path": self.path, "headers": dict(self.headers), "body": body,
                                          "t": time.monotonic()})
                r = fake.script(i, body)
                if r.delay_s:
                    time.sleep(r.delay_s)
                if r.drop:
                    self.close_connection = True
                    self.connection.close()
                    return
                if r.raw is not None:
                    payload = r.raw
                elif r.status != 200:
                    payload = json.dumps({"error": {"message": "scripted failure", "type": "server_error"}}).encode()
                elif r.no_choices:
                    payload = json.dumps({"id": f"chatcmpl-{i}", "object": "chat.completion", "created": 0,
                                          "model": body.get("model", "?"), "choices": []}).encode()
                else:
                    msg = {"role": "assistant", "content": r.text}
                    if r.refusal is not None:
                        msg["refusal"] = r.refusal
                    payload = json.dumps({
                        "id": f"chatcmpl-{i}", "object": "chat.completion", "created": 0,
                        "model": body.get("model", "?"),
                        "choices": [{"index": 0, "message": msg, "finish_reason": "stop"}],
                        "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120}}).encode()
                self.send_response(r.status)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(payload)))
                for k, v in r.headers.items():
                    self.send_header(k, v)
                self.end_headers()
                if r.drip_s:
                    try:
                        for k in range(len(payload)):
                            self.wfile.write(payload[k:k + 1])
                            self.wfile.flush()
                            time.sleep(r.drip_s)
                            if fake.closing:
                                return
                    except OSError:  # the client gave up
                        return
                else:
                    try:
                        self.wfile.write(payload)
                    except OSError:  # the client gave up
                        return
                fake.replied.append(time.monotonic())

        class Server(ThreadingHTTPServer):
            def handle_error(self, request, client_address):  # a client that hung up (timeout tests)
                import sys

                fake.server_errors.append(repr(sys.exc_info()[1]))

        self.server_errors: list[str] = []
        self.server = Server(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def close(self):
        self.closing = True
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def vlm_server():
    s = FakeVLM()
    yield s
    s.close()
