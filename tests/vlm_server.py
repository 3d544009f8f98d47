"""A local stand-in for the OpenAI, Gemini and Anthropic HTTP APIs, so the real SDK clients can be tested offline.

The server answers ``POST /v1/chat/completions`` (OpenAI), ``POST /v1beta/models/{model}:generateContent``
or its ``/v1/`` twin (Gemini) and ``POST /v1/messages`` (Anthropic) from a scripted queue of replies:
answer texts, or HTTP errors such as 429 and 500 to exercise retries. Every request it receives is
recorded (path, headers, JSON body), and it counts how many requests are in flight at once so a
concurrency limit can be checked. ``free_port`` gives a port nothing listens on, so a test can point a
provider at an endpoint that is down and later start the server there (the same URL, the same cache key).
"""

from __future__ import annotations

import base64
import json
import re
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

_GEMINI_PATH = re.compile(r"^/v1(?:beta)?/models/([^/:]+):generateContent$")  # the SDK's default is v1


def free_port() -> int:
    """A local TCP port that was free a moment ago: connecting to it fails until a server binds it."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@dataclass(frozen=True)
class HTTPFailure:
    """A scripted error reply: ``status`` with an API-shaped error body."""

    status: int
    message: str = "scripted failure"


@dataclass(frozen=True)
class Received:
    """One request as the server saw it."""

    path: str
    headers: dict[str, str]
    body: dict[str, Any]

    @property
    def api(self) -> str:
        """Which API the request spoke: openai, gemini or anthropic."""
        if self.path.endswith("/chat/completions"):
            return "openai"
        return "gemini" if _GEMINI_PATH.match(self.path) else "anthropic"

    def texts(self) -> list[str]:
        """Every text part of the request, system prompt included, in order."""
        if self.api == "openai":
            return [part if isinstance(part, str) else part.get("text", "")
                    for message in self.body["messages"]
                    for part in ([message["content"]] if isinstance(message["content"], str) else message["content"])
                    if isinstance(part, str) or part.get("type") == "text"]
        if self.api == "gemini":
            system = self.body.get("systemInstruction", {}).get("parts", [])
            parts = system + [part for content in self.body["contents"] for part in content["parts"]]
            return [part["text"] for part in parts if "text" in part]
        system = self.body.get("system")
        texts = [system] if isinstance(system, str) else [block["text"] for block in system or []]
        for message in self.body["messages"]:
            content = message["content"]
            texts += [content] if isinstance(content, str) else [b["text"] for b in content if b["type"] == "text"]
        return texts

    def text(self) -> str:
        return "\n".join(self.texts())

    def images(self) -> list[bytes]:
        """The decoded bytes of every image attached to the request."""
        if self.api == "openai":
            urls = [part["image_url"]["url"] for message in self.body["messages"]
                    if not isinstance(message["content"], str)
                    for part in message["content"] if part.get("type") == "image_url"]
            return [base64.b64decode(url.split(",", 1)[1]) for url in urls if url.startswith("data:image/png;base64,")]
        if self.api == "gemini":
            return [_b64url(part["inlineData"]["data"]) for content in self.body["contents"]
                    for part in content["parts"] if "inlineData" in part]
        return [base64.b64decode(block["source"]["data"]) for message in self.body["messages"]
                if not isinstance(message["content"], str)
                for block in message["content"] if block["type"] == "image"]

    def roles(self) -> list[str]:
        """The conversation's roles in order (system excluded), normalised to user/assistant."""
        if self.api == "gemini":
            return ["assistant" if c.get("role") == "model" else "user" for c in self.body["contents"]]
        return [m["role"] for m in self.body["messages"] if m["role"] != "system"]


def _b64url(data: str) -> bytes:
    """Decode base64 in either alphabet, padded or not (the Gemini SDK sends URL-safe, unpadded)."""
    return base64.urlsafe_b64decode(data + "=" * (-len(data) % 4))


