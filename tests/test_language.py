"""Landmark extraction: the offline parser's sequencing rules, the LLM backend against a local OpenAI-compatible
server (answer, timeout, malformed JSON, retries, cache), the instruction set and the `landmarks` command."""

from __future__ import annotations

import io
import json
import threading
import time
import warnings
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from kiterunner.cli import main
from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.language import NoLandmarkError, RuleBasedExtractor, make_extractor, normalise_phrase
from kiterunner.language.instruction_set import heldout_by_rule, load_instruction_set
from kiterunner.language.llm import (LLMConfig, LLMFallbackWarning, OpenAIExtractor, build_messages,
                                     parse_answer)


@pytest.fixture(scope="module")
def parser() -> RuleBasedExtractor:
    return RuleBasedExtractor()


# -- offline parser ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("instruction, expected", [
    # plain sequencing: then, commas, semicolons, 'and', 'first ... finally'
    ("Go to the old well, then the wooden bridge, then the barn.", ["old well", "wooden bridge", "barn"]),
    ("Visit the pond, the orchard and the greenhouse.", ["pond", "orchard", "greenhouse"]),
    ("Drive to the kiosk; turn at the statue; stop at the gate.", ["kiosk", "statue", "gate"]),
    ("First find the scarecrow and finally stop at the tractor.", ["scarecrow", "tractor"]),
    # 'after' in the middle puts the clause it introduces first
    ("Stop at the red van after you pass the lamp post.", ["lamp post", "red van"]),
    ("Halt beside the shed once you have passed the well and the silo.", ["well", "silo", "shed"]),
    ("After passing the fountain, stop at the bench.", ["fountain", "bench"]),
    # 'before' puts its clause last, whether it comes first or last
    ("Before reaching the barn, go past the silo.", ["silo", "barn"]),
    ("Go past the silo before you reach the barn.", ["silo", "barn"]),
    # 'on the way to', 'via', 'past', 'passing'
    ("On the way to the chapel, pass the oak and the well.", ["oak", "well", "chapel"]),
    ("Pass the oak on the way to the chapel.", ["oak", "chapel"]),
    ("Go to the chapel via the old mill.", ["old mill", "chapel"]),
    ("Walk to the chapel past the cemetery gate.", ["cemetery gate", "chapel"]),
    ("Drive to the depot, passing the water tower.", ["water tower", "depot"]),
    # 'until', 'once you reach', 'from ... to'
    ("Keep going straight until you reach the hedge, then turn to the gazebo.", ["hedge", "gazebo"]),
    ("Once you reach the gazebo, turn left toward the pergola.", ["gazebo", "pergola"]),
    ("Turn left toward the pergola once you reach the gazebo.", ["gazebo", "pergola"]),
    ("Drive to the pergola from the gazebo.", ["gazebo", "pergola"]),
    # a subordinate clause set off by commas hangs on the clause after it
    ("Go to the gate, after passing the hut, stop at the well.", ["gate", "hut", "well"]),
])
def test_sequencing_constructions(parser, instruction, expected):
    assert parser.extract(instruction) == expected


@pytest.mark.parametrize("instruction, expected", [
    # verbs, directions, distances, politeness and generic route words are not landmarks
    ("Please kindly head north-east for about 25 metres, then turn sharp right at the blue mailbox.",
     ["blue mailbox"]),
    ("Could you drive 100 feet forward along the path and stop at the yellow tractor?", ["yellow tractor"]),
    ("Take the second left after the tall pine and make your way to the shed.", ["tall pine", "shed"]),
    ("Keep the pond on your left and continue slowly to the red barn.", ["pond", "red barn"]),
    # modifiers and relations stay with their noun, written as the user wrote them (lower-cased, no article)
    ("Go to the Large Blue Solar Panel next to the statue on the pedestal.",
     ["large blue solar panel next to the statue on the pedestal"]),
    ("Stop at the black and white gate.", ["black and white gate"]),
    # catalogue names keep nouns that look like verbs ('bus stop', 'sign')
    ("Stop at the bus stop, then turn left at the sign.", ["bus stop", "sign"]),
    # an unknown imperative verb opening a clause is dropped
    ("Zoom past the rusty barrel and trundle over to the haystack.", ["rusty barrel", "haystack"]),
])
def test_drops_what_is_not_a_landmark(parser, instruction, expected):
    assert parser.extract(instruction) == expected


@pytest.mark.parametrize("instruction", ["Go straight for 20 metres and turn left.", "Please stop.",
                                         "turn around, then head north", ""])
def test_no_landmark_is_a_clear_error(parser, instruction):
    with pytest.raises(NoLandmarkError, match="names no landmark"):
        parser.extract(instruction)


