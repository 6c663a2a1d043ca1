"""The VLM task parser against a local OpenAI-compatible server (127.0.0.1, port 0, started here)."""

from __future__ import annotations

import json
import logging
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from photohoi_bench.core.errors import ParseError, SchemaError
from photohoi_bench.parse import PARSERS, get_parser
from photohoi_bench.parse.vlm import VLMConfig, VLMError, VLMTaskParser, task_reply_schema
from photohoi_bench.recover.scene_files import load_scene

SECRET = "sk-test-Zq81secretvalue"
KEY_ENV = "PHOTOHOI_TEST_VLM_KEY"


class _Server:
    """Scripted chat-completions server: each request pops the next (status, body, headers, delay)."""

    def __init__(self) -> None:
        self.script: list[tuple[int, object, dict, float]] = []
        self.requests: list[dict] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep the test output clean
                pass

            def do_POST(self):
                length = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(length))
                outer.requests.append({"path": self.path, "headers": dict(self.headers), "body": body})
                status, reply, headers, delay = outer.script.pop(0) if outer.script else (500, "script exhausted", {}, 0.0)
                if delay:
                    time.sleep(delay)
                data = reply.encode() if isinstance(reply, str) else json.dumps(reply).encode()
                try:
                    self.send_response(status)
                    for k, v in headers.items():
                        self.send_header(k, v)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    @property
    def endpoint(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def reply(self, content: str) -> None:
        self.script.append((200, {"id": "x", "object": "chat.completion", "choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]}, {}, 0.0))

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture()
def server():
    s = _Server()
    yield s
    s.close()


@pytest.fixture(scope="module")
def scene():
    return load_scene("kitchen-01")


@pytest.fixture()
def parser_factory(server, monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    waits: list[float] = []

    def make(**kw):
        cfg = VLMConfig(endpoint=server.endpoint, model="test-vlm", api_key_env=KEY_ENV, timeout_s=kw.pop("timeout_s", 5.0), **kw)
        p = VLMTaskParser(cfg, sleep=waits.append)
        p.waits = waits
        return p

    return make


GOOD = {"action": "place", "interaction_object": "banana-1", "goal_object": "plate-1", "relation": "on", "task_objects": ["banana-1", "plate-1"]}
IMAGE = np.zeros((48, 64, 3), dtype=np.uint8)


def test_registered_lazily():
    assert "vlm-v1" in PARSERS
    assert PARSERS.metadata("vlm-v1")["description"]


def test_good_reply_and_request_shape(server, parser_factory, scene):
    server.reply(json.dumps(GOOD))
    spec = parser_factory().parse("I am hungry, put the banana on the plate", scene, IMAGE)
    assert (spec.action, spec.interaction_object, spec.goal_object, spec.relation) == ("place", "banana-1", "plate-1", "on")
    assert spec.task_objects == ("banana-1", "plate-1")
    req = server.requests[0]
    assert req["path"] == "/v1/chat/completions"
    assert req["headers"]["Authorization"] == f"Bearer {SECRET}"
    body = req["body"]
    assert body["model"] == "test-vlm"
    fmt = body["response_format"]
    assert fmt["type"] == "json_schema" and fmt["json_schema"]["strict"] is True
    assert fmt["json_schema"]["schema"]["properties"]["interaction_object"]["enum"] == [o.instance_id for o in scene.objects]
    user = body["messages"][1]["content"]
    assert user[1]["type"] == "image_url" and user[1]["image_url"]["url"].startswith("data:image/png;base64,")
    assert "banana-1" in user[0]["text"] and "I am hungry" in user[0]["text"]


def test_code_fence_and_lifted_goal_dropped(server, parser_factory, scene):
    server.reply("```json\n" + json.dumps({**GOOD, "action": "pick_up", "interaction_object": "mug-1", "goal_object": None, "relation": "lifted", "task_objects": ["mug-1"]}) + "\n```")
    spec = parser_factory().parse("Pick up the mug", scene)
    assert spec.relation == "lifted" and spec.goal_object is None


def test_malformed_json_is_retried_with_the_reason(server, parser_factory, scene):
    server.reply("{not json")
    server.reply(json.dumps(GOOD))
    p = parser_factory()
    spec = p.parse("put the banana on the plate", scene)
    assert spec.interaction_object == "banana-1"
    assert len(server.requests) == 2
    followup = server.requests[1]["body"]["messages"][-1]["content"]
    assert "not valid JSON" in followup
    assert p.waits == [0.5]  # backoff before the second attempt


def test_schema_violation_then_exhausted(server, parser_factory, scene):
    for _ in range(3):
        server.reply(json.dumps({**GOOD, "relation": "onto"}))
    p = parser_factory(backoff_s=0.1, backoff_factor=2.0)
    with pytest.raises(VLMError, match="does not match the schema") as info:
        p.parse("put the banana on the plate", scene)
    assert isinstance(info.value, ParseError)
    assert len(server.requests) == 3
    assert p.waits == [0.1, 0.2]


def test_object_not_in_photo(server, parser_factory, scene):
    for _ in range(2):
        server.reply(json.dumps({**GOOD, "goal_object": "fridge-1", "task_objects": ["banana-1", "fridge-1"]}))
    with pytest.raises(VLMError, match=r"\['fridge-1'\] are not in the photo") as info:
        parser_factory(max_attempts=2).parse("put the banana in the fridge", scene)
    assert "banana-1" in info.value.candidates


def test_inconsistent_task_is_invalid(server, parser_factory, scene):
    server.reply(json.dumps({**GOOD, "goal_object": "banana-1"}))
    with pytest.raises(VLMError, match="inconsistent"):
        parser_factory(max_attempts=1).parse("put the banana on the banana", scene)


def test_fallback_to_rules(server, parser_factory, scene, caplog):
    server.reply("nonsense")
    with caplog.at_level(logging.WARNING, logger="photohoi_bench.parse.vlm"):
        spec = parser_factory(max_attempts=1, fallback="rules-v1").parse("I am hungry, put the banana on the plate", scene)
    assert (spec.interaction_object, spec.goal_object) == ("banana-1", "plate-1")
    assert "falling back to the rules-v1 parser" in caplog.text


def test_timeout_is_retried(server, parser_factory, scene):
    server.script.append((200, {"choices": [{"message": {"content": json.dumps(GOOD)}}]}, {}, 1.5))
    server.reply(json.dumps(GOOD))
    t0 = time.perf_counter()
    spec = parser_factory(timeout_s=0.3).parse("put the banana on the plate", scene)
    assert spec.goal_object == "plate-1"
    assert time.perf_counter() - t0 < 1.4


def test_timeout_exhausted(server, parser_factory, scene):
    server.script.append((200, "{}", {}, 1.0))
    with pytest.raises(VLMError, match="no reply .* within 0.2 s"):
        parser_factory(timeout_s=0.2, max_attempts=1).parse("put the banana on the plate", scene)


def test_http_500_and_429_are_retried(server, parser_factory, scene):
    server.script.append((500, {"error": "boom"}, {}, 0.0))
    server.script.append((429, {"error": "slow down"}, {"Retry-After": "3"}, 0.0))
    server.reply(json.dumps(GOOD))
    p = parser_factory()
    p.config = VLMConfig(**{**p.config.__dict__, "max_attempts": 3})
    assert p.parse("put the banana on the plate", scene).goal_object == "plate-1"
    assert len(server.requests) == 3
    assert p.waits == [0.5, 3.0]  # Retry-After wins over the shorter backoff


def test_http_401_is_not_retried(server, parser_factory, scene):
    server.script.append((401, {"error": f"invalid key {SECRET}"}, {}, 0.0))
    with pytest.raises(VLMError, match="HTTP 401") as info:
        parser_factory().parse("put the banana on the plate", scene)
    assert len(server.requests) == 1
    assert SECRET not in str(info.value)


def test_api_key_never_logged_or_in_errors(server, parser_factory, scene, caplog):
    # The server echoes the key back in every failure it can.
    server.script.append((500, {"error": f"bad key {SECRET}"}, {}, 0.0))
    server.reply(f"not json {SECRET}")
    server.reply(json.dumps({**GOOD, "interaction_object": SECRET}))
    p = parser_factory()
    with caplog.at_level(logging.DEBUG):
        with pytest.raises(VLMError) as info:
            p.parse("put the banana on the plate", scene)
    assert len(server.requests) == 3
    assert SECRET not in caplog.text
    assert SECRET not in str(info.value) and SECRET not in repr(info.value)
    assert SECRET not in repr(p) and SECRET not in repr(p.config)
    assert KEY_ENV in repr(p)


def test_no_key_no_header(server, parser_factory, scene, monkeypatch):
    monkeypatch.delenv(KEY_ENV)
    server.reply(json.dumps(GOOD))
    parser_factory().parse("put the banana on the plate", scene)
    assert "Authorization" not in server.requests[0]["headers"]


def test_config_errors(monkeypatch):
    with pytest.raises(SchemaError, match="endpoint"):
        VLMConfig(endpoint="localhost:8000", model="m")
    with pytest.raises(SchemaError, match="max_attempts"):
        VLMConfig(endpoint="http://x", model="m", max_attempts=0)
    with pytest.raises(SchemaError, match="api_key_env"):
        VLMConfig(endpoint="http://x", model="m", extra_headers={"Authorization": "Bearer x"})
    monkeypatch.delenv("PHOTOHOI_VLM_ENDPOINT", raising=False)
    with pytest.raises(SchemaError, match="PHOTOHOI_VLM_ENDPOINT"):
        get_parser("vlm-v1")
    monkeypatch.setenv("PHOTOHOI_VLM_ENDPOINT", "http://127.0.0.1:1/v1")
    monkeypatch.setenv("PHOTOHOI_VLM_MODEL", "m")
    assert get_parser("vlm-v1").config.model == "m"


def test_schema_shape():
    s = task_reply_schema(["a-1", "b-1"])
    assert s["properties"]["goal_object"]["anyOf"][1] == {"type": "null"}
    assert set(s["required"]) == {"action", "interaction_object", "goal_object", "relation", "task_objects"}
