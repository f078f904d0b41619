"""Landmark extraction by an LLM behind any OpenAI-compatible chat endpoint (GPT-4o as in the paper, or a local
Ollama / vLLM server): the instruction's parse asked for as JSON against PARSE_SCHEMA, validated, asked once more
with the problem when invalid, then answered by the offline parser; answers are cached on disk. The prompt is
prompt.yaml beside this file."""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
import json
import os
import re
import time
import warnings
from dataclasses import dataclass, fields
from pathlib import Path

import yaml

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.language.extractor import PARSE_SCHEMA, InstructionParse, LandmarkExtractor, ParseResultError
from kiterunner.language.place_filter import offline_extractor
from kiterunner.outputs import atomic_write_bytes

RESPONSE_FORMATS = ("json_schema", "json_object", "none")
PROMPT_FILE = "prompt.yaml"


@dataclass(frozen=True)
class Prompt:
    """The backend's prompt as read from prompt.yaml: the system message, the retry message ({error} is the
    problem found in the answer) and the few-shot examples (instruction, answer as a parse)."""

    system: str
    retry: str
    examples: tuple[tuple[str, InstructionParse], ...]


@functools.cache
def load_prompt(path: str | None = None) -> Prompt:
    """The prompt file (default: the packaged prompt.yaml), checked: every example's answer must match the schema."""
    source = Path(path) if path else importlib.resources.files("kiterunner") / "language" / PROMPT_FILE
    try:
        raw = yaml.safe_load(source.read_text("utf-8"))
        system, retry, examples = str(raw["system"]).strip(), str(raw["retry"]).strip(), raw["examples"]
        shots = tuple((str(e["instruction"]), InstructionParse.from_json(e["answer"])) for e in examples)
    except (OSError, yaml.YAMLError, KeyError, TypeError, ParseResultError) as exc:
        raise ConfigError(f"the LLM prompt file {source} is unusable: {exc}") from exc
    if "{error}" not in retry:
        raise ConfigError(f"the LLM prompt file {source}: 'retry' must contain {{error}}")
    return Prompt(system, retry, shots)


class LLMFallbackWarning(UserWarning):
    """The LLM could not give an answer (timeout, HTTP error, malformed JSON): the offline parser answered."""


class LLMRequestError(KiterunnerError):
    """The LLM endpoint did not answer: timeout, connection failure or an HTTP error, after the retries."""


class LLMAnswerError(KiterunnerError):
    """The LLM's answer is not JSON matching PARSE_SCHEMA."""


def default_cache_dir() -> Path:
    """$KITERUNNER_CACHE/llm, else ~/.cache/kiterunner/llm."""
    root = os.environ.get("KITERUNNER_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "kiterunner") / "llm"


@dataclass(frozen=True)
class LLMConfig:
    """Where and how to ask the LLM. Unset fields of `from_env` come from KITERUNNER_LLM_BASE_URL,
    KITERUNNER_LLM_MODEL and OPENAI_API_KEY."""

    model: str = "gpt-4o"
    base_url: str | None = None  # None: OpenAI's own endpoint
    api_key: str | None = None  # a local server needs none
    timeout_s: float = 30.0
    max_retries: int = 2  # further tries after a timeout, connection error, 429 or 5xx
    backoff_s: float = 1.0  # wait before retry k is backoff_s * 2**k
    response_format: str = "json_schema"  # json_schema, json_object (older servers) or none
    temperature: float = 0.0
    cache_dir: str | None = None  # None: default_cache_dir()
    use_cache: bool = True
    fallback: bool = True  # on failure answer with the offline parser and warn; False raises instead

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model.strip():
            raise ConfigError("LLM model name must be a non-empty string (set KITERUNNER_LLM_MODEL)")
        if not self.timeout_s > 0:
            raise ConfigError(f"LLM timeout_s must be > 0, got {self.timeout_s}")
        if not isinstance(self.max_retries, int) or self.max_retries < 0:
            raise ConfigError(f"LLM max_retries must be an integer >= 0, got {self.max_retries}")
        if self.backoff_s < 0:
            raise ConfigError(f"LLM backoff_s must be >= 0, got {self.backoff_s}")
        if self.response_format not in RESPONSE_FORMATS:
            raise ConfigError(f"LLM response_format must be one of {RESPONSE_FORMATS}, got {self.response_format!r}")
        if not 0.0 <= self.temperature <= 2.0:
            raise ConfigError(f"LLM temperature must be in [0, 2], got {self.temperature}")
        if self.base_url is None and not self.api_key:
            raise ConfigError("the openai landmark backend needs OPENAI_API_KEY, or KITERUNNER_LLM_BASE_URL for a "
                              "local OpenAI-compatible server")

    @classmethod
    def from_env(cls, **overrides) -> LLMConfig:
        unknown = set(overrides) - {f.name for f in fields(cls)}
        if unknown:
            raise ConfigError(f"unknown LLM settings {sorted(unknown)}")
        values = {"base_url": os.environ.get("KITERUNNER_LLM_BASE_URL") or None,
                  "model": os.environ.get("KITERUNNER_LLM_MODEL") or cls.model,
                  "api_key": os.environ.get("OPENAI_API_KEY") or None}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)