def test_normalise_phrase():
    assert normalise_phrase("  The  Red Bollard. ") == "red bollard"
    assert normalise_phrase("a statue on the pedestal") == "statue on the pedestal"


def test_instruction_set_is_big_varied_and_split_by_rule(parser):
    examples = load_instruction_set()
    assert len(examples) >= 120
    assert all(3 <= len(ex.landmarks) <= 5 for ex in examples)
    held = [ex for ex in examples if ex.split == "heldout"]
    assert all(heldout_by_rule(ex.id) == (ex.split == "heldout") for ex in examples)
    assert 0.35 <= len(held) / len(examples) <= 0.45
    words = " ".join(" ".join(ex.landmarks) for ex in examples)
    for synonym in ("bollard", "sculpture", "telephone box", "photovoltaic panel"):
        assert synonym in words


def test_instruction_set_rejects_a_broken_file(tmp_path):
    bad = tmp_path / "set.json"
    bad.write_text(json.dumps({"instructions": [{"id": 2, "split": "dev", "instruction": "x", "landmarks": ["x"]}]}))
    with pytest.raises(KiterunnerError, match="against the rule"):
        load_instruction_set(bad)
    bad.write_text("{not json")
    with pytest.raises(KiterunnerError, match="unreadable"):
        load_instruction_set(bad)


