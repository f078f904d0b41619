"""Landmark extraction by an LLM behind any OpenAI-compatible chat endpoint (GPT-4o as in the paper, or a local
Ollama / vLLM server), with an on-disk answer cache and a fall-back to the offline parser."""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import warnings
from dataclasses import dataclass, fields
from pathlib import Path

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.language.extractor import LandmarkExtractor, NoLandmarkError, normalise_phrase
from kiterunner.language.rules import RuleBasedExtractor
from kiterunner.outputs import atomic_write_bytes

RESPONSE_FORMATS = ("json_schema", "json_object", "none")

LANDMARK_SCHEMA = {
    "type": "object",
    "properties": {"landmarks": {"type": "array", "items": {"type": "string"}}},
    "required": ["landmarks"],
    "additionalProperties": False,
}

SYSTEM_PROMPT = (
    "You turn a robot navigation instruction into the ordered list of landmarks the robot must visit or pass. "
    "Rules: list landmarks in the order the robot will reach them, even when the sentence names them in another "
    "order ('stop at X after you pass Y' gives Y then X; 'before reaching X, pass Y' gives Y then X); a start "
    "landmark comes first. Copy each landmark in the instruction's own words, lower-cased, without a leading "
    "article, keeping its colour, size and relation to another object ('bench near the fountain'). Leave out "
    "verbs, directions (left, right, north), distances and polite words. Answer with JSON only: "
    '{"landmarks": ["...", "..."]}; an instruction that names no landmark gives {"landmarks": []}.'
)

# Few-shot examples: none of them is in the project's instruction set.
FEW_SHOT = (
    ("Please turn left at the old oak tree, then drive 30 metres to the blue mailbox.",
     ["old oak tree", "blue mailbox"]),
    ("Stop next to the white van after you pass the playground and the brick wall.",
     ["playground", "brick wall", "white van"]),
    ("Before you reach the tall flag pole, go past the bench by the pond.",
     ["bench by the pond", "tall flag pole"]),
    ("Head north for a bit and then turn around.", []),
)


class LLMFallbackWarning(UserWarning):
    """The LLM could not give an answer (timeout, HTTP error, malformed JSON): the offline parser answered."""


class LLMRequestError(KiterunnerError):
    """The LLM endpoint did not answer: timeout, connection failure or an HTTP error, after the retries."""


class LLMAnswerError(KiterunnerError):
    """The LLM's answer is not JSON of the form {"landmarks": [str, ...]}."""


def default_cache_dir() -> Path:
    """$KITERUNNER_CACHE/llm, else ~/.cache/kiterunner/llm."""
    root = os.environ.get("KITERUNNER_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "kiterunner") / "llm"


@dataclass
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


def build_messages(instruction: str) -> list[dict[str, str]]:
    """The chat prompt: system rules, the few-shot examples as turns, then the instruction."""
    messages = [{"role": "system", "content": SYSTEM_PROMPT}]
    for text, landmarks in FEW_SHOT:
        messages.append({"role": "user", "content": text})
        messages.append({"role": "assistant", "content": json.dumps({"landmarks": landmarks})})
    messages.append({"role": "user", "content": instruction.strip()})
    return messages


_FENCE = re.compile(r"^\s*```(?:json)?\s*(.*?)\s*```\s*$", re.DOTALL)


def parse_answer(content: str | None) -> list[str]:
    """The landmark list from the model's answer, checked against LANDMARK_SCHEMA (a ```json fence is allowed)."""
    if not content:
        raise LLMAnswerError("the LLM gave an empty answer")
    fenced = _FENCE.match(content)
    try:
        data = json.loads(fenced.group(1) if fenced else content)
    except ValueError as exc:
        raise LLMAnswerError(f"the LLM answer is not JSON: {content[:80]!r}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("landmarks"), list):
        raise LLMAnswerError(f'the LLM answer lacks a "landmarks" list: {content[:80]!r}')
    if not all(isinstance(x, str) for x in data["landmarks"]):
        raise LLMAnswerError(f'the LLM answer\'s "landmarks" are not all strings: {content[:80]!r}')
    return [p for p in (normalise_phrase(x) for x in data["landmarks"]) if p]


class OpenAIExtractor(LandmarkExtractor):
    """Asks an OpenAI-compatible chat endpoint for the ordered landmarks (a few-shot prompt, JSON answer)."""

    def __init__(self, config: LLMConfig | None = None):
        self.config = config if config is not None else LLMConfig.from_env()
        self._client = None
        self._response_format = self.config.response_format
        self._offline = RuleBasedExtractor()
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

    def extract(self, instruction: str) -> list[str]:
        messages = build_messages(instruction)
        key = self.cache_key(messages)
        landmarks = self._cached(key)
        if landmarks is None:
            try:
                landmarks = parse_answer(self._ask(messages))
            except (LLMRequestError, LLMAnswerError) as exc:
                return self._fall_back(instruction, exc)
            self._store(key, instruction, landmarks)
        if not landmarks:
            raise NoLandmarkError(instruction)
        return landmarks

    def _fall_back(self, instruction: str, exc: Exception) -> list[str]:
        reason = f"{type(exc).__name__}: {exc}"
        if not self.config.fallback:
            raise KiterunnerError(f"the LLM at {self.config.base_url or 'api.openai.com'} gave no usable answer "
                                  f"({reason})") from exc
        warnings.warn(f"LLM landmark extraction failed ({reason}); using the offline parser instead",
                      LLMFallbackWarning, stacklevel=3)
        return self._offline.extract(instruction)

    def _ask(self, messages: list[dict[str, str]]) -> str | None:
        client = self._get_client()
        import openai

        attempt = 0
        while True:
            kwargs = {"model": self.config.model, "messages": messages, "temperature": self.config.temperature,
                      "timeout": self.config.timeout_s}
            if self._response_format == "json_schema":
                kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                    "name": "landmarks", "schema": LANDMARK_SCHEMA, "strict": True}}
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

    def _cached(self, key: str) -> list[str] | None:
        if not self.config.use_cache:
            return None
        path = self._cache_path(key)
        try:
            entry = json.loads(path.read_text("utf-8"))
            landmarks = entry["landmarks"]
        except (OSError, ValueError, KeyError, TypeError):
            return None  # absent or damaged: ask again and overwrite
        if not isinstance(landmarks, list) or not all(isinstance(x, str) for x in landmarks):
            return None
        return landmarks

    def _store(self, key: str, instruction: str, landmarks: list[str]) -> None:
        if not self.config.use_cache:
            return
        try:
            self.cache_dir.mkdir(parents=True, exist_ok=True)
            entry = {"model": self.config.model, "instruction": instruction, "landmarks": landmarks}
            atomic_write_bytes(self._cache_path(key), json.dumps(entry).encode("utf-8"))
        except OSError as exc:
            warnings.warn(f"could not write the LLM cache in {self.cache_dir}: {exc}", stacklevel=3)
