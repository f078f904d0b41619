"""The LLM landmark backend against a small OpenAI-compatible HTTP server started by the test, answering from a
script: a valid parse, malformed JSON, a wrong shape, a retry that fixes it, timeouts, server errors, a server
without structured outputs; the cache; the prompt file."""

from __future__ import annotations

import json
import threading
import time
import warnings
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from kiterunner.cli import main
from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.language import InstructionParse, Landmark, NoLandmarkError, make_extractor
from kiterunner.language.extractor import PARSE_SCHEMA
from kiterunner.language.instruction_set import load_instruction_set
from kiterunner.language.llm import (LLMConfig, LLMFallbackWarning, OpenAIExtractor, build_messages, load_prompt,
                                     parse_answer)

GOOD = {"landmarks": [{"name": "The Tall Oak", "qualifier": ""}, {"name": "bench", "qualifier": "near the pond"}],
        "avoid": [{"name": "red tractor", "qualifier": ""}], "stay_on": ["gravel track"]}
GOOD_PARSE = InstructionParse((Landmark("tall oak"), Landmark("bench", "near the pond")), (Landmark("red tractor"),),
                              ("gravel track",))


class ScriptedLLMServer:
    """POST /v1/chat/completions on 127.0.0.1. Each request takes the next entry of `script` (the last one repeats):
    a dict is sent as the answer's JSON, a str as the answer's raw text, an int as an HTTP error status, and
    "sleep" waits `sleep_s` first. `requests` records the bodies; `schema_supported` False refuses json_schema."""

    def __init__(self):
        self.script: list = [GOOD]
        self.requests: list[dict] = []
        self.sleep_s = 1.5
        self.schema_supported = True
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                if self.path != "/v1/chat/completions":
                    return self._send(404, {"error": {"message": "not found"}})
                if not server.schema_supported and body.get("response_format", {}).get("type") == "json_schema":
                    return self._send(400, {"error": {"message": "response_format json_schema is not supported"}})
                server.requests.append(body)
                step = server.script[min(len(server.requests), len(server.script)) - 1]
                if step == "sleep":
                    time.sleep(server.sleep_s)
                    step = GOOD
                if isinstance(step, int):
                    return self._send(step, {"error": {"message": "scripted failure"}})
                content = step if isinstance(step, str) else json.dumps(step)
                self._send(200, {"id": "cmpl-1", "object": "chat.completion", "created": 0, "model": body["model"],
                                 "choices": [{"index": 0, "finish_reason": "stop",
                                              "message": {"role": "assistant", "content": content}}],
                                 "usage": {"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2}})

            def _send(self, status, payload):
                data = json.dumps(payload).encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout test)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.httpd.block_on_close = False
        self.base_url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture()
def server():
    with ScriptedLLMServer() as s:
        yield s


def llm(server: ScriptedLLMServer, tmp_path, **overrides) -> OpenAIExtractor:
    settings = dict(model="test-model", base_url=server.base_url, timeout_s=5.0, max_retries=0, backoff_s=0.01,
                    cache_dir=str(tmp_path / "cache"))
    settings.update(overrides)
    return OpenAIExtractor(LLMConfig(**settings))


def test_a_valid_answer_is_validated_and_normalised(server, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        extractor = llm(server, tmp_path)
        assert extractor.parse("Go to the tall oak, then the bench near the pond.") == GOOD_PARSE
        assert extractor.extract("Go to the tall oak, then the bench near the pond.") == ["tall oak",
                                                                                         "bench near the pond"]
    body = server.requests[0]
    assert body["model"] == "test-model"
    assert body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["schema"] == PARSE_SCHEMA
    prompt = load_prompt()
    assert body["messages"][0] == {"role": "system", "content": prompt.system}
    assert len(body["messages"]) == 2 + 2 * len(prompt.examples)
    assert body["messages"][-1]["content"] == "Go to the tall oak, then the bench near the pond."


def test_an_invalid_answer_is_sent_back_once_with_the_error(server, tmp_path):
    server.script = ["this is {not json", GOOD]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert llm(server, tmp_path).parse("Go to the tall oak.") == GOOD_PARSE
    assert len(server.requests) == 2
    retry = server.requests[1]["messages"]
    assert retry[-2] == {"role": "assistant", "content": "this is {not json"}
    assert "not valid" in retry[-1]["content"] and "not JSON" in retry[-1]["content"]


@pytest.mark.parametrize("bad, reason", [
    ("this is {not json", "not JSON"),
    ({"landmarks": ["gate"], "avoid": [], "stay_on": []}, "each of \"landmarks\""),
    ({"landmarks": []}, "missing keys"),
    ({"landmarks": [], "avoid": [], "stay_on": [], "route": []}, "unknown keys"),
    ({"landmarks": [{"name": 3, "qualifier": ""}], "avoid": [], "stay_on": []}, "each of \"landmarks\""),
    ({"landmarks": [], "avoid": [], "stay_on": "trail"}, "stay_on"),
    ("", "empty"),
])
def test_two_invalid_answers_fall_back_to_the_offline_parser(server, tmp_path, bad, reason):
    server.script = [bad]
    with pytest.warns(LLMFallbackWarning, match="offline parser") as caught:
        got = llm(server, tmp_path).parse("Avoid the kiosk and go to the gate, then the fountain.")
    assert reason in str(caught[0].message) and "after a retry" in str(caught[0].message)
    assert got.phrases == ["gate", "fountain"] and got.avoid_phrases == ["kiosk"]
    assert len(server.requests) == 2


def test_a_timeout_falls_back_without_waiting(server, tmp_path):
    server.script = ["sleep"]
    extractor = llm(server, tmp_path, timeout_s=0.3)
    t0 = time.perf_counter()
    with pytest.warns(LLMFallbackWarning, match="offline parser"):
        got = extractor.extract("Stop at the kiosk after you pass the statue.")
    assert time.perf_counter() - t0 < 1.4
    assert got == ["statue", "kiosk"]


def test_failure_without_fallback_raises(server, tmp_path):
    server.script = ["nope"]
    with pytest.raises(KiterunnerError, match="no usable answer"):
        llm(server, tmp_path, fallback=False).parse("Go to the gate.")


def test_server_errors_are_retried_with_backoff(server, tmp_path):
    server.script = [503, GOOD]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert llm(server, tmp_path, max_retries=1).parse("x") == GOOD_PARSE
    assert len(server.requests) == 2
    server.requests.clear()
    server.script = [503]
    with pytest.warns(LLMFallbackWarning, match="no answer after 2 tries"):
        llm(server, tmp_path, max_retries=1, use_cache=False).parse("Go to the gate.")


def test_a_server_without_structured_outputs_gets_json_object(server, tmp_path):
    server.schema_supported = False
    assert llm(server, tmp_path).parse("x") == GOOD_PARSE
    assert [r["response_format"]["type"] for r in server.requests] == ["json_object"]


def test_cache_hits_do_not_reach_the_server_and_failures_are_not_cached(server, tmp_path):
    first = llm(server, tmp_path).parse("Go to the tall oak.")
    second = llm(server, tmp_path).parse("Go to the tall oak.")  # a fresh instance
    assert second == first and len(server.requests) == 1
    llm(server, tmp_path, model="other-model").parse("Go to the tall oak.")
    assert len(server.requests) == 2  # the key includes the model
    server.script = ["bad"]
    with pytest.warns(LLMFallbackWarning):
        llm(server, tmp_path).parse("Go to the gate.")
    server.script = [GOOD]
    assert llm(server, tmp_path).parse("Go to the gate.") == GOOD_PARSE  # asked again, not the fallback cached
    (next((tmp_path / "cache").iterdir())).write_text("{damaged")
    assert llm(server, tmp_path).parse("Go to the tall oak.") == GOOD_PARSE


def test_an_answer_without_landmarks_means_no_landmark(server, tmp_path):
    server.script = [{"landmarks": [], "avoid": [], "stay_on": []}]
    extractor = llm(server, tmp_path)
    assert extractor.parse("Turn around.").landmarks == ()
    with pytest.raises(NoLandmarkError):
        extractor.extract("Turn around.")


def test_parse_answer_accepts_a_fenced_json_block():
    text = '```json\n{"landmarks": [{"name": "A red post", "qualifier": ""}], "avoid": [], "stay_on": []}\n```'
    assert parse_answer(text).phrases == ["red post"]


def test_prompt_file_is_valid_and_its_examples_are_not_from_the_instruction_sets(tmp_path):
    prompt = load_prompt()
    assert "{error}" in prompt.retry and len(prompt.examples) >= 3
    assert any(answer.avoid for _, answer in prompt.examples) and any(a.stay_on for _, a in prompt.examples)
    texts = {ex.instruction for name in ("project", "people") for ex in load_instruction_set(name=name)}
    assert not texts & {m["content"] for m in build_messages("x") if m["role"] == "user"}
    bad = tmp_path / "prompt.yaml"
    bad.write_text("system: hi\nretry: again\nexamples: []\n")
    with pytest.raises(ConfigError, match="must contain"):
        load_prompt(str(bad))
    bad.write_text("system: hi\nretry: '{error}'\nexamples: [{instruction: x, answer: {landmarks: []}}]\n")
    with pytest.raises(ConfigError, match="missing keys"):
        load_prompt(str(bad))


def test_config_validation_and_environment(monkeypatch, tmp_path):
    with pytest.raises(ConfigError, match="timeout_s"):
        LLMConfig(base_url="http://127.0.0.1:1/v1", timeout_s=0)
    with pytest.raises(ConfigError, match="response_format"):
        LLMConfig(base_url="http://127.0.0.1:1/v1", response_format="xml")
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("KITERUNNER_LLM_BASE_URL", raising=False)
    with pytest.raises(ConfigError, match="OPENAI_API_KEY"):
        LLMConfig.from_env()
    monkeypatch.setenv("KITERUNNER_LLM_BASE_URL", "http://127.0.0.1:9/v1")
    monkeypatch.setenv("KITERUNNER_LLM_MODEL", "llama3")
    monkeypatch.setenv("KITERUNNER_CACHE", str(tmp_path))
    extractor = make_extractor("openai", timeout_s=2.0)
    assert extractor.config.model == "llama3" and extractor.config.base_url == "http://127.0.0.1:9/v1"
    assert extractor.cache_dir == tmp_path / "llm"
    with pytest.raises(ConfigError, match="unknown LLM settings"):
        make_extractor("openai", temprature=0.5)


def test_cli_openai_backend_json_and_detail(server, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("KITERUNNER_CACHE", str(tmp_path))
    args = ["landmarks", "Go to the tall oak.", "--backend", "openai", "--base-url", server.base_url, "--model", "m"]
    assert main([*args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ["tall oak", "bench near the pond"]
    assert main([*args, "--detail"]) == 0
    assert InstructionParse.from_json(json.loads(capsys.readouterr().out)) == GOOD_PARSE
    assert main(["landmarks", "x", "--model", "m"]) == 2  # LLM options without the LLM backend