def test_language_never_imports_the_simulator():
    import subprocess
    import sys

    code = ("import sys, kiterunner.language, kiterunner.language.llm, kiterunner.language.cli; "
            "kiterunner.language.RuleBasedExtractor().extract('go to the gate'); "
            "assert not [m for m in sys.modules if m.startswith('kiterunner.world')], 'world imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_factory():
    assert isinstance(make_extractor(), RuleBasedExtractor)
    with pytest.raises(KiterunnerError, match="unknown landmark backend"):
        make_extractor("gpt5000")


# -- LLM backend against a local OpenAI-compatible server ---------------------------------------------------------

class FakeLLMServer:
    """POST /v1/chat/completions on 127.0.0.1; `mode` says how to answer; `requests` records the bodies."""

    def __init__(self):
        self.mode = "ok"
        self.answer = {"landmarks": ["The Tall Oak", "blue mailbox"]}
        self.requests: list[dict] = []
        self.sleep_s = 1.5
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                server.requests.append(body)
                mode = server.mode
                if self.path != "/v1/chat/completions":
                    return self._send(404, {"error": {"message": "not found"}})
                if mode == "sleep":
                    time.sleep(server.sleep_s)
                if mode == "no_schema" and body.get("response_format", {}).get("type") == "json_schema":
                    return self._send(400, {"error": {"message": "response_format json_schema is not supported"}})
                if mode == "flaky" and len(server.requests) == 1:
                    return self._send(503, {"error": {"message": "busy"}})
                content = "this is {not json" if mode == "malformed" else json.dumps(server.answer)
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
def llm_server():
    with FakeLLMServer() as server:
        yield server


def llm(server: FakeLLMServer, tmp_path, **overrides) -> OpenAIExtractor:
    settings = dict(model="test-model", base_url=server.base_url, timeout_s=5.0, max_retries=0, backoff_s=0.01,
                    cache_dir=str(tmp_path / "cache"))
    settings.update(overrides)
    return OpenAIExtractor(LLMConfig(**settings))


def test_llm_answer_is_validated_and_normalised(llm_server, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = llm(llm_server, tmp_path).extract("Turn at the tall oak and go to the blue mailbox.")
    assert got == ["tall oak", "blue mailbox"]
    body = llm_server.requests[0]
    assert body["model"] == "test-model"
    assert body["response_format"]["type"] == "json_schema"
    assert body["messages"][0]["role"] == "system" and len(body["messages"]) == 2 + 2 * 4
    assert body["messages"][-1]["content"] == "Turn at the tall oak and go to the blue mailbox."


def test_llm_timeout_falls_back_to_the_offline_parser(llm_server, tmp_path):
    llm_server.mode = "sleep"
    extractor = llm(llm_server, tmp_path, timeout_s=0.3)
    t0 = time.perf_counter()
    with pytest.warns(LLMFallbackWarning, match="offline parser"):
        got = extractor.extract("Stop at the kiosk after you pass the statue.")
    assert time.perf_counter() - t0 < 1.4  # did not wait for the server
    assert got == ["statue", "kiosk"]


def test_llm_malformed_json_falls_back_with_a_warning(llm_server, tmp_path):
    llm_server.mode = "malformed"
    with pytest.warns(LLMFallbackWarning, match="not JSON"):
        assert llm(llm_server, tmp_path).extract("Go to the gate, then the fountain.") == ["gate", "fountain"]
    # and a wrong shape is caught too
    llm_server.mode, llm_server.answer = "ok", {"places": ["gate"]}
    with pytest.warns(LLMFallbackWarning, match='"landmarks"'):
        llm(llm_server, tmp_path).extract("Go to the gate, then the fountain.")


def test_llm_failure_without_fallback_raises(llm_server, tmp_path):
    llm_server.mode = "malformed"
    with pytest.raises(KiterunnerError, match="no usable answer"):
        llm(llm_server, tmp_path, fallback=False).extract("Go to the gate.")


def test_llm_cache_hit_does_not_reach_the_server(llm_server, tmp_path):
    first = llm(llm_server, tmp_path).extract("Go to the tall oak, then the blue mailbox.")
    assert len(llm_server.requests) == 1
    second = llm(llm_server, tmp_path).extract("Go to the tall oak, then the blue mailbox.")  # a fresh instance
    assert second == first and len(llm_server.requests) == 1
    llm(llm_server, tmp_path, model="other-model").extract("Go to the tall oak, then the blue mailbox.")
    assert len(llm_server.requests) == 2  # the key includes the model
    llm(llm_server, tmp_path, use_cache=False).extract("Go to the tall oak, then the blue mailbox.")
    assert len(llm_server.requests) == 3


def test_llm_failed_answers_are_not_cached(llm_server, tmp_path):
    llm_server.mode = "malformed"
    with pytest.warns(LLMFallbackWarning):
        llm(llm_server, tmp_path).extract("Go to the gate.")
    llm_server.mode = "ok"
    assert llm(llm_server, tmp_path).extract("Go to the gate.") == ["tall oak", "blue mailbox"]
    assert len(llm_server.requests) == 2


def test_llm_retries_a_server_error_with_backoff(llm_server, tmp_path):
    llm_server.mode = "flaky"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert llm(llm_server, tmp_path, max_retries=1).extract("x") == ["tall oak", "blue mailbox"]
    assert len(llm_server.requests) == 2


def test_llm_without_structured_outputs_uses_json_object(llm_server, tmp_path):
    llm_server.mode = "no_schema"
    assert llm(llm_server, tmp_path).extract("x") == ["tall oak", "blue mailbox"]
    assert [r["response_format"]["type"] for r in llm_server.requests] == ["json_schema", "json_object"]


def test_llm_empty_answer_means_no_landmark(llm_server, tmp_path):
    llm_server.answer = {"landmarks": []}
    with pytest.raises(NoLandmarkError):
        llm(llm_server, tmp_path).extract("Turn around.")


def test_parse_answer_accepts_a_fenced_json_block():
    assert parse_answer('```json\n{"landmarks": ["A red post"]}\n```') == ["red post"]


def test_prompt_few_shot_examples_are_not_from_the_instruction_set():
    texts = {ex.instruction for ex in load_instruction_set()}
    assert not texts & {m["content"] for m in build_messages("x") if m["role"] == "user"}


def test_llm_config_validation_and_environment(monkeypatch, tmp_path):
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


# -- command line --------------------------------------------------------------------------------------------------

def test_cli_prints_landmarks(capsys):
    assert main(["landmarks", "Stop at the kiosk after you pass the statue."]) == 0
    assert capsys.readouterr().out.splitlines() == ["statue", "kiosk"]
    assert main(["landmarks", "Stop at the kiosk after you pass the statue.", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ["statue", "kiosk"]


def test_cli_reads_standard_input(capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO("go to the gate then the kiosk\nvisit the red car\n"))
    assert main(["landmarks", "--json"]) == 0
    assert [json.loads(line) for line in capsys.readouterr().out.splitlines()] == [["gate", "kiosk"], ["red car"]]


def test_cli_no_landmark_exits_2_with_one_line(capsys, monkeypatch):
    assert main(["landmarks", "turn left and go 20 m"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "names no landmark" in err
    monkeypatch.setattr("sys.stdin", io.StringIO("go to the gate\nturn left\n"))
    assert main(["landmarks"]) == 2
    captured = capsys.readouterr()
    assert captured.out.splitlines() == ["gate", ""]  # outputs stay aligned with the input lines
    assert "input line(s) 2" in captured.err


def test_cli_openai_backend(llm_server, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("KITERUNNER_CACHE", str(tmp_path))
    assert main(["landmarks", "Turn at the tall oak.", "--backend", "openai", "--base-url", llm_server.base_url,
                 "--model", "m", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ["tall oak", "blue mailbox"]
    assert main(["landmarks", "x", "--model", "m"]) == 2  # LLM options without the LLM backend