def _reply_body(api: str, model: str, text: str) -> dict[str, Any]:
    if api == "openai":
        return {"id": "chatcmpl-test", "object": "chat.completion", "created": int(time.time()), "model": model,
                "choices": [{"index": 0, "finish_reason": "stop",
                             "message": {"role": "assistant", "content": text}}],
                "usage": {"prompt_tokens": 10, "completion_tokens": 5, "total_tokens": 15}}
    if api == "gemini":
        return {"candidates": [{"content": {"role": "model", "parts": [{"text": text}]}, "finishReason": "STOP",
                                "index": 0}],
                "usageMetadata": {"promptTokenCount": 10, "candidatesTokenCount": 5, "totalTokenCount": 15},
                "modelVersion": model}
    return {"id": "msg_test", "type": "message", "role": "assistant", "model": model,
            "content": [{"type": "text", "text": text}], "stop_reason": "end_turn", "stop_sequence": None,
            "usage": {"input_tokens": 10, "output_tokens": 5}}


def _error_body(api: str, failure: HTTPFailure) -> dict[str, Any]:
    if api == "gemini":
        return {"error": {"code": failure.status, "message": failure.message, "status": "UNAVAILABLE"}}
    if api == "anthropic":
        return {"type": "error", "error": {"type": "api_error", "message": failure.message}}
    return {"error": {"message": failure.message, "type": "server_error", "code": None}}


class ScriptedLLMServer:
    """The fake API server; use as a context manager, ``url`` is its root (``http://127.0.0.1:PORT``).

    Args:
        default: the answer text (or error) given once the scripted queue is empty.
        delay_s: how long each request is held before it is answered (to make overlap observable).
        port: the port to listen on; 0 for any free one.
    """

    def __init__(self, default: str | HTTPFailure = "ANSWER: [1, 2]", delay_s: float = 0.0, port: int = 0) -> None:
        self.default = default
        self.delay_s = delay_s
        self.received: list[Received] = []
        self.max_in_flight = 0
        self._queue: deque[str | HTTPFailure] = deque()
        self._in_flight = 0
        self._lock = threading.Lock()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", port), self._handler())
        self._httpd.daemon_threads = True
        # a short poll interval: shutdown() waits for the serve loop's next poll
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.01}, daemon=True)

    @property
    def url(self) -> str:
        host, port = self._httpd.server_address[:2]
        return f"http://{host}:{port}"

    def script(self, *replies: str | HTTPFailure) -> None:
        """Queue replies, answered in order to whichever requests come next."""
        with self._lock:
            self._queue.extend(replies)

    def __enter__(self) -> ScriptedLLMServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Shut the server down and close its socket (later requests fail to connect)."""
        if self._thread.is_alive():
            self._httpd.shutdown()
            self._thread.join(timeout=5)
        self._httpd.server_close()

    def _next(self) -> str | HTTPFailure:
        with self._lock:
            return self._queue.popleft() if self._queue else self.default

    def _handle(self, path: str, headers: dict[str, str], body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        received = Received(path=path, headers=headers, body=body)
        with self._lock:
            self.received.append(received)
            self._in_flight += 1
            self.max_in_flight = max(self.max_in_flight, self._in_flight)
        try:
            time.sleep(self.delay_s)
            reply = self._next()
        finally:
            with self._lock:
                self._in_flight -= 1
        api = received.api
        if isinstance(reply, HTTPFailure):
            return reply.status, _error_body(api, reply)
        gemini = _GEMINI_PATH.match(path)
        model = gemini.group(1) if gemini else body.get("model", "")
        return 200, _reply_body(api, model, reply)

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_POST(self) -> None:
                length = int(self.headers.get("content-length", "0"))
                body = json.loads(self.rfile.read(length) or b"{}")
                path = self.path.split("?", 1)[0]
                known = path in ("/v1/chat/completions", "/v1/messages") or _GEMINI_PATH.match(path)
                if known:
                    status, payload = server._handle(path, {k.lower(): v for k, v in self.headers.items()}, body)
                else:
                    status, payload = 404, {"error": {"message": f"no route {path}"}}
                data = json.dumps(payload).encode()
                self.send_response(status)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(data)))
                self.send_header("connection", "close")  # no kept-alive sockets: stop() really stops answering
                self.close_connection = True
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, format: str, *args: object) -> None:  # keep test output quiet
                return

        return Handler