def build_messages(instruction: str, prompt: Prompt | None = None) -> list[dict[str, str]]:
    """The chat prompt: system rules, the few-shot examples as turns, then the instruction."""
    prompt = prompt or load_prompt()
    messages = [{"role": "system", "content": prompt.system}]
    for text, answer in prompt.examples:
        messages.append({"role": "user", "content": text})
        messages.append({"role": "assistant", "content": json.dumps(answer.to_json())})
    messages.append({"role": "user", "content": instruction.strip()})
    return messages


_FENCE = re.compile(r"^\s*```(?:json)?\s*(.*?)\s*```\s*$", re.DOTALL)


def parse_answer(content: str | None) -> InstructionParse:
    """The parse in the model's answer, checked against PARSE_SCHEMA (a ```json fence is allowed)."""
    if not content:
        raise LLMAnswerError("the answer is empty")
    fenced = _FENCE.match(content)
    try:
        data = json.loads(fenced.group(1) if fenced else content)
    except ValueError as exc:
        raise LLMAnswerError(f"the answer is not JSON ({exc.args[0]}): {content[:80]!r}") from exc
    try:
        return InstructionParse.from_json(data)
    except ParseResultError as exc:
        raise LLMAnswerError(f"the answer does not match the schema: {exc}") from exc


class OpenAIExtractor(LandmarkExtractor):
    """Asks an OpenAI-compatible chat endpoint for the instruction's parse (a few-shot prompt, JSON answer)."""

    def __init__(self, config: LLMConfig | None = None):
        self.config = config if config is not None else LLMConfig.from_env()
        self._client = None
        self._response_format = self.config.response_format
        self._offline = offline_extractor()
        self.cache_dir = Path(self.config.cache_dir) if self.config.cache_dir else default_cache_dir()

    def _get_client(self):
        if self._client is None:
            try:
                import openai
            except ImportError as exc:
                raise KiterunnerError("the openai landmark backend needs the openai package: "
                                      "pip install 'kiterunner[llm]'") from exc
            # Retries are ours (with backoff and a fall-back), so the client's own are off.
            self._client = openai.OpenAI(base_url=self.config.base_url, api_key=self.config.api_key or "unused",
                                         timeout=self.config.timeout_s, max_retries=0)
        return self._client

    def cache_key(self, messages: list[dict[str, str]]) -> str:
        blob = json.dumps({"model": self.config.model, "messages": messages,
                           "temperature": self.config.temperature}, sort_keys=True)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()

    def parse(self, instruction: str) -> InstructionParse:
        messages = build_messages(instruction)
        key = self.cache_key(messages)
        result = self._cached(key)
        if result is None:
            try:
                result = self._ask_valid(messages)
            except (LLMRequestError, LLMAnswerError) as exc:
                return self._fall_back(instruction, exc)
            self._store(key, instruction, result)
        return result

    def _ask_valid(self, messages: list[dict[str, str]]) -> InstructionParse:
        """The answer's parse; an invalid answer is sent back once with what is wrong with it."""
        content = self._ask(messages)
        try:
            return parse_answer(content)
        except LLMAnswerError as exc:
            retry = [*messages, {"role": "assistant", "content": content or ""},
                     {"role": "user", "content": load_prompt().retry.format(error=exc)}]
            try:
                return parse_answer(self._ask(retry))
            except LLMAnswerError as again:
                raise LLMAnswerError(f"{again} (after a retry; first answer: {exc})") from again

    def _fall_back(self, instruction: str, exc: Exception) -> InstructionParse:
        reason = f"{type(exc).__name__}: {exc}"
        if not self.config.fallback:
            raise KiterunnerError(f"the LLM at {self.config.base_url or 'api.openai.com'} gave no usable answer "
                                  f"({reason})") from exc
        warnings.warn(f"LLM landmark extraction failed ({reason}); using the offline parser instead",
                      LLMFallbackWarning, stacklevel=4)
        return self._offline.parse(instruction)

    def _ask(self, messages: list[dict[str, str]]) -> str | None:
        client = self._get_client()
        import openai

        attempt = 0
        while True:
            kwargs = {"model": self.config.model, "messages": messages, "temperature": self.config.temperature,
                      "timeout": self.config.timeout_s}
            if self._response_format == "json_schema":
                kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                    "name": "instruction_parse", "schema": PARSE_SCHEMA, "strict": True}}
            elif self._response_format == "json_object":
                kwargs["response_format"] = {"type": "json_object"}
            try:
                response = client.chat.completions.create(**kwargs)
            except openai.BadRequestError as exc:
                if self._response_format == "json_schema" and "response_format" in str(exc):
                    self._response_format = "json_object"  # a server without structured outputs
                    continue
                raise LLMRequestError(f"the LLM endpoint refused the request: {exc}") from exc
            except (openai.APITimeoutError, openai.APIConnectionError, openai.RateLimitError,
                    openai.InternalServerError) as exc:
                if attempt >= self.config.max_retries:
                    raise LLMRequestError(f"no answer after {attempt + 1} tries: {type(exc).__name__}: {exc}") from exc
                time.sleep(self.config.backoff_s * 2 ** attempt)
                attempt += 1
                continue
            except openai.OpenAIError as exc:
                raise LLMRequestError(f"{type(exc).__name__}: {exc}") from exc
            try:
                return response.choices[0].message.content
            except (AttributeError, IndexError, TypeError) as exc:
                raise LLMAnswerError(f"the LLM response has no message: {exc}") from exc

    def _cache_path(self, key: str) -> Path:
        return self.cache_dir / f"{key}.json"

    def _cached(self, key: str) -> InstructionParse | None:
        if not self.config.use_cache:
            return None
        try:
            entry = json.loads(self._cache_path(key).read_text("utf-8"))
            return InstructionParse.from_json(entry["parse"])
        except (OSError, ValueError, KeyError, TypeError, ParseResultError):
            return None  # absent or damaged: ask again and overwrite

    def _store(self, key: str, instruction: str, result: InstructionParse) -> None:
        if not self.config.use_cache:
            return
        try:
            self.cache_dir.mkdir(parents=True, exist_ok=True)
            entry = {"model": self.config.model, "instruction": instruction, "parse": result.to_json()}
            atomic_write_bytes(self._cache_path(key), json.dumps(entry).encode("utf-8"))
        except OSError as exc:
            warnings.warn(f"could not write the LLM cache in {self.cache_dir}: {exc}", stacklevel=3)
